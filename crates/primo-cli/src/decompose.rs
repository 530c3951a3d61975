//! `primo decompose FILE.bvh`: anechoic sources of a clip's joint-angle curves.

use crate::plot::{Chart, Series, Style};
use anyhow::{Context, Result, bail};
use ndarray::{Array2, s};
use primo_anechoic::{AnechoicParams, Init, Mode, pca_vaf};
use primo_learn::{Clip, ClipParams, TrainParams, prepare_and_locate};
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
    #[command(flatten)]
    span: crate::train::SpanArgs,
    /// Only these joints (comma-separated names).
    #[arg(long)]
    joints: Option<String>,
    /// periodic (whole cycles, circular delays) or linear (bounded delays).
    #[arg(long, default_value = "periodic")]
    mode: String,
    /// Seeded restarts (random rotations of the PCA start) in addition to the PCA and greedy starts.
    #[arg(long, default_value_t = 0)]
    restarts: usize,
    /// Seed of the restarts.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The most alternating iterations of the fit (it stops earlier when the error's
    /// relative change falls below 1e-7).
    #[arg(long, default_value_t = 100)]
    max_iterations: usize,
    /// Thorough search for large delays: start from the N best-ranked sets of channels
    /// (exact delay search, source hops; never worse than the default fit, but 8-75 s per
    /// shared clip instead of 0.1 s; 10 is a good choice).
    #[arg(long, value_name = "N")]
    channel_starts: Option<usize>,
    /// Draw the sources over one cycle (their mean over the span's whole cycles) into this
    /// SVG file.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn decompose_error_in(
    file: &std::path::Path,
) -> impl Fn(primo_learn::LearnError) -> anyhow::Error + '_ {
    move |e| crate::train::hinted(e, crate::train::Command::Decompose, file)
}

/// The sources over one cycle, as chart series: the mean of `sources_at` over the `cycles`
/// whole cycles of a span of `span_secs` (with one cycle, the span itself), `samples + 1`
/// points from phase 0 to 1.
fn mean_cycle_series(
    model: &primo_anechoic::AnechoicModel,
    span_secs: f64,
    cycles: usize,
    samples: usize,
) -> Vec<Series> {
    let cycle = span_secs / cycles as f64;
    let mut values = vec![0.0; model.n_sources()];
    let mut series: Vec<Series> = (0..model.n_sources())
        .map(|j| Series {
            label: format!("source {}", j + 1),
            points: Vec::with_capacity(samples + 1),
            style: Style::Line,
            colour: j,
        })
        .collect();
    for k in 0..=samples {
        let phase = k as f64 / samples as f64;
        let mut mean = vec![0.0; values.len()];
        for c in 0..cycles {
            model.sources_at((c as f64 + phase) * cycle, &mut values);
            for (m, v) in mean.iter_mut().zip(&values) {
                *m += v / cycles as f64;
            }
        }
        for (s, v) in series.iter_mut().zip(&mean) {
            s.points.push((phase, *v));
        }
    }
    series
}

