//! `primo export INPUT... --gltf OUT.gltf|OUT.glb`: BVH clips or models as one glTF scene.

use anyhow::{Context, Result, bail};
use primo_bvh::{Bvh, UpAxis};
use primo_dynamics::{Graph, GraphKind};
use primo_model::Primitive;
use primo_runtime::{Crowd, CrowdParams};
use std::path::{Path, PathBuf};

/// Arguments of `primo export`.
#[derive(clap::Args)]
pub struct Args {
    /// BVH files (each one character, as it is) or model files (a gait played for two
    /// cycles, a move played once from its start to its end; a character set's first gait,
    /// or `SET.primo.json#NAME` its behaviour NAME).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output `.gltf` (JSON with the buffer embedded) or `.glb` (binary).
    #[arg(long)]
    gltf: PathBuf,
    /// Frames per second when playing model files.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
}

/// Two cycles of a primitive played by one uncoupled character, as a clip; a move played
/// once, from its first pose to its last.
pub fn play_model(model: &Primitive, fps: f64) -> Result<Bvh> {
    if model.file.is_once() {
        let m = primo_runtime::CharacterModel::new(model.clone())?;
        return Ok(primo_runtime::record_once(&m, fps, 0.0)?);
    }
    if model.file.kind == primo_model::MotionKind::EnterLoopLeave {
        let player = primo_runtime::GesturePlayer::new(&model.file)?;
        return Ok(primo_runtime::record_gesture(
            &player,
            fps,
            model.file.clip.cycles,
        )?);
    }
    play_model_for(model, fps, 2.0)
}

/// `cycles` cycles of a periodic primitive played by one uncoupled character, as a clip.
pub fn play_model_for(model: &Primitive, fps: f64, cycles: f64) -> Result<Bvh> {
    let mut crowd = Crowd::new(
        vec![model.clone()],
        CrowdParams::new(Graph::standard(GraphKind::AllToAll, 1)?, 0.0),
    )?;
    let frames = (crate::limits::frame_count(cycles * model.file.period_secs, fps)? - 1).max(2);
    let channels = crowd.bind_skeleton(0).channel_count();
    crate::limits::check_memory(
        (frames as u64 * channels as u64 * 8).saturating_mul(3),
        &format!("{frames} frames of {channels} channels"),
    )?;
    let take = primo_runtime::record(&mut crowd, frames, fps, None)?;
    take.characters
        .into_iter()
        .next()
        .map(|c| c.clip)
        .context("recording one character")
}

/// Write `clip` to `out` (`.bvh`, else a glTF scene named after `model`), atomically.
pub fn write_clip(out: &Path, model: &Path, clip: &Bvh) -> Result<()> {
    let is_bvh = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
    if is_bvh {
        let text = primo_bvh::write_string(clip, primo_bvh::WriteOptions::default())
            .with_context(|| format!("writing {}", out.display()))?;
        return crate::output::write_atomic(out, text.as_bytes());
    }
    let name = model
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    crate::export::write(
        out,
        &[primo_gltf::Character {
            name,
            bvh: clip,
            metres_per_unit: clip.unit.metres_per_unit(),
        }],
    )
}

/// Write characters to a `.gltf` or `.glb` file (by extension), atomically.
pub fn write(path: &Path, characters: &[primo_gltf::Character]) -> Result<()> {
    let doc = primo_gltf::build(characters)?;
    let bytes = match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("gltf") => doc.to_gltf(),
        Some("glb") => doc.to_glb(),
        _ => bail!(
            "--gltf {}: the file name must end in .gltf or .glb",
            path.display()
        ),
    };
    crate::output::write_atomic(path, &bytes)
}

/// Run `primo export`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs(a.inputs.iter().map(|p| p.as_path()));
    if !(a.fps.is_finite() && (1.0..=240.0).contains(&a.fps)) {
        bail!("--fps must be between 1 and 240");
    }
    if !matches!(
        a.gltf.extension().and_then(|e| e.to_str()),
        Some("gltf" | "glb")
    ) {
        bail!(
            "--gltf {}: the file name must end in .gltf or .glb",
            a.gltf.display()
        );
    }
    let mut clips = Vec::new();
    for input in &a.inputs {
        let is_bvh = input
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
        let mut bvh = if is_bvh {
            primo_bvh::read_file(input)?
        } else {
            let model = crate::output::read_primitive(input)?;
            play_model(&model, a.fps)?
        };
        if bvh.detect_up_axis() == UpAxis::Z {
            bvh.convert_up_axis(UpAxis::Z, UpAxis::Y);
        }
        let name = input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        clips.push((name, bvh));
    }
    let characters: Vec<primo_gltf::Character> = clips
        .iter()
        .map(|(name, bvh)| primo_gltf::Character {
            name: name.clone(),
            bvh,
            metres_per_unit: bvh.unit.metres_per_unit(),
        })
        .collect();
    write(&a.gltf, &characters)?;
    println!(
        "wrote {} ({} character{})",
        a.gltf.display(),
        characters.len(),
        if characters.len() == 1 { "" } else { "s" }
    );
    Ok(())
}
