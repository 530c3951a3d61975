//! Principal component analysis, the baseline the anechoic model is compared with.
//!
//! PCA models `x_i(t) = m_i + sum_j v_ij p_j(t)` with no delays; its variance explained with
//! `n` components is the sum of the `n` largest eigenvalues of the channel covariance over
//! its trace.

use crate::error::{AnechoicError, check_finite};
use nalgebra::{DMatrix, SymmetricEigen};
use ndarray::ArrayView2;

/// Eigen-decomposition of the channel covariance, largest first.
pub(crate) fn covariance_eigen(signals: &ArrayView2<f64>) -> (Vec<f64>, DMatrix<f64>, Vec<f64>) {
    let (t, c) = signals.dim();
    let means: Vec<f64> = (0..c).map(|j| signals.column(j).sum() / t as f64).collect();
    let mut cov = DMatrix::<f64>::zeros(c, c);
    for row in signals.rows() {
        for a in 0..c {
            let da = row[a] - means[a];
            for b in a..c {
                cov[(a, b)] += da * (row[b] - means[b]);
            }
        }
    }
    for a in 0..c {
        for b in 0..a {
            cov[(a, b)] = cov[(b, a)];
        }
    }
    let eig: SymmetricEigen<f64, nalgebra::Dyn> = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..c).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let values: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i].max(0.0)).collect();
    let mut vectors = DMatrix::zeros(c, c);
    for (k, &i) in order.iter().enumerate() {
        vectors.set_column(k, &eig.eigenvectors.column(i));
    }
    (values, vectors, means)
}

/// Variance accounted for by the first `1..=max_components` principal components
/// (`result[n - 1]` is the VAF with `n` components), as fractions in [0, 1].
///
/// ```
/// use ndarray::Array2;
/// // Two channels that are copies of one another: one component explains everything.
/// let x = Array2::from_shape_fn((50, 2), |(t, _)| (t as f64 * 0.3).sin());
/// let vaf = primo_anechoic::pca_vaf(x.view(), 2).unwrap();
/// assert!((vaf[0] - 1.0).abs() < 1e-12);
/// ```
pub fn pca_vaf(signals: ArrayView2<f64>, max_components: usize) -> Result<Vec<f64>, AnechoicError> {
    check_finite(&signals)?;
    let (t, c) = signals.dim();
    if t < 2 || c == 0 {
        return Err(AnechoicError::InvalidInput(format!(
            "PCA needs at least 2 frames and 1 channel, got {t} x {c}"
        )));
    }
    let (values, _, _) = covariance_eigen(&signals);
    let total: f64 = values.iter().sum();
    if total <= 0.0 {
        return Err(AnechoicError::InvalidInput(
            "the signals have zero variance".into(),
        ));
    }
    let mut out = Vec::with_capacity(max_components);
    let mut acc = 0.0;
    for n in 0..max_components {
        acc += values.get(n).copied().unwrap_or(0.0);
        out.push((acc / total).min(1.0));
    }
    Ok(out)
}
