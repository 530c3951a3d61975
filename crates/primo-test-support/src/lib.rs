//! Helpers for primo's tests: where the shared mocap lives, temporary directories, running the
//! `primo` binary and the Node tools, and measuring feet in written BVH ([`feet`]).
//!
//! A dev-dependency only: nothing a user links depends on it.
#![allow(missing_docs, clippy::unwrap_used)]

pub mod feet;

use std::path::PathBuf;

/// Report that (part of) the running test does not run, and why. The test binary prints
/// one summary per reason when it exits, after its `test result` line, on the standard error
/// stream (which the test harness does not capture, so it shows in a plain `cargo test`; each
/// such line starts with `SKIPPED`). Under CI ([`under_ci`], set by `.ci/run`) a skip is a
/// failure instead: CI has every input.
pub fn skip(reason: &str) {
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test").to_string();
    assert!(!under_ci(), "{test} would skip under CI: {reason}");
    static REGISTER: std::sync::Once = std::sync::Once::new();
    REGISTER.call_once(|| {
        // SAFETY: `atexit` only stores the pointer of a function that lives as long as the
        // process; the C runtime calls it once, at exit, after `main` returned.
        #[allow(unsafe_code)]
        unsafe {
            atexit(print_skips);
        }
    });
    let mut skips = SKIPS.lock().unwrap_or_else(|e| e.into_inner());
    if !skips.iter().any(|(t, r)| *t == test && r == reason) {
        skips.push((test, reason.to_string()));
    }
}

#[allow(unsafe_code)]
unsafe extern "C" {
    fn atexit(callback: extern "C" fn()) -> std::ffi::c_int;
}

/// The skips of this test binary: (test, reason).
static SKIPS: std::sync::Mutex<Vec<(String, String)>> = std::sync::Mutex::new(Vec::new());

/// At exit: one line per reason, naming the binary and the tests.
extern "C" fn print_skips() {
    use std::io::Write;
    let skips = SKIPS.lock().unwrap_or_else(|e| e.into_inner());
    let binary = std::env::args()
        .next()
        .and_then(|a| {
            let stem = std::path::Path::new(&a)
                .file_stem()?
                .to_string_lossy()
                .into_owned();
            // cargo names test binaries `NAME-HASH`.
            Some(match stem.rsplit_once('-') {
                Some((name, hash)) if hash.chars().all(|c| c.is_ascii_hexdigit()) => {
                    name.to_string()
                }
                _ => stem,
            })
        })
        .unwrap_or_default();
    let mut reasons: Vec<&str> = Vec::new();
    for (_, r) in skips.iter() {
        if !reasons.contains(&r.as_str()) {
            reasons.push(r);
        }
    }
    let mut err = std::io::stderr().lock();
    for reason in reasons {
        let mut tests: Vec<&str> = skips
            .iter()
            .filter(|(_, r)| r == reason)
            .map(|(t, _)| t.as_str())
            .collect();
        tests.sort_unstable();
        let _ = writeln!(
            err,
            "SKIPPED in {} test{} of `{binary}`: {reason} ({})",
            tests.len(),
            if tests.len() == 1 { "" } else { "s" },
            tests.join(", ")
        );
    }
}

/// Whether the tests run under CI: `$CI` set to anything but empty, `0` or `false`.
pub fn under_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !matches!(v.as_str(), "" | "0" | "false"))
}

/// `$PRIMO_MOCAP_DIR`, else `../shared/mocap` beside the checkout. `None` (with a [`skip`]
/// line; a failure under CI) when absent.
pub fn mocap_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("PRIMO_MOCAP_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/mocap"),
    };
    if dir.join("manifest.json").is_file() {
        Some(dir)
    } else {
        skip(&format!(
            "what reads the shared mocap does not run: no manifest.json in {} (set PRIMO_MOCAP_DIR)",
            dir.display()
        ));
        None
    }
}

/// The shared mocap's `styles/` folder, or `None` (with a [`skip`] line) when it or the
/// shared mocap is absent.
pub fn styles_dir() -> Option<PathBuf> {
    let styles = mocap_dir()?.join("styles");
    if styles.join("manifest.json").is_file() {
        Some(styles)
    } else {
        skip(&format!(
            "what reads the style clips does not run: no manifest.json in {}",
            styles.display()
        ));
        None
    }
}

