//! Anechoic fit speed: 3 sources on 60 channels x 600 frames (5 s at 120 Hz) and
//! 60 x 7200 (a minute at 120 Hz), gait-like synthetic signals.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::Array2;
use primo_anechoic::{AnechoicParams, Init};
use std::f64::consts::TAU;

/// Gait-like: 3 smooth sources with a 1 s cycle, 60 channels with random weights and delays,
/// small cycle-to-cycle drift and noise (deterministic pseudo-random numbers).
fn clip(frames: usize) -> Array2<f64> {
    let mut s: u64 = 0x1234_5678;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 1_000_000) as f64 / 500_000.0 - 1.0
    };
    let params: Vec<(f64, f64, f64)> = (0..60).map(|_| (rnd(), rnd() * 0.3, rnd())).collect();
    let noise: Vec<f64> = (0..frames * 60).map(|_| rnd() * 0.01).collect();
    Array2::from_shape_fn((frames, 60), |(t, i)| {
        let (w, d, ph) = params[i];
        let x = TAU * (t as f64 / 120.0 - d);
        w * (x.sin() + 0.4 * (2.0 * x + ph).sin() + 0.15 * (3.0 * x).cos())
            + 0.3 * ph * (x + 1.0).cos()
            + noise[t * 60 + i]
    })
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("anechoic");
    g.sample_size(10);
    for frames in [600usize, 7200] {
        let x = clip(frames);
        for (label, init) in [("pca", Init::Pca), ("auto", Init::Auto)] {
            let mut p = AnechoicParams::new(3);
            p.init = init;
            let vaf = p.fit(x.view(), 1.0 / 120.0).unwrap().vaf;
            eprintln!("60x{frames} {label}: vaf {vaf:.5}");
            g.bench_function(format!("60x{frames}/3-sources/{label}"), |b| {
                b.iter(|| p.fit(std::hint::black_box(x.view()), 1.0 / 120.0).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
