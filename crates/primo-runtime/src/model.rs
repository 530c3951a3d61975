//! The immutable runtime form of a model, [`CharacterModel`]: its tables, skeleton layout,
//! gait, root track, legs, standing pose and output layout. [`crate::build`] makes it once
//! from a model file; the per-frame jobs (`pose`, `footik`, `footlock`, `stand`, the
//! crowd's stages) read it and never change it. This module holds the data and its
//! accessors only, so every job can read a model without reaching up to the builder.

use crate::baked::{BakedPrimitive, CellGrid};
pub use crate::contact::ContactPointInfo;
use crate::legfk::LegFk;
use crate::root::{GAIT_BINS, RootTrack};
use nalgebra::Vector3;
use primo_bvh::{EulerOrder, Joint, LengthUnit, PortableLayout, Skeleton};
use primo_model::Primitive;
use std::f64::consts::TAU;
use std::ops::Range;

/// A model ready to play: tables, skeleton layout, gait and output layout (module docs).
#[derive(Debug, Clone)]
pub struct CharacterModel {
    pub(crate) baked: BakedPrimitive,
    pub(crate) joints: Vec<Joint>,
    /// Per joint: its rotation channels' range in `Pose::rotations_rad`.
    pub(crate) rotation_range: Vec<Range<usize>>,
    /// Per rotation channel: its index in the model's BVH row.
    pub(crate) row_of_rotation: Vec<usize>,
    /// Per BVH row index: its rotation channel (`u32::MAX` for position channels).
    pub(crate) slot_of_row: Vec<u32>,
    /// Per joint: its translation from the parent (offset, or its static position channels).
    pub(crate) parent_from_joint_translation: Vec<Vector3<f64>>,
    /// The static BVH row (offsets in position channels, means in rotation channels).
    pub(crate) base_row: Vec<f64>,
    pub(crate) pelvis: usize,
    pub(crate) pelvis_order: Option<EulerOrder>,
    pub(crate) points: Vec<ContactPointInfo>,
    /// Per phase bin: which contact points may support the body (bit `k`: point `k`'s foot is
    /// on the ground); 0 in flight.
    pub(crate) support: Vec<u8>,
    pub(crate) forward_speed_per_sec: f64,
    pub(crate) heading_rate_rad_per_cycle: f64,
    pub(crate) omega_rad_per_sec: f64,
    pub(crate) output: PortableLayout,
    /// Whether the bind skeleton has moving position channels below its root, so the output
    /// jobs go through the BVH row ([`crate::bind`]); decided once, when the model is built.
    pub(crate) bind_by_row: bool,
    pub(crate) unit: LengthUnit,
    /// The legs the foot clearance job bends.
    pub(crate) legs: Vec<Leg>,
    /// Per leg, the pelvis-relative transforms of the hip's parent, hip, knee and ankle as
    /// the table's pose puts them ([`crate::footik::LEG_TABLE_WIDTH`] values per leg), baked
    /// on the oscillator's grid: the foot lock reads them instead of walking the chain by
    /// forward kinematics every frame. `None` when a leg's chain is longer than 16 joints.
    pub(crate) leg_table: Option<CellGrid>,
    /// Per contact point: the joints from the pelvis down to its joint.
    pub(crate) point_chains: Vec<Vec<usize>>,
    /// The contact points' forward kinematics from a pose (a blend of styles).
    pub(crate) leg_fk: LegFk,
    /// Ground distance the pelvis covers per cycle: the learned stride (format version 3),
    /// else the one the pinned supporting points give.
    pub(crate) stride_per_cycle: f64,
    /// The learned root motion, baked per phase bin ([`crate::root`]).
    pub(crate) root: RootTrack,
    /// Styles 1.. of a format-version-2 model (style 0 is this one); empty for one style.
    pub(crate) styles: Vec<CharacterModel>,
    /// Every style's name (one for a model of one style).
    pub(crate) style_names: Vec<String>,
    /// Per pair of styles `k < l` ([`pair_index`]): the second-order correction of the
    /// weighted sum of their contact points (module docs of `style`); empty for one style,
    /// more than [`MAX_PAIR_STYLES`] styles, or legs that cannot be walked.
    pub(crate) pair_points: Vec<CellGrid>,
    /// The standing pose ([`crate::stand`]).
    pub(crate) stand: StandPose,
    /// The widest sweep of the body about the pelvis over the cycle, model units
    /// ([`CharacterModel::body_radius`]).
    pub(crate) body_radius: f64,
}

/// Most styles a model may have for its blends to use pair corrections of their contact
/// points (`K (K - 1) / 2` tables of the points; 28 at most, about 22 MB for six points);
/// a model with more walks the legs of every blend.
pub const MAX_PAIR_STYLES: usize = 8;

/// The slot of the pair of styles `k < l` among `count` styles.
#[inline]
pub(crate) fn pair_index(k: usize, l: usize, count: usize) -> usize {
    debug_assert!(k < l && l < count);
    k * count - k * (k + 1) / 2 + (l - k - 1)
}

impl CharacterModel {
    /// The widest sweep of the body over the ground about the pelvis over the gait cycle:
    /// the largest horizontal distance of any joint (or end site) from the pelvis, over 64
    /// phases of the limit cycle, model units. A run's is wider than a walk's (its feet and
    /// hands reach further forward and back). The navigation's avoidance radius of a
    /// character is at least this.
    pub fn body_radius(&self) -> f64 {
        self.styles
            .iter()
            .map(|s| s.body_radius)
            .fold(self.body_radius, f64::max)
    }

