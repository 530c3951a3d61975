//! Output directories (`simulate --out`, `demo --out`) that never eat user data.
//!
//! Rules (README "Output directories"):
//!
//! * The target is resolved before any check: a symbolic link given as `--out` is refused; the
//!   part of the path that exists is canonicalised (symbolic links and `..` resolved), and a
//!   `..` after a missing directory is refused (`typo/../Documents` would otherwise resolve only
//!   once `typo` had been created).
//! * The current working directory, or a directory holding it, is never replaced.
//! * An existing target is replaced only when every entry in it is a regular file listed in its
//!   marker file (`.primo-simulate`), which is primo's manifest of the files it wrote. Anything
//!   else, such as a file a user added, makes primo refuse and name that entry. An empty
//!   directory may be replaced.
//! * Files are written into a temporary sibling `.NAME.primo-tmp-PID` (a name longer than 64
//!   bytes shortened to its first 32 characters and a hash, so every name can be written), whose marker lists each
//!   file before the file is created. On Linux the complete new directory and the old one are
//!   then swapped in one `renameat2(RENAME_EXCHANGE)`; elsewhere (or when the file system cannot
//!   exchange) the old directory is renamed aside to `.NAME.primo-old-PID` and the new one
//!   renamed in. Only then are the old files deleted, by the old manifest. A kill at any point
//!   leaves the complete old or the complete new output under the final name (with the
//!   two-rename fallback, a kill between the renames leaves the old output aside, and the next
//!   run renames it back).
//! * Leftover temporaries of other runs are cleaned up only when their owner process (the PID
//!   in the name) is gone: `/proc/PID` on Linux; on systems without `/proc` they are left alone.

use anyhow::{Context, Result, bail};
use std::io::Write as _;
use std::path::{Component, Path, PathBuf};

/// The marker and manifest file in every directory primo writes.
pub const MARKER: &str = ".primo-simulate";

const MARKER_HEADER: &str =
    "primo output directory: primo replaces it only while it holds nothing but these files";

/// Test hook: with `PRIMO_DEBUG_OUT_STEPS=1` every step of a directory write prints
/// `primo-debug-step: WHAT` on stderr and waits for a line on stdin, so a test can kill the
/// process at a chosen step.
fn debug_step(what: &str) {
    if std::env::var_os("PRIMO_DEBUG_OUT_STEPS").is_some() {
        eprintln!("primo-debug-step: {what}");
        let mut line = String::new();
        let _ = std::io::stdin().read_line(&mut line);
    }
}

/// A directory being written: files go into a temporary sibling until [`OutDir::commit`].
pub struct OutDir {
    target: PathBuf,
    parent: PathBuf,
    name: String,
    tmp: PathBuf,
    marker: std::fs::File,
    files: Vec<String>,
    committed: bool,
}

/// Resolve `--out`: refuse a symbolic link and `..` after a missing directory; canonicalise
/// the existing part.
pub fn resolve(out: &Path) -> Result<PathBuf> {
    if out.as_os_str().is_empty() {
        bail!("--out is empty");
    }
    // `components()` drops a trailing `/` and `.`, so `link/` and `link/.` are checked as `link`.
    let normal: PathBuf = out.components().collect();
    if std::fs::symlink_metadata(&normal).is_ok_and(|m| m.file_type().is_symlink()) {
        bail!(
            "--out {} is a symbolic link: primo does not replace links; give the directory itself",
            out.display()
        );
    }
    let cwd = std::env::current_dir().context("reading the current directory")?;
    let abs = if out.is_absolute() {
        out.to_path_buf()
    } else {
        cwd.join(out)
    };
    let mut existing = PathBuf::new();
    let mut missing: Vec<std::ffi::OsString> = Vec::new();
    for comp in abs.components() {
        if missing.is_empty() {
            let next = existing.join(comp.as_os_str());
            if std::fs::symlink_metadata(&next).is_ok() {
                existing = next;
                continue;
            }
        }
        match comp {
            Component::CurDir => {}
            Component::ParentDir => bail!(
                "--out {}: `..` after the missing directory {}: primo resolves a path only where it exists; create the directory or give the path without `..`",
                out.display(),
                existing
                    .join(missing.first().map(PathBuf::from).unwrap_or_default())
                    .display()
            ),
            Component::Normal(n) => missing.push(n.to_os_string()),
            Component::Prefix(_) | Component::RootDir => {}
        }
    }
    let mut target = std::fs::canonicalize(&existing)
        .with_context(|| format!("resolving --out {}", out.display()))?;
    for m in missing {
        target.push(m);
    }
    Ok(target)
}

