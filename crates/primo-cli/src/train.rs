//! `primo train FILE.bvh -o MODEL.primo.json`: learn a primitive from a clip;
//! `primo train A.bvh B.bvh ... -o MODEL.primo.json`: styles of one movement with shared
//! sources (a format-version-2 model);
//! `primo train --behaviour NAME=FILE.bvh ... -o SET.primo.json`: a character set (`set`).

use anyhow::{Result, anyhow, bail};
use primo_learn::TrainParams;
use primo_learn::{KindChoice, LearnError, Learned};
use serde_json::json;
use std::path::PathBuf;

mod set;

/// Arguments of `primo train`.
#[derive(clap::Args)]
pub struct Args {
    /// The BVH clip; several clips of one skeleton (styles of one movement) make one model
    /// with shared sources and a style per clip.
    #[arg(required_unless_present_any = ["behaviour", "behaviours"], value_name = "FILE")]
    files: Vec<PathBuf>,
    /// A behaviour of a character set, `NAME=FILE.bvh` (repeat it for each behaviour;
    /// `NAME=A.bvh,B.bvh` for a gait in several styles): each clip is learned as what it is
    /// (a gait, else a gesture, else a move played once) and all go into one
    /// format-version-7 file (`primo inspect-model` lists them). `NAME=MODEL.primo.json`
    /// takes a model trained before as it is.
    #[arg(long = "behaviour", value_name = "NAME=FILE")]
    behaviour: Vec<String>,
    /// A character set's behaviours from a JSON manifest (each one's kind, span and period;
    /// README "Character sets").
    #[arg(long, value_name = "MANIFEST.json")]
    behaviours: Option<PathBuf>,
    /// Where to write the model (atomically).
    #[arg(short = 'o', long = "out")]
    out: PathBuf,
    /// Number of anechoic sources, or `auto` (styles only): the smallest count with which
    /// every style's mean cycle reaches --target-vaf through the shared sources.
    #[arg(long, default_value = "3")]
    sources: String,
    /// With `--sources auto`: the VAF (0..1) every style must reach [default: 0.95].
    #[arg(long)]
    target_vaf: Option<f64>,
    /// The styles' names, comma-separated, one per file (default: each file name's style
    /// part, `bandai2_walk_elderly_001.bvh` -> `elderly`).
    #[arg(long)]
    style_names: Option<String>,
    #[command(flatten)]
    span: SpanArgs,
    /// Foot joints, `LEFT,RIGHT` (default: found by name and geometry).
    #[arg(long)]
    feet: Option<String>,
    /// The quality gate: the least VAF (0..1) the primitive must reach on its training
    /// cycles for a model to be written.
    #[arg(long, default_value_t = 0.8, allow_hyphen_values = true)]
    min_vaf: f64,
    /// Keep the training span's turn in the primitive (its `heading_rate_rad_per_cycle` and
    /// the track's lateral drift): an unsteered character then walks the clip's curve. By
    /// default a primitive walks straight unless it is steered.
    #[arg(long)]
    keep_turn: bool,
    /// Learn a move played once from rest to rest (a bow, a kick, a hand raised) instead of
    /// a gait: its sources by the anechoic fit in non-periodic mode, played once along an arc
    /// of the limit cycle (a format-version-5 model). Chosen by itself when the clip has no
    /// clear period and --period is not given. --start/--end give the move's span (default:
    /// where the body moves, with 0.3 s of rest on each side).
    #[arg(long)]
    once: bool,
    /// Learn a gesture that enters, loops and leaves (a wave): the loop's period from the few
    /// channels that wave, the loop as a periodic primitive, the entry and the exit as moves
    /// played once, in one format-version-6 model. Tried by itself before --once when the
    /// clip has no clear period.
    #[arg(long, conflicts_with = "once")]
    gesture: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// `--start`, `--end` and `--period`: where the whole cycles are and how long one is
/// (`train`, `decompose`).
#[derive(clap::Args)]
pub struct SpanArgs {
    /// Start of the span to take whole cycles from, seconds (default: the most regular span
    /// is found; `primo decompose --mode linear` takes the clip's start).
    #[arg(long)]
    pub start: Option<f64>,
    /// End of that span, seconds (default: found; in linear mode, the clip's end).
    #[arg(long)]
    pub end: Option<f64>,
    /// The period, seconds, instead of detecting it.
    #[arg(long)]
    pub period: Option<f64>,
}

impl SpanArgs {
    /// Set the span and period of training parameters.
    pub fn apply(&self, p: &mut TrainParams) {
        p.start_secs = self.start;
        p.end_secs = self.end;
        p.period_secs = self.period;
    }
}

/// Run `primo train`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs(a.files.iter().map(|p| p.as_path()));
    crate::output::refuse_input("-o", &a.out)?;
    if !a.behaviour.is_empty() || a.behaviours.is_some() {
        let sources = a.sources.parse().map_err(|_| {
            anyhow!(
                "--sources takes a number with a character set, got `{}`",
                a.sources
            )
        })?;
        return set::run(&a, sources);
    }
    let auto = a.sources == "auto";
    if a.target_vaf.is_some() && !auto {
        bail!(
            "--target-vaf applies only with --sources auto (it picks the smallest source count that reaches it); drop it, or add --sources auto"
        );
    }
    let sources: usize = if auto {
        3
    } else {
        a.sources
            .parse()
            .map_err(|_| anyhow!("--sources takes a number or `auto`, got `{}`", a.sources))?
    };
    if a.files.len() > 1 {
        if a.once || a.gesture {
            bail!(
                "--once and --gesture take one clip (styles of moves and gestures are not supported yet)"
            );
        }
        return run_styles(a, auto, sources);
    }
    if auto {
        bail!("--sources auto needs two or more files (styles with shared sources)");
    }
    if a.style_names.is_some() {
        bail!("--style-names needs two or more files (one name per file)");
    }
    let file = a.files[0].clone();
    let bvh = primo_bvh::read_file(&file)?;
    let p = train_params(&a, sources)?;
    let name = file_name(&file);
    let bar = crate::output::spinner("training");
    let progress = |stage: &str| bar.set_message(stage.to_string());
    let note = |what: &str| {
        bar.suspend(|| eprintln!("note: {name} has no clear period: learning it as {what}"))
    };
    let choice = if a.once {
        KindChoice::Once
    } else if a.gesture {
        KindChoice::Gesture
    } else {
        KindChoice::Auto
    };
    let trained = primo_learn::train_any(&bvh, &name, &p, choice, &progress, &note)
        .map_err(|e| hinted(e, Command::Train, &file))?;
    bar.finish_and_clear();
    let report = match trained {
        Learned::Plain(r) => *r,
        Learned::Gesture(g) => return finish_gesture(&a, &file, &g),
    };
    report.model.write(&a.out)?;
    let m = &report.model;
    if a.json {
        return crate::output::print_json(&primo_learn::report::clip_json(
            Some(&a.out.display().to_string()),
            m,
            &report.figures,
            report.channels_used,
            &report.svr_choice,
        ));
    }
    println!("{} -> {}", file.display(), a.out.display());
    if m.is_once() {
        print_once(m, report.channels_used);
        return Ok(());
    }
    println!(
        "  period {:.3} s, {} cycles ({:.2}-{:.2} s), {} moving channels{}",
        m.period_secs,
        m.clip.cycles,
        m.clip.start_secs,
        m.clip.end_secs,
        report.channels_used,
        if m.clip.dropped_tpose_frame {
            ", T-pose first frame dropped"
        } else {
            ""
        }
    );
    println!(
        "  VAF: anechoic {:.2} %, primitive (through the SVRs) {:.2} %; RMS error {:.2} deg",
        100.0 * m.metrics.vaf_sources,
        100.0 * m.metrics.vaf_primitive,
        m.metrics.rms_error_deg
    );
    let per: Vec<String> = report
        .figures
        .cycle_vaf
        .iter()
        .map(|v| format!("{:.1}", 100.0 * v))
        .collect();
    println!(
        "  cycle variability: the mean cycle explains {:.2} % of the time-normalised cycles ({:.2} % of the plain cut; per cycle: {})",
        100.0 * report.figures.vaf_mean_cycle,
        100.0 * report.figures.vaf_mean_cycle_fixed,
        per.join(", ")
    );
    println!(
        "  span score {:.1} % (each cycle explained by the mean of the others); detected period {:.3} s",
        100.0 * report.figures.span_score,
        report.figures.detected_period_secs
    );
    for (j, ch) in report.svr_choice.iter().enumerate() {
        println!(
            "  source {}: SVR kernel eps {}, C {}, epsilon {}, {} support vectors",
            j + 1,
            ch.kernel_eps,
            ch.c,
            ch.loss_eps,
            m.sources[j].support_vectors.len()
        );
    }
    let feet: Vec<String> = m
        .feet
        .iter()
        .map(|f| m.skeleton.joints[f.joint].name.clone())
        .collect();
    let rm = &m.root_motion;
    let skate = if rm.forward_speed_per_sec > 0.0 {
        1.0 - rm.planted_speed_per_sec / rm.forward_speed_per_sec
    } else {
        0.0
    };
    println!(
        "  feet {}; pelvis {} moves {:.1} {}/s ({:.1} with its feet planted{}); floor at {:.1} {}{}",
        feet.join(", "),
        m.skeleton.joints[rm.pelvis_joint].name,
        rm.forward_speed_per_sec,
        m.skeleton.unit,
        rm.planted_speed_per_sec,
        if skate > 0.03 {
            format!(
                ": the take's feet slide {:.0} % of its stride",
                100.0 * skate
            )
        } else {
            String::new()
        },
        rm.floor_height,
        m.skeleton.unit,
        if report.figures.floor_slope_rad != 0.0 {
            format!(
                ", levelled by {:.2} degrees",
                report.figures.floor_slope_rad.to_degrees()
            )
        } else {
            String::new()
        }
    );
    for j in primo_learn::report::reexpressed_joints(m) {
        println!(
            "  {} learned in {} (its own {} comes near gimbal lock in this clip); written in {}",
            j["joint"].as_str().unwrap_or("?"),
            j["learned_order"].as_str().unwrap_or("?"),
            j["output_order"].as_str().unwrap_or("?"),
            j["output_order"].as_str().unwrap_or("?"),
        );
    }
    Ok(())
}

