//! Shared output helpers: JSON on stdout, atomic file writes.

use anyhow::{Context, Result};
use std::path::Path;

/// Print one JSON value as a single line on stdout.
pub fn print_json(value: &serde_json::Value) -> Result<()> {
    println!(
        "{}",
        serde_json::to_string(value).context("serialising JSON output")?
    );
    Ok(())
}

/// The files this run reads ([`note_inputs`]), which no output may replace.
static INPUTS: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Note the files a command reads (before it writes anything): [`refuse_input`] and
/// [`refuse_inputs_inside`] then refuse an output that is one of them.
pub fn note_inputs<'a>(paths: impl IntoIterator<Item = &'a Path>) {
    if let Ok(mut v) = INPUTS.lock() {
        v.extend(paths.into_iter().map(Path::to_path_buf));
    }
}

/// Whether `a` and `b` name the same existing file (after links and `..`).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
        false
    }
    #[cfg(not(unix))]
    {
        matches!(
            (std::fs::canonicalize(a), std::fs::canonicalize(b)),
            (Ok(x), Ok(y)) if x == y
        )
    }
}

/// Refuse an output file name that cannot be one: a directory (`.`, `Docs/`, an existing
/// directory) or a path under a file (`notes.txt/x`), saying what was expected.
pub fn check_file_name(flag: &str, out: &Path) -> Result<()> {
    let text = out.to_string_lossy();
    if text.ends_with('/')
        || matches!(text.as_ref(), "." | "..")
        || text.ends_with("/.")
        || text.ends_with("/..")
        || out.is_dir()
    {
        anyhow::bail!(
            "{flag} {} is a directory: {flag} wants a file name (such as {})",
            out.display(),
            out.join("NAME").display()
        );
    }
    if let Some(file) = out
        .ancestors()
        .skip(1)
        .filter(|a| !a.as_os_str().is_empty())
        .find(|a| a.exists())
        && !file.is_dir()
    {
        anyhow::bail!(
            "{flag} {}: {} is a file, not a directory",
            out.display(),
            file.display()
        );
    }
    Ok(())
}

/// Refuse to write `out` (given as `flag`) over a file this run reads, or where no file can
/// be ([`check_file_name`]).
pub fn refuse_input(flag: &str, out: &Path) -> Result<()> {
    check_file_name(flag, out)?;
    let inputs = INPUTS.lock().map(|v| v.clone()).unwrap_or_default();
    if let Some(input) = inputs.iter().find(|i| same_file(i, out)) {
        anyhow::bail!(
            "{flag} {} is {}an input of this run: primo never writes over what it reads; give another file name",
            out.display(),
            if input == out {
                String::new()
            } else {
                format!("the same file as {}, ", input.display())
            }
        );
    }
    Ok(())
}

/// Refuse to replace the directory `dir` (given as `flag`) when a file this run reads is in
/// it.
pub fn refuse_inputs_inside(flag: &str, dir: &Path) -> Result<()> {
    let Ok(dir) = std::fs::canonicalize(dir) else {
        return Ok(());
    };
    let inputs = INPUTS.lock().map(|v| v.clone()).unwrap_or_default();
    for input in inputs {
        if let Ok(c) = std::fs::canonicalize(&input)
            && c.starts_with(&dir)
        {
            anyhow::bail!(
                "{flag} {} holds {}, an input of this run: primo never replaces what it reads; choose another {flag}",
                dir.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// Write a file atomically (temporary file in the same directory, then rename). Errors name
/// the file (once). A file this run reads is refused ([`refuse_input`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    refuse_input("the output", path)?;
    primo_bvh::write_atomic(path, bytes).map_err(|e| match e {
        e @ primo_bvh::BvhError::Io { .. } => anyhow::Error::new(e),
        other => anyhow::Error::new(other).context(format!("writing {}", path.display())),
    })
}

/// A progress bar on stderr; hidden when stderr is not a terminal.
pub fn progress(len: u64, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{bar:40}} {{pos}}/{{len}} {what} {{elapsed}}"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// A spinner on stderr for work of unknown length; hidden when stderr is not a terminal.
pub fn spinner(what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(what.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    bar
}

/// A model file's model: `FILE` (one model, or a character set's first gait) or `FILE#NAME`
/// (the character set's behaviour `NAME`; `#` splits only when `FILE#NAME` is not itself a
/// file). Errors name the file.
pub fn read_model(arg: &Path) -> Result<primo_model::ModelFile> {
    let (path, behaviour) = split_behaviour(arg);
    read_behaviour(&path, behaviour.as_deref())
}

/// `SET.primo.json#NAME` as the file and the behaviour's name; a path that exists as it is
/// (or has no `#NAME`) is the file alone.
pub fn split_behaviour(arg: &Path) -> (std::path::PathBuf, Option<String>) {
    let text = arg.to_string_lossy();
    match text.rsplit_once('#') {
        Some((file, name)) if !arg.exists() && !name.is_empty() => {
            (std::path::PathBuf::from(file), Some(name.to_string()))
        }
        _ => (arg.to_path_buf(), None),
    }
}

/// A model file's model, or its character set's behaviour `behaviour` (`None`: one model's
/// file, or a set's first gait). Errors name the file.
pub fn read_behaviour(path: &Path, behaviour: Option<&str>) -> Result<primo_model::ModelFile> {
    primo_model::Document::read(path)
        .and_then(|d| d.pick(behaviour))
        .map_err(|e| e.with_path(path))
        .with_context(|| format!("loading {} as a model file", path.display()))
}

/// [`read_model`] as an evaluation-ready primitive, with the character set it was picked
/// from (`None` for a file of one model): the file is read once.
pub fn read_primitive_and_set(
    arg: &Path,
) -> Result<(primo_model::Primitive, Option<primo_model::CharacterSet>)> {
    let (path, behaviour) = split_behaviour(arg);
    let context = || format!("loading {} as a model file", path.display());
    let doc = primo_model::Document::read(&path)
        .map_err(|e| e.with_path(&path))
        .with_context(context)?;
    let (file, set) = match doc {
        primo_model::Document::Set(s) => (s.pick(behaviour.as_deref()), Some(s)),
        doc => (doc.pick(behaviour.as_deref()), None),
    };
    let file = file.map_err(|e| e.with_path(&path)).with_context(context)?;
    let primitive = primo_model::Primitive::new(file)
        .with_context(|| format!("loading {} as a model file", arg.display()))?;
    Ok((primitive, set))
}

/// [`read_model`] as an evaluation-ready primitive.
pub fn read_primitive(arg: &Path) -> Result<primo_model::Primitive> {
    read_primitive_and_set(arg).map(|(p, _)| p)
}

/// A `TIME:NAME,TIME:NAME,...` timeline (`--commands`): times in seconds, finite, >= 0 and in
/// order, names trimmed; errors name `flag` and the pair.
pub fn parse_timeline(flag: &str, text: &str) -> Result<Vec<(f64, String)>> {
    let mut out: Vec<(f64, String)> = Vec::new();
    for pair in text.split(',') {
        let Some((t, name)) = pair.split_once(':') else {
            anyhow::bail!("{flag}: `{pair}` is not TIME:NAME");
        };
        let t: f64 = t
            .trim()
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
            .with_context(|| format!("{flag}: `{t}` in `{pair}` is not a time >= 0"))?;
        if out.last().is_some_and(|(last, _)| t < *last) {
            anyhow::bail!("{flag}: `{pair}` comes before the command ahead of it");
        }
        out.push((t, name.trim().to_string()));
    }
    Ok(out)
}
