//! # primo-bvh
//!
//! Reading, writing and evaluating BVH motion-capture files.
//!
//! * [`parse`] / [`read_file`]: a strict-but-tolerant reader for real files (any skeleton,
//!   any channel order per joint, CRLF or mixed line endings, tabs, exponent numbers, wrapped
//!   motion rows). Errors name the line and column; nothing panics and allocation is bounded
//!   by the input size. Tolerated oddities (frame-count mismatch) land in [`Bvh::warnings`].
//! * [`write_string`] / [`write_file`]: LF, tab-indented BVH that three.js and Blender read,
//!   keeping every joint's channel order; 6 decimals by default.
//! * Kinematics: [`Bvh::world_from_joint`] (forward kinematics with nalgebra isometries),
//!   [`Bvh::rotation_curves`] (continuous joint angles in radians for signal processing),
//!   up-axis detection and conversion, scaling, and re-expression in another Euler order.
//!
//! Angles are degrees in the file and radians in every API that returns curves.
#![warn(missing_docs)]

mod channel;
mod error;
mod kinematics;
mod parse;
pub mod portable;
mod skeleton;
mod transform;
mod write;

pub use channel::{Axis, Channel, EulerOrder, channel_rotation};
pub use error::BvhError;
pub use kinematics::{
    CurveChannel, JointCurves, parent_from_joint, parent_from_joint_with, write_joint_channels,
};
pub use parse::{MAX_DEPTH, MAX_FILE_BYTES, parse, read_capped, read_file};
pub use portable::{PortableLayout, is_portable};
pub use skeleton::{Bvh, Joint, LengthUnit, Motion, Skeleton, UpAxis};
pub use transform::{gimbal_free_orders, gimbal_margins};
pub use write::{
    WriteOptions, check_writable, header_string, joint_name_problem, owner_alive, push_row,
    temp_name, write_atomic, write_file, write_string,
};