/// Run `primo decompose`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs([a.file.as_path()]);
    let mode = match a.mode.as_str() {
        "periodic" => Mode::Periodic,
        "linear" => Mode::Linear,
        other => bail!("--mode must be periodic or linear, got `{other}`"),
    };
    if a.sources == 0 {
        bail!("--sources must be at least 1");
    }
    let bvh = primo_bvh::read_file(&a.file)?;
    let name = a
        .file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // The same preparation, period and span as `primo train`.
    let mut tp = TrainParams::new();
    tp.n_sources = 1;
    a.span.apply(&mut tp);
    tp.validate().map_err(decompose_error_in(&a.file))?;
    let mut candidates = Vec::new();
    let (clip, span) = match mode {
        Mode::Periodic => {
            let (clip, located) = prepare_and_locate(&bvh, &name, &tp, &|_| {})
                .map_err(decompose_error_in(&a.file))?;
            candidates = located.candidates;
            (clip, Some(located.span))
        }
        Mode::Linear => (
            Clip::prepare(&bvh, &name, &ClipParams::default())
                .map_err(decompose_error_in(&a.file))?,
            None,
        ),
    };
    let dt = clip.frame_time_secs();
    let bvh = &clip.bvh;
    // The moving channels, or those of the joints asked for.
    let mut keep: Vec<usize> = clip.moving.clone();
    if let Some(names) = &a.joints {
        let mut joints = Vec::new();
        for jn in names.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let Some(j) = bvh.skeleton.find(jn) else {
                let known: Vec<&str> = bvh
                    .skeleton
                    .joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect();
                bail!(
                    "--joints: no joint `{jn}` in {} (joints: {})",
                    a.file.display(),
                    known.join(", ")
                );
            };
            joints.push(j);
        }
        keep.retain(|&c| joints.contains(&clip.curves.channels[c].joint));
    }
    let curves = clip.curves.select(&keep);
    let dropped = clip.curves.channels.len() - keep.len();
    let n = curves.channels.len();
    if n == 0 {
        bail!(
            "no rotation channel of the joints asked for moves in {}",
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
    let x = Array2::from_shape_vec((frames, n), curves.values.clone()).context("curve matrix")?;
    let fs = primo_learn::frame_span(span.as_ref(), frames, dt, a.span.start, a.span.end, &name)
        .map_err(decompose_error_in(&a.file))?;
    let (span_start, span_frames, period_secs, cycles) =
        (fs.start_frame, fs.frames, fs.period_secs, fs.cycles);
    let xs = x
        .slice(s![span_start..span_start + span_frames, ..])
        .to_owned();
    let mut params = AnechoicParams::new(a.sources);
    params.mode = mode;
    params.restarts = a.restarts;
    params.seed = a.seed;
    params.max_iterations = a.max_iterations;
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
        // The span holds `cycles` whole cycles: the fit's sources are periodic over the
        // span, so their mean over the cycles is periodic over one cycle and its curves
        // join at phase 0 and 1.
        let cycles = cycles.unwrap_or(1).max(1);
        let series = mean_cycle_series(&model, span_frames as f64 * dt, cycles, 200);
        let chart = Chart {
            title: format!(
                "Anechoic sources of {}{}",
                a.file
                    .file_name()
                    .map(|f| f.to_string_lossy())
                    .unwrap_or_default(),
                if cycles > 1 {
                    format!(", mean of {cycles} cycles")
                } else {
                    String::new()
                }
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
            "channels_static": dropped,
            "frames_used": span_frames,
            "span_start_secs": span_start as f64 * dt,
            "span_end_secs": (span_start + span_frames) as f64 * dt,
            "period_secs": period_secs,
            "cycles": cycles,
            "span_score": span.map(|s| s.score),
            "period_candidates": candidates.iter().map(|c| json!({
                "period_secs": c.period_secs,
                "autocorrelation": c.autocorrelation,
                "span_score": c.span.map(|s| s.score),
                "cycles": c.span.map(|s| s.cycles),
                "chosen": span.is_some_and(|s| (s.period_frames - c.period_frames).abs() < 1e-9),
            })).collect::<Vec<_>>(),
            "iterations": model.iterations,
            "converged": model.converged,
            "stop_reason": model.stop_reason.as_str(),
            "last_relative_change": model.last_relative_change,
            "per_joint_vaf": joint_vaf,
        }));
    }
    println!("{}", a.file.display());
    println!(
        "  channels     {n} moving rotation channels ({dropped} static or not asked for, left at their mean)"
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
    println!(
        "  fit          {}",
        model.stop_summary_for("--max-iterations")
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

#[cfg(test)]
mod tests {
    use super::mean_cycle_series;
    use ndarray::Array2;
    use primo_anechoic::AnechoicParams;
    use std::f64::consts::TAU;

    /// Two cycles whose halves differ (a component periodic over the whole span): the first
    /// cycle alone does not join at phase 0 and 1, the mean of both does.
    #[test]
    fn plotted_sources_join_at_phase_0_and_1() {
        let (frames, dt) = (240, 1.0 / 120.0);
        let span = frames as f64 * dt;
        let x = Array2::from_shape_fn((frames, 3), |(f, c)| {
            let t = f as f64 * dt;
            let cycle = (TAU * 2.0 * t / span + 0.4 * c as f64).sin();
            let drift = 0.6 * (TAU * t / span).cos();
            (1.0 + 0.3 * c as f64) * cycle + drift
        });
        let model = AnechoicParams::new(1).fit(x.view(), dt).unwrap();
        let gap = |cycles: usize, span_secs: f64| {
            let s = &mean_cycle_series(&model, span_secs, cycles, 100)[0].points;
            (s[0].1 - s[s.len() - 1].1).abs()
        };
        // One cycle of the fit (what the plot drew before) leaves a gap.
        assert!(gap(1, span / 2.0) > 0.1, "{}", gap(1, span / 2.0));
        assert!(gap(2, span) < 1e-9, "{}", gap(2, span));
    }
}