/// The shared mocap's `behaviours/` folder (waves, hand raises, a bow, a call, a kick, a
/// dash), or `None` (with a [`skip`] line) when it or the shared mocap is absent.
pub fn behaviours_dir() -> Option<PathBuf> {
    let dir = mocap_dir()?.join("behaviours");
    if dir.join("manifest.json").is_file() {
        Some(dir)
    } else {
        skip(&format!(
            "what reads the behaviour clips does not run: no manifest.json in {}",
            dir.display()
        ));
        None
    }
}

/// The seven walk styles of the shared style set, in file-name order.
pub const WALK_STYLES: [&str; 7] = [
    "active",
    "elderly",
    "exhausted",
    "feminine",
    "masculine",
    "normal",
    "youthful",
];

/// The style set's walk takes `bandai2_walk_<style>_001.bvh`, read, with their file names
/// ([`WALK_STYLES`] order), or `None` (with a [`skip`] line) when the folder is absent.
pub fn style_walks() -> Option<Vec<(primo_bvh::Bvh, String)>> {
    let dir = styles_dir()?;
    Some(
        WALK_STYLES
            .iter()
            .map(|s| {
                let f = format!("bandai2_walk_{s}_001.bvh");
                let bvh = primo_bvh::read_file(dir.join(&f))
                    .unwrap_or_else(|e| panic!("{}: {e}", dir.join(&f).display()));
                (bvh, f)
            })
            .collect(),
    )
}

/// Whether `chromium` runs; if not, a [`skip`] line (a failure under CI).
pub fn chromium_available() -> bool {
    let ok = std::process::Command::new("chromium")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        skip("chromium is not installed (.ci/run installs it)");
    }
    ok
}

pub struct Entry {
    pub file: String,
    pub frames_declared: usize,
    pub frames_in_file: usize,
    pub joints: usize,
    pub end_sites: usize,
    pub channels: usize,
    pub fps: f64,
    pub root: String,
    pub root_channels: Vec<String>,
}

pub fn manifest(dir: &std::path::Path) -> Vec<Entry> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).expect("manifest.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("manifest is JSON");
    let files = v["files"].as_array().expect("files array");
    files
        .iter()
        .map(|f| Entry {
            file: f["file"].as_str().unwrap().to_string(),
            frames_declared: f["frames_declared"].as_u64().unwrap() as usize,
            frames_in_file: f["frames_in_file"].as_u64().unwrap() as usize,
            joints: f["joints"].as_u64().unwrap() as usize,
            end_sites: f["end_sites"].as_u64().unwrap() as usize,
            channels: f["channels"].as_u64().unwrap() as usize,
            fps: f["fps"].as_f64().unwrap(),
            root: f["root"].as_str().unwrap().to_string(),
            root_channels: f["root_channels"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_str().unwrap().to_string())
                .collect(),
        })
        .collect()
}

/// The `primo` binary under test (set by cargo for primo-cli's integration tests).
pub fn primo_exe() -> PathBuf {
    PathBuf::from(
        std::env::var_os("CARGO_BIN_EXE_primo").expect("run through cargo test -p primo-cli"),
    )
}

/// Runs the `primo` binary with these arguments and captures its output.
pub fn primo<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Output {
    std::process::Command::new(primo_exe())
        .args(args)
        .output()
        .expect("run primo")
}