/// Write a gesture's model and say what it holds (`--json`: the loop's keys, `kind`,
/// `loop_period_secs`, `loop_cycles`, and `enter`/`leave` with their `duration_secs`,
/// `span_secs`, `vaf_primitive`).
fn finish_gesture(a: &Args, file: &std::path::Path, g: &primo_learn::GestureReport) -> Result<()> {
    g.model.write(&a.out)?;
    let m = &g.model;
    let part = |r: &primo_learn::TrainReport| {
        json!({
            "duration_secs": r.model.duration_secs,
            "span_secs": [r.model.clip.start_secs, r.model.clip.end_secs],
            "vaf_sources": r.model.metrics.vaf_sources,
            "vaf_primitive": r.model.metrics.vaf_primitive,
        })
    };
    if a.json {
        let mut j = primo_learn::report::clip_json(
            Some(&a.out.display().to_string()),
            m,
            &g.looped.figures,
            g.looped.channels_used,
            &g.looped.svr_choice,
        );
        let more = json!({
            "loop_period_secs": m.period_secs,
            "loop_cycles": m.clip.cycles,
            "waving_channels": g.found.channels.len(),
            "enter": part(&g.enter),
            "leave": part(&g.leave),
        });
        if let (Some(j), serde_json::Value::Object(more)) = (j.as_object_mut(), more) {
            j.extend(more);
        }
        return crate::output::print_json(&j);
    }
    println!("{} -> {}", file.display(), a.out.display());
    println!(
        "  a gesture: entry {:.2} s, loop of {:.3} s ({} cycles, {:.2}-{:.2} s of the clip, {} waving channels), exit {:.2} s",
        g.enter.model.duration_secs.unwrap_or(0.0),
        m.period_secs,
        m.clip.cycles,
        m.clip.start_secs,
        m.clip.end_secs,
        g.found.channels.len(),
        g.leave.model.duration_secs.unwrap_or(0.0)
    );
    println!(
        "  VAF of the primitives: entry {:.2} %, loop {:.2} %, exit {:.2} %",
        100.0 * g.enter.model.metrics.vaf_primitive,
        100.0 * m.metrics.vaf_primitive,
        100.0 * g.leave.model.metrics.vaf_primitive
    );
    Ok(())
}