    /// Which contact points may support the body at `phase_cycles` (bit `k` for point `k`).
    #[inline]
    pub(crate) fn support_mask(&self, phase_cycles: f64) -> u8 {
        self.support[((phase_cycles * GAIT_BINS as f64) as usize).min(GAIT_BINS - 1)]
    }

    /// Number of styles (1 for a model of one style).
    pub fn style_count(&self) -> usize {
        1 + self.styles.len()
    }

    /// The styles' names, in the model file's order.
    pub fn style_names(&self) -> &[String] {
        &self.style_names
    }

    /// Style `k`'s runtime form (style 0 is this model itself); `None` past the last.
    pub fn style(&self, k: usize) -> Option<&CharacterModel> {
        if k == 0 {
            Some(self)
        } else {
            self.styles.get(k - 1)
        }
    }

    /// The primitive it plays.
    pub fn primitive(&self) -> &Primitive {
        &self.baked.primitive
    }

    /// The model's skeleton (the joints its rotation channels belong to).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The bind skeleton every output of this model is expressed on ([`crate::bind`]): the
    /// model's joints in the portable layout (position channels on the root only, root
    /// OFFSET 0, every other joint's bind transform its OFFSET).
    pub fn bind_skeleton(&self) -> &Skeleton {
        self.output.skeleton()
    }

    /// The pelvis: the joint the root motion moves, an index into the bind skeleton
    /// ([`CharacterModel::bind_skeleton`]; the same index in the model's own joints).
    pub fn pelvis_joint(&self) -> usize {
        self.pelvis
    }

    /// The model's length unit.
    pub fn unit(&self) -> LengthUnit {
        self.unit
    }

    /// The points it stands on.
    pub fn contact_points(&self) -> &[ContactPointInfo] {
        &self.points
    }

    /// Number of rotation channels in a pose.
    pub fn rotation_channels(&self) -> usize {
        self.row_of_rotation.len()
    }

    /// The learned eigenfrequency, rad/s.
    pub fn omega_rad_per_sec(&self) -> f64 {
        self.omega_rad_per_sec
    }

    /// Ground distance per cycle (model units): the learned stride (format version 3), or
    /// for older files the one the pinned supporting points give. The pelvis covers this
    /// per cycle at any cadence.
    pub fn stride_per_cycle(&self) -> f64 {
        self.stride_per_cycle
    }

    /// Ground speed at the learned frequency: the stride per cycle times cycles per second
    /// (model units per second).
    pub fn ground_speed_per_sec(&self) -> f64 {
        self.stride_per_cycle * self.omega_rad_per_sec / TAU
    }

    /// The ground speed the clip had (model units per second).
    pub fn clip_speed_per_sec(&self) -> f64 {
        self.forward_speed_per_sec
    }
}

/// A leg the clearance job can bend: the foot, and the joints from the pelvis down to its
/// ankle (pelvis first).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Leg {
    pub foot: usize,
    pub chain: Vec<usize>,
    /// The knee's hinge in the thigh's frame (the hip joint's): the axis about which the
    /// shin turns away from the thigh's line as the knee bends, from the pose over the cycle
    /// where the knee bends most. A near-straight knee has no plane of its own to bend in
    /// (the thigh and shin are almost parallel), so the hinge comes from the model.
    pub knee_axis: Vector3<f64>,
    /// The Euler orders of the hip, knee and ankle (looked up once: the IK writes them every
    /// frame).
    pub orders: [primo_bvh::EulerOrder; 3],
}

/// A model's standing pose ([`crate::stand`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StandPose {
    /// Every rotation channel, radians (pose order).
    pub rotations_rad: Vec<f64>,
    /// The contact points relative to the pelvis (3 values each), as the pose puts them.
    pub rel: Vec<f64>,
    /// The pelvis height that puts the lowest contact point on the floor, model units.
    pub height: f64,
}

/// A model file of the repository (`data/`, `tests/golden/`) in its runtime form, for tests.
#[cfg(test)]
pub(crate) fn repository_model(relative: &str) -> CharacterModel {
    let path = format!("{}/../../{relative}", env!("CARGO_MANIFEST_DIR"));
    CharacterModel::new(Primitive::read(&path).unwrap()).unwrap()
}

/// A model file of the repository made into a move played once over 0.6 of its circle (a
/// format-version-5 model whose root steps 5 units forward over the move), for tests.
#[cfg(test)]
pub(crate) fn repository_move(relative: &str) -> CharacterModel {
    let gait = repository_model(relative);
    let mut file = gait.primitive().file.clone();
    file.format_version = primo_model::FORMAT_VERSION_ONCE;
    file.kind = primo_model::MotionKind::Once;
    file.duration_secs = Some(0.6 * file.period_secs);
    let n = file.root_motion.bob.len();
    file.root_motion.stride_per_cycle = Some([0.0, 5.0]);
    file.root_motion.ground_sway = vec![[0.0, 0.0]; n];
    CharacterModel::new(Primitive::new(file).unwrap()).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_slots_cover_every_pair_once() {
        for count in 2..=MAX_PAIR_STYLES {
            let mut seen = vec![false; count * (count - 1) / 2];
            for k in 0..count {
                for l in k + 1..count {
                    let i = pair_index(k, l, count);
                    assert!(!seen[i], "{count}: ({k}, {l}) twice");
                    seen[i] = true;
                }
            }
            assert!(seen.iter().all(|s| *s), "{count}");
        }
    }
}
