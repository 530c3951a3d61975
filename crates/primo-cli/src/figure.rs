//! `primo figure fig4|fig5 --out DIR`: the paper's Figures 4 and 5 from simulation.
//!
//! * fig4a: log of the dispersion averaged over trials, `ln(mean R)`, over time, all-to-all
//!   N = 3, several k (paper Fig. 4a).
//! * fig4b: offset time vs k for the four graph kinds, N = 5 (Fig. 4b): where the regression
//!   line of the exponential regime crosses `R = 1`, as in the paper (the CSV also has the
//!   crossing of the initial level).
//! * fig5a: measured rate vs k for the four kinds, N = 5, with the linearised prediction
//!   `k lambda2` (dashed) and the guaranteed rate `k lambda2 - mu` of the contraction bound
//!   (dotted) (Fig. 5a).
//! * fig5b: slope d(rate)/dk vs N = 3..10 for the four kinds (markers) against lambda2(N)
//!   (dashed) (Fig. 5b).
//!
//! Time is in seconds with omega = 2 pi, so one second is one gait cycle.

use crate::outdir::OutDir;
use crate::plot::{Chart, Series, Style};
use anyhow::{Result, bail};
use primo_dynamics::{
    Graph, GraphKind, Integrator, SyncParams, measure_slope, measure_sync, spectrum,
};
use std::path::PathBuf;

/// Arguments of `primo figure`.
#[derive(clap::Args)]
pub struct Args {
    /// fig4 or fig5.
    which: String,
    /// Output directory (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// Random starts per point.
    #[arg(long, default_value_t = 40)]
    trials: usize,
    /// Seed of the random initial phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

const SWEEP_N: usize = 5;
const SWEEP_K: [f64; 6] = [0.25, 0.5, 0.75, 1.0, 1.5, 2.0];
const FIG4A_K: [f64; 5] = [0.111, 0.2, 0.334, 0.5, 1.0];

fn base(trials: usize, seed: u64) -> SyncParams {
    let mut p = SyncParams::new(Graph::AllToAll { n: 3 }, 1.0);
    p.trials = trials;
    p.seed = seed;
    p.sample_interval_secs = 0.02;
    p.integrator = Integrator::Rk4 {
        max_step_secs: 0.01,
    };
    p
}

struct SweepPoint {
    kind: GraphKind,
    k: f64,
    lambda2: f64,
    rate: Option<f64>,
    offset: Option<f64>,
    offset_initial: Option<f64>,
    converged: bool,
}

fn sweep(trials: usize, seed: u64, bar: &indicatif::ProgressBar) -> Result<Vec<SweepPoint>> {
    let mut out = Vec::new();
    for kind in GraphKind::ALL {
        let g = Graph::standard(kind, SWEEP_N)?;
        let l2 = spectrum(&g)?.lambda2;
        for &k in &SWEEP_K {
            let mut p = base(trials, seed);
            p.graph = g.clone();
            p.k = k;
            p.seconds = (4.0 + 16.0 / (k * l2)).clamp(10.0, 240.0);
            let m = measure_sync(&p)?;
            out.push(SweepPoint {
                kind,
                k,
                lambda2: l2,
                rate: m.fit.map(|f| f.rate_per_sec),
                offset: m.fit.filter(|f| f.converged).map(|f| f.offset_secs),
                offset_initial: m
                    .fit
                    .filter(|f| f.converged)
                    .map(|f| f.initial_level_offset_secs),
                converged: m.fit.is_some_and(|f| f.converged),
            });
            bar.inc(1);
        }
    }
    Ok(out)
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x}")).unwrap_or_default()
}

/// Run `primo figure`.
pub fn run(a: Args) -> Result<()> {
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if !["fig4", "fig5"].contains(&a.which.as_str()) {
        bail!("unknown figure `{}`: expected fig4 or fig5", a.which);
    }
    // The output directory's rules (README "Output directories"), checked before the runs.
    let mut out = OutDir::begin(&a.out)?;
    if a.which == "fig4" {
        fig4(&a, &mut out)?;
    } else {
        fig5(&a, &mut out)?;
    }
    out.commit()
}