/// What `primo train` prints of a move played once.
fn print_once(m: &primo_model::ModelFile, channels_used: usize) {
    println!(
        "  a move played once: {:.3} s ({:.2}-{:.2} s of the clip), {} moving channels, an arc of {:.0} degrees of a {:.3} s limit cycle",
        m.duration_secs.unwrap_or(0.0),
        m.clip.start_secs,
        m.clip.end_secs,
        channels_used,
        (m.omega_rad_per_sec * m.duration_secs.unwrap_or(0.0)).to_degrees(),
        m.period_secs
    );
    println!(
        "  VAF: anechoic (non-periodic) {:.2} %, primitive (through the SVRs) {:.2} %; RMS error {:.2} deg; {} support vectors",
        100.0 * m.metrics.vaf_sources,
        100.0 * m.metrics.vaf_primitive,
        m.metrics.rms_error_deg,
        m.metrics.support_vectors
    );
}

/// The training settings the flags give.
fn train_params(a: &Args, sources: usize) -> Result<TrainParams> {
    let mut p = TrainParams::new();
    p.n_sources = sources;
    a.span.apply(&mut p);
    p.min_vaf = a.min_vaf;
    p.keep_turn = a.keep_turn;
    if let Some(f) = &a.feet {
        let parts: Vec<&str> = f.split(',').map(str::trim).collect();
        if parts.len() != 2 || parts.iter().any(|s| s.is_empty()) {
            bail!("--feet takes two joint names, LEFT,RIGHT; got `{f}`");
        }
        p.feet = Some((parts[0].to_string(), parts[1].to_string()));
    }
    Ok(p)
}

