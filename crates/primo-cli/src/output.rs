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

/// Write a file atomically (temporary file in the same directory, then rename). Errors name
/// the file (once).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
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
