//! `primo inspect-model FILE [--json]`: what a model file holds. For a character set, each
//! behaviour (its name, kind, period or duration, styles, VAF); for one model, the same line.

use anyhow::{Context, Result};
use primo_model::{Document, ModelFile, MotionKind};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Arguments of `primo inspect-model`.
#[derive(clap::Args)]
pub struct Args {
    /// The model file (one model, or a character set).
    file: PathBuf,
    /// Print one JSON object: `file`, `kind` (`character_set`, or the model's kind),
    /// `format_version`, `producer`, `joints`, `unit`, and `behaviours`, one object each with
    /// `name`, `kind`, `format_version`, `clip`, `period_secs` (a gait's cycle or a gesture's
    /// loop; null for a move played once), `duration_secs` (a move's; null otherwise),
    /// `enter_secs`/`leave_secs`/`loop_cycles` (a gesture's), `styles`, `stands`, `speed_per_sec`,
    /// `channels`, `sources`, `support_vectors`, `vaf_sources`, `vaf_primitive`.
    #[arg(long)]
    json: bool,
}

/// One behaviour (or a lone model) as `inspect-model --json` and `train --behaviour --json`
/// give it.
pub fn behaviour_json(name: &str, m: &ModelFile) -> Value {
    let periodic = m.kind != MotionKind::Once;
    let gait = m.kind == MotionKind::Periodic;
    let part = |p: &Option<Box<ModelFile>>| p.as_ref().and_then(|p| p.duration_secs);
    let support_vectors = m.metrics.support_vectors
        + [&m.enter, &m.leave]
            .iter()
            .filter_map(|p| p.as_ref().map(|p| p.metrics.support_vectors))
            .sum::<usize>();
    json!({
        "name": name,
        "kind": m.kind.as_str(),
        "format_version": m.format_version,
        "clip": m.clip.name,
        "period_secs": periodic.then_some(m.period_secs),
        "duration_secs": m.duration_secs,
        "enter_secs": part(&m.enter),
        "leave_secs": part(&m.leave),
        "loop_cycles": (m.kind == MotionKind::EnterLoopLeave).then_some(m.clip.cycles),
        "styles": m.style_names(),
        "stands": gait,
        "speed_per_sec": gait.then_some(m.root_motion.forward_speed_per_sec),
        "channels": m.channels.len(),
        "sources": m.sources.len(),
        "support_vectors": support_vectors,
        "vaf_sources": m.metrics.vaf_sources,
        "vaf_primitive": m.metrics.vaf_primitive,
    })
}

/// One behaviour in words: `walk  gait, period 1.020 s, 3 styles (a, b, c), 132 cm/s, VAF 97.1 %`.
pub fn behaviour_line(name: &str, m: &ModelFile) -> String {
    let what = match m.kind {
        MotionKind::Periodic => {
            let styles = m.style_names();
            format!(
                "gait, period {:.3} s{}, {:.1} {}/s (stops and stands)",
                m.period_secs,
                if styles.len() > 1 {
                    format!(", {} styles ({})", styles.len(), styles.join(", "))
                } else {
                    String::new()
                },
                m.root_motion.forward_speed_per_sec,
                m.skeleton.unit
            )
        }
        MotionKind::Once => format!("move played once, {:.2} s", m.duration_secs.unwrap_or(0.0)),
        MotionKind::EnterLoopLeave => format!(
            "gesture: entry {:.2} s, loop {:.3} s ({} cycles in the clip), exit {:.2} s",
            m.enter
                .as_ref()
                .and_then(|p| p.duration_secs)
                .unwrap_or(0.0),
            m.period_secs,
            m.clip.cycles,
            m.leave
                .as_ref()
                .and_then(|p| p.duration_secs)
                .unwrap_or(0.0)
        ),
    };
    format!(
        "{name}: {what}; from {}, VAF {:.1} %",
        m.clip.name,
        100.0 * m.metrics.vaf_primitive
    )
}

/// Run `primo inspect-model`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs([a.file.as_path()]);
    let doc = Document::read(&a.file)
        .with_context(|| format!("reading {} as a model file", a.file.display()))?;
    let stem = a
        .file
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = stem
        .strip_suffix(".primo.json")
        .unwrap_or(&stem)
        .to_string();
    let (kind, version, producer, items): (&str, u32, &str, Vec<(&str, &ModelFile)>) = match &doc {
        Document::Model(m) => (
            m.kind.as_str(),
            m.format_version,
            &m.producer,
            vec![(stem.as_str(), m.as_ref())],
        ),
        Document::Set(s) => (
            primo_model::SET_KIND,
            s.format_version,
            &s.producer,
            s.behaviours
                .iter()
                .map(|b| (b.name.as_str(), &b.model))
                .collect(),
        ),
    };
    let skeleton = &items[0].1.skeleton;
    if a.json {
        return crate::output::print_json(&json!({
            "file": a.file.display().to_string(),
            "kind": kind,
            "format_version": version,
            "producer": producer,
            "joints": skeleton.joints.len(),
            "unit": skeleton.unit,
            "behaviours": items.iter().map(|(n, m)| behaviour_json(n, m)).collect::<Vec<_>>(),
        }));
    }
    match &doc {
        Document::Set(s) => println!(
            "{}: a character set of {} behaviours on one skeleton of {} joints ({}), format version {}",
            a.file.display(),
            s.behaviours.len(),
            skeleton.joints.len(),
            skeleton.unit,
            version
        ),
        Document::Model(m) => println!(
            "{}: one model ({}), {} joints ({}), format version {}",
            a.file.display(),
            m.kind.as_str(),
            skeleton.joints.len(),
            skeleton.unit,
            version
        ),
    }
    for (n, m) in &items {
        println!("  {}", behaviour_line(n, m));
    }
    Ok(())
}
