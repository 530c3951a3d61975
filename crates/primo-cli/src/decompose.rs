//! `primo decompose FILE.bvh`: anechoic sources of a clip's joint-angle curves.

use crate::plot::{Chart, Series, Style};
use anyhow::{Context, Result, bail};
use ndarray::{Array2, s};
use primo_anechoic::{
    AnechoicParams, Init, Mode, PeriodParams, detect_period, pca_vaf, whole_cycle_span,
};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `primo decompose`.
#[derive(clap::Args)]
pub struct Args {
    /// The BVH file.
    file: PathBuf,
    /// Number of sources.
    #[arg(long, default_value_t = 3)]
    sources: usize,
    /// Start of the span to analyse, seconds (default: the clip's start).
    #[arg(long)]
    start: Option<f64>,
    /// End of the span, seconds (default: the clip's end).
    #[arg(long)]
    end: Option<f64>,
    /// Only these joints (comma-separated names).
    #[arg(long)]
    joints: Option<String>,
    /// periodic (whole cycles, circular delays) or linear (bounded delays).
    #[arg(long, default_value = "periodic")]
    mode: String,
    /// The period in seconds, instead of detecting it.
    #[arg(long)]
    period: Option<f64>,
    /// Seeded restarts (random rotations of the PCA start) in addition to the PCA and greedy starts.
    #[arg(long, default_value_t = 0)]
    restarts: usize,
    /// Seed of the restarts.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Thorough search for large delays: start from the N best-ranked sets of channels
    /// (exact delay search, source hops; never worse than the default fit, but 8-75 s per
    /// shared clip instead of 0.1 s; 10 is a good choice).
    #[arg(long, value_name = "N")]
    channel_starts: Option<usize>,
    /// Draw the sources over one cycle into this SVG file.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Channels with a standard deviation below this (radians) are left at their mean.
pub const MIN_STD_RAD: f64 = 1e-3;

/// Run `primo decompose`.
pub fn run(a: Args) -> Result<()> {
    let mode = match a.mode.as_str() {
        "periodic" => Mode::Periodic,
        "linear" => Mode::Linear,
        other => bail!("--mode must be periodic or linear, got `{other}`"),
    };
    if a.sources == 0 {
        bail!("--sources must be at least 1");
    }
    let bvh = primo_bvh::read_file(&a.file)?;
    primo_anechoic::check_frame_time(bvh.frame_time_secs())
        .with_context(|| format!("{}: Frame Time", a.file.display()))?;
    let dt = bvh.frame_time_secs();
    let mut curves = bvh.rotation_curves();
    if let Some(names) = &a.joints {
        let mut keep = Vec::new();
        for name in names.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let Some(j) = bvh.skeleton.find(name) else {
                let known: Vec<&str> = bvh
                    .skeleton
                    .joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect();
                bail!(
                    "--joints: no joint `{name}` in {} (joints: {})",
                    a.file.display(),
                    known.join(", ")
                );
            };
            keep.extend((0..curves.channels.len()).filter(|&c| curves.channels[c].joint == j));
        }
        curves = curves.select(&keep);
    }
    let (curves, dropped) = curves.without_static(MIN_STD_RAD);
    let n = curves.channels.len();
    if n == 0 {
        bail!(
            "no rotation channel moves by more than {MIN_STD_RAD} rad in {}",
            a.file.display()
        );
    }
    if a.sources > n {
        bail!(
            "--sources {} is more than the {n} moving channels",
            a.sources
        );
    }
    let frames = curves.frames;
    let duration = frames as f64 * dt;
    let start = a.start.unwrap_or(0.0);
    let end = a.end.unwrap_or(duration);
    if !(start.is_finite()
        && end.is_finite()
        && start >= 0.0
        && end > start
        && end <= duration + 1e-9)
    {
        bail!("the span {start}..{end} s is outside the clip (0..{duration:.3} s) or empty");
    }
    let f0 = (start / dt).round() as usize;
    let f1 = ((end / dt).round() as usize).min(frames);
    let x = Array2::from_shape_vec((frames, n), curves.values.clone()).context("curve matrix")?;
    let region = x.slice(s![f0..f1, ..]);
    if region.nrows() < 8 {
        bail!(
            "the span {start}..{end} s holds {} frames; at least 8 are needed",
            region.nrows()
        );
    }
    let (period_secs, span_start, span_frames, cycles) = match mode {
        Mode::Periodic => {
            let period = match a.period {
                Some(p) => {
                    if !(p.is_finite() && p > 2.0 * dt) {
                        bail!("--period must be longer than two frames, got {p}");
                    }
                    p
                }
                None => {
                    detect_period(region, dt, &PeriodParams::default())
                        .with_context(|| format!("{}: finding the period", a.file.display()))?
                        .period_secs
                }
            };
            let span = whole_cycle_span(region, period / dt)
                .with_context(|| format!("{}: choosing whole cycles", a.file.display()))?;
            (
                Some(period),
                f0 + span.start_frame,
                span.frames,
                Some(span.cycles),
            )
        }
        Mode::Linear => (None, f0, region.nrows(), None),
    };
    let xs = x
        .slice(s![span_start..span_start + span_frames, ..])
        .to_owned();
    let mut params = AnechoicParams::new(a.sources);
    params.mode = mode;
    params.restarts = a.restarts;
    params.seed = a.seed;
    if let Some(candidates) = a.channel_starts {
        if candidates == 0 {
            bail!("--channel-starts must be at least 1");
        }
        params.init = Init::ChannelStarts { candidates };
        // The span holds whole cycles: its exact period.
        params.period_secs = cycles.map(|c| span_frames as f64 * dt / c as f64);
    }
    let bar = crate::output::spinner("separating sources");
    let model = params.fit(xs.view(), dt)?;
    bar.finish_and_clear();
    let pca = pca_vaf(xs.view(), 8)?;
    let pca_same = pca[a.sources.min(8) - 1];
    // Per-joint VAF: residual over variance, summed over the joint's channels.
    let recon = model.reconstruct();
    let mut per_joint: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for (c, ch) in curves.channels.iter().enumerate() {
        let col = xs.column(c);
        let mean = col.sum() / span_frames as f64;
        let var: f64 = col.iter().map(|v| (v - mean) * (v - mean)).sum();
        let res: f64 = col
            .iter()
            .zip(recon.column(c))
            .map(|(v, r)| (v - r) * (v - r))
            .sum();
        let e = per_joint
            .entry(bvh.skeleton.joints[ch.joint].name.clone())
            .or_default();
        e.0 += res;
        e.1 += var;
    }
    let joint_vaf: BTreeMap<String, f64> = per_joint
        .iter()
        .map(|(k, (r, v))| (k.clone(), if *v > 0.0 { 1.0 - r / v } else { 1.0 }))
        .collect();
    if let Some(path) = &a.plot {
        let cycle = period_secs.unwrap_or(span_frames as f64 * dt);
        let samples = 200;
        let mut values = vec![0.0; a.sources];
        let mut series: Vec<Series> = (0..a.sources)
            .map(|j| Series {
                label: format!("source {}", j + 1),
                points: Vec::with_capacity(samples + 1),
                style: Style::Line,
                colour: j,
            })
            .collect();
        for k in 0..=samples {
            let t = cycle * k as f64 / samples as f64;
            model.sources_at(t, &mut values);
            for (s, v) in series.iter_mut().zip(&values) {
                s.points.push((t / cycle, *v));
            }
        }
        let chart = Chart {
            title: format!(
                "Anechoic sources of {}",
                a.file
                    .file_name()
                    .map(|f| f.to_string_lossy())
                    .unwrap_or_default()
            ),
            x_label: "phase (cycles)".into(),
            y_label: "source (unit variance)".into(),
            series,
        };
        crate::output::write_atomic(path, chart.to_svg().as_bytes())?;
    }
    if a.json {
        return crate::output::print_json(&json!({
            "file": a.file.display().to_string(),
            "mode": a.mode,
            "sources": a.sources,
            "vaf": model.vaf,
            "pca_vaf": pca_same,
            "pca_vaf_by_components": pca,
            "channels_used": n,
            "channels_static": dropped.len(),
            "frames_used": span_frames,
            "span_start_secs": span_start as f64 * dt,
            "span_end_secs": (span_start + span_frames) as f64 * dt,
            "period_secs": period_secs,
            "cycles": cycles,
            "iterations": model.iterations,
            "converged": model.converged,
            "per_joint_vaf": joint_vaf,
        }));
    }
    println!("{}", a.file.display());
    println!(
        "  channels     {n} moving rotation channels ({} static, left at their mean)",
        dropped.len()
    );
    match (period_secs, cycles) {
        (Some(p), Some(c)) => println!(
            "  period       {p:.3} s; span {:.3}-{:.3} s = {c} whole cycles ({span_frames} frames)",
            span_start as f64 * dt,
            (span_start + span_frames) as f64 * dt
        ),
        _ => println!(
            "  span         {:.3}-{:.3} s ({span_frames} frames, linear mode)",
            span_start as f64 * dt,
            (span_start + span_frames) as f64 * dt
        ),
    }
    println!(
        "  VAF          {:.2} % with {} anechoic sources; PCA with {} components: {:.2} %",
        100.0 * model.vaf,
        a.sources,
        a.sources,
        100.0 * pca_same
    );
    let pcs: Vec<String> = pca
        .iter()
        .enumerate()
        .map(|(k, v)| format!("{}: {:.1}", k + 1, 100.0 * v))
        .collect();
    println!("  PCA by components  {}", pcs.join("  "));
    println!("  per joint (VAF %):");
    let mut rows: Vec<(&String, &f64)> = joint_vaf.iter().collect();
    rows.sort_by(|a, b| a.1.total_cmp(b.1));
    for (name, v) in rows {
        println!("    {name:<24} {:6.2}", 100.0 * v);
    }
    Ok(())
}
