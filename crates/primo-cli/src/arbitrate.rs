//! `primo arbitrate`: a character's behaviour arbitration (`primo_runtime::arbiter`) run over
//! a command timeline: when transitions start and complete, the weights over time, and the
//! guarantees (contraction rates, the metric's condition, the flicker-free frequency).

use anyhow::{Context, Result, bail};
use primo_runtime::{Arbiter, ArbiterEvent, ArbiterParams};
use serde_json::json;

/// Arguments of `primo arbitrate`.
#[derive(clap::Args)]
pub struct Args {
    /// The behaviours' names, comma-separated (for example `walk,wave,bow`).
    #[arg(long, default_value = "walk,wave")]
    behaviours: String,
    /// The behaviour the character starts on, at rest (default the first).
    #[arg(long)]
    start: Option<String>,
    /// The commands: `TIME:NAME` pairs, comma-separated, times in seconds, in order (for
    /// example `0:walk,1.5:wave,4:walk`); each holds until the next.
    #[arg(long, conflicts_with = "alternate")]
    commands: Option<String>,
    /// Commands alternating between behaviours, comma-separated, `--hz` full cycles a second.
    #[arg(long)]
    alternate: Option<String>,
    /// How fast `--alternate` cycles through its behaviours, Hz (one visit of each a cycle).
    #[arg(long, default_value_t = 10.0)]
    hz: f64,
    /// Simulated seconds.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Frames per second.
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// The command filter's rate, 1/s.
    #[arg(long, default_value_t = ArbiterParams::default().command_rate_per_sec)]
    command_rate: f64,
    /// How far another behaviour's filtered command must lead the active one's (0 to 1).
    #[arg(long, default_value_t = ArbiterParams::default().margin)]
    margin: f64,
    /// How long a transition takes, seconds.
    #[arg(long, default_value_t = ArbiterParams::default().blend_secs)]
    blend_secs: f64,
    /// The least time between two transitions' starts, seconds.
    #[arg(long, default_value_t = ArbiterParams::default().min_interval_secs)]
    min_interval_secs: f64,
    /// Also write every frame's command, filtered command and weights as CSV.
    #[arg(long)]
    csv: Option<std::path::PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// `names` split on commas, each trimmed and non-empty, or an error naming `flag`.
fn names(flag: &str, text: &str) -> Result<Vec<String>> {
    let out: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
    if out.iter().any(String::is_empty) {
        bail!("{flag} `{text}`: a name is empty (names are comma-separated)");
    }
    Ok(out)
}

/// The index of `name` among `behaviours`, or an error naming `flag` and what there is.
fn index_of(flag: &str, name: &str, behaviours: &[String]) -> Result<usize> {
    behaviours.iter().position(|b| b == name).with_context(|| {
        format!(
            "{flag}: no behaviour `{name}` (--behaviours is {})",
            behaviours.join(",")
        )
    })
}

/// The command at each frame.
fn timeline(a: &Args, behaviours: &[String], frames: usize) -> Result<Vec<usize>> {
    if let Some(text) = &a.commands {
        let steps: Vec<(f64, usize)> = crate::output::parse_timeline("--commands", text)?
            .into_iter()
            .map(|(t, name)| Ok((t, index_of("--commands", &name, behaviours)?)))
            .collect::<Result<_>>()?;
        let start = index_of(
            "--start",
            a.start.as_deref().unwrap_or(&behaviours[0]),
            behaviours,
        )?;
        return Ok((0..frames)
            .map(|f| {
                let t = f as f64 / a.fps;
                steps
                    .iter()
                    .rev()
                    .find(|(at, _)| *at <= t)
                    .map_or(start, |(_, c)| *c)
            })
            .collect());
    }
    let Some(text) = &a.alternate else {
        bail!("give the commands: --commands TIME:NAME,... or --alternate NAME,NAME,...");
    };
    let cycle: Vec<usize> = names("--alternate", text)?
        .iter()
        .map(|n| index_of("--alternate", n, behaviours))
        .collect::<Result<_>>()?;
    if !(a.hz.is_finite() && a.hz > 0.0 && a.hz <= 1000.0) {
        bail!("--hz must be in (0, 1000], got {}", a.hz);
    }
    let per_cycle = cycle.len() as f64;
    Ok((0..frames)
        .map(|f| {
            let t = f as f64 / a.fps;
            cycle[((t * a.hz * per_cycle) as usize) % cycle.len()]
        })
        .collect())
}

/// Run `primo arbitrate`.
pub fn run(a: Args) -> Result<()> {
    let behaviours = names("--behaviours", &a.behaviours)?;
    if !(a.fps.is_finite() && a.fps > 0.0 && a.fps <= 1000.0) {
        bail!("--fps must be in (0, 1000], got {}", a.fps);
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {}", a.seconds);
    }
    let params = ArbiterParams {
        command_rate_per_sec: a.command_rate,
        margin: a.margin,
        blend_secs: a.blend_secs,
        min_interval_secs: a.min_interval_secs,
    };
    let flag_of = |e: &primo_runtime::RuntimeError| {
        let text = e.to_string();
        [
            ("command_rate_per_sec", "--command-rate"),
            ("margin", "--margin"),
            ("blend_secs", "--blend-secs"),
            ("min_interval_secs", "--min-interval-secs"),
        ]
        .iter()
        .find(|(field, _)| text.contains(field))
        .map_or(text.clone(), |(field, flag)| text.replacen(field, flag, 1))
    };
    let bounds = params.bounds().map_err(|e| anyhow::anyhow!(flag_of(&e)))?;
    let frames = (a.seconds * a.fps).round() as usize;
    let commands = timeline(&a, &behaviours, frames)?;
    let start = index_of(
        "--start",
        a.start.as_deref().unwrap_or(&behaviours[0]),
        &behaviours,
    )?;
    let mut arbiter = Arbiter::new(params, behaviours.len(), start)
        .map_err(|e| anyhow::anyhow!("--behaviours: {}", flag_of(&e)))?;
    let frame_time_secs = 1.0 / a.fps;
    let mut csv = String::from("time_secs,command");
    for b in &behaviours {
        csv.push_str(&format!(",filtered_{b},weight_{b}"));
    }
    csv.push('\n');
    // (from, to, start, completed)
    let mut transitions: Vec<(usize, usize, f64, Option<f64>)> = Vec::new();
    for (f, &c) in commands.iter().enumerate() {
        let t = (f + 1) as f64 * frame_time_secs;
        match arbiter.step(c, frame_time_secs)? {
            Some(ArbiterEvent::Started { from, to }) => transitions.push((from, to, t, None)),
            Some(ArbiterEvent::Completed { .. }) => {
                if let Some(last) = transitions.last_mut() {
                    last.3 = Some(t);
                }
            }
            None => {}
        }
        if a.csv.is_some() {
            csv.push_str(&format!("{t},{}", behaviours[c]));
            for (fc, w) in arbiter.filtered_command().iter().zip(arbiter.weights()) {
                csv.push_str(&format!(",{fc},{w}"));
            }
            csv.push('\n');
        }
    }
    if let Some(path) = &a.csv {
        crate::output::write_atomic(path, csv.as_bytes())?;
    }
    let starts: Vec<f64> = transitions.iter().map(|t| t.2).collect();
    let most_in_half_second = starts
        .iter()
        .map(|&s| starts.iter().filter(|&&o| o >= s && o < s + 0.5).count())
        .max()
        .unwrap_or(0);
    let all_completed = transitions.iter().all(|t| t.3.is_some());
    if a.json {
        let list: Vec<serde_json::Value> = transitions
            .iter()
            .map(|(from, to, s, done)| {
                json!({
                    "from": behaviours[*from],
                    "to": behaviours[*to],
                    "start_secs": s,
                    "complete_secs": done,
                })
            })
            .collect();
        return crate::output::print_json(&json!({
            "behaviours": behaviours,
            "seconds": a.seconds,
            "fps": a.fps,
            "params": {
                "command_rate_per_sec": params.command_rate_per_sec,
                "margin": params.margin,
                "blend_secs": params.blend_secs,
                "min_interval_secs": params.min_interval_secs,
            },
            "bounds": {
                "command_rate_per_sec": bounds.command_rate_per_sec,
                "weight_rate_per_sec": bounds.weight_rate_per_sec,
                "metric_condition": bounds.metric_condition,
                "flicker_free_above_hz": bounds.flicker_free_above_hz,
                "latency_secs": bounds.latency_secs,
            },
            "transitions": list,
            "transitions_started": transitions.len(),
            "most_starts_in_half_second": most_in_half_second,
            "all_completed": all_completed,
            "active": behaviours[arbiter.active()],
            "weights": arbiter.weights(),
        }));
    }
    println!(
        "contracting: command filter {:.3} /s, weights {:.3} /s (metric condition {:.1}); commands alternating faster than {:.2} Hz never start a transition; a held command starts one after {:.3} s",
        bounds.command_rate_per_sec,
        bounds.weight_rate_per_sec,
        bounds.metric_condition,
        bounds.flicker_free_above_hz,
        bounds.latency_secs
    );
    for (from, to, s, done) in &transitions {
        match done {
            Some(d) => println!(
                "{s:.3} s: {} -> {} (complete at {d:.3} s)",
                behaviours[*from], behaviours[*to]
            ),
            None => println!(
                "{s:.3} s: {} -> {} (still blending at the end)",
                behaviours[*from], behaviours[*to]
            ),
        }
    }
    println!(
        "{} transitions in {} s, at most {} starting within 0.5 s; now on {}",
        transitions.len(),
        a.seconds,
        most_in_half_second,
        behaviours[arbiter.active()]
    );
    Ok(())
}
