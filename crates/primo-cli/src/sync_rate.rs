//! `primo sync-rate`: measured synchronisation rate over random starts.

use crate::graph_arg::{CouplingArgs, GraphArgs, check_finite, in_flags};
use anyhow::{Result, bail};
use primo_dynamics::{
    Averaging, Integrator, LeaderSpec, SyncParams, analyse, measure_sync_with_progress,
};

/// Arguments of `primo sync-rate`.
#[derive(clap::Args)]
#[command(
    mut_arg("k", |a| a.help("Coupling gain k").required(true)),
    mut_arg("leader_alpha", |a| a.help("Add a leader driving every follower with this gain")),
)]
pub struct Args {
    #[command(flatten)]
    graph: GraphArgs,
    #[command(flatten)]
    coupling: CouplingArgs,
    /// Random starts to average over.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Simulated seconds per trial.
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// Seed of the random initial phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Hopf mu.
    #[arg(long, default_value_t = 1.0)]
    mu: f64,
    /// Eigenfrequency, rad/s (default one cycle per second).
    #[arg(long, default_value_t = std::f64::consts::TAU)]
    omega: f64,
    /// Integration step, seconds (RK4; subdivided further when coupling is stiff).
    #[arg(long, default_value_t = 0.005)]
    step_secs: f64,
    /// Time between dispersion samples, seconds.
    #[arg(long, default_value_t = 0.01)]
    sample_secs: f64,
    /// What is averaged over the trials before the log-curve is fitted: `r` (the paper's
    /// Fig. 4: ln of the mean dispersion) or `log-r` (the mean of ln R, primo's earlier
    /// default; with it `offset_initial_level_secs` reproduces earlier offsets).
    #[arg(long, default_value = "r")]
    average: String,
    /// Also write the averaged log-dispersion curves as CSV.
    #[arg(long)]
    csv: Option<std::path::PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Run `primo sync-rate`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs([std::path::Path::new(&a.graph.graph)]);
    let graph = a.graph.build()?;
    let CouplingArgs { k, leader_alpha } = a.coupling;
    if let Some(k) = k {
        crate::graph_arg::warn_if_repulsive("--k", k);
    }
    let Some(k) = k else {
        bail!("--k is required (the coupling gain)");
    };
    check_finite("--k", k)?;
    if !(a.mu.is_finite() && a.mu > 0.0) {
        bail!("--mu must be a finite number > 0, got {}", a.mu);
    }
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let Ok(averaging) = Averaging::parse(&a.average) else {
        bail!("--average must be r or log-r, got `{}`", a.average);
    };
    let mut p = SyncParams::new(graph.clone(), k);
    p.mu = a.mu;
    p.omega_rad_per_sec = check_finite("--omega", a.omega)?;
    p.leader_alpha = leader_alpha;
    p.trials = a.trials;
    p.seconds = a.seconds;
    p.seed = a.seed;
    p.sample_interval_secs = a.sample_secs;
    p.averaging = averaging;
    p.integrator = Integrator::Rk4 {
        max_step_secs: a.step_secs,
    };
    p.validate().map_err(in_flags)?;
    let leader = leader_alpha.map(|alpha| LeaderSpec {
        alpha,
        targets: None,
    });
    let bound = analyse(&graph, a.mu, Some(k), leader.as_ref()).map_err(in_flags)?;
    let bar = crate::output::progress(a.trials as u64, "trials");
    let m = measure_sync_with_progress(&p, &|d| bar.set_position(d as u64)).map_err(in_flags)?;
    bar.finish_and_clear();
    if let Some(path) = &a.csv {
        let leader = m.mean_log_leader_error.is_some();
        let mut text = String::from("time_secs,mean_log_dispersion");
        if leader {
            text.push_str(",mean_log_leader_error");
        }
        text.push_str(",log_mean_dispersion");
        if leader {
            text.push_str(",log_mean_leader_error");
        }
        text.push('\n');
        for (i, t) in m.times_secs.iter().enumerate() {
            text.push_str(&format!("{t},{}", m.mean_log_dispersion[i]));
            if let Some(e) = &m.mean_log_leader_error {
                text.push_str(&format!(",{}", e[i]));
            }
            text.push_str(&format!(",{}", m.log_mean_dispersion[i]));
            if let Some(e) = &m.log_mean_leader_error {
                text.push_str(&format!(",{}", e[i]));
            }
            text.push('\n');
        }
        crate::output::write_atomic(path, text.as_bytes())?;
    }
    let gk = bound.with_k.as_ref();
    let lambda2 = bound.spectrum.lambda2;
    let fit = m.fit;
    if a.json {
        let v = m.to_json(&p, &bound, &a.graph.name());
        return crate::output::print_json(&v);
    }
    println!(
        "graph {}, n = {}, k = {}, {} trials x {} s (seed {}); fitted {}",
        a.graph.name(),
        graph.len(),
        k,
        a.trials,
        a.seconds,
        a.seed,
        match averaging {
            Averaging::MeanR => "ln(mean R)",
            Averaging::MeanLogR => "mean ln R",
        }
    );
    match fit {
        Some(f) => {
            let secs = |v: f64| {
                if v.is_finite() {
                    format!("{v:.3} s")
                } else {
                    "none (the fitted line does not fall)".to_string()
                }
            };
            println!(
                "measured rate {:.4} /s, offset {} (line at R = 1; at the initial level {}) (fit {:.2}-{:.2} s, r^2 {:.4}){}",
                f.rate_per_sec,
                secs(f.offset_secs),
                secs(f.initial_level_offset_secs),
                f.window_start_secs,
                f.window_end_secs,
                f.r_squared,
                if f.converged {
                    ""
                } else {
                    "  [did not reach the exponential regime: tail fit]"
                }
            );
        }
        None => println!("no rate could be fitted (record too short)"),
    }
    if let Some(g) = gk {
        println!(
            "lambda2 {:.6}; linearised phase rate k lambda2{} = {:.4} /s; contraction bound {:.4} /s ({})",
            lambda2,
            if leader_alpha.is_some() {
                " + alpha"
            } else {
                ""
            },
            g.coupling_min,
            g.rate_bound_per_sec,
            if g.contracting {
                "contracting"
            } else {
                "not guaranteed"
            }
        );
    }
    if let Some(lf) = m.leader_fit {
        println!(
            "leader tracking error rate {:.4} /s{}",
            lf.rate_per_sec,
            if lf.converged { "" } else { " [not converged]" }
        );
    }
    Ok(())
}