/// Check that an existing directory is primo's own output: every entry a regular file listed
/// in its manifest. Returns the listed names (empty for an empty directory).
fn check_replaceable(dir: &Path) -> Result<Vec<String>> {
    let mut entries: Vec<(String, std::fs::FileType)> = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let e = e.with_context(|| format!("reading {}", dir.display()))?;
        let ft = e
            .file_type()
            .with_context(|| format!("reading {}", e.path().display()))?;
        entries.push((e.file_name().to_string_lossy().into_owned(), ft));
    }
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    let has_marker = entries.iter().any(|(n, ft)| n == MARKER && ft.is_file());
    if !has_marker {
        if let Some((first, _)) = entries.first() {
            bail!(
                "{} exists and primo did not write it (it has no {MARKER} file; it holds {first}): primo only replaces its own output; choose another --out",
                dir.display()
            );
        }
        return Ok(Vec::new());
    }
    let listed = read_manifest(&dir.join(MARKER))?;
    for (name, ft) in &entries {
        if name == MARKER {
            continue;
        }
        if !listed.iter().any(|l| l == name) {
            bail!(
                "{} holds {name}, which primo did not write: primo only replaces its own output; move {name} away or choose another --out",
                dir.display()
            );
        }
        if !ft.is_file() {
            bail!(
                "{} holds {name}, which is not a regular file primo wrote: move it away or choose another --out",
                dir.display()
            );
        }
    }
    Ok(listed)
}

/// Whether this process may create and remove entries in `dir` (`access(W_OK)` on Linux,
/// which also knows root's rights; elsewhere the permission bits).
fn writable(dir: &Path) -> bool {
    #[cfg(target_os = "linux")]
    {
        rustix::fs::access(dir, rustix::fs::Access::WRITE_OK).is_ok()
    }
    #[cfg(not(target_os = "linux"))]
    {
        std::fs::metadata(dir).is_ok_and(|m| !m.permissions().readonly())
    }
}

/// The files a marker lists. Markers of primo before manifests (`written by primo simulate`)
/// list nothing; their outputs are recognised by primo's own file names.
fn read_manifest(marker: &Path) -> Result<Vec<String>> {
    let meta = std::fs::symlink_metadata(marker)
        .with_context(|| format!("reading {}", marker.display()))?;
    if meta.len() > 16 << 20 {
        bail!("{}: too large for a primo manifest", marker.display());
    }
    let text =
        std::fs::read_to_string(marker).with_context(|| format!("reading {}", marker.display()))?;
    if text.starts_with("written by primo simulate") {
        return Ok(legacy_names(marker.parent().unwrap_or(Path::new("."))));
    }
    Ok(text
        .lines()
        .filter_map(|l| l.strip_prefix("file "))
        .map(str::to_string)
        .collect())
}

