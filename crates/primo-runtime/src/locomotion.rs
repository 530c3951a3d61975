//! Locomotion: where a character stands and which way it faces.
//!
//! Each frame the pose gives every contact point's position relative to the pelvis
//! (heading excluded). The character's state is its pelvis position on the ground, its
//! heading and its supporting point with that point's anchor in the world:
//!
//! 1. **Pin.** The supporting point chosen last frame stays where it was: the pelvis is
//!    placed at `anchor - R(heading) rel`. This frame's motion is therefore carried by the
//!    point that was on the ground, also on the frame where the support changes (so the
//!    root moves every frame). A heading change pivots the body about that point.
//!    Without a supporting point (the flight of a run) the pelvis moves along the heading at
//!    the clip's ground speed times the cadence.
//! 2. **Height.** With a supporting point at this phase, the pelvis is placed so that point
//!    is at height 0; in flight it follows the model's gait height table. A point of a foot
//!    on the ground that would sink below -0.4 cm lifts the body (so none goes below -0.5 cm,
//!    even as written with rounded decimals); a foot off the ground that reaches too low is
//!    lifted by bending its leg ([`crate::footik`]).
//! 3. **Hand-over.** The lowest point of the feet on the ground at this phase (the model's
//!    gait table says which feet) becomes the support: heel strike, flat foot, toe off, the
//!    other foot. When it changes, its anchor is where it is now, so the hand-over moves
//!    nothing.
//!
//! A step of the stride is what the legs do relative to the pelvis, so the speed follows the
//! cadence: at `c` times the learned frequency the character walks `c` times as fast with the
//! same stride.

use crate::build::{CharacterModel, GAIT_BINS};
use nalgebra::Vector3;

/// One character's place in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Locomotion {
    /// Pelvis position on the ground plane `(x, z)`, model units.
    pub root_xz: [f64; 2],
    /// Heading about +Y, radians (0: the model's own forward, +Z).
    pub heading_rad: f64,
    /// `(sin, cos)` of the heading, kept with it.
    heading_sin_cos: (f64, f64),
    /// The supporting contact point (index into [`CharacterModel::contact_points`]), if any.
    pub support: Option<usize>,
    /// Where the supporting point is held, `(x, z)`.
    pub anchor_xz: [f64; 2],
}

impl Locomotion {
    /// A character standing at `root_xz`, facing `heading_rad`, not yet supported.
    pub fn new(root_xz: [f64; 2], heading_rad: f64) -> Locomotion {
        Locomotion {
            root_xz,
            heading_rad,
            heading_sin_cos: heading_rad.sin_cos(),
            support: None,
            anchor_xz: root_xz,
        }
    }

    /// Turn to `heading_rad` (wrapped into `[0, 2 pi)`).
    #[inline]
    pub fn set_heading(&mut self, heading_rad: f64) {
        if heading_rad != self.heading_rad {
            self.heading_rad = heading_rad.rem_euclid(std::f64::consts::TAU);
            self.heading_sin_cos = self.heading_rad.sin_cos();
        }
    }
}

/// `v` rotated by `heading` about +Y (the x and z components).
#[inline]
pub(crate) fn rotate_xz(cos_h: f64, sin_h: f64, x: f64, z: f64) -> [f64; 2] {
    [cos_h * x + sin_h * z, -sin_h * x + cos_h * z]
}

/// How far below the ground a foot point may reach before it lifts the body (0.4 cm in the
/// model's unit).
pub(crate) fn sink_margin(model: &CharacterModel) -> f64 {
    0.004 / model.unit.metres_per_unit()
}

/// Place one character for this frame (module docs): `rel` holds the contact points'
/// positions relative to the pelvis (3 values each), `phase_cycles` the phase in `[0, 1)`,
/// `flight_step` the ground distance to cover without support this frame. Returns the pelvis
/// position.
#[inline]
pub(crate) fn place(
    model: &CharacterModel,
    loco: &mut Locomotion,
    rel: &[f64],
    phase_cycles: f64,
    flight_step: f64,
    margin: f64,
    mask: u8,
) -> Vector3<f64> {
    let (sin_h, cos_h) = loco.heading_sin_cos;
    let point = |k: usize| [rel[3 * k], rel[3 * k + 1], rel[3 * k + 2]];
    // 1. Pin last frame's support (or fly).
    match loco.support {
        Some(k) => {
            let p = point(k);
            let w = rotate_xz(cos_h, sin_h, p[0], p[2]);
            loco.root_xz = [loco.anchor_xz[0] - w[0], loco.anchor_xz[1] - w[1]];
        }
        None => {
            loco.root_xz[0] += flight_step * sin_h;
            loco.root_xz[1] += flight_step * cos_h;
        }
    }
    // 2. Height: on the lowest point of the feet on the ground now, as this pose puts them.
    let f = phase_cycles * GAIT_BINS as f64;
    let bin = (f as usize).min(GAIT_BINS - 1);
    let now = (0..model.points.len())
        .filter(|&k| mask & (1 << k) != 0)
        .min_by(|&a, &b| rel[3 * a + 1].total_cmp(&rel[3 * b + 1]));
    let mut y = match now {
        Some(k) => -point(k)[1],
        None => {
            let a = f - bin as f64;
            let next = if bin + 1 == GAIT_BINS { 0 } else { bin + 1 };
            model.pelvis_height[bin] * (1.0 - a) + model.pelvis_height[next] * a
        }
    };
    // Feet on the ground never sink (feet off it are lifted by the clearance job instead); in
    // flight, no foot does.
    let sinkable = if mask == 0 { u8::MAX } else { mask };
    let lowest = (0..model.points.len())
        .filter(|&k| sinkable & (1 << k) != 0)
        .map(|k| rel[3 * k + 1])
        .fold(f64::INFINITY, f64::min);
    if lowest.is_finite() && y + lowest < -margin {
        y = -lowest - margin;
    }
    // 3. Hand-over.
    if now != loco.support {
        if let Some(k) = now {
            let p = point(k);
            let w = rotate_xz(cos_h, sin_h, p[0], p[2]);
            loco.anchor_xz = [loco.root_xz[0] + w[0], loco.root_xz[1] + w[1]];
        }
        loco.support = now;
    }
    Vector3::new(loco.root_xz[0], y, loco.root_xz[1])
}

/// Turn `heading` towards `target` by at most `max_step` radians (the shorter way round).
#[inline]
pub(crate) fn turn_towards(heading: f64, target: f64, max_step: f64) -> f64 {
    let d = (target - heading + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    heading + d.clamp(-max_step, max_step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turning_takes_the_short_way_and_is_bounded() {
        assert!((turn_towards(0.0, 0.1, 1.0) - 0.1).abs() < 1e-12);
        assert!((turn_towards(0.0, 3.0, 0.5) - 0.5).abs() < 1e-12);
        // From just below pi to just above -pi: a small step across the seam.
        let h = turn_towards(3.1, -3.1, 1.0);
        assert!(
            (h - (3.1 + (std::f64::consts::TAU - 6.2))).abs() < 1e-9,
            "{h}"
        );
    }

    #[test]
    fn rotation_about_y_matches_the_heading_convention() {
        // Heading 90 degrees turns +Z (forward) into +X.
        let (s, c) = std::f64::consts::FRAC_PI_2.sin_cos();
        let w = rotate_xz(c, s, 0.0, 1.0);
        assert!((w[0] - 1.0).abs() < 1e-12 && w[1].abs() < 1e-12);
    }
}
