//! # primo-learn
//!
//! Turns a motion-capture clip into a movement primitive a Hopf oscillator can drive. Each
//! stage is a module of its own:
//!
//! 1. [`clip`]: one preparation for every analysis: a converter's T-pose first frame dropped,
//!    Z-up clips converted to Y-up (the up axis from the legs), the heading (the pelvis's
//!    smoothed yaw) taken out of the joints and kept as root motion, unwrapped rotation
//!    curves in radians, the moving channels.
//! 2. [`cycles`]: the period and the most regular span of whole cycles (primo-anechoic's
//!    [`detect_period`](primo_anechoic::detect_period): candidates from the summed
//!    autocorrelation, each scored by how well its own mean cycle explains its cycles,
//!    leave-one-out), then time normalisation: the cycle boundaries move, contiguous and in
//!    order, each cycle's length within `max_cycle_stretch` of the period, to fit the mean
//!    cycle; the fit never falls below the plain fixed-length cut.
//! 3. [`sources`]: anechoic sources of the mean cycle (periodic mode), then one epsilon-SVR
//!    per source with a Gaussian kernel (linfa-svm, shrinking off), trained on oscillator
//!    states `r (cos phi, sin phi)` with `r` in {0.8, 1.0, 1.2} so the map stays sensible off
//!    the limit cycle; kernel width, C and epsilon by a grid search that holds out every
//!    fourth phase.
//! 4. [`locomotion`]: root motion from the pelvis (ground speed along +Z, vertical bob, heading
//!    rate) and the feet (by name and geometry) with their ground-contact phases.
//! 5. [`styles`]: several clips of one skeleton (styles of one movement) with shared sources
//!    and per-style means, weights, delays, period, root motion and contact phases (a
//!    format-version-2 model), each compared with its own separate training.
//! 6. [`compare`](mod@compare): simulated clips judged against their source in the world frame (travel
//!    speed, flight, backwards steps, jerk, heading drift, foot slide, the floor, closest
//!    approach), what `primo compare` prints.
//! 7. [`once`]: moves played once from rest to rest (a bow, a kick): the move's span, its
//!    sources by the anechoic fit in non-periodic (linear) mode, learned on the circle the
//!    fit pads them to, and played as an arc of that limit cycle (a format-version-5 model).
//! 8. [`gesture`]: gestures that enter, loop and leave (a wave), and [`any`]: a clip learned
//!    as whatever it is (gait, then gesture, then once), as `primo train` and each behaviour
//!    of a character set do.
//! 9. [`metrics`]: VAF of the re-synthesised primitive against every time-normalised cycle,
//!    and the quality gate ([`TrainParams::min_vaf`]): below it, no model is made.
#![warn(missing_docs)]

pub mod any;
pub mod clip;
pub mod compare;
pub mod cycles;
mod error;
pub mod explain;
pub mod gesture;
mod hyperparams;
pub mod locomotion;
pub mod metrics;
pub mod once;
pub mod report;
pub mod sources;
pub mod styles;
pub mod svr;
mod train;

pub use any::{KindChoice, Learned, has_no_period, train_any};
pub use clip::{
    Clip, ClipParams, GIMBAL_MARGIN_RAD, JointOrders, WorldMotion, has_tpose_first_frame,
    world_motion,
};
pub use compare::{CompareParams, Comparison, FileComparison, MotionFigures, compare};
pub use cycles::{Cycles, FrameSpan, LocatedSpan, frame_span, locate_span};
pub use error::{GATE_ADVICE, LearnError};
pub use explain::{Explanation, FIT_MIN_BLEND_VAF, FIT_MIN_VAF, explain};
pub use gesture::{GestureReport, train_gesture};
pub use hyperparams::TrainParams;
pub use once::train_once;
pub use report::ClipFigures;
pub use styles::{
    SourceCount, StyleReport, StylesReport, check_same_skeleton, style_from_file_name,
    style_names_from_file_names, train_styles,
};
pub use train::{TrainReport, prepare_and_locate, prepare_and_locate_with, train};