fn fig4(a: &Args, out: &mut OutDir) -> Result<()> {
    let bar = crate::output::progress((FIG4A_K.len() + 4 * SWEEP_K.len()) as u64, "runs");
    // (a) log-dispersion over time.
    let mut curves = Vec::new();
    for &k in &FIG4A_K {
        let mut p = base(a.trials, a.seed);
        p.k = k;
        p.seconds = 40.0;
        curves.push((k, measure_sync(&p)?));
        bar.inc(1);
    }
    let mut csv = String::from("time_secs");
    for (k, _) in &curves {
        csv.push_str(&format!(",k={k}"));
    }
    csv.push('\n');
    for i in 0..curves[0].1.times_secs.len() {
        csv.push_str(&format!("{}", curves[0].1.times_secs[i]));
        for (_, m) in &curves {
            csv.push_str(&format!(",{}", m.fitted_dispersion()[i]));
        }
        csv.push('\n');
    }
    out.write("fig4a.csv", csv.as_bytes())?;
    let chart = Chart {
        title: "Fig. 4a: log of the mean dispersion, all-to-all N = 3".into(),
        x_label: "time (s = gait cycles)".into(),
        y_label: "ln(mean R)".into(),
        series: curves
            .iter()
            .enumerate()
            .map(|(i, (k, m))| Series {
                label: format!("k = {k}"),
                points: m
                    .times_secs
                    .iter()
                    .zip(m.fitted_dispersion())
                    .filter(|(_, v)| **v > primo_dynamics::LOG_FLOOR)
                    .map(|(t, v)| (*t, *v))
                    .collect(),
                style: Style::Line,
                colour: i,
            })
            .collect(),
    };
    out.write("fig4a.svg", chart.to_svg().as_bytes())?;
    // (b) offset time vs k.
    let pts = sweep(a.trials, a.seed, &bar)?;
    bar.finish_and_clear();
    let mut csv = String::from(
        "graph,n,k,lambda2,offset_secs,rate_per_sec,converged,offset_initial_level_secs\n",
    );
    for p in &pts {
        csv.push_str(&format!(
            "{},{SWEEP_N},{},{},{},{},{},{}\n",
            p.kind.name(),
            p.k,
            p.lambda2,
            opt(p.offset),
            opt(p.rate),
            p.converged,
            opt(p.offset_initial)
        ));
    }
    out.write("fig4b.csv", csv.as_bytes())?;
    let chart = Chart {
        title: format!("Fig. 4b: offset time vs coupling, N = {SWEEP_N}"),
        x_label: "coupling strength k".into(),
        y_label: "offset time (s; regression line at R = 1)".into(),
        series: GraphKind::ALL
            .iter()
            .enumerate()
            .map(|(i, kind)| Series {
                label: kind.name().into(),
                points: pts
                    .iter()
                    .filter(|p| p.kind == *kind)
                    .filter_map(|p| p.offset.map(|o| (p.k, o)))
                    .collect(),
                style: Style::Line,
                colour: i,
            })
            .collect(),
    };
    out.write("fig4b.svg", chart.to_svg().as_bytes())?;
    println!(
        "wrote fig4a.svg, fig4a.csv, fig4b.svg, fig4b.csv in {}",
        a.out.display()
    );
    Ok(())
}

fn fig5(a: &Args, out: &mut OutDir) -> Result<()> {
    let ns: Vec<usize> = (3..=10).collect();
    let bar = crate::output::progress((4 * SWEEP_K.len() + 4 * ns.len()) as u64, "runs");
    let pts = sweep(a.trials, a.seed, &bar)?;
    let mu = base(a.trials, a.seed).mu;
    let mut csv =
        String::from("graph,n,k,lambda2,rate_per_sec,predicted_rate_per_sec,rate_bound_per_sec\n");
    for p in &pts {
        csv.push_str(&format!(
            "{},{SWEEP_N},{},{},{},{},{}\n",
            p.kind.name(),
            p.k,
            p.lambda2,
            opt(p.rate),
            p.k * p.lambda2,
            p.k * p.lambda2 - mu
        ));
    }
    out.write("fig5a.csv", csv.as_bytes())?;
    let mut series = Vec::new();
    for (i, kind) in GraphKind::ALL.iter().enumerate() {
        let mine: Vec<&SweepPoint> = pts.iter().filter(|p| p.kind == *kind).collect();
        series.push(Series {
            label: format!("{} (measured)", kind.name()),
            points: mine
                .iter()
                .filter_map(|p| p.rate.map(|r| (p.k, r)))
                .collect(),
            style: Style::Markers,
            colour: i,
        });
        series.push(Series {
            label: format!("{}: k lambda2", kind.name()),
            points: mine.iter().map(|p| (p.k, p.k * p.lambda2)).collect(),
            style: Style::Dashed,
            colour: i,
        });
        series.push(Series {
            label: format!("{}: k lambda2 - mu (bound)", kind.name()),
            points: mine.iter().map(|p| (p.k, p.k * p.lambda2 - mu)).collect(),
            style: Style::Dotted,
            colour: i,
        });
    }
    out.write(
        "fig5a.svg",
        Chart {
            title: format!("Fig. 5a: convergence rate vs coupling, N = {SWEEP_N}"),
            x_label: "coupling strength k".into(),
            y_label: "rate (1/s)".into(),
            series,
        }
        .to_svg()
        .as_bytes(),
    )?;
    // (b) slope vs N.
    let mut rows = Vec::new();
    for kind in GraphKind::ALL {
        for &n in &ns {
            let g = Graph::standard(kind, n)?;
            let l2 = spectrum(&g)?.lambda2;
            let (slope, _) = measure_slope(&g, l2, &[1.0, 2.0, 3.0], &base(a.trials, a.seed))?;
            rows.push((kind, n, l2, slope));
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let mut csv = String::from("graph,n,lambda2,measured_slope,relative_error\n");
    for (kind, n, l2, s) in &rows {
        csv.push_str(&format!("{},{n},{l2},{s},{}\n", kind.name(), s / l2 - 1.0));
    }
    out.write("fig5b.csv", csv.as_bytes())?;
    let mut series = Vec::new();
    for (i, kind) in GraphKind::ALL.iter().enumerate() {
        let mine: Vec<_> = rows.iter().filter(|r| r.0 == *kind).collect();
        series.push(Series {
            label: format!("{} (simulated)", kind.name()),
            points: mine.iter().map(|r| (r.1 as f64, r.3)).collect(),
            style: Style::Markers,
            colour: i,
        });
        series.push(Series {
            label: format!("{}: lambda2(N)", kind.name()),
            points: mine.iter().map(|r| (r.1 as f64, r.2)).collect(),
            style: Style::Dashed,
            colour: i,
        });
    }
    out.write(
        "fig5b.svg",
        Chart {
            title: "Fig. 5b: slope d(rate)/dk vs N".into(),
            x_label: "number of oscillators N".into(),
            y_label: "slope (1/s per unit k)".into(),
            series,
        }
        .to_svg()
        .as_bytes(),
    )?;
    println!(
        "wrote fig5a.svg, fig5a.csv, fig5b.svg, fig5b.csv in {}",
        a.out.display()
    );
    Ok(())
}