/// Panics, showing `what` and the command's stderr, unless it exited successfully.
pub fn assert_success(out: &std::process::Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `node SCRIPT ARGS...` with a script of a `tools/` package (see [`node_tool`]).
pub fn node<S: AsRef<std::ffi::OsStr>>(
    tool: &std::path::Path,
    script: &str,
    args: &[S],
) -> std::process::Output {
    std::process::Command::new("node")
        .arg(tool.join(script))
        .args(args)
        .output()
        .expect("run node")
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh temporary directory, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("primo-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A Node tool folder under `tools/` with its npm package installed, or `None` with a
/// [`skip`] line (a failure under CI).
pub fn node_tool(folder: &str, package: &str) -> Option<PathBuf> {
    let tool = repo_root().join("tools").join(folder);
    let ready = tool
        .join("node_modules")
        .join(package)
        .join("package.json")
        .is_file()
        && std::process::Command::new("node")
            .arg("--version")
            .output()
            .is_ok();
    if ready {
        return Some(tool);
    }
    skip(&format!(
        "{package} is not installed (run `npm ci` in tools/{folder}; it needs Node and npm)"
    ));
    None
}

/// Blender (Debian's `blender` package), or `None` with a printed reason. Under CI a missing
/// Blender is a failure, not a skip.
pub fn blender() -> Option<PathBuf> {
    let exe = std::env::var_os("PRIMO_BLENDER")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("blender"));
    let works = std::process::Command::new(&exe)
        .args(["-b", "--factory-startup", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if works {
        return Some(exe);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI must install Blender (apt-get install blender python3-numpy)"
    );
    eprintln!("SKIPPED: Blender not installed (apt-get install blender python3-numpy)");
    None
}

/// Run `primo demo --seconds 6 --fps 15 --out DIR` from the repository root and return its
/// standard output.
pub fn run_demo(out_dir: &std::path::Path) -> String {
    let out = std::process::Command::new(primo_exe())
        .current_dir(repo_root())
        .args(["demo", "--seconds", "6", "--fps", "15", "--out"])
        .arg(out_dir)
        .output()
        .expect("run primo demo");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// What [`trained`] learns a clip as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Learn {
    /// A gait (`primo_learn::train`).
    Gait,
    /// A move played once (`primo_learn::train_once`).
    Once,
}

/// The clip at `path` trained as `learn` with the default parameters, once per test binary:
/// the tests of every file that ask for the same clip share one training (a caller that asks
/// while another trains it waits). The model's name is the file's name. Panics naming the
/// clip when it does not read or train.
pub fn trained(path: &std::path::Path, learn: Learn) -> primo_model::ModelFile {
    use std::collections::BTreeMap;
    use std::sync::{Arc, Mutex, OnceLock};
    type Slot = Arc<OnceLock<primo_model::ModelFile>>;
    static MODELS: Mutex<BTreeMap<(PathBuf, Learn), Slot>> = Mutex::new(BTreeMap::new());
    let slot = {
        let mut models = MODELS.lock().unwrap_or_else(|e| e.into_inner());
        models
            .entry((path.to_path_buf(), learn))
            .or_default()
            .clone()
    };
    slot.get_or_init(|| {
        let bvh = primo_bvh::read_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let params = primo_learn::TrainParams::new();
        let model = match learn {
            Learn::Gait => primo_learn::train(&bvh, &name, &params, &|_| {}).map(|r| r.model),
            Learn::Once => primo_learn::train_once(&bvh, &name, &params, &|_| {}).map(|r| r.model),
        };
        model.unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    })
    .clone()
}

/// Data shaped as training gives an SVR: `n` phases on three rings (radii 0.8, 1.0, 1.2) and
/// a two-harmonic target `sin(2 phi) + 0.3 cos(phi + 0.4)`, plus, with a seed, deterministic
/// noise uniform in `[-0.025, 0.025]`. The SVR solver's tests, its cross-check against
/// linfa-svm and its benchmark (noise-free, as `tools/svr-compare` fits it) share it.
pub fn svr_rings(n: usize, noise_seed: Option<u64>) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut state = noise_seed.unwrap_or(0);
    let mut noise = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let scale = if noise_seed.is_some() { 0.05 } else { 0.0 };
    let mut x = Vec::new();
    let mut y = Vec::new();
    for s in 0..n {
        let phi = std::f64::consts::TAU * s as f64 / n as f64;
        for r in [0.8, 1.0, 1.2] {
            x.push([r * phi.cos(), r * phi.sin()]);
            y.push((2.0 * phi).sin() + 0.3 * (phi + 0.4).cos() + scale * noise());
        }
    }
    (x, y)
}

/// Fails naming the files of `dir` (`*.rs`) that `root` (a file in `dir` that is a test
/// binary's crate root) does not declare as a module (`mod NAME;`, or `#[path = "FILE"]`
/// before a `mod`). The crates build each test folder as one binary (`autotests = false`), so a
/// new file that is not declared would never run.
pub fn assert_every_test_file_is_a_module(dir: &std::path::Path, root: &str) {
    let text = std::fs::read_to_string(dir.join(root))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.join(root).display()));
    let mut declared = std::collections::BTreeSet::new();
    for line in text.lines().map(str::trim) {
        if let Some(file) = line
            .strip_prefix("#[path = \"")
            .and_then(|l| l.strip_suffix("\"]"))
        {
            declared.insert(file.to_string());
        } else if let Some(name) = line.strip_prefix("mod ").and_then(|l| l.strip_suffix(';')) {
            declared.insert(format!("{name}.rs"));
        }
    }
    let missing: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".rs") && f != root && !declared.contains(f))
        .collect();
    assert!(
        missing.is_empty(),
        "{} does not declare {missing:?} as modules: they would never run",
        dir.join(root).display()
    );
}
