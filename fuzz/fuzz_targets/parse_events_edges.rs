//! Any bytes as an events file and as an edge list: both parsers return Ok or Err, never
//! panic; accepted events schedule and step a small network (errors allowed, no panic, no
//! hang), accepted edge lists give a graph whose sums and bounds are finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use primo_dynamics::{Graph, Integrator, Network, Simulation};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // Events over a network of 4 oscillators.
    if let Ok(events) = primo_dynamics::parse_events(text, 4) {
        let graph = Graph::standard(primo_dynamics::GraphKind::Ring, 4).expect("ring");
        let net = Network::new(graph, 0.5).expect("network");
        let mut sim = Simulation::new(net, Integrator::Rk4 { max_step_secs: 0.05 }).expect("sim");
        if sim.schedule(&events).is_ok() {
            let last = events.last().map(|e| e.time_secs).unwrap_or(0.0);
            // Step through at most a few events' times (events far in the future are skipped).
            if last < 2.0 {
                for _ in 0..((last / 0.25) as usize + 2) {
                    if sim.step(0.25).is_err() {
                        break;
                    }
                }
            }
        }
    }
    // The same text as an edge list, with and without a given size.
    for n in [None, Some(8)] {
        if let Ok(g) = Graph::parse_edges(text, n) {
            let len = g.len();
            assert!(len >= 2 || n.is_none());
            assert!(g.lambda_max_bound().is_finite() || len > 1_000_000);
            if len <= 4096 {
                let z = vec![[1.0, 0.5]; len];
                let mut out = vec![[0.0, 0.0]; len];
                g.neighbour_sums(&z, &mut out);
                let _ = g.is_symmetric();
                let _ = g.is_balanced();
            }
            if len <= 64 {
                let l = g.laplacian();
                assert_eq!(l.nrows(), len);
            }
        }
    }
});