/// Names that primo versions without a manifest wrote (`simulate` and `demo`).
fn legacy_names(dir: &Path) -> Vec<String> {
    let fixed = [
        "phases.csv",
        "model.primo.json",
        "report.md",
        "dispersion.svg",
        "sources.svg",
        "stability.svg",
        "index.html",
    ];
    let digits = |s: &str| s.len() >= 3 && s.bytes().all(|b| b.is_ascii_digit());
    let is_legacy = |n: &str| {
        if fixed.contains(&n) {
            return true;
        }
        let movie = |rest: &str| {
            rest.strip_prefix("movie")
                .and_then(|r| r.get(..1).map(|d| (d, &r[1..])))
                .filter(|(d, _)| ("1"..="9").contains(d))
                .map(|(_, r)| r.to_string())
        };
        if let Some(r) = n
            .strip_prefix("character_")
            .and_then(|r| r.strip_suffix(".bvh"))
        {
            return digits(r);
        }
        if let Some(r) = movie(n) {
            if r == ".glb" || r == "_phases.csv" {
                return true;
            }
            if let Some(c) = r
                .strip_prefix("_character_")
                .and_then(|c| c.strip_suffix(".bvh"))
            {
                return digits(c);
            }
        }
        false
    };
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| is_legacy(n))
        .collect()
}

/// Delete the listed regular files and the marker from `dir`, then the directory if it is
/// empty. Returns the first entry left behind, if any.
fn remove_listed(dir: &Path, listed: &[String]) -> Result<Option<String>> {
    let mut left = None;
    let mut names: Vec<(String, std::fs::FileType)> = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let e = e.with_context(|| format!("reading {}", dir.display()))?;
        let ft = e
            .file_type()
            .with_context(|| format!("reading {}", e.path().display()))?;
        names.push((e.file_name().to_string_lossy().into_owned(), ft));
    }
    names.sort_by(|a, b| a.0.cmp(&b.0));
    // The marker goes last, so an interrupted clean-up can be finished by the next run.
    for (name, ft) in names.iter().filter(|(n, _)| n != MARKER) {
        if ft.is_file() && listed.iter().any(|l| l == name) {
            let p = dir.join(name);
            std::fs::remove_file(&p).with_context(|| format!("deleting {}", p.display()))?;
            debug_step(&format!("deleted old {name}"));
        } else if left.is_none() {
            left = Some(name.clone());
        }
    }
    if left.is_none() {
        let m = dir.join(MARKER);
        if m.is_file() {
            std::fs::remove_file(&m).with_context(|| format!("deleting {}", m.display()))?;
        }
        std::fs::remove_dir(dir).with_context(|| format!("removing {}", dir.display()))?;
        debug_step("removed old directory");
    }
    Ok(left)
}

use primo_bvh::owner_alive;

/// The target's name as it appears in its temporary siblings' names: itself up to 64 bytes,
/// else its first 32 characters, `~` and a 64-bit FNV-1a hash of the whole name, so that
/// `.TAG.primo-tmp-PID` stays far below the 255 bytes a file system takes for any name the
/// target can have.
fn tag(name: &str) -> String {
    if name.len() <= 64 {
        return name.to_string();
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    let head: String = name.chars().take(32).collect();
    format!("{head}~{h:016x}")
}

/// Clean up `.NAME.primo-tmp-PID` and `.NAME.primo-old-PID` siblings whose owner is gone. An
/// old directory set aside by a run killed between its two renames is renamed back when the
/// target is missing.
fn clean_stale(parent: &Path, name: &str, target: &Path) -> Result<()> {
    let Ok(rd) = std::fs::read_dir(parent) else {
        return Ok(());
    };
    let tmp_prefix = format!(".{}.primo-tmp-", tag(name));
    let old_prefix = format!(".{}.primo-old-", tag(name));
    let mut stale: Vec<(PathBuf, bool)> = Vec::new();
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let (rest, is_old) = match (n.strip_prefix(&tmp_prefix), n.strip_prefix(&old_prefix)) {
            (Some(r), _) => (r, false),
            (_, Some(r)) => (r, true),
            _ => continue,
        };
        let Ok(pid) = rest.parse::<u32>() else {
            continue;
        };
        if e.file_type().is_ok_and(|t| t.is_dir()) && !owner_alive(pid) {
            stale.push((e.path(), is_old));
        }
    }
    stale.sort();
    for (dir, is_old) in stale {
        let marker = dir.join(MARKER);
        if !marker.is_file() {
            // Not (or no longer) a primo directory with a manifest: only an empty one goes.
            let _ = std::fs::remove_dir(&dir);
            continue;
        }
        if is_old && std::fs::symlink_metadata(target).is_err() {
            std::fs::rename(&dir, target).with_context(|| {
                format!(
                    "restoring {} from {} (left by an interrupted run)",
                    target.display(),
                    dir.display()
                )
            })?;
            continue;
        }
        // A leftover that cannot be removed (read-only, say) is reported, never a reason to
        // refuse this run.
        match read_manifest(&marker).and_then(|listed| remove_listed(&dir, &listed)) {
            Ok(None) => {}
            Ok(Some(left)) => eprintln!(
                "warning: left {}: it holds {left}, which primo did not write",
                dir.display()
            ),
            Err(e) => eprintln!(
                "warning: could not remove {}, left by an interrupted run ({e:#}); delete it by hand when convenient",
                dir.display()
            ),
        }
    }
    Ok(())
}

