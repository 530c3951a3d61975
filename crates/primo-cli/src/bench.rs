//! `primo bench --model MODEL`: character-frames per second of a crowd.

use anyhow::{Context, Result, bail};
use primo_dynamics::{Graph, GraphKind};
use primo_model::Primitive;
use primo_runtime::scenario::navigation_for;
use primo_runtime::{CharacterModel, Crowd, CrowdParams, Navigation};
use serde_json::json;
use std::path::PathBuf;

/// The bundled sample model: `primo train data/sample_walk.bvh -o data/sample_walk.primo.json`
/// (a test checks that it is exactly that training's output).
const BUNDLED_MODEL: &str = include_str!("../../../data/sample_walk.primo.json");

/// Arguments of `primo bench`.
#[derive(clap::Args)]
pub struct Args {
    /// The model to play (default: the bundled sample model, `data/sample_walk.primo.json`,
    /// built into the binary; `SET.primo.json#NAME` for a character set's behaviour).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Characters.
    #[arg(long, default_value_t = 1000)]
    characters: usize,
    /// Simulated seconds (at 60 Hz).
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    #[arg(long, default_value = "ring", help = format!("The coupling graph: {}", crate::graph_arg::kind_names()))]
    graph: String,
    /// Time a navigation scenario instead (circle, crossing or follow-path, with
    /// --characters characters): navigation and avoidance included in the figure.
    #[arg(long, conflicts_with = "graph")]
    scenario: Option<String>,
    /// Every character blends two of the model's styles (character i: styles i and i + 1
    /// modulo the style count, weights from 0.3/0.7 to 0.7/0.3); needs a model of several
    /// styles (`primo train A.bvh B.bvh ...`).
    #[arg(long)]
    blend: bool,
    /// Start every character at phase 0, in step, as a coupled group converges to (default:
    /// phases scattered at random from a fixed seed, so every character reads other table
    /// cells: the worst case for memory).
    #[arg(long, conflicts_with = "scenario")]
    in_step: bool,
    /// Leave the feet as the primitive poses them (`CrowdParams::foot_ik` off: the level of
    /// detail for characters far from the camera); by default feet on the ground are held
    /// by leg IK.
    #[arg(long)]
    no_foot_ik: bool,
    /// A tenth of the characters (every tenth) play a gesture of the model's character set
    /// over their arms at all times (`Crowd::play`, started again when it ends): the set's
    /// first gesture, else its first move played once; needs `--model SET.primo.json`.
    #[arg(long)]
    behaviours: bool,
    /// Also write what an engine uploads after every step, as the C API's
    /// `primo_crowd_local_transforms` / `primo_crowd_model_matrices` do: `local` (every
    /// joint's local transform, f32, metres) or `matrices` (model-space 4x4 matrices).
    #[arg(long, value_parser = ["local", "matrices"])]
    outputs: Option<String>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The overlay `--behaviours` plays: the set's first gesture, else its first move (`set`:
/// the character set `--model` was read from, if it is one).
fn bench_overlay(
    a: &Args,
    set: Option<&primo_model::CharacterSet>,
) -> Result<Option<(String, primo_model::ModelFile)>> {
    if !a.behaviours {
        return Ok(None);
    }
    let Some(path) = &a.model else {
        bail!("--behaviours needs --model SET.primo.json (a character set with a gesture)");
    };
    let file = crate::output::split_behaviour(path).0;
    let Some(set) = set else {
        bail!(
            "--behaviours: {} is one model, not a character set",
            file.display()
        );
    };
    let pick = |kind: primo_model::MotionKind| set.behaviours.iter().find(|b| b.model.kind == kind);
    let Some(b) = pick(primo_model::MotionKind::EnterLoopLeave)
        .or_else(|| pick(primo_model::MotionKind::Once))
    else {
        bail!("--behaviours: {} holds no gesture or move", file.display());
    };
    Ok(Some((b.name.clone(), b.model.clone())))
}

/// Run `primo bench`.
pub fn run(a: Args) -> Result<()> {
    if a.characters == 0 {
        bail!("--characters must be at least 1");
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        bail!("--seconds must be > 0");
    }
    let frames = crate::limits::frame_count(a.seconds, 60.0)? - 1;
    let Some(kind) = GraphKind::parse(&a.graph) else {
        bail!(
            "--graph must be one of {}, got `{}`",
            crate::graph_arg::kind_names(),
            a.graph
        )
    };
    let mut set = None;
    let (model, model_name) = match &a.model {
        Some(path) => {
            let (model, s) = crate::output::read_primitive_and_set(path)?;
            set = s;
            (model, path.display().to_string())
        }
        None => (
            Primitive::new(
                primo_model::ModelFile::from_json(BUNDLED_MODEL)
                    .context("the bundled sample model")?,
            )
            .context("the bundled sample model")?,
            "data/sample_walk.primo.json (bundled)".to_string(),
        ),
    };
    crate::limits::check_memory(
        Crowd::estimate_bytes(std::slice::from_ref(&model), a.characters),
        &format!("--characters {}", a.characters),
    )?;
    let styles = model.file.style_count();
    if a.blend && styles < 2 {
        bail!("--blend needs a model of several styles; {model_name} has one");
    }
    let channels = model.n_channels();
    let joints = model.file.skeleton.joints.len();
    let graph = Graph::standard(kind, a.characters)?;
    // Keep k * lambda_max moderate so the figure measures poses, not stiffness sub-steps.
    let k = 0.4 / graph.lambda_max_bound();
    let built = std::sync::Arc::new(
        CharacterModel::new(model.clone()).with_context(|| format!("building {model_name}"))?,
    );
    let scenario = match &a.scenario {
        Some(name) => Some(
            navigation_for(name, &built, Some(a.characters))
                .with_context(|| format!("--scenario {name}"))?,
        ),
        None => None,
    };
    let overlay = bench_overlay(&a, set.as_ref())?;
    let run = |parallel: bool| -> Result<f64> {
        let (mut crowd, mut nav) = match &scenario {
            Some(s) => {
                let mut params = s.crowd.clone();
                params.foot_ik = !a.no_foot_ik;
                let crowd = Crowd::with_models(vec![built.clone()], params)?;
                let mut nav = Navigation::new(&crowd, s.nav.clone(), s.plans.clone())?;
                nav.set_parallel(parallel);
                (crowd, Some(nav))
            }
            None => {
                let mut params = CrowdParams::new(graph.clone(), k);
                if a.in_step {
                    params.initial_phases_rad = vec![0.0; a.characters];
                }
                params.foot_ik = !a.no_foot_ik;
                (Crowd::with_models(vec![built.clone()], params)?, None)
            }
        };
        crowd.set_parallel(parallel);
        if a.blend {
            for i in 0..crowd.len() {
                let w = 0.3 + 0.4 * (i % 101) as f64 / 100.0;
                let mix =
                    primo_runtime::StyleMix::new(&[(i % styles, w), ((i + 1) % styles, 1.0 - w)])?;
                crowd.set_style(i, mix)?;
            }
        }
        if let Some((name, file)) = &overlay {
            crowd.add_overlay(name, file)?;
        }
        let metres = built.unit().metres_per_unit();
        let mut scratch = primo_runtime::BindScratch::default();
        let per = match a.outputs.as_deref() {
            Some("matrices") => primo_runtime::MATRIX_FLOATS,
            _ => primo_runtime::TRANSFORM_FLOATS,
        };
        let mut out = match a.outputs {
            Some(_) => vec![0f32; crowd.joint_start(crowd.len()) * per],
            None => Vec::new(),
        };
        let t = std::time::Instant::now();
        for _ in 0..frames {
            if let Some((name, _)) = &overlay {
                for i in (0..crowd.len()).step_by(10) {
                    if crowd.playing(i).is_none() {
                        crowd.play(i, name, a.seconds)?;
                    }
                }
            }
            match &mut nav {
                Some(n) => crowd.step_with(1.0 / 60.0, n)?,
                None => crowd.step(1.0 / 60.0)?,
            }
            match a.outputs.as_deref() {
                Some("local") => crowd.write_local_transforms(metres, &mut scratch, &mut out)?,
                Some(_) => crowd.write_model_matrices(metres, &mut scratch, &mut out)?,
                None => {}
            }
        }
        Ok((frames * a.characters) as f64 / t.elapsed().as_secs_f64())
    };
    let single = run(false)?;
    let parallel = run(true)?;
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    if a.json {
        return crate::output::print_json(&json!({
            "character_frames_per_sec": parallel.max(single),
            "character_frames_per_sec_single_thread": single,
            "character_frames_per_sec_parallel": parallel,
            "threads": threads,
            "characters": a.characters,
            "model": model_name,
            "frames": frames,
            "graph": kind.name(),
            "scenario": a.scenario,
            "channels": channels,
            "joints": joints,
            "styles": styles,
            "blend": a.blend,
            "in_step": a.in_step,
            "foot_ik": !a.no_foot_ik,
            "behaviours": overlay.as_ref().map(|(name, _)| json!({"overlay": name, "share": 0.1})),
            "outputs": a.outputs,
        }));
    }
    let what = match &a.scenario {
        Some(s) => format!("scenario {s} (navigation included)"),
        None => format!("{} graph", kind.name()),
    };
    let what = if a.blend {
        format!("{what}, every character blending two of {styles} styles")
    } else {
        what
    };
    let what = match &overlay {
        Some((name, _)) => format!("{what}, every tenth character playing `{name}` over its arms"),
        None => what,
    };
    let what = match &a.outputs {
        Some(o) => format!("{what}, writing every joint's {o} transforms (f32) after each step"),
        None => what,
    };
    let what = if a.in_step {
        format!("{what}, starting in step")
    } else {
        what
    };
    println!(
        "{model_name}: {} characters ({joints} joints, {channels} channels), {what}, {frames} frames: {single:.0} character-frames/s on one thread, {parallel:.0} on {threads} threads",
        a.characters,
    );
    Ok(())
}
