//! How well one cycle explains a set of cycles.
//!
//! `vaf(cycles, model) = 1 - sum_k |c_k - model|^2 / sum_k |c_k - g|^2`, with `g` each
//! channel's grand mean over every sample of every cycle: the fraction of the cycles'
//! variance that the one cycle `model` explains (1 is perfect; it can be negative). For a
//! fixed set of cycles the best `model` in least squares is their mean cycle, so the mean
//! cycle's VAF is the ceiling of any one-cycle primitive.

use ndarray::Array2;

/// Squared residual of `model` against every cycle, and the cycles' total variance.
fn residual_and_variance(cycles: &[Array2<f64>], model: &Array2<f64>) -> (f64, f64) {
    let (n, c) = model.dim();
    let mut grand = vec![0.0; c];
    for cyc in cycles {
        for s in 0..n {
            for k in 0..c {
                grand[k] += cyc[[s, k]];
            }
        }
    }
    let count = (cycles.len() * n).max(1) as f64;
    grand.iter_mut().for_each(|g| *g /= count);
    let (mut res, mut var) = (0.0, 0.0);
    for cyc in cycles {
        for s in 0..n {
            for k in 0..c {
                res += (cyc[[s, k]] - model[[s, k]]).powi(2);
                var += (cyc[[s, k]] - grand[k]).powi(2);
            }
        }
    }
    (res, var)
}

/// VAF of the one cycle `model` (`n x channels`) against every cycle (module docs).
pub fn vaf(cycles: &[Array2<f64>], model: &Array2<f64>) -> f64 {
    let (res, var) = residual_and_variance(cycles, model);
    if var > 0.0 { 1.0 - res / var } else { 1.0 }
}

/// RMS difference between `model` and every cycle, in the cycles' unit (radians).
pub fn rms(cycles: &[Array2<f64>], model: &Array2<f64>) -> f64 {
    let (res, _) = residual_and_variance(cycles, model);
    let count = (cycles.len() * model.len()).max(1) as f64;
    (res / count).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_cycle_is_the_best_one_cycle_model() {
        let cycles: Vec<Array2<f64>> = (0..4)
            .map(|k| {
                Array2::from_shape_fn((16, 2), |(s, c)| {
                    (s as f64 * 0.4 + c as f64).sin() + 0.1 * k as f64
                })
            })
            .collect();
        let mean = crate::cycles::mean_cycle(&cycles);
        let best = vaf(&cycles, &mean);
        assert!(best > 0.9 && best < 1.0, "{best}");
        assert_eq!(vaf(&cycles[..1], &cycles[0]), 1.0);
        let off = &mean + 0.05;
        assert!(vaf(&cycles, &off) < best);
        assert!(rms(&cycles, &off) > rms(&cycles, &mean));
    }
}
