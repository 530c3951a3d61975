//! Locomotion: where a character stands and which way it faces.
//!
//! The character's place is its pelvis position on the ground, its heading with its turn
//! rate, and the lock state of its two feet. Each frame three jobs move it:
//!
//! 1. **Heading** ([`crate::heading`]): a critically damped second-order system turns the
//!    heading towards the desired one (navigation, an app) with bounded turn rate and turn
//!    acceleration; an unsteered character keeps its heading (or turns as its clip did, for
//!    a primitive trained with `--keep-turn`).
//! 2. **Root** (`crate::root`): the pelvis moves over the ground by the learned root motion
//!    of the phase step (the actor's stride and sway in the heading frame, turned by the
//!    heading) and stands at the learned height for its phase.
//! 3. **Feet** ([`crate::footlock`]): a foot on the ground is held where it landed and the
//!    leg reaches it by inverse kinematics; a foot in the air follows the pose, blended back
//!    from its last correction, and clears the floor.
//!
//! The stride is what the phase advances, so the speed follows the cadence: at `c` times the
//! learned frequency the character walks `c` times as fast with the same stride.

use crate::footlock::FootLock;

/// One character's place in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Locomotion {
    /// Pelvis position on the ground plane `(x, z)`, model units.
    pub root_xz: [f64; 2],
    /// Heading about +Y, radians (0: the model's own forward, +Z).
    pub heading_rad: f64,
    /// The heading's rate of change, rad/s (a state of the heading dynamics).
    pub turn_rate_rad_per_sec: f64,
    /// `(sin, cos)` of the heading, kept with it.
    pub(crate) heading_sin_cos: (f64, f64),
    /// The feet (left, right): held or free, and their corrections.
    pub feet: [FootLock; 2],
    /// How far the pelvis is lowered below its learned height so held feet stay in reach.
    pub pelvis_drop: f64,
    /// The ramp whose smoothstep is the gait level ([`Locomotion::gait`]).
    pub(crate) gait_ramp: f64,
    /// Where the standing sway starts (the phase when the gait left its full level; `None`
    /// while walking).
    pub(crate) sway_phase_rad: Option<f64>,
}

impl Locomotion {
    /// A character standing at `root_xz`, facing `heading_rad`, not turning, feet free.
    pub fn new(root_xz: [f64; 2], heading_rad: f64) -> Locomotion {
        Locomotion {
            root_xz,
            heading_rad,
            turn_rate_rad_per_sec: 0.0,
            heading_sin_cos: heading_rad.sin_cos(),
            feet: [FootLock::default(); 2],
            pelvis_drop: 0.0,
            gait_ramp: 1.0,
            sway_phase_rad: None,
        }
    }

    /// The gait level: 1 walks as the primitive plays, 0 stands ([`crate::stand`]).
    #[inline]
    pub fn gait(&self) -> f64 {
        crate::stand::gait_level(self.gait_ramp)
    }

    /// Whether the character stands (gait level 0).
    pub fn is_standing(&self) -> bool {
        self.gait_ramp == 0.0
    }

    /// Turn to `heading_rad` at once (wrapped into `[0, 2 pi)`); the turn rate is kept.
    #[inline]
    pub fn set_heading(&mut self, heading_rad: f64) {
        if heading_rad != self.heading_rad {
            self.heading_rad = heading_rad.rem_euclid(std::f64::consts::TAU);
            self.heading_sin_cos = self.heading_rad.sin_cos();
        }
    }
}
