//! `primo play MODEL -o OUT.bvh`: one model played alone, as a clip: a gait for `--cycles`
//! cycles, a move played once from its first pose to its last (then `--hold` seconds of its
//! end pose), a gesture's entry, `--loop-cycles` of its loop and its exit. `.gltf`/`.glb` outputs write a glTF scene instead.

use anyhow::{Context, Result, bail};
use primo_bvh::Bvh;
use primo_model::Primitive;
use primo_runtime::CharacterModel;
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `primo play`.
#[derive(clap::Args)]
pub struct Args {
    /// The model file (one model, or a character set: see --behaviour).
    model: PathBuf,
    /// The behaviour of a character set to play (default: its first gait; `primo
    /// inspect-model` lists them).
    #[arg(long)]
    behaviour: Option<String>,
    /// Output `.bvh` (or `.gltf`/`.glb`), written atomically.
    #[arg(short = 'o', long = "out")]
    out: PathBuf,
    /// Frames per second (1 to 240).
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Cycles of a gait (ignored for a move played once).
    #[arg(long, default_value_t = 2.0)]
    cycles: f64,
    /// Seconds of a move's end pose after it (ignored for a gait).
    #[arg(long, default_value_t = 0.0)]
    hold: f64,
    /// Cycles of a gesture's loop between its entry and its exit (default: as many as the
    /// clip had).
    #[arg(long)]
    loop_cycles: Option<usize>,
    /// Layer a gesture or a move played once over the gait by body part: its arms over the
    /// gait's legs, pelvis and root ("wave while walking"). A behaviour of the same character
    /// set, or a model file `MODEL.primo.json[#NAME]` of the same skeleton. The clip is as
    /// long as the gesture (with `--loop-cycles`) and its two blends.
    #[arg(long, value_name = "BEHAVIOUR")]
    over: Option<String>,
    /// Seconds over which `--over`'s arms turn from the gait's to the gesture's first pose
    /// before it plays, and from its last pose back after it (0 to 10).
    #[arg(long, default_value_t = 0.4)]
    blend_secs: f64,
    /// Play a character set's behaviours in place as commands ask: `TIME:NAME` pairs,
    /// comma-separated, in order (for example `0:stand,1:wave,5:bow,9:stand`); `stand` is
    /// the set's first gait's standing pose (unless the set has a behaviour of that name).
    /// Transitions are chosen by the arbitration (`primo arbitrate`) and blended over
    /// --blend-secs; the character starts at rest on --behaviour (default `stand`).
    #[arg(long, conflicts_with = "over")]
    commands: Option<String>,
    /// Seconds of the --commands clip.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Print one JSON object: `model`, `behaviour` (null for one model's file), `out`, `kind`,
    /// `frames`, `duration_secs`, `fps`; with `--over`, also `over`, `over_kind`,
    /// `blend_secs` and `layered_joints` (the joint names the over drives); with
    /// `--commands`, `kind` is `sequence` and `transitions` lists `from`, `to`,
    /// `chosen_secs`, `began_secs`.
    #[arg(long)]
    json: bool,
}

/// Run `primo play`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs([a.model.as_path()]);
    crate::output::refuse_input("-o", &a.out)?;
    if !(a.fps.is_finite() && (1.0..=240.0).contains(&a.fps)) {
        bail!("--fps must be between 1 and 240, got {}", a.fps);
    }
    if !(a.cycles.is_finite() && a.cycles > 0.0 && a.cycles <= 10_000.0) {
        bail!("--cycles must be in (0, 10000], got {}", a.cycles);
    }
    if !(a.hold.is_finite() && (0.0..=3600.0).contains(&a.hold)) {
        bail!("--hold must be between 0 and 3600 seconds, got {}", a.hold);
    }
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("bvh" | "gltf" | "glb")) {
        bail!(
            "-o {}: the file name must end in .bvh, .gltf or .glb",
            a.out.display()
        );
    }
    if let Some(commands) = &a.commands {
        return crate::play_sequence::run(
            &a.model,
            commands,
            a.behaviour.as_deref(),
            &a.out,
            &crate::play_sequence::Options {
                fps: a.fps,
                seconds: a.seconds,
                blend_secs: a.blend_secs,
                json: a.json,
            },
        );
    }
    let file = match &a.behaviour {
        Some(b) => crate::output::read_behaviour(&a.model, Some(b))?,
        None => crate::output::read_model(&a.model)?,
    };
    let prim = Primitive::new(file)
        .with_context(|| format!("loading {} as a model file", a.model.display()))?;
    let kind = prim.file.kind;
    let mut layered = None;
    let clip = match &a.over {
        None => played(&prim, &a).with_context(|| format!("playing {}", a.model.display()))?,
        Some(over) => {
            let (clip, over_kind, joints) = layered_play(&prim, over, &a)
                .with_context(|| format!("playing {over} over {}", a.model.display()))?;
            layered = Some((over_kind, joints));
            clip
        }
    };
    crate::export::write_clip(&a.out, &a.model, &clip)?;
    let frames = clip.frames();
    let secs = frames.saturating_sub(1) as f64 / a.fps;
    if a.json {
        let mut j = json!({
            "model": a.model.display().to_string(),
            "behaviour": a.behaviour,
            "out": a.out.display().to_string(),
            "kind": kind.as_str(),
            "frames": frames,
            "duration_secs": secs,
            "fps": a.fps,
        });
        if let Some((over_kind, joints)) = &layered {
            j["over"] = json!(a.over);
            j["over_kind"] = json!(over_kind.as_str());
            j["blend_secs"] = json!(a.blend_secs);
            j["layered_joints"] = json!(joints);
        }
        return crate::output::print_json(&j);
    }
    println!(
        "wrote {} ({} frames, {secs:.2} s of a {} model)",
        a.out.display(),
        frames,
        kind.as_str()
    );
    Ok(())
}

