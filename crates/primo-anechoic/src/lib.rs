//! # primo-anechoic
//!
//! Anechoic blind source separation (Omlor & Giese, NIPS 2006; JMLR 12, 2011) of joint-angle
//! curves, the period and whole-cycle span detection that precede it, and a PCA baseline.
//!
//! Joint-angle trajectories are approximated by few sources with a weight *and a time delay*
//! per channel and source:
//!
//! ```text
//! x_i(t) = m_i + sum_j w_ij s_j(t - tau_ij)
//! ```
//!
//! Because each joint may see each source with its own delay, three anechoic sources explain
//! about as much of a gait as five or six principal components. See [`fit`](AnechoicParams::fit)
//! for the algorithm (module `fit`'s documentation gives the maths).
//!
//! ```
//! use ndarray::Array2;
//! use primo_anechoic::AnechoicParams;
//! // Two channels that are the same sine, one delayed by 5 frames.
//! let x = Array2::from_shape_fn((100, 2), |(t, c)| {
//!     (std::f64::consts::TAU * (t as f64 - 5.0 * c as f64) / 50.0).sin()
//! });
//! let model = AnechoicParams::new(1).fit(x.view(), 0.01).unwrap();
//! assert!(model.vaf() > 0.999);
//! ```
//!
//! Training side only: this crate is not linked by the runtime.
#![warn(missing_docs)]

mod alternate;
mod error;
mod fit;
mod init;
mod joint;
mod model;
mod params;
mod pca;
mod period;
mod problem;
mod shared;
mod starts;

pub use error::{AnechoicError, FRAME_TIME_RANGE_SECS, NO_PERIOD_ADVICE, check_frame_time};
pub use model::AnechoicModel;
pub use params::{AnechoicParams, Init, Mode, StopReason};
pub use pca::pca_vaf;
pub use period::{
    CycleSpan, Period, PeriodCandidate, PeriodParams, autocorrelation, detect_period,
    detect_period_where, regular_span, regular_span_where,
};
pub use shared::{AutoSources, SharedFit, fit_with_given_sources};
