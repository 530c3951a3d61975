//! `primo play MODEL -o OUT.bvh`: one model played alone, as a clip: a gait for `--cycles`
//! cycles, a move played once from its first pose to its last (then `--hold` seconds of its
//! end pose), a gesture's entry, `--loop-cycles` of its loop and its exit. `.gltf`/`.glb` outputs write a glTF scene instead.

use anyhow::{Context, Result, bail};
use primo_bvh::{Bvh, WriteOptions};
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
    /// Print one JSON object: `model`, `behaviour` (null for one model's file), `out`, `kind`,
    /// `frames`, `duration_secs`, `fps`.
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
    let file = match &a.behaviour {
        Some(b) => crate::output::read_behaviour(&a.model, Some(b))?,
        None => crate::output::read_model(&a.model)?,
    };
    let prim = Primitive::new(file)
        .with_context(|| format!("loading {} as a model file", a.model.display()))?;
    let kind = prim.file.kind;
    let clip = played(&prim, &a).with_context(|| format!("playing {}", a.model.display()))?;
    if ext.as_deref() == Some("bvh") {
        let text = primo_bvh::write_string(&clip, WriteOptions::default())
            .with_context(|| format!("writing {}", a.out.display()))?;
        crate::output::write_atomic(&a.out, text.as_bytes())?;
    } else {
        let name = a
            .model
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        crate::export::write(
            &a.out,
            &[primo_gltf::Character {
                name,
                bvh: &clip,
                metres_per_unit: clip.unit.metres_per_unit(),
            }],
        )?;
    }
    let frames = clip.frames();
    let secs = frames.saturating_sub(1) as f64 / a.fps;
    if a.json {
        return crate::output::print_json(&json!({
            "model": a.model.display().to_string(),
            "behaviour": a.behaviour,
            "out": a.out.display().to_string(),
            "kind": kind.as_str(),
            "frames": frames,
            "duration_secs": secs,
            "fps": a.fps,
        }));
    }
    println!(
        "wrote {} ({} frames, {secs:.2} s of a {} model)",
        a.out.display(),
        frames,
        kind.as_str()
    );
    Ok(())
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