impl OutDir {
    /// Resolve and check `out` without changing anything (to refuse a bad `--out` before a
    /// long run); [`OutDir::begin`] checks again.
    pub fn check(out: &Path) -> Result<()> {
        Self::plan(out).map(|_| ())
    }

    fn plan(out: &Path) -> Result<(PathBuf, PathBuf, String)> {
        let target = resolve(out)?;
        let (Some(parent), Some(name)) = (target.parent(), target.file_name()) else {
            bail!(
                "--out {} resolves to {}, which primo cannot replace",
                out.display(),
                target.display()
            );
        };
        let (parent, name) = (parent.to_path_buf(), name.to_string_lossy().into_owned());
        let cwd = std::env::current_dir()
            .and_then(std::fs::canonicalize)
            .context("reading the current directory")?;
        if cwd.starts_with(&target) {
            bail!(
                "--out {} is {}, which is (or holds) the current directory: primo does not replace the directory it runs in; run it from elsewhere or choose another --out",
                out.display(),
                target.display()
            );
        }
        if let Some(file) = target.ancestors().skip(1).find(|a| a.exists())
            && !file.is_dir()
        {
            bail!(
                "--out {}: {} is a file, not a directory",
                out.display(),
                file.display()
            );
        }
        match std::fs::symlink_metadata(&target) {
            Ok(m) if m.is_dir() => {
                check_replaceable(&target)?;
                crate::output::refuse_inputs_inside("--out", &target)?;
                if !writable(&target) {
                    bail!(
                        "--out {}: primo cannot remove its old files there (the directory is read-only): make it writable (chmod u+w {}) or choose another --out",
                        out.display(),
                        target.display()
                    );
                }
            }
            Ok(_) => bail!("--out {} exists and is not a directory", target.display()),
            Err(_) => {}
        }
        Ok((target, parent, name))
    }