/// `--over`: the behaviour `over` (of the same set, or a model file) played over the gait
/// `prim` by body part; with the over's kind and the names of the joints it drives.
fn layered_play(
    prim: &Primitive,
    over: &str,
    a: &Args,
) -> Result<(Bvh, primo_model::MotionKind, Vec<String>)> {
    if prim.file.is_once() || prim.file.kind == primo_model::MotionKind::EnterLoopLeave {
        bail!(
            "--over plays a gesture over a gait; {} is a {} model",
            a.model.display(),
            prim.file.kind.as_str()
        );
    }
    // A model file (`MODEL.primo.json[#NAME]`), else a behaviour of the gait's own set.
    let over_path = std::path::Path::new(over);
    let file = if crate::output::split_behaviour(over_path).0.is_file() {
        crate::output::read_model(over_path)?
    } else {
        let (set, _) = crate::output::split_behaviour(&a.model);
        crate::output::read_behaviour(&set, Some(over))?
    };
    let over_prim = Primitive::new(file).with_context(|| format!("loading {over} as a model"))?;
    let over_kind = over_prim.file.kind;
    if !(over_prim.file.is_once() || over_kind == primo_model::MotionKind::EnterLoopLeave) {
        bail!(
            "--over {over}: a gait cannot be layered over a gait (it is a {} model; blend styles \
             with --style instead)",
            over_kind.as_str()
        );
    }
    let over_clip = played(&over_prim, a)?;
    let over_secs = over_clip.frames().saturating_sub(1) as f64 * over_clip.frame_time_secs();
    if !(a.blend_secs.is_finite()
        && (0.0..=primo_runtime::layer::MAX_BLEND_SECS).contains(&a.blend_secs))
    {
        bail!(
            "--blend-secs must be between 0 and 10 seconds, got {}",
            a.blend_secs
        );
    }
    let cycles = (over_secs + 2.0 * a.blend_secs) / prim.file.period_secs + 1.0;
    let base = crate::export::play_model_for(prim, a.fps, cycles)?;
    let mask = primo_runtime::arm_joints(&base)
        .with_context(|| format!("finding the arms of {}", a.model.display()))?;
    let clip = primo_runtime::layer_clips(&base, &over_clip, &mask, a.blend_secs)
        .with_context(|| format!("layering {over} over {}", a.model.display()))?;
    let joints = primo_runtime::layer::joint_names(&base.skeleton, &mask)
        .into_iter()
        .map(str::to_owned)
        .collect();
    Ok((clip, over_kind, joints))
}

/// The model played as `a` asks.
fn played(prim: &Primitive, a: &Args) -> Result<Bvh> {
    if prim.file.kind == primo_model::MotionKind::EnterLoopLeave {
        let player = primo_runtime::GesturePlayer::new(&prim.file)?;
        let n = a.loop_cycles.unwrap_or(prim.file.clip.cycles);
        crate::limits::frame_count(player.duration_secs(n)?, a.fps)?;
        return Ok(primo_runtime::record_gesture(&player, a.fps, n)?);
    }
    if prim.file.is_once() {
        let model = CharacterModel::new(prim.clone())?;
        let secs = prim.file.duration_secs.unwrap_or(0.0) + a.hold;
        crate::limits::frame_count(secs, a.fps)?;
        return Ok(primo_runtime::record_once(&model, a.fps, a.hold)?);
    }
    crate::export::play_model_for(prim, a.fps, a.cycles)
}
