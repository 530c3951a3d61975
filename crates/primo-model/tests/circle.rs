//! `Primitive::joint_angles_on_circle` (a table row from sources sampled on a finer circle)
//! gives what `Primitive::joint_angles` gives state by state.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_model::{ModelFile, Primitive};
use std::f64::consts::TAU;

fn golden(name: &str) -> ModelFile {
    ModelFile::read(format!(
        "{}/../../tests/golden/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The version-1 golden model with `count` support vectors per source scattered about the
/// unit circle (radii 0.8-1.2) and coefficients in [-5, 5], kernel width `eps`.
fn many_vectors(eps: f64, count: usize) -> Primitive {
    Primitive::new(many_vectors_file(eps, count)).unwrap()
}

/// The model file of [`many_vectors`].
fn many_vectors_file(eps: f64, count: usize) -> ModelFile {
    let mut f = golden("model_v1.primo.json");
    let mut seed = 12345u64;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for s in &mut f.sources {
        s.kernel_eps = eps;
        s.support_vectors = (0..count)
            .map(|k| {
                let (a, r) = (
                    TAU * (k as f64 + uniform()) / count as f64,
                    0.8 + 0.4 * uniform(),
                );
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        s.coefficients = (0..count).map(|_| 10.0 * uniform() - 5.0).collect();
    }
    f
}

/// Largest difference between the circle's angles and the exact ones, over `n` states.
fn worst(p: &Primitive, r: f64, n: usize) -> f64 {
    let nc = p.n_channels();
    let mut fast = vec![0.0; n * nc];
    p.joint_angles_on_circle(r, n, &mut fast);
    let mut exact = vec![0.0; nc];
    let mut worst = 0.0f64;
    for i in 0..n {
        let phi = TAU * i as f64 / n as f64;
        p.joint_angles([r * phi.cos(), r * phi.sin()], &mut exact);
        for (a, b) in exact.iter().zip(&fast[i * nc..(i + 1) * nc]) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

#[test]
fn circle_rows_match_exact_evaluation() {
    // The bar: a sixth of what storing a table's values as `f32` differences already loses
    // on a 1-radian swing (6e-8 rad).
    for (eps, count) in [(0.1, 140), (0.02, 200), (0.5, 40)] {
        let p = many_vectors(eps, count);
        for r in [0.5, 1.0, 1.5] {
            // A table row (512 states) and a finer one.
            for n in [512, 4096] {
                let w = worst(&p, r, n);
                println!("eps {eps}, {count} vectors, r {r}, {n} states: worst {w:.2e} rad");
                assert!(w < 1e-8, "eps {eps}, r {r}, {n} states: off by {w:e}");
            }
        }
    }
    // The circle is used for kernels as wide as training picks (0.1 on the shared walks):
    // an exact evaluation would differ by nothing at all.
    assert!(worst(&many_vectors(0.1, 140), 1.0, 4096) > 0.0);
}

#[test]
fn every_golden_model_and_style_matches() {
    for name in ["model_v1.primo.json", "model_v2.primo.json"] {
        let f = golden(name);
        let mut files = vec![f.clone()];
        files.extend((0..f.style_count()).filter_map(|k| f.style_model(k)));
        for file in files {
            let p = Primitive::new(file).unwrap();
            for (r, n) in [(1.0, 512), (0.7, 4096), (1.3, 4096)] {
                let w = worst(&p, r, n);
                assert!(w < 1e-8, "{name}, r {r}, {n} states: off by {w:e}");
            }
        }
    }
}

#[test]
fn narrow_kernels_are_evaluated_exactly() {
    // A kernel far narrower than the circle's spacing: the circle would miss its peaks, so
    // every state is evaluated exactly (the same bits as joint_angles).
    let p = many_vectors(1e-6, 50);
    assert_eq!(worst(&p, 1.0, 4096), 0.0);
}

/// `Primitive::source` leaves out the terms beyond `KERNEL_CUTOFF`: against the full sum of
/// every support vector's Gaussian it stays within `e^-40 sum |c_k|`.
#[test]
fn the_kernel_cutoff_loses_less_than_its_bound() {
    for eps in [0.005, 0.02, 0.1] {
        let f = many_vectors_file(eps, 400);
        let p = Primitive::new(f.clone()).unwrap();
        for (j, s) in f.sources.iter().enumerate() {
            let bound = (-primo_model::KERNEL_CUTOFF).exp()
                * s.coefficients.iter().map(|c| c.abs()).sum::<f64>();
            for k in 0..200 {
                let a = 0.0314 * k as f64;
                let r = 0.5 + k as f64 / 200.0;
                let z = [r * a.cos(), r * a.sin()];
                let full = s.bias
                    + s.support_vectors
                        .iter()
                        .zip(&s.coefficients)
                        .map(|(v, c)| {
                            c * (-((z[0] - v[0]).powi(2) + (z[1] - v[1]).powi(2)) / eps).exp()
                        })
                        .sum::<f64>();
                let ours = p.source(j, z);
                assert!(
                    (ours - full).abs() <= bound + 1e-12 * full.abs().max(1.0),
                    "eps {eps}: {ours} vs {full}"
                );
            }
        }
    }
}

/// The bundled sample's model at every radius a runtime table bakes (0.5 to 1.5, rows of 512
/// states): at four of the radii the first circle misses the bar, and a finer one is sampled
/// instead of evaluating every state exactly (which costs several times more: what made
/// baking a walk's tables slow); every row stays within 1e-8 of the exact evaluation.
#[test]
fn a_circle_that_misses_is_sampled_finer_not_given_up() {
    let p = Primitive::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/sample_walk.primo.json"
    ))
    .unwrap();
    for k in 0..21 {
        let r = 0.5 + k as f64 / 20.0;
        let w = worst(&p, r, 512);
        assert!(w < 1e-8, "r {r}: off by {w:e}");
        assert!(w > 0.0, "r {r}: evaluated exactly");
    }
}
