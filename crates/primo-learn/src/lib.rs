//! # primo-learn
//!
//! Turns a motion-capture clip into a movement primitive a Hopf oscillator can drive:
//!
//! 1. Rotation curves (radians, unwrapped) of the clip, after dropping a converter's T-pose
//!    first frame (detected: frame 0 far from frame 1 compared with every other step) and
//!    converting Z-up clips to Y-up.
//! 2. The period and the longest span of whole cycles (primo-anechoic), or the span given;
//!    every cycle resampled to `samples_per_cycle` samples and averaged into a mean cycle.
//! 3. Anechoic sources of the mean cycle (periodic mode).
//! 4. One epsilon-SVR per source with a Gaussian kernel (linfa-svm, shrinking off), trained on
//!    oscillator states `r (cos phi, sin phi)` with `r` in {0.8, 1.0, 1.2} so the map stays
//!    sensible off the limit cycle; kernel width, C and epsilon by a seeded grid search that
//!    holds out every fourth phase.
//! 5. Root motion from the pelvis (mean ground speed, vertical bob over the cycle) and the feet
//!    (by name and geometry) with their ground-contact phases.
//!
//! Metrics compare one re-synthesised cycle, phase-aligned, with every cycle of the span.
#![warn(missing_docs)]

mod train;

pub use train::{LearnError, TrainParams, TrainReport, has_tpose_first_frame, train};