    /// Resolve and check `out`, then open a temporary directory beside it. Nothing outside
    /// the temporary directory changes until [`OutDir::commit`] (except that missing parent
    /// directories are created).
    pub fn begin(out: &Path) -> Result<OutDir> {
        let (target, parent, name) = Self::plan(out)?;
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("creating {}", parent.display()))?;
        clean_stale(&parent, &name, &target)?;
        let tmp = parent.join(format!(".{}.primo-tmp-{}", tag(&name), std::process::id()));
        if std::fs::symlink_metadata(&tmp).is_ok() {
            bail!(
                "{} exists (another primo with this process id?): remove it or choose another --out",
                tmp.display()
            );
        }
        std::fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let marker = std::fs::File::create(tmp.join(MARKER))
            .and_then(|mut f| {
                writeln!(f, "{MARKER_HEADER}")?;
                Ok(f)
            })
            .with_context(|| format!("writing {}", tmp.join(MARKER).display()));
        let marker = match marker {
            Ok(m) => m,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&tmp);
                return Err(e);
            }
        };
        debug_step("created temporary directory");
        Ok(OutDir {
            target,
            parent,
            name,
            tmp,
            marker,
            files: Vec::new(),
            committed: false,
        })
    }

    /// The resolved target directory.
    #[allow(dead_code)]
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Create file `name` in the temporary directory (listed in the manifest first).
    pub fn create(&mut self, name: &str) -> Result<std::io::BufWriter<std::fs::File>> {
        if name.is_empty() || name.contains(['/', '\\', '\n']) || name == MARKER {
            bail!("internal: bad output file name {name:?}");
        }
        if !self.files.iter().any(|f| f == name) {
            writeln!(self.marker, "file {name}")
                .and_then(|_| self.marker.flush())
                .with_context(|| format!("writing {}", self.tmp.join(MARKER).display()))?;
            self.files.push(name.to_string());
        }
        let path = self.tmp.join(name);
        let f = std::fs::File::create(&path)
            .with_context(|| format!("writing {}", self.shown(name)))?;
        Ok(std::io::BufWriter::with_capacity(64 << 10, f))
    }

    /// Open file `name` of the temporary directory for reading (a spool written before).
    pub fn open(&self, name: &str) -> std::io::Result<std::fs::File> {
        std::fs::File::open(self.tmp.join(name))
    }

    /// Delete file `name` from the temporary directory and from the manifest (a spool that
    /// was only scratch space). The manifest is rewritten whole.
    pub fn discard(&mut self, name: &str) -> Result<()> {
        let path = self.tmp.join(name);
        std::fs::remove_file(&path).with_context(|| format!("deleting {}", path.display()))?;
        self.files.retain(|f| f != name);
        let marker = self.tmp.join(MARKER);
        let mut text = format!("{MARKER_HEADER}\n");
        for f in &self.files {
            text.push_str(&format!("file {f}\n"));
        }
        use std::io::Seek as _;
        self.marker
            .set_len(0)
            .and_then(|_| self.marker.seek(std::io::SeekFrom::Start(0)))
            .and_then(|_| self.marker.write_all(text.as_bytes()))
            .and_then(|_| self.marker.flush())
            .with_context(|| format!("writing {}", marker.display()))?;
        Ok(())
    }

    /// Write file `name` whole.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<()> {
        let mut f = self.create(name)?;
        f.write_all(bytes)
            .and_then(|_| f.flush())
            .with_context(|| format!("writing {}", self.shown(name)))?;
        debug_step(&format!("wrote {name}"));
        Ok(())
    }

    /// Finish a file made by [`OutDir::create`] (flush; errors name the file).
    pub fn finish(&self, name: &str, mut f: std::io::BufWriter<std::fs::File>) -> Result<()> {
        f.flush()
            .with_context(|| format!("writing {}", self.shown(name)))?;
        drop(f);
        debug_step(&format!("wrote {name}"));
        Ok(())
    }

    /// How a file is named in messages: its final path.
    pub fn shown(&self, name: &str) -> String {
        self.target.join(name).display().to_string()
    }

    /// Put the new directory in place of the old one, then delete the old files.
    pub fn commit(mut self) -> Result<()> {
        writeln!(self.marker, "complete")
            .and_then(|_| self.marker.sync_all())
            .with_context(|| format!("writing {}", self.tmp.join(MARKER).display()))?;
        debug_step("manifest complete");
        // Check again: the target may have changed while the files were written.
        let old_listed = match std::fs::symlink_metadata(&self.target) {
            Ok(m) if m.is_dir() => Some(check_replaceable(&self.target)?),
            Ok(_) => bail!("{} appeared and is not a directory", self.target.display()),
            Err(_) => None,
        };
        let Some(old_listed) = old_listed else {
            std::fs::rename(&self.tmp, &self.target)
                .with_context(|| format!("renaming into {}", self.target.display()))?;
            self.committed = true;
            debug_step("renamed new directory in");
            return Ok(());
        };
        // Where the old output ends up.
        let old = if exchange(&self.tmp, &self.target) {
            self.committed = true;
            debug_step("exchanged old and new directories");
            self.tmp.clone()
        } else {
            let aside = self.parent.join(format!(
                ".{}.primo-old-{}",
                tag(&self.name),
                std::process::id()
            ));
            std::fs::rename(&self.target, &aside).with_context(|| {
                format!(
                    "moving {} aside to {}",
                    self.target.display(),
                    aside.display()
                )
            })?;
            debug_step("moved old directory aside");
            if let Err(e) = std::fs::rename(&self.tmp, &self.target) {
                let _ = std::fs::rename(&aside, &self.target);
                return Err(e).with_context(|| format!("renaming into {}", self.target.display()));
            }
            self.committed = true;
            debug_step("renamed new directory in");
            aside
        };
        match remove_listed(&old, &old_listed) {
            Ok(None) => {}
            Ok(Some(left)) => eprintln!(
                "warning: the new output is in {}, but the old one was left in {}: it holds {left}, which primo did not write",
                self.target.display(),
                old.display()
            ),
            Err(e) => eprintln!(
                "warning: the new output is in {}, but deleting the old one in {} failed: {e:#}",
                self.target.display(),
                old.display()
            ),
        }
        Ok(())
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = remove_listed(&self.tmp, &self.files);
        }
    }
}

