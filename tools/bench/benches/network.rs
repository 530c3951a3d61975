//! Dynamics benchmarks: the paper's measurement workload, big rings at 60 Hz, and the cost
//! per oscillator-step for every graph kind and size.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use primo_dynamics::*;

fn sync_workload(c: &mut Criterion) {
    // 100 trials x N = 10 x 20 s at 1 ms steps (the target: < 0.5 s).
    let mut p = SyncParams::new(Graph::standard(GraphKind::AllToAll, 10).unwrap(), 0.2);
    p.trials = 100;
    p.seconds = 20.0;
    p.sample_interval_secs = 0.01;
    p.integrator = Integrator::Rk4 {
        max_step_secs: 0.001,
    };
    let mut g = c.benchmark_group("sync");
    g.sample_size(10);
    p.threads = 1;
    g.bench_function("100x10x20s@1ms/1-thread", |b| {
        b.iter(|| measure_sync(&p).unwrap())
    });
    p.threads = 2;
    g.bench_function("100x10x20s@1ms/2-threads", |b| {
        b.iter(|| measure_sync(&p).unwrap())
    });
    g.finish();
}

/// A `kind` network of `n` oscillators at random phases, with k scaled so that
/// k * lambda_max stays 0.4 for every kind and size: one RK4 step per 60 Hz frame, so a frame
/// costs one oscillator-step each. (Stronger coupling adds sub-steps in proportion to
/// k * lambda_max; see `stiff` below.)
fn frame_sim(kind: GraphKind, n: usize) -> Simulation {
    let graph = Graph::standard(kind, n).unwrap();
    let k = 0.4 / graph.lambda_max_bound();
    let mut s = Simulation::new(
        Network::new(graph, k).unwrap(),
        Integrator::Rk4 {
            max_step_secs: 1.0 / 60.0,
        },
    )
    .unwrap();
    s.randomize_phases(1);
    s
}

/// One 60 Hz frame of `s`, stepping the same network frame after frame as a game loop does
/// (a fresh clone per iteration would mostly measure page faults on its new buffers).
fn bench_frame(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: String,
    s: &mut Simulation,
) {
    g.bench_function(name, |b| b.iter(|| s.step(1.0 / 60.0).unwrap()));
}

fn per_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step60hz");
    for kind in GraphKind::ALL {
        for n in [10usize, 1_000, 10_000, 100_000] {
            let mut s = frame_sim(kind, n);
            g.throughput(Throughput::Elements(n as u64));
            if n >= 10_000 {
                g.sample_size(20);
            }
            bench_frame(&mut g, format!("{}/{n}", kind.name()), &mut s);
        }
    }
    g.finish();
}

fn per_step_parallel(c: &mut Criterion) {
    // The same frame split between threads (bit-identical results).
    if !cfg!(feature = "parallel") {
        eprintln!("step60hz-parallel skipped: run with --features parallel");
        return;
    }
    let mut g = c.benchmark_group("step60hz-parallel");
    g.sample_size(20);
    for kind in GraphKind::ALL {
        let n = 100_000;
        let mut s = frame_sim(kind, n);
        s.set_parallel(true);
        g.throughput(Throughput::Elements(n as u64));
        bench_frame(&mut g, format!("{}/{n}", kind.name()), &mut s);
    }
    g.finish();
}

fn stiff(c: &mut Criterion) {
    // All-to-all 1e4 with k = 0.1: k * lambda_max = 1e3, about 7 sub-steps per 60 Hz frame.
    let graph = Graph::standard(GraphKind::AllToAll, 10_000).unwrap();
    let mut s = Simulation::new(Network::new(graph, 0.1).unwrap(), Integrator::default()).unwrap();
    s.randomize_phases(1);
    let mut g = c.benchmark_group("stiff");
    g.sample_size(20);
    g.bench_function("all/10000/k=0.1", |b| {
        b.iter_batched_ref(
            || s.clone(),
            |s| s.step(1.0 / 60.0).unwrap(),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, sync_workload, per_step, per_step_parallel, stiff);
criterion_main!(benches);
