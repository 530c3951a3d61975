//! # primo-runtime
//!
//! What a game or another app links: load model files, create a [`Crowd`] of characters on a
//! coupling graph, [`Crowd::step`] it every frame, read each character's [`Pose`].
//!
//! * Dynamics: one Andronov-Hopf oscillator per character (primo-dynamics), coupled over the
//!   graph, with optional leaders and an event timeline.
//! * Poses: each rotation channel's angle is baked onto a polar grid of the oscillator state,
//!   `(r, phi)`. A delay is a rotation of the state, so `m_i + sum_j w_ij s_j(R(-omega tau_ij) z)`
//!   depends on `(r, phi)` alone and one bilinear lookup per channel gives the delayed mixture
//!   exactly as the primitive defines it, on and off the limit cycle (`r` is clamped to the
//!   grid, `[0.5, 1.5]` in 21 rows by 512 phases, and angles to the training range plus a margin).
//! * Root motion: the feet's positions relative to the pelvis are baked with the angles; the
//!   stance foot (the one whose learned contact phase is active; the lower one
//!   with hysteresis otherwise) is anchored in the world and the root translates so that it does
//!   not slide; the character's heading rotates the whole body about the vertical.
//!
//! * Poses: [`Pose::rotations_rad`] holds every rotation channel of the skeleton (radians, BVH
//!   row order, each joint's channels in its Euler order) and the root position; quaternions,
//!   world transforms and whole BVH rows are computed on request.
//! * Threads: with the `parallel` feature, [`Crowd::set_parallel`] splits the oscillators' RK4
//!   stages and the poses between cores; results are bit-identical to one thread.
//!
//! Per-frame work allocates nothing: every buffer is sized when the crowd is built.
#![warn(missing_docs)]

mod baked;
mod crowd;

pub use baked::{BakedPrimitive, table_bytes};
pub use crowd::{Crowd, CrowdParams, Formation, MAX_EXTENT, Pose, RuntimeError};

/// The README's examples, compiled as doc tests so that they stay true.
#[doc = include_str!("../../../README.md")]
#[doc(hidden)]
pub struct ReadmeExamples;