fn file_name(path: &std::path::Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `primo train A.bvh B.bvh ... -o MODEL`: styles with shared sources.
fn run_styles(a: Args, auto: bool, sources: usize) -> Result<()> {
    let p = train_params(&a, sources)?;
    let names: Vec<String> = match &a.style_names {
        Some(list) => {
            let names: Vec<String> = list.split(',').map(|s| s.trim().to_string()).collect();
            if names.len() != a.files.len() || names.iter().any(String::is_empty) {
                bail!(
                    "--style-names takes one non-empty name per file ({} files), got `{list}`",
                    a.files.len()
                );
            }
            names
        }
        None => {
            let files: Vec<String> = a.files.iter().map(|f| file_name(f)).collect();
            let files: Vec<&str> = files.iter().map(String::as_str).collect();
            primo_learn::style_names_from_file_names(&files)
        }
    };
    let target_vaf = a.target_vaf.unwrap_or(0.95);
    if auto && !(target_vaf > 0.0 && target_vaf <= 1.0) {
        bail!("--target-vaf must be in (0, 1], got {target_vaf}");
    }
    let mut bvhs = Vec::with_capacity(a.files.len());
    for f in &a.files {
        bvhs.push(primo_bvh::read_file(f)?);
    }
    let files: Vec<String> = a.files.iter().map(|f| file_name(f)).collect();
    let clips = style_clips(&bvhs, &files, &names);
    let count = if auto {
        primo_learn::SourceCount::Auto { target_vaf, max: 8 }
    } else {
        primo_learn::SourceCount::Fixed(sources)
    };
    let bar = crate::output::spinner("training styles");
    let report = primo_learn::train_styles(&clips, &p, count, &|stage| {
        bar.set_message(stage.to_string())
    })
    .map_err(|e| {
        // Name the file the error concerns when the library did.
        let file = a
            .files
            .iter()
            .find(|f| e.to_string().starts_with(&file_name(f)))
            .unwrap_or(&a.files[0]);
        hinted(e, Command::Train, file)
    })?;
    bar.finish_and_clear();
    report.model.write(&a.out)?;
    let m = &report.model;
    let first = &report.styles[0];
    if a.json {
        let styles: Vec<serde_json::Value> = report
            .styles
            .iter()
            .map(|s| {
                json!({
                    "style": s.name,
                    "file": s.clip,
                    "period_secs": s.period_secs,
                    "cycles": s.cycles,
                    "phase_shift_cycles": s.phase_shift_cycles,
                    "vaf_sources": s.metrics.vaf_sources,
                    "vaf_primitive": s.metrics.vaf_primitive,
                    "rms_error_deg": s.metrics.rms_error_deg,
                    "vaf_primitive_separate": s.vaf_primitive_separate,
                    "vaf_primitive_shared_minus_separate": s.vaf_primitive_separate.map(|v| s.metrics.vaf_primitive - v),
                    "vaf_mean_cycle_shared": s.vaf_mean_cycle_shared,
                    "vaf_mean_cycle_separate": s.vaf_mean_cycle_separate,
                    "vaf_mean_cycle_shared_minus_separate": s.vaf_mean_cycle_shared - s.vaf_mean_cycle_separate,
                })
            })
            .collect();
        // The keys of one clip's training describe the first style.
        let mut j = primo_learn::report::clip_json(
            Some(&a.out.display().to_string()),
            m,
            &first.figures,
            report.channels_used,
            &report.svr_choice,
        );
        let more = json!({
            "format_version": m.format_version,
            "sources": report.n_sources,
            "sources_auto": report.auto.as_ref().map(|(tried, reached)| json!({
                "target_vaf": target_vaf,
                "reached": reached,
                "min_style_vaf_by_sources": tried,
            })),
            "styles": styles,
        });
        if let (Some(j), serde_json::Value::Object(more)) = (j.as_object_mut(), more) {
            j.extend(more);
        }
        return crate::output::print_json(&j);
    }
    println!(
        "{} styles -> {} ({} shared sources{}, {} channels, {} support vectors)",
        report.styles.len(),
        a.out.display(),
        report.n_sources,
        match &report.auto {
            Some((_, true)) => format!(
                ": the fewest with every style >= {:.1} %",
                100.0 * target_vaf
            ),
            Some((_, false)) => format!(
                ": no count up to 8 brings every style to {:.1} %",
                100.0 * target_vaf
            ),
            None => String::new(),
        },
        report.channels_used,
        m.metrics.support_vectors
    );
    println!(
        "  {:<12} {:>8} {:>6} {:>10} {:>10} {:>10} {:>10}",
        "style", "period s", "cycles", "primitive", "separate", "cycle sh.", "cycle sep."
    );
    for s in &report.styles {
        println!(
            "  {:<12} {:>8.3} {:>6} {:>9.2}% {:>10} {:>9.2}% {:>9.2}%",
            s.name,
            s.period_secs,
            s.cycles,
            100.0 * s.metrics.vaf_primitive,
            s.vaf_primitive_separate
                .map_or("-".to_string(), |v| format!("{:.2}%", 100.0 * v)),
            100.0 * s.vaf_mean_cycle_shared,
            100.0 * s.vaf_mean_cycle_separate
        );
    }
    Ok(())
}

/// Which command reports a training error (the flags to suggest differ).
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `primo train`.
    Train,
    /// `primo decompose`.
    Decompose,
    /// `primo demo`.
    Demo,
    /// `primo explain`.
    Explain,
}

