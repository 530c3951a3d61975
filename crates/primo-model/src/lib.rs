//! # primo-model
//!
//! The model file a training run writes and a runtime loads, and the fast evaluation of the
//! primitive it describes. No training code: apps link this crate (and primo-bvh for the
//! skeleton) only.
//!
//! A primitive maps the state `z = (x, y)` of an Andronov-Hopf oscillator (limit cycle: the
//! unit circle, phase `phi` with `z = (cos phi, sin phi)`, `phi = 0` at the start of the
//! training span, advancing at `omega` rad/s) to joint angles:
//!
//! ```text
//! s_j(z)   = sum_k c_jk exp(-|z - v_jk|^2 / eps_j) + b_j          (Gaussian-kernel SVR)
//! xi_i(z)  = m_i + sum_j w_ij s_j(R(-omega tau_ij) z)             (anechoic mixture)
//! ```
//!
//! Delays are applied by rotating the state back by `omega * tau_ij` before evaluating the
//! source, which keeps them right off the limit cycle too. The file format is documented in
//! `docs/model-format.md`; [`ModelFile`] is the saved form, [`Primitive`] the validated,
//! evaluation-ready form.
#![warn(missing_docs)]

mod file;
mod primitive;
mod set;

pub use file::{
    ChannelData, ClipInfo, ContactPoint, FORMAT_NAME, FORMAT_VERSION, FORMAT_VERSION_GESTURE,
    FORMAT_VERSION_ONCE, FORMAT_VERSION_ORDERS, FORMAT_VERSION_ROOT, FORMAT_VERSION_STYLES,
    FootData, JointData, KERNEL_EPS_RANGE, MAX_COEFFICIENT, MAX_DELAY_PERIODS, MAX_FILE_BYTES,
    MAX_JOINTS, MAX_KERNEL_TERMS, MAX_LENGTH, MAX_MEAN_RAD, MAX_SAMPLES, MAX_SOURCES, MAX_STYLES,
    MAX_SUPPORT_VECTOR, MAX_SUPPORT_VECTORS, MAX_WEIGHT, Metrics, ModelError, ModelFile,
    MotionKind, PERIOD_RANGE_SECS, RootMotion, SkeletonData, SourceSvr, StyleChannel, StyleData,
    has_root_tracks,
};
pub use primitive::{CircleCache, KERNEL_CUTOFF, Primitive};
pub use set::{
    Behaviour, CharacterSet, Document, FORMAT_VERSION_SET, MAX_BEHAVIOUR_NAME, MAX_BEHAVIOURS,
    SET_KIND, check_name, same_skeleton,
};
