//! primo's epsilon-SVR solver (`primo_learn::svr`, libsvm's SMO) against linfa-svm's on the same
//! data: the predictions agree within 1e-4 at a stopping tolerance of 1e-6.
#![allow(missing_docs, clippy::unwrap_used)]

use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use primo_learn::svr::{KernelMatrix, SvrSettings, fit};

/// Points on three rings and a two-harmonic target with a little deterministic noise.
fn data(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
    primo_test_support::svr_rings(n, Some(seed))
}

#[test]
fn it_predicts_as_linfa_svm_does() {
    for (n, kernel_eps, c, loss_eps) in [
        (48, 0.1, 10.0, 0.01),
        (48, 0.02, 100.0, 0.005),
        (64, 0.2, 100.0, 0.005),
        (40, 0.05, 1.0, 0.02),
    ] {
        let (x, y) = data(n, n as u64);
        let settings = SvrSettings {
            c,
            loss_eps,
            tolerance: 1e-6,
        };
        let ours = fit(0, &KernelMatrix::gaussian(&x, kernel_eps), &y, settings).expect("fits");
        assert!(ours.converged && ours.iterations > 0);
        let xa = Array2::from_shape_fn((x.len(), 2), |(i, k)| x[i][k]);
        let theirs = Svm::<f64, f64>::params()
            .c_svr(c, Some(loss_eps))
            .gaussian_kernel(kernel_eps)
            .eps(1e-6)
            .shrinking(false)
            .fit(&Dataset::new(xa, Array1::from(y.clone())))
            .expect("linfa fits");
        for k in 0..50 {
            let (phi, r) = (0.41 * k as f64, 0.75 + 0.01 * k as f64);
            let z = [r * phi.cos(), r * phi.sin()];
            let a = ours.predict(&x, kernel_eps, &z);
            let b = theirs.predict(ndarray::array![z[0], z[1]]);
            assert!(
                (a - b).abs() < 1e-4,
                "n {n}, eps {kernel_eps}, C {c}: {a} vs {b}"
            );
        }
    }
}
