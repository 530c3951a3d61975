//! `primo play SET --commands 0:stand,1:wave,5:bow`: a character set's behaviours played in
//! place as commands ask (`primo_runtime::sequence`): the arbitration chooses, a move plays
//! whole, a gesture loops until it is told to leave and then exits, every transition is
//! blended, the feet stay planted.

use anyhow::{Context, Result, bail};
use primo_model::Document;
use primo_runtime::{ArbiterParams, Command, NamedBehaviour};
use serde_json::json;
use std::path::Path;

use primo_runtime::sequence::STAND;

/// What `play --commands` reads besides the set and the commands.
pub struct Options {
    /// Frames per second.
    pub fps: f64,
    /// Seconds of the clip.
    pub seconds: f64,
    /// Seconds of each transition's blend.
    pub blend_secs: f64,
    /// Print JSON.
    pub json: bool,
}

/// The set's behaviours that play in place, with its gaits' names
/// (`primo_runtime::sequence::set_behaviours`).
fn behaviours(model: &Path) -> Result<(Vec<NamedBehaviour>, Vec<String>)> {
    let doc = Document::read(model)
        .with_context(|| format!("loading {} as a model file", model.display()))?;
    let Document::Set(set) = doc else {
        bail!(
            "--commands plays the behaviours of a character set; {} is one model (make a set \
             with `primo train --behaviour NAME=FILE ...`)",
            model.display()
        );
    };
    primo_runtime::sequence::set_behaviours(&set)
        .with_context(|| format!("preparing the behaviours of {}", model.display()))
}

/// `--commands` as commands, each name looked up in `names`.
fn parse_commands(text: &str, names: &[&str], gaits: &[String]) -> Result<Vec<Command>> {
    crate::output::parse_timeline("--commands", text)?
        .into_iter()
        .map(|(at_secs, name)| {
            Ok(Command {
                at_secs,
                behaviour: lookup("--commands", &name, names, gaits)?,
            })
        })
        .collect()
}

/// The index of `name`, or an error naming `flag`, the gaits (which travel) and what there is.
fn lookup(flag: &str, name: &str, names: &[&str], gaits: &[String]) -> Result<usize> {
    if let Some(i) = names.iter().position(|n| *n == name) {
        return Ok(i);
    }
    if gaits.iter().any(|g| g == name) {
        bail!(
            "{flag}: `{name}` is a gait: it travels, so it plays in a crowd (`primo simulate`); \
             in place a character stands (`{STAND}`)"
        );
    }
    bail!(
        "{flag}: `{name}` is not a behaviour that plays in place; there are {}",
        names.join(", ")
    )
}

/// Run `primo play SET --commands ...`.
pub fn run(
    model: &Path,
    commands: &str,
    start: Option<&str>,
    out: &Path,
    o: &Options,
) -> Result<()> {
    if !(o.seconds.is_finite() && o.seconds > 0.0 && o.seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {}", o.seconds);
    }
    if !(o.blend_secs.is_finite() && (0.0..=10.0).contains(&o.blend_secs)) {
        bail!(
            "--blend-secs must be between 0 and 10 seconds, got {}",
            o.blend_secs
        );
    }
    crate::limits::frame_count(o.seconds, o.fps)?;
    let (behaviours, gaits) = behaviours(model)?;
    let names: Vec<&str> = behaviours.iter().map(|b| b.name.as_str()).collect();
    if names.is_empty() {
        bail!(
            "{} has nothing that plays in place (no gait to stand from, no move or gesture)",
            model.display()
        );
    }
    let commands = parse_commands(commands, &names, &gaits)?;
    let start = match start {
        Some(name) => lookup("--behaviour", name, &names, &gaits)?,
        None => 0,
    };
    let recorded = primo_runtime::record_sequence(
        &behaviours,
        &commands,
        start,
        o.seconds,
        o.fps,
        ArbiterParams::default(),
        o.blend_secs,
    )
    .with_context(|| format!("playing the behaviours of {}", model.display()))?;
    crate::export::write_clip(out, model, &recorded.clip)?;
    let frames = recorded.clip.frames();
    if o.json {
        let transitions: Vec<serde_json::Value> = recorded
            .transitions
            .iter()
            .map(|t| {
                json!({
                    "from": names[t.from],
                    "to": names[t.to],
                    "chosen_secs": t.chosen_secs,
                    "began_secs": t.began_secs,
                })
            })
            .collect();
        return crate::output::print_json(&json!({
            "model": model.display().to_string(),
            "behaviour": names[start],
            "out": out.display().to_string(),
            "kind": "sequence",
            "frames": frames,
            "duration_secs": frames.saturating_sub(1) as f64 / o.fps,
            "fps": o.fps,
            "blend_secs": o.blend_secs,
            "behaviours": names,
            "transitions": transitions,
        }));
    }
    for t in &recorded.transitions {
        println!(
            "{:.2} s: {} -> {} (chosen at {:.2} s)",
            t.began_secs, names[t.from], names[t.to], t.chosen_secs
        );
    }
    println!(
        "wrote {} ({frames} frames, {:.2} s, {} transitions)",
        out.display(),
        o.seconds,
        recorded.transitions.len()
    );
    Ok(())
}
