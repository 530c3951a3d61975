//! The points a character stands on: each fixed to a joint, on the ground during its learned
//! contact phases.

use nalgebra::Vector3;

/// The most contact points a model may be built with (its support masks are bytes).
pub(crate) const MAX_POINTS: usize = 8;

/// A point a character can stand on.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPointInfo {
    /// Which foot (0 left, 1 right).
    pub foot: usize,
    /// `heel`, `toe` or `toe_end`.
    pub name: String,
    /// The joint it is fixed to.
    pub joint: usize,
    /// Its position in that joint's frame, model units.
    pub offset: Vector3<f64>,
    /// When it is on the ground, `[start, end]` phases in cycles.
    pub contact: Vec<[f64; 2]>,
}

/// The most contact points a model a crowd plays may have (three per foot: the stages keep
/// them in a fixed-size buffer); no more than a model may be built with.
pub const MAX_CONTACT_POINTS: usize = 6;
const _: () = assert!(MAX_CONTACT_POINTS <= MAX_POINTS);
