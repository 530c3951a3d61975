//! Threaded RK4 stages give the same bits as sequential ones.
#![cfg(feature = "parallel")]
#![allow(missing_docs, clippy::unwrap_used)]

use primo_dynamics::{Graph, GraphKind, Integrator, Leader, Network, Simulation};

fn run(net: &Network, parallel: bool) -> Vec<[f64; 2]> {
    let mut sim = Simulation::new(
        net.clone(),
        Integrator::Rk4 {
            max_step_secs: 1.0 / 60.0,
        },
    )
    .unwrap();
    sim.randomize_phases(7);
    sim.set_parallel(parallel);
    for _ in 0..30 {
        sim.step(1.0 / 60.0).unwrap();
    }
    sim.state().to_vec()
}

#[test]
fn parallel_stepping_is_bit_identical() {
    let n = 9_000;
    let mut graphs: Vec<Graph> = GraphKind::ALL
        .iter()
        .map(|&k| Graph::standard(k, n).unwrap())
        .collect();
    let edges: String = (0..n)
        .map(|i| format!("{i} {} 0.5\n{i} {}\n", (i * 7 + 3) % n, (i + 11) % n))
        .collect();
    graphs.push(Graph::parse_edges(&edges, Some(n)).unwrap());
    for graph in graphs {
        let k = 0.3 / graph.lambda_max_bound();
        let mut net = Network::new(graph, k).unwrap();
        net.add_leader(Leader {
            alpha: 0.2,
            targets: Some((0..n).step_by(3).collect()),
        })
        .unwrap();
        let offsets: Vec<f64> = (0..=n).map(|i| (i % 5) as f64 * 0.1).collect();
        for with_offsets in [false, true] {
            if with_offsets {
                net.set_phase_offsets(&offsets).unwrap();
            }
            let a = run(&net, false);
            let b = run(&net, true);
            assert!(a.iter().all(|s| s[0].is_finite() && s[1].is_finite()));
            assert_eq!(a, b, "{:?} offsets {with_offsets}", net.graph().len());
            // The run did move the states (so equality is not trivial).
            assert_ne!(a, run_zero(&net));
        }
    }
}

fn run_zero(net: &Network) -> Vec<[f64; 2]> {
    let mut sim = Simulation::new(net.clone(), Integrator::default()).unwrap();
    sim.randomize_phases(7);
    sim.state().to_vec()
}
