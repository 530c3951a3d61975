//! `primo stability`: contraction bounds of a coupled Hopf network.

use crate::graph_arg::{CouplingArgs, GraphArgs, check_finite, in_flags, parse_targets};
use anyhow::{Result, bail};
use primo_dynamics::{LeaderSpec, analyse};
use serde_json::json;

/// Arguments of `primo stability`.
#[derive(clap::Args)]
#[command(mut_arg("k", |a| a.help("A coupling gain k to check")))]
pub struct Args {
    #[command(flatten)]
    graph: GraphArgs,
    #[command(flatten)]
    coupling: CouplingArgs,
    /// The Hopf parameter mu (squared limit-cycle radius; sup of the Jacobian's eigenvalues).
    #[arg(long, default_value_t = 1.0)]
    mu: f64,
    /// Followers the leader drives (comma-separated indices; default all).
    #[arg(long)]
    leader_targets: Option<String>,
    /// Also the heading dynamics' contraction, as the crowd steers under navigation
    /// (`primo_runtime::heading`; `heading` in `--json`).
    #[arg(long)]
    navigation: bool,
    /// Natural frequency of the heading dynamics, rad/s (with --navigation).
    #[arg(long, default_value_t = primo_runtime::heading::DEFAULT_HEADING_FREQ_RAD_PER_SEC, requires = "navigation")]
    turn_freq: f64,
    /// The fastest turn, degrees per second (with --navigation).
    #[arg(long, default_value_t = 90.0, requires = "navigation")]
    max_turn_rate_deg: f64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The heading dynamics' bounds and contraction (`stability --navigation`).
fn heading_json(a: &Args) -> Result<Option<serde_json::Value>> {
    if !a.navigation {
        return Ok(None);
    }
    let p = primo_runtime::heading::HeadingParams {
        natural_freq_rad_per_sec: a.turn_freq,
        max_turn_rate_rad_per_sec: a.max_turn_rate_deg.to_radians(),
    };
    p.validate().map_err(|e| {
        anyhow::anyhow!(
            "{}",
            e.to_string()
                .replace("natural_freq_rad_per_sec", "--turn-freq")
                .replace(
                    "max_turn_rate_rad_per_sec",
                    "--max-turn-rate-deg (in rad/s)"
                )
        )
    })?;
    Ok(Some(json!({
        "natural_freq_rad_per_sec": p.natural_freq_rad_per_sec,
        "max_turn_rate_rad_per_sec": p.max_turn_rate_rad_per_sec,
        "max_turn_accel_rad_per_sec2": p.max_turn_accel_rad_per_sec2(),
        "error_bound_rad": p.error_bound_rad(),
        "contraction_rate_per_sec": p.contraction_rate(),
        "metric_condition": primo_runtime::heading::metric_condition(p.natural_freq_rad_per_sec),
        "metric": "Theta = [[w/2, 0], [w, 1]] on (heading difference, turn-rate difference)",
    })))
}

/// Run `primo stability`.
pub fn run(a: Args) -> Result<()> {
    let graph = a.graph.build()?;
    let CouplingArgs { k, leader_alpha } = a.coupling;
    if let Some(k) = k {
        crate::graph_arg::warn_if_repulsive("--k", k);
    }
    if !(a.mu.is_finite() && a.mu > 0.0 && a.mu <= 1e6) {
        bail!(
            "--mu must be a number in (0, 1e6] (the squared limit-cycle radius; primo's models use 1), got {}",
            crate::limits::num(a.mu)
        );
    }
    if let Some(k) = k {
        check_finite("--k", k)?;
    }
    let leader = match leader_alpha {
        None => {
            if a.leader_targets.is_some() {
                bail!("--leader-targets needs --leader-alpha");
            }
            None
        }
        Some(alpha) => {
            if !(alpha.is_finite() && alpha >= 0.0) {
                bail!("--leader-alpha must be a finite number >= 0, got {alpha}");
            }
            let targets = a.leader_targets.as_deref().map(parse_targets).transpose()?;
            if let Some(t) = &targets
                && let Some(bad) = t.iter().find(|&&i| i >= graph.len())
            {
                bail!(
                    "--leader-targets: follower {bad} is out of range (the group has {}, 0..{})",
                    graph.len(),
                    graph.len() - 1
                );
            }
            Some(LeaderSpec { alpha, targets })
        }
    };
    if leader.is_some() && k.is_none() {
        bail!("--leader-alpha needs --k (the group gain) to evaluate the leader conditions");
    }
    let heading = heading_json(&a)?;
    let r = analyse(&graph, a.mu, k, leader.as_ref()).map_err(in_flags)?;
    let name = a.graph.name();
    if a.json {
        let mut v = r.to_json();
        v["graph"] = json!(name);
        if let Some(h) = heading {
            v["heading"] = h;
        }
        return crate::output::print_json(&v);
    }
    if let Some(h) = &heading {
        println!(
            "heading dynamics (w = {} rad/s, turn rate <= {:.1} deg/s, turn acceleration <= {:.1} deg/s^2): contracting at {:.3} /s in the metric Theta = [[w/2, 0], [w, 1]] (condition number {:.2}) once the heading error is below {:.1} deg",
            h["natural_freq_rad_per_sec"],
            a.max_turn_rate_deg,
            h["max_turn_accel_rad_per_sec2"]
                .as_f64()
                .unwrap_or(0.0)
                .to_degrees(),
            h["contraction_rate_per_sec"].as_f64().unwrap_or(0.0),
            h["metric_condition"].as_f64().unwrap_or(0.0),
            h["error_bound_rad"].as_f64().unwrap_or(0.0).to_degrees()
        );
    }
    println!("graph {name}, n = {} followers, mu = {}", r.n, r.mu);
    print!(
        "lambda2 = {:.6} ({}",
        r.spectrum.lambda2,
        r.spectrum.method.as_str()
    );
    if let Some((l2, _)) = r.numeric_check {
        print!("; dense check {l2:.6}");
    }
    if r.spectrum.residual > 0.0 {
        print!("; residual {:.1e}", r.spectrum.residual);
    }
    println!("), lambda_max = {:.6}", r.spectrum.lambda_max);
    if let Some(note) = &r.note {
        println!("note: {note}");
    }
    // A leader that drives every follower adds its alpha to lambda_min (eq. 19-21), so the
    // group's bound is lower than mu / lambda2: say both, or the two lines seem to disagree.
    let uniform_alpha = r
        .with_k
        .as_ref()
        .and_then(|g| g.leader.as_ref())
        .filter(|l| l.group_condition_applies)
        .map(|l| l.alpha);
    if r.applies {
        match uniform_alpha {
            None => println!(
                "synchrony guaranteed for k > k_min = mu / lambda2 = {:.6}",
                r.k_min
            ),
            Some(alpha) => println!(
                "without a leader, synchrony is guaranteed for k > k_min = mu / lambda2 = {:.6}; \
                 the leader's alpha = {alpha} lowers that bound (below)",
                r.k_min
            ),
        }
    }
    println!(
        "a newcomer coupled to all {} members joins the synchronised group for k > mu / n = {:.6} (section 4.5)",
        r.n, r.k_min_follower
    );
    if let Some(g) = &r.with_k {
        if g.at_bound {
            println!(
                "k = {}: at the bound (lambda_min = {:.6} = mu): the strict condition is not met, no rate is guaranteed",
                g.k, g.coupling_min
            );
        } else {
            let lambda_min = match uniform_alpha {
                None => format!("lambda_min = {:.6}", g.coupling_min),
                Some(alpha) => format!(
                    "lambda_min = k lambda2 + alpha = {:.6} + {alpha} = {:.6}",
                    g.coupling_min - alpha,
                    g.coupling_min
                ),
            };
            println!(
                "k = {}: {} ({lambda_min} vs mu = {}); guaranteed rate {:.6} /s",
                g.k,
                if g.contracting {
                    "contracting"
                } else {
                    "NOT guaranteed"
                },
                r.mu,
                g.rate_bound_per_sec
            );
        }
        let f = &g.follower;
        println!(
            "newcomer: k n = {:.6} {} mu = {} -> {}",
            f.coupling,
            if f.at_bound {
                "="
            } else if f.joins {
                ">"
            } else {
                "<"
            },
            r.mu,
            if f.at_bound {
                "at the bound, not guaranteed".to_string()
            } else if f.joins {
                format!("joins the group (rate {:.6} /s)", f.rate_bound_per_sec)
            } else {
                "not guaranteed".to_string()
            }
        );
        if let Some(l) = &g.leader {
            if l.group_condition_applies {
                println!(
                    "leader alpha = {}: group synchrony needs k lambda2 + alpha > mu (k > {:.6})",
                    l.alpha, l.k_min_with_leader
                );
            } else {
                println!(
                    "leader drives only some followers: the group-synchrony condition does not apply"
                );
            }
            println!(
                "tracking the leader: lambda_min(k L + A) = {:.6} {} mu = {} -> {}",
                l.tracking_min,
                if l.tracking_at_bound {
                    "="
                } else if l.tracks_leader {
                    ">"
                } else {
                    "<"
                },
                r.mu,
                if l.tracking_at_bound {
                    "at the bound, not guaranteed"
                } else if l.tracks_leader {
                    "every follower converges onto the leader"
                } else {
                    "not guaranteed"
                }
            );
        }
    }
    Ok(())
}