/// [`primo_learn::TrainParams`] fields and the flags that set them.
const FLAGS: [(&str, &str); 6] = [
    ("n_sources", "--sources"),
    ("start_secs", "--start"),
    ("end_secs", "--end"),
    ("period_secs", "--period"),
    ("min_vaf", "--min-vaf"),
    ("feet", "--feet"),
];

/// A library message with parameter names replaced by their flags (`feet` only as a whole
/// parameter name, since the word is common).
fn in_flags(text: &str) -> String {
    let mut t = text.to_string();
    for (name, flag) in &FLAGS[..5] {
        t = t.replace(name, flag);
    }
    t
}

/// A training error in the command line's words: parameters named by their flags, and what
/// to try when no period was found or the quality gate refused the primitive.
pub fn hinted(e: LearnError, command: Command, file: &std::path::Path) -> anyhow::Error {
    let periodic_hint = match command {
        Command::Train => {
            "give the period with --period SECS and a span of whole cycles with --start/--end, or use a cleaner take"
        }
        Command::Decompose => {
            "give the period with --period SECS and a span of whole cycles with --start/--end, or analyse it with --mode linear"
        }
        Command::Demo => {
            "the demo needs a periodic clip: give another with --bvh, or train this one with `primo train` (which takes the period and a span) and play the model with `primo simulate`"
        }
        Command::Explain => "explain needs a periodic clip of the model's skeleton",
    };
    match e {
        LearnError::InvalidParameter { name, message } => {
            let flag = FLAGS.iter().find(|f| f.0 == name).map_or(name, |f| f.1);
            anyhow!("{}: invalid {flag}: {}", file.display(), in_flags(&message))
        }
        LearnError::Anechoic {
            error: primo_anechoic::AnechoicError::NoClearPeriod { .. },
            ..
        } => {
            let text = e.to_string();
            match text.strip_suffix(primo_anechoic::NO_PERIOD_ADVICE) {
                Some(head) => anyhow!("{}{periodic_hint}", in_flags(head)),
                None => anyhow!("{}; {periodic_hint}", in_flags(&text)),
            }
        }
        LearnError::Clip { ref message, .. } if message.starts_with("no clear period") => {
            anyhow!("{}; {periodic_hint}", in_flags(&e.to_string()))
        }
        LearnError::BelowQualityGate { .. } => {
            let more = match command {
                Command::Demo | Command::Explain => periodic_hint,
                _ => {
                    "try a steadier span with --start/--end, the period with --period SECS, --min-vaf to lower the gate, or a cleaner take"
                }
            };
            let text = e.to_string();
            let head = text.strip_suffix(primo_learn::GATE_ADVICE).unwrap_or(&text);
            anyhow!("{}{more}; no model was written", in_flags(head))
        }
        other => anyhow!(in_flags(&other.to_string())),
    }
}

/// The clips of a model of several styles as `train_styles` takes them: each clip with its
/// file name and its style's name.
pub(crate) fn style_clips<'a>(
    bvhs: &'a [primo_bvh::Bvh],
    files: &'a [String],
    names: &'a [String],
) -> Vec<(&'a primo_bvh::Bvh, &'a str, &'a str)> {
    bvhs.iter()
        .zip(files)
        .zip(names)
        .map(|((b, f), n)| (b, f.as_str(), n.as_str()))
        .collect()
}