/// Swap two directories atomically (Linux `renameat2(RENAME_EXCHANGE)`); false when the
/// system or file system cannot.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> bool {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).is_ok()
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legacy_names_are_primo_outputs_only() {
        let dir = std::env::temp_dir().join(format!("primo-outdir-legacy-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for n in [
            "character_000.bvh",
            "movie3_character_012.bvh",
            "movie9.glb",
            "phases.csv",
            "notes.txt",
            "character_x.bvh",
            "movie0.glb",
        ] {
            std::fs::write(dir.join(n), "x").unwrap();
        }
        let mut names = legacy_names(&dir);
        names.sort();
        assert_eq!(
            names,
            [
                "character_000.bvh",
                "movie3_character_012.bvh",
                "movie9.glb",
                "phases.csv"
            ]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The two-rename fallback killed between its renames leaves the old output aside and
    /// nothing under the final name: the next run renames it back first.
    #[test]
    fn an_old_output_set_aside_by_a_dead_run_is_restored() {
        let dir = std::env::temp_dir().join(format!("primo-outdir-restore-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let dead = {
            let mut c = std::process::Command::new("true").spawn().unwrap();
            let pid = c.id();
            c.wait().unwrap();
            pid
        };
        let aside = dir.join(format!(".out.primo-old-{dead}"));
        std::fs::create_dir(&aside).unwrap();
        std::fs::write(
            aside.join(MARKER),
            format!("{MARKER_HEADER}\nfile a.bvh\ncomplete\n"),
        )
        .unwrap();
        std::fs::write(aside.join("a.bvh"), "old").unwrap();
        let target = dir.join("out");
        let mut out = OutDir::begin(&target).unwrap();
        // Restored before anything else happens; dropping the unfinished new one keeps it.
        assert_eq!(
            std::fs::read_to_string(target.join("a.bvh")).unwrap(),
            "old"
        );
        assert!(!aside.exists());
        out.write("b.bvh", b"new").unwrap();
        drop(out);
        assert_eq!(
            std::fs::read_to_string(target.join("a.bvh")).unwrap(),
            "old"
        );
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "temporary removed"
        );
        // A committed replacement deletes the old files by their manifest.
        let mut out = OutDir::begin(&target).unwrap();
        out.write("b.bvh", b"new").unwrap();
        out.commit().unwrap();
        assert!(!target.join("a.bvh").exists());
        assert_eq!(
            std::fs::read_to_string(target.join("b.bvh")).unwrap(),
            "new"
        );
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
