//! Behaviour of the coupled network: integrators, stiffness, events, the paper's cases and
//! the measured rate slope against lambda_2.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_dynamics::*;
use std::f64::consts::{PI, TAU};

fn sim(graph: Graph, k: f64, integrator: Integrator) -> Simulation {
    Simulation::new(Network::new(graph, k).unwrap(), integrator).unwrap()
}

fn all(n: usize) -> Graph {
    Graph::standard(GraphKind::AllToAll, n).unwrap()
}

/// The parameter an `InvalidParameter` error names (any other outcome fails the test).
fn bad_param<T>(r: Result<T, DynamicsError>) -> &'static str {
    match r {
        Err(DynamicsError::InvalidParameter { name, .. }) => name,
        Err(e) => panic!("not a parameter error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn single_oscillator_reaches_its_limit_cycle() {
    let mut net = Network::new(all(1), 0.0).unwrap();
    net.set_mu_all(2.25).unwrap();
    net.set_omega_all(3.0).unwrap();
    let mut s = Simulation::new(net, Integrator::default()).unwrap();
    s.set_state(&[[0.1, 0.0]]).unwrap();
    s.step(20.0).unwrap();
    let [x, y] = s.state()[0];
    assert!(((x * x + y * y).sqrt() - 1.5).abs() < 1e-6);
    // Phase advances at omega on the cycle.
    let p0 = y.atan2(x);
    s.step(0.5).unwrap();
    let [x, y] = s.state()[0];
    assert!((wrap_angle(y.atan2(x) - p0) - 1.5).abs() < 1e-6);
}

#[test]
fn rk4_and_dormand_prince_agree() {
    let g = Graph::standard(GraphKind::Ring, 7).unwrap();
    let mut a = sim(
        g.clone(),
        0.4,
        Integrator::Rk4 {
            max_step_secs: 0.001,
        },
    );
    let mut b = sim(
        g,
        0.4,
        Integrator::DormandPrince {
            rel_tol: 1e-10,
            abs_tol: 1e-12,
        },
    );
    a.randomize_phases(3);
    b.randomize_phases(3);
    for _ in 0..300 {
        a.step(1.0 / 60.0).unwrap();
        b.step(1.0 / 60.0).unwrap();
    }
    for (p, q) in a.state().iter().zip(b.state()) {
        assert!(
            (p[0] - q[0]).abs() < 1e-7 && (p[1] - q[1]).abs() < 1e-7,
            "{p:?} vs {q:?}"
        );
    }
}

#[test]
fn strong_coupling_stays_finite_at_60_hz() {
    for (graph, name) in [
        (all(10), "all"),
        (Graph::standard(GraphKind::Ring, 100).unwrap(), "ring"),
        (Graph::standard(GraphKind::Star, 50).unwrap(), "star"),
        (Graph::standard(GraphKind::Chain, 30).unwrap(), "chain"),
    ] {
        for k in [1e2, 1e3, 1e4] {
            for integrator in [
                Integrator::default(),
                Integrator::DormandPrince {
                    rel_tol: 1e-6,
                    abs_tol: 1e-9,
                },
            ] {
                let mut s = sim(graph.clone(), k, integrator);
                s.randomize_phases(7);
                for _ in 0..60 {
                    s.step(1.0 / 60.0).unwrap();
                }
                assert!(
                    s.state()
                        .iter()
                        .all(|v| v[0].is_finite() && v[1].is_finite()),
                    "{name} k={k}"
                );
                // Bounded: the radius stays near the limit cycle's.
                assert!(
                    s.state().iter().all(|v| v[0].hypot(v[1]) < 1.5),
                    "{name} k={k}"
                );
                // Where k * lambda2 >> 1/s (all-to-all, star) synchrony is reached within the
                // second; chains and rings of this size have lambda2 ~ 1e-2 and may also hold
                // twisted states, so only boundedness is asserted for them.
                if name == "all" || name == "star" {
                    let mut ph = Vec::new();
                    s.phases_into(&mut ph);
                    assert!(
                        kuramoto_dispersion(&ph) < 1e-3,
                        "{name} k={k}: {}",
                        kuramoto_dispersion(&ph)
                    );
                }
            }
        }
    }
    // Repulsive coupling (movie 3, k = -2) stays finite too.
    let mut s = sim(all(3), -2.0, Integrator::default());
    s.randomize_phases(1);
    s.step(30.0).unwrap();
    assert!(
        s.state()
            .iter()
            .all(|v| v[0].is_finite() && v[1].is_finite())
    );
}

#[test]
fn mean_field_equals_explicit_all_to_all_edges() {
    let n = 6;
    let mut text = String::new();
    for i in 0..n {
        for j in i + 1..n {
            text.push_str(&format!("{i} {j}\n"));
        }
    }
    let edges = Graph::parse_edges(&text, Some(n)).unwrap();
    let mut a = sim(all(n), 0.3, Integrator::default());
    let mut b = sim(edges, 0.3, Integrator::default());
    a.randomize_phases(11);
    b.randomize_phases(11);
    a.step(5.0).unwrap();
    b.step(5.0).unwrap();
    for (p, q) in a.state().iter().zip(b.state()) {
        assert!((p[0] - q[0]).abs() < 1e-10 && (p[1] - q[1]).abs() < 1e-10);
    }
}

#[test]
fn events_apply_at_their_time() {
    let mut s = sim(
        all(2),
        1.0,
        Integrator::Rk4 {
            max_step_secs: 0.001,
        },
    );
    s.schedule(&[
        Event {
            time_secs: 0.0,
            kind: EventKind::Coupling(false),
        },
        Event {
            time_secs: 1.0,
            kind: EventKind::PerturbPhase {
                oscillator: 1,
                angle_rad: PI / 2.0,
                duration_secs: 0.0,
            },
        },
        Event {
            time_secs: 2.0,
            kind: EventKind::Coupling(true),
        },
    ])
    .unwrap();
    let mut ph = Vec::new();
    // Uncoupled and in phase until 1 s; then a quarter-turn apart, kept while uncoupled.
    s.step(0.99).unwrap();
    s.phases_into(&mut ph);
    assert!(wrap_angle(ph[1] - ph[0]).abs() < 1e-9);
    s.step(0.02).unwrap();
    s.phases_into(&mut ph);
    assert!((wrap_angle(ph[1] - ph[0]) - PI / 2.0).abs() < 1e-9);
    s.step(0.98).unwrap();
    s.phases_into(&mut ph);
    assert!((wrap_angle(ph[1] - ph[0]) - PI / 2.0).abs() < 1e-9);
    // Coupling back on at 2 s: they re-synchronise.
    s.step(10.0).unwrap();
    s.phases_into(&mut ph);
    assert!(wrap_angle(ph[1] - ph[0]).abs() < 1e-6);
    // Omega change.
    let mut s = sim(all(1), 0.0, Integrator::default());
    s.schedule(&[Event {
        time_secs: 0.5,
        kind: EventKind::SetOmega {
            oscillator: None,
            omega_rad_per_sec: 1.0,
        },
    }])
    .unwrap();
    s.step(1.0).unwrap();
    let [x, y] = s.state()[0];
    assert!((wrap_angle(y.atan2(x)) - wrap_angle(0.5 * TAU + 0.5)).abs() < 1e-6);
    // Events in the past or out of range are refused.
    assert_eq!(
        bad_param(s.schedule(&[Event {
            time_secs: 0.2,
            kind: EventKind::Coupling(true)
        }])),
        "time_secs"
    );
    assert_eq!(
        bad_param(s.schedule(&[Event {
            time_secs: 2.0,
            kind: EventKind::PerturbPhase {
                oscillator: 5,
                angle_rad: 1.0,
                duration_secs: 0.0,
            }
        }])),
        "oscillator"
    );
}

#[test]
fn phase_offsets_are_reached() {
    let g = Graph::standard(GraphKind::Ring, 4).unwrap();
    let mut net = Network::new(g, 1.0).unwrap();
    let offsets = [0.0, PI / 2.0, PI, 3.0 * PI / 2.0];
    net.set_phase_offsets(&offsets).unwrap();
    let mut s = Simulation::new(net, Integrator::default()).unwrap();
    s.randomize_phases(5);
    s.step(30.0).unwrap();
    let mut ph = Vec::new();
    s.phases_into(&mut ph); // phases minus offsets
    assert!(kuramoto_dispersion(&ph) < 1e-6);
    let raw: Vec<f64> = s.state().iter().map(|v| v[1].atan2(v[0])).collect();
    assert!((wrap_angle(raw[1] - raw[0]) - PI / 2.0).abs() < 1e-5);
}

#[test]
fn leaders_drive_followers() {
    let mut net = Network::new(all(4), 0.0).unwrap();
    let l = net
        .add_leader(Leader {
            alpha: 2.0,
            targets: None,
        })
        .unwrap();
    assert_eq!(l, 4);
    let mut s = Simulation::new(net, Integrator::default()).unwrap();
    s.randomize_phases(9);
    s.step(20.0).unwrap();
    let mut ph = Vec::new();
    s.phases_into(&mut ph);
    for i in 0..4 {
        assert!(
            wrap_angle(ph[i] - ph[4]).abs() < 1e-6,
            "follower {i} tracks the leader"
        );
    }
    let mut net = Network::new(all(4), 0.0).unwrap();
    assert_eq!(
        bad_param(net.add_leader(Leader {
            alpha: 1.0,
            targets: Some(vec![7])
        })),
        "targets"
    );
    assert_eq!(
        bad_param(net.add_leader(Leader {
            alpha: -1.0,
            targets: None
        })),
        "alpha"
    );
}

fn quick(graph: Graph, k: f64) -> SyncParams {
    let mut p = SyncParams::new(graph, k);
    p.trials = 40;
    p.sample_interval_secs = 0.02;
    p.integrator = Integrator::Rk4 {
        max_step_secs: 0.01,
    };
    p
}

#[test]
fn paper_all_to_all_three_fast_and_slow() {
    let fast = measure_sync(&quick(all(3), 0.334)).unwrap().fit.unwrap();
    let mut slow_p = quick(all(3), 0.111);
    slow_p.seconds = 60.0;
    let slow = measure_sync(&slow_p).unwrap().fit.unwrap();
    assert!(fast.converged && slow.converged);
    // Near synchrony the rate is k * lambda2 = 3k.
    assert!(
        (fast.rate_per_sec / (3.0 * 0.334) - 1.0).abs() < 0.05,
        "{fast:?}"
    );
    assert!(
        (slow.rate_per_sec / (3.0 * 0.111) - 1.0).abs() < 0.05,
        "{slow:?}"
    );
    assert!(fast.offset_secs < slow.offset_secs);
}

/// The measured curves, the fitted line and the offset time, recomputed directly: the trials
/// simulated one by one, `R` averaged and then logged (the paper's Fig. 4), a least-squares
/// line over the reported window, and where it crosses `R = 1`.
#[test]
fn offsets_match_a_direct_computation() {
    let graph = Graph::standard(GraphKind::Chain, 5).unwrap();
    let mut p = quick(graph.clone(), 1.0);
    p.trials = 12;
    p.seconds = 30.0;
    p.seed = 7;
    let m = measure_sync(&p).unwrap();
    assert_eq!(m.averaging, Averaging::MeanR);
    let samples = m.times_secs.len();
    let (mut sum_r, mut sum_log_r) = (vec![0.0; samples], vec![0.0; samples]);
    for trial in 0..p.trials {
        let mut net = Network::new(graph.clone(), p.k).unwrap();
        net.set_mu_all(p.mu).unwrap();
        net.set_omega_all(p.omega_rad_per_sec).unwrap();
        let mut s = Simulation::new(net, p.integrator).unwrap();
        s.randomize_phases(trial_seed(p.seed, trial));
        let mut phases = Vec::new();
        for i in 0..samples {
            if i > 0 {
                s.step(p.sample_interval_secs).unwrap();
            }
            s.phases_into(&mut phases);
            let r = kuramoto_dispersion(&phases);
            sum_r[i] += r;
            sum_log_r[i] += r.ln();
        }
    }
    let n = p.trials as f64;
    for i in 0..samples {
        let direct = (sum_r[i] / n).ln();
        assert!(
            (m.log_mean_dispersion[i] - direct).abs() <= 1e-12 * direct.abs().max(1.0),
            "sample {i}: {} vs {direct}",
            m.log_mean_dispersion[i]
        );
        let direct = sum_log_r[i] / n;
        assert!((m.mean_log_dispersion[i] - direct).abs() <= 1e-12 * direct.abs().max(1.0));
    }
    // The paper's Fig. 4a plots the log of the mean, which is never below the mean of the logs.
    assert!(
        m.log_mean_dispersion
            .iter()
            .zip(&m.mean_log_dispersion)
            .all(|(a, b)| a >= b)
    );
    let fit = m.fit.unwrap();
    assert!(fit.converged, "{fit:?}");
    // Least squares over the reported window, written out.
    let (t, y): (Vec<f64>, Vec<f64>) = m
        .times_secs
        .iter()
        .zip(&m.log_mean_dispersion)
        .filter(|(t, _)| **t >= fit.window_start_secs && **t <= fit.window_end_secs)
        .map(|(t, y)| (*t, *y))
        .unzip();
    let k = t.len() as f64;
    let (st, sy) = (t.iter().sum::<f64>(), y.iter().sum::<f64>());
    let stt: f64 = t.iter().map(|v| v * v).sum();
    let sty: f64 = t.iter().zip(&y).map(|(a, b)| a * b).sum();
    let slope = (k * sty - st * sy) / (k * stt - st * st);
    let intercept = (sy - slope * st) / k;
    assert!(
        (fit.rate_per_sec + slope).abs() < 1e-9 * slope.abs(),
        "{fit:?}"
    );
    // The offset ends where the line reaches ln R = 0, the initial-level offset where it
    // reaches the first sample's level.
    let offset = -intercept / slope;
    assert!(
        (fit.offset_secs - offset).abs() < 1e-9,
        "{} vs {offset}",
        fit.offset_secs
    );
    let initial = (m.log_mean_dispersion[0] - intercept) / slope;
    assert!((fit.initial_level_offset_secs - initial).abs() < 1e-9);
    // R starts below 1, so R = 1 is reached earlier on the line than the initial level; with
    // the paper's averaging the chain's offset is positive (a plateau before the decay).
    assert!(fit.offset_secs < fit.initial_level_offset_secs);
    assert!(fit.offset_secs > 0.0, "{fit:?}");
    // The alternative averaging fits the mean of the logs.
    p.averaging = Averaging::MeanLogR;
    let g = measure_sync(&p).unwrap();
    assert_eq!(g.mean_log_dispersion, m.mean_log_dispersion);
    assert_eq!(
        g.fit,
        fit_exponential(&g.times_secs, &g.mean_log_dispersion)
    );
    assert_ne!(g.fit, m.fit);
}

#[test]
fn paper_chain_three() {
    let fast = measure_sync(&quick(Graph::standard(GraphKind::Chain, 3).unwrap(), 1.0))
        .unwrap()
        .fit
        .unwrap();
    let slow = measure_sync(&quick(Graph::standard(GraphKind::Chain, 3).unwrap(), 0.333))
        .unwrap()
        .fit
        .unwrap();
    assert!(
        fast.rate_per_sec > 2.5 * slow.rate_per_sec,
        "{fast:?} {slow:?}"
    );
    assert!((fast.rate_per_sec - 1.0).abs() < 0.05);
}

#[test]
fn paper_leader_group_of_four() {
    let mut with = quick(all(4), 0.01);
    with.leader_alpha = Some(1.0);
    let mut without = with.clone();
    without.leader_alpha = Some(0.0);
    let a = measure_sync(&with).unwrap();
    let b = measure_sync(&without).unwrap();
    let fa = a.fit.unwrap();
    let fb = b.fit.unwrap();
    assert!(fa.converged, "alpha = 1 converges: {fa:?}");
    assert!(!fb.converged, "alpha = 0 does not within 20 s: {fb:?}");
    // Group dispersion decays at k N + alpha, tracking error at alpha.
    assert!((fa.rate_per_sec - 1.04).abs() < 0.06, "{fa:?}");
    let lf = a.leader_fit.unwrap();
    assert!(
        lf.converged && (lf.rate_per_sec - 1.0).abs() < 0.06,
        "{lf:?}"
    );
    let last_a = *a.mean_log_dispersion.last().unwrap();
    let last_b = *b.mean_log_dispersion.last().unwrap();
    assert!(last_a < last_b - 10.0);
}

#[test]
fn measured_slope_equals_lambda2() {
    let mut base = SyncParams::new(all(3), 1.0);
    base.trials = 16;
    base.sample_interval_secs = 0.02;
    base.integrator = Integrator::Rk4 {
        max_step_secs: 0.01,
    };
    let mut worst: f64 = 0.0;
    for kind in GraphKind::ALL {
        for n in 3..=10 {
            let g = Graph::standard(kind, n).unwrap();
            let l2 = spectrum(&g).unwrap().lambda2;
            let (slope, _) = measure_slope(&g, l2, &[1.0, 2.0, 3.0], &base).unwrap();
            let err = (slope / l2 - 1.0).abs();
            worst = worst.max(err);
            assert!(
                err < 0.05,
                "{} n={n}: slope {slope} vs lambda2 {l2}",
                kind.name()
            );
        }
    }
    eprintln!("worst |slope/lambda2 - 1| = {worst:.4}");
}

#[test]
fn measurements_are_deterministic_across_thread_counts() {
    let mut p = quick(Graph::standard(GraphKind::Star, 5).unwrap(), 0.5);
    p.trials = 9;
    p.seconds = 5.0;
    p.threads = 1;
    let a = measure_sync(&p).unwrap();
    p.threads = 4;
    let b = measure_sync(&p).unwrap();
    assert_eq!(a, b);
    p.seed = 2;
    let c = measure_sync(&p).unwrap();
    assert_ne!(a.mean_log_dispersion, c.mean_log_dispersion);
}

#[test]
fn hundred_thousand_oscillators() {
    for kind in GraphKind::ALL {
        let g = Graph::standard(kind, 100_000).unwrap();
        let mut s = sim(g, 0.5, Integrator::default());
        s.randomize_phases(1);
        s.step(1.0 / 60.0).unwrap();
        assert!(s.state().iter().all(|v| v[0].is_finite()));
        let sp = spectrum(s.network().graph()).unwrap();
        assert!(sp.lambda2 > 0.0);
    }
}

#[test]
fn bad_parameters_are_errors() {
    assert_eq!(bad_param(Network::new(all(3), f64::INFINITY)), "k");
    let mut net = Network::new(all(3), 1.0).unwrap();
    assert_eq!(bad_param(net.set_mu_all(0.0)), "mu");
    assert_eq!(bad_param(net.set_mu_all(-1.0)), "mu");
    assert_eq!(bad_param(net.set_omega(9, 1.0)), "oscillator");
    assert_eq!(bad_param(Graph::standard(GraphKind::Chain, 0)), "n");
    // One oscillator has no synchrony to analyse; mu must be > 0.
    assert_eq!(bad_param(analyse(&all(1), 1.0, None, None)), "n");
    assert_eq!(bad_param(analyse(&all(3), 0.0, None, None)), "mu");
    let mut p = SyncParams::new(all(3), 1.0);
    p.trials = 0;
    assert_eq!(bad_param(measure_sync(&p)), "trials");
    let mut s = sim(all(2), 1.0, Integrator::default());
    assert_eq!(bad_param(s.step(f64::NAN)), "frame_time_secs");
    assert_eq!(bad_param(s.step(-1.0)), "frame_time_secs");
    assert_eq!(
        bad_param(Simulation::new(
            Network::new(all(2), 1.0).unwrap(),
            Integrator::Rk4 { max_step_secs: 0.0 }
        )),
        "max_step_secs"
    );
}

/// Two uncoupled oscillators at the same frequency, RK4 with 1 ms steps.
fn uncoupled_pair() -> Simulation {
    let net = Network::new(Graph::standard(GraphKind::AllToAll, 2).unwrap(), 0.0).unwrap();
    Simulation::new(
        net,
        Integrator::Rk4 {
            max_step_secs: 1e-3,
        },
    )
    .unwrap()
}

/// Issue 33 item 7: a burst of perturbations at one time (10,000 lines `0.1 perturb 1 A`)
/// turns the phase exactly as one perturbation by their sum (they add up into one ramp; the
/// burst is applied in time linear in its length).
#[test]
fn a_burst_of_perturbations_adds_up_to_their_sum() {
    let run = |events: Vec<Event>| {
        let mut s = uncoupled_pair();
        s.schedule(&events).unwrap();
        for _ in 0..60 {
            s.step(1.0 / 60.0).unwrap();
        }
        s.state().to_vec()
    };
    let perturb = |angle_rad: f64| Event {
        time_secs: 0.1,
        kind: EventKind::PerturbPhase {
            oscillator: 1,
            angle_rad,
            duration_secs: 0.5,
        },
    };
    let burst = run(vec![perturb(1e-4); 10_000]);
    let one = run(vec![perturb(1.0)]);
    for (a, b) in burst.iter().zip(&one) {
        assert!(
            (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
            "{a:?} {b:?}"
        );
    }
    // Instant ones too, and perturbations of another span or oscillator stay apart.
    let mut mixed = vec![perturb(0.5), perturb(0.5)];
    mixed.push(Event {
        time_secs: 0.1,
        kind: EventKind::PerturbPhase {
            oscillator: 0,
            angle_rad: 0.25,
            duration_secs: 0.0,
        },
    });
    let m = run(mixed);
    let gap = |st: &[[f64; 2]]| {
        let d = st[1][1].atan2(st[1][0]) - st[0][1].atan2(st[0][0]);
        (d + PI).rem_euclid(2.0 * PI) - PI
    };
    assert!((gap(&m) - 0.75).abs() < 1e-9, "{}", gap(&m));
}

#[test]
fn a_spread_perturbation_turns_the_phase_gradually_by_the_whole_angle() {
    // Two uncoupled oscillators at the same frequency: the perturbed one ends `angle` ahead,
    // and halfway through the ramp it is half-way there.
    let mut s = uncoupled_pair();
    s.schedule(&[Event {
        time_secs: 0.1,
        kind: EventKind::PerturbPhase {
            oscillator: 1,
            angle_rad: 1.2,
            duration_secs: 0.5,
        },
    }])
    .unwrap();
    let gap = |s: &Simulation| {
        let st = s.state();
        let d = st[1][1].atan2(st[1][0]) - st[0][1].atan2(st[0][0]);
        (d + PI).rem_euclid(2.0 * PI) - PI
    };
    let mut last = 0.0;
    for frame in 1..=60 {
        s.step(1.0 / 60.0).unwrap();
        let g = gap(&s);
        // Never more than the ramp's rate times a frame at once.
        assert!(
            g - last <= 1.2 / 0.5 / 60.0 + 1e-9,
            "frame {frame}: {last} -> {g}"
        );
        last = g;
        if frame == 21 {
            assert!((g - 0.6).abs() < 1e-6, "{g}");
        }
    }
    assert!((last - 1.2).abs() < 1e-9, "{last}");
}

/// The phase spread of oscillators `range` (radians, largest pairwise difference).
fn spread(sim: &Simulation, range: std::ops::Range<usize>) -> f64 {
    let mut phases = Vec::new();
    sim.phases_into(&mut phases);
    let p = &phases[range];
    let mut worst = 0.0f64;
    for a in p {
        for b in p {
            let d = (a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            worst = worst.max(d.abs());
        }
    }
    worst
}

#[test]
fn a_member_joining_a_running_group_is_coupled_and_synchronises() {
    let net = Network::new(Graph::standard(GraphKind::AllToAll, 3).unwrap(), 1.0).unwrap();
    let mut sim = Simulation::new(net, Integrator::default()).unwrap();
    sim.network_mut()
        .add_leader(Leader {
            alpha: 0.5,
            targets: None,
        })
        .unwrap();
    sim = Simulation::new(sim.network().clone(), Integrator::default()).unwrap();
    sim.randomize_phases(3);
    // An event for the leader (oscillator 3 now) at 2 s.
    sim.schedule(&[Event {
        time_secs: 2.0,
        kind: EventKind::SetState {
            oscillator: 3,
            state: [0.0, 2.0],
        },
    }])
    .unwrap();
    sim.step(1.0).unwrap();
    // Half a cycle out of phase with the rest.
    let (x, y) = (sim.state()[0][0], sim.state()[0][1]);
    let at = sim
        .add_member(1.0, std::f64::consts::TAU, [-x, -y])
        .unwrap();
    assert_eq!(at, 3);
    assert_eq!(sim.network().followers(), 4);
    assert!(sim.network().is_leader(4));
    assert!(spread(&sim, 0..4) > 3.0);
    sim.step(1.0).unwrap();
    // The leader's event followed it to index 4.
    assert_eq!(sim.state()[4], [0.0, 2.0]);
    assert_ne!(sim.state()[3], [0.0, 2.0]);
    for _ in 0..1200 {
        sim.step(1.0 / 60.0).unwrap();
    }
    assert!(spread(&sim, 0..5) < 1e-3, "{}", spread(&sim, 0..5));
    let e = sim
        .add_member(1.0, f64::NAN, [1.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("omega_rad_per_sec"), "{e}");
    assert_eq!(sim.state().len(), 5);
}

#[test]
fn an_oscillator_leaving_takes_its_events_and_the_rest_run_on() {
    let net = Network::new(Graph::standard(GraphKind::Ring, 4).unwrap(), 0.0).unwrap();
    let mut sim = Simulation::new(net, Integrator::default()).unwrap();
    let mut twin = Simulation::new(
        Network::new(Graph::standard(GraphKind::Ring, 3).unwrap(), 0.0).unwrap(),
        Integrator::default(),
    )
    .unwrap();
    let perturb = |oscillator| Event {
        time_secs: 1.0,
        kind: EventKind::PerturbPhase {
            oscillator,
            angle_rad: 0.7,
            duration_secs: 0.5,
        },
    };
    sim.schedule(&[perturb(1), perturb(3)]).unwrap();
    twin.schedule(&[perturb(2)]).unwrap();
    sim.step(0.5).unwrap();
    twin.step(0.5).unwrap();
    sim.remove_oscillator(1).unwrap();
    assert_eq!(sim.network().graph(), &Graph::Ring { n: 3 });
    for _ in 0..120 {
        sim.step(1.0 / 60.0).unwrap();
        twin.step(1.0 / 60.0).unwrap();
    }
    // Uncoupled: the three left run exactly as a network that never had the fourth.
    for (a, b) in sim.state().iter().zip(twin.state()) {
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    }
    let e = sim.remove_oscillator(3).unwrap_err().to_string();
    assert_eq!(e, "invalid oscillator: 3 is not one of the 3 oscillators");
}
