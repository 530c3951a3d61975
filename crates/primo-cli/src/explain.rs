//! `primo explain FILE.bvh --model MODEL`: a clip explained with a model's shared sources.

use anyhow::Result;
use primo_learn::TrainParams;
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `primo explain`.
#[derive(clap::Args)]
pub struct Args {
    /// The BVH clip (periodic, the model's skeleton).
    file: PathBuf,
    /// The model (a model of several styles, `primo train A.bvh B.bvh ...`; one style works
    /// too).
    #[arg(long)]
    model: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Run `primo explain`.
pub fn run(a: Args) -> Result<()> {
    let model = crate::output::read_model(&a.model)?;
    let bvh = primo_bvh::read_file(&a.file)?;
    let name = a
        .file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bar = crate::output::spinner("explaining");
    let e = primo_learn::explain(&bvh, &name, &model, &TrainParams::new())
        .map_err(|e| crate::train::hinted(e, crate::train::Command::Explain, &a.file))?;
    bar.finish_and_clear();
    if a.json {
        let weights: serde_json::Map<String, serde_json::Value> = e
            .best_blend
            .iter()
            .map(|(s, w)| (s.clone(), json!(w)))
            .collect();
        return crate::output::print_json(&json!({
            "file": a.file.display().to_string(),
            "model": a.model.display().to_string(),
            "vaf": e.vaf,
            "vaf_mean_cycle": e.vaf_mean_cycle,
            "period_secs": e.period_secs,
            "cycles": e.cycles,
            "nearest_styles": e.nearest_styles.iter().map(|(s, d)| json!({"style": s, "distance": d})).collect::<Vec<_>>(),
            "best_blend": {"weights": weights, "vaf": e.best_blend_vaf},
            "fits_model": e.misfit().is_none(),
            "fits_model_reason": e.misfit(),
        }));
    }
    println!("{} with {}", a.file.display(), a.model.display());
    println!(
        "  period {:.3} s, {} cycles; the model's sources explain {:.2} % ({:.2} % of the mean cycle)",
        e.period_secs,
        e.cycles,
        100.0 * e.vaf,
        100.0 * e.vaf_mean_cycle
    );
    let near: Vec<String> = e
        .nearest_styles
        .iter()
        .map(|(s, d)| format!("{s} {d:.3}"))
        .collect();
    println!(
        "  nearest styles (mean, weight and delay distance): {}",
        near.join(", ")
    );
    let blend: Vec<String> = e
        .best_blend
        .iter()
        .filter(|(_, w)| *w > 1e-3)
        .map(|(s, w)| format!("{s}={w:.2}"))
        .collect();
    println!(
        "  best blend {} explains {:.2} %",
        blend.join(","),
        100.0 * e.best_blend_vaf
    );
    if let Some(why) = e.misfit() {
        eprintln!(
            "warning: {} does not fit the model: {why}",
            a.file.display()
        );
    }
    Ok(())
}
