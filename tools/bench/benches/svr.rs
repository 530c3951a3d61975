//! The epsilon-SVR solver on data shaped as training gives it: `n` phases on three rings
//! (0.8, 1.0, 1.2) and a two-harmonic target, `z = sin(2 phi) + 0.3 cos(phi + 0.4)`.
//! `tools/svr-compare/sklearn_svr.py` fits the same data with scikit-learn's SVR (libsvm) for the
//! side-by-side figures in BENCHMARKS.md.
//!
//! `cd tools/bench && cargo bench --bench svr`

#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use primo_learn::svr::{KernelMatrix, SvrSettings, fit};
use std::hint::black_box;

fn data(n: usize) -> (Vec<[f64; 2]>, Vec<f64>) {
    primo_test_support::svr_rings(n, None)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("svr");
    group.sample_size(10);
    for (n, kernel_eps, c_box, loss_eps) in [
        (64, 0.1, 10.0, 0.005),
        (64, 0.2, 100.0, 0.005),
        (180, 0.02, 100.0, 0.005),
        (180, 0.1, 100.0, 0.02),
    ] {
        let (x, y) = data(n);
        let settings = SvrSettings {
            c: c_box,
            loss_eps,
            tolerance: 1e-3,
        };
        let name = format!(
            "fit {} points, eps {kernel_eps}, C {c_box}, loss {loss_eps}",
            x.len()
        );
        group.bench_function(name, |b| {
            b.iter(|| {
                let kernel = KernelMatrix::gaussian(&x, kernel_eps);
                black_box(fit(0, &kernel, &y, settings).expect("fits"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
