//! `primo train FILE.bvh -o MODEL.primo.json`: learn a primitive from a clip.

use anyhow::{Context, Result, bail};
use primo_learn::{TrainParams, train};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `primo train`.
#[derive(clap::Args)]
pub struct Args {
    /// The BVH clip.
    file: PathBuf,
    /// Where to write the model (atomically).
    #[arg(short = 'o', long = "out")]
    out: PathBuf,
    /// Number of anechoic sources.
    #[arg(long, default_value_t = 3)]
    sources: usize,
    /// Start of the span to take cycles from, seconds.
    #[arg(long)]
    start: Option<f64>,
    /// End of that span, seconds.
    #[arg(long)]
    end: Option<f64>,
    /// The period, seconds, instead of detecting it.
    #[arg(long)]
    period: Option<f64>,
    /// Foot joints, `LEFT,RIGHT` (default: found by name and geometry).
    #[arg(long)]
    feet: Option<String>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Run `primo train`.
pub fn run(a: Args) -> Result<()> {
    let bvh = primo_bvh::read_file(&a.file)?;
    let mut p = TrainParams::new();
    p.n_sources = a.sources;
    p.start_secs = a.start;
    p.end_secs = a.end;
    p.period_secs = a.period;
    p.seed = a.seed;
    if let Some(f) = &a.feet {
        let parts: Vec<&str> = f.split(',').map(str::trim).collect();
        if parts.len() != 2 || parts.iter().any(|s| s.is_empty()) {
            bail!("--feet takes two joint names, LEFT,RIGHT; got `{f}`");
        }
        p.feet = Some((parts[0].to_string(), parts[1].to_string()));
    }
    let name = a
        .file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bar = crate::output::spinner("training");
    let report = train(&bvh, &name, &p, &|stage| bar.set_message(stage.to_string()))
        .with_context(|| format!("training on {}", a.file.display()))?;
    bar.finish_and_clear();
    report.model.write(&a.out)?;
    let m = &report.model;
    if a.json {
        return crate::output::print_json(&json!({
            "model": a.out.display().to_string(),
            "period_secs": m.period_secs,
            "cycles": m.clip.cycles,
            "span_secs": [m.clip.start_secs, m.clip.end_secs],
            "vaf_sources": m.metrics.vaf_sources,
            "vaf_primitive": m.metrics.vaf_primitive,
            "support_vectors": m.metrics.support_vectors,
            "rms_error_deg": m.metrics.rms_error_deg,
            "channels_used": report.channels_used,
            "vaf_mean_cycle": report.vaf_mean_cycle,
            "cycle_vaf": report.cycle_vaf,
            "dropped_tpose_frame": m.clip.dropped_tpose_frame,
            "svr": report.svr_choice.iter().map(|(e, c, l)| json!({"kernel_eps": e, "c": c, "epsilon": l})).collect::<Vec<_>>(),
            "feet": m.feet.iter().map(|f| m.skeleton.joints[f.joint].name.clone()).collect::<Vec<_>>(),
        }));
    }
    println!("{} -> {}", a.file.display(), a.out.display());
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
        .cycle_vaf
        .iter()
        .map(|v| format!("{:.1}", 100.0 * v))
        .collect();
    println!(
        "  cycle variability: the mean cycle explains {:.2} % of every cycle (per cycle: {})",
        100.0 * report.vaf_mean_cycle,
        per.join(", ")
    );
    for (j, (e, c, l)) in report.svr_choice.iter().enumerate() {
        println!(
            "  source {}: SVR kernel eps {e}, C {c}, epsilon {l}, {} support vectors",
            j + 1,
            m.sources[j].support_vectors.len()
        );
    }
    let feet: Vec<String> = m
        .feet
        .iter()
        .map(|f| m.skeleton.joints[f.joint].name.clone())
        .collect();
    println!(
        "  feet {}; pelvis {} moves {:.1} {}/s",
        feet.join(", "),
        m.skeleton.joints[m.root_motion.pelvis_joint].name,
        m.root_motion.forward_speed_per_sec,
        m.skeleton.unit
    );
    Ok(())
}
