//! Heading dynamics: a character turns like a body with inertia, never by a jump.
//!
//! The heading `h` is a state of its own with its turn rate `v = dh/dt`, driven by the
//! desired heading `h*` (navigation, an app) through a critically damped second-order
//! system with natural frequency `w` whose error is saturated:
//!
//! ```text
//! dh/dt = v
//! dv/dt = w^2 sat(e) - 2 w v,      e = wrap(h* - h) in (-pi, pi],  sat(e) = clamp(e, -E, E)
//! E = 2 v_max / w
//! ```
//!
//! **Bounds.** In a long saturated turn `v` tends to `w E / 2 = v_max` and never exceeds it
//! (from `|v| <= v_max`, `dv/dt` points inwards at `|v| = v_max`); the turn acceleration is at
//! most `w^2 E + 2 w v_max = 4 w v_max`. A desired heading that flips from frame to frame is
//! filtered twice over (the system is a second-order low-pass with cut-off `w`), so the
//! turn rate cannot chatter.
//!
//! **Contraction.** Where the error is not saturated (`|e| < E`) the system is linear: two
//! characters' differences `x = (dh, dv)` under the same command obey `dx/dt = A x` with
//! `A = [[0, 1], [-w^2, -2 w]]`, whose eigenvalue `-w` is double (critical damping: no
//! overshoot). `A` is not contracting in the identity metric, but in the coordinates
//! `y = Theta x`, `Theta = [[a w, 0], [w, 1]]` (`y1 = a w dh`, `y2 = dv + w dh`), it is
//! `Theta A Theta^-1 = [[-w, a w], [0, -w]]`, whose symmetric part has largest eigenvalue
//! `-w (1 - a / 2)`. With `a = 1/2` ([`contraction_rate`]): any two headings driven by the
//! same command converge at least as `exp(-3 w t / 4)` in the metric `M = Theta^T Theta`,
//! whose condition number [`metric_condition`] gives. Saturated, the error decreases
//! monotonically at the bounded rate until it enters the linear region, so every turn ends
//! in the contracting regime.
//!
//! [`HeadingParams`] holds `w` and `v_max`; `step` advances one character by one frame
//! (semi-implicit Euler in sub-steps of at most 1/120 s, stable for `w dt < 1`).

use crate::error::{RuntimeError, param};

/// The heading dynamics' parameters (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingParams {
    /// Natural frequency `w`, rad/s: how quickly a turn settles (about `4.7 / w` seconds to
    /// within 5 % of a small step).
    pub natural_freq_rad_per_sec: f64,
    /// The fastest turn, rad/s.
    pub max_turn_rate_rad_per_sec: f64,
}

/// Default natural frequency of the heading dynamics, rad/s: a small turn settles (to within
/// 5 %) in about 0.8 s, a quarter turn at 90 deg/s in about 1.2 s; a steady turn lags by
/// `2 / w` = 0.33 s. Slower (2.5 and 4 rad/s were tried) and walkers in the `circle` and
/// `follow-path` scenarios turned too late to keep apart and to keep their slots.
pub const DEFAULT_HEADING_FREQ_RAD_PER_SEC: f64 = 6.0;

impl HeadingParams {
    /// Check the parameters: both finite and > 0.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        for (name, v) in [
            ("natural_freq_rad_per_sec", self.natural_freq_rad_per_sec),
            ("max_turn_rate_rad_per_sec", self.max_turn_rate_rad_per_sec),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1e3) {
                return Err(param(
                    name,
                    format!("must be finite, > 0 and <= 1000, got {v}"),
                ));
            }
        }
        Ok(())
    }

    /// The saturation of the error, radians (`E = 2 v_max / w`).
    pub fn error_bound_rad(&self) -> f64 {
        2.0 * self.max_turn_rate_rad_per_sec / self.natural_freq_rad_per_sec
    }

    /// The largest turn acceleration, rad/s^2 (`4 w v_max`).
    pub fn max_turn_accel_rad_per_sec2(&self) -> f64 {
        4.0 * self.natural_freq_rad_per_sec * self.max_turn_rate_rad_per_sec
    }

    /// The contraction rate in the linear region, 1/s (`3 w / 4`).
    pub fn contraction_rate(&self) -> f64 {
        contraction_rate(self.natural_freq_rad_per_sec)
    }

    /// How far a character turns within `secs` from a straight walk (turn rate zero) when
    /// asked for a half turn: what a planner may count on reaching in that time, radians.
    /// (Integrated with `step` itself at 1/120 s, so it is exactly what the crowd does.)
    pub fn turn_within_secs(&self, secs: f64) -> f64 {
        let (mut h, mut v) = (0.0, 0.0);
        let frames = (secs.max(0.0) * 120.0).round() as usize;
        for _ in 0..frames.min(120 * 60) {
            step(
                self,
                &mut h,
                &mut v,
                std::f64::consts::PI * 0.999,
                1.0 / 120.0,
            );
        }
        h
    }
}

/// The contraction rate of the unsaturated heading dynamics with natural frequency `w`
/// (module docs): `3 w / 4`.
pub fn contraction_rate(w: f64) -> f64 {
    0.75 * w
}

/// The condition number of the metric `Theta = [[w / 2, 0], [w, 1]]` in which the heading
/// dynamics contract (ratio of its largest to smallest singular value).
pub fn metric_condition(w: f64) -> f64 {
    // Singular values of [[a, 0], [b, 1]]: sqrt of the eigenvalues of Theta^T Theta.
    let (a, b) = (0.5 * w, w);
    let (p, q, r) = (a * a + b * b, b, 1.0); // [[p, q], [q, r]]
    let tr = p + r;
    let det = p * r - q * q;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let (hi, lo) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(f64::MIN_POSITIVE));
    (hi / lo).sqrt()
}

/// `target - heading` wrapped into `(-pi, pi]`.
#[inline]
pub(crate) fn wrap_angle(d: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (d + PI).rem_euclid(TAU) - PI;
    if w == -PI { PI } else { w }
}

/// Advance `(heading_rad, rate_rad_per_sec)` by `frame_time_secs` towards `target_rad`
/// (module docs).
#[inline]
pub(crate) fn step(
    p: &HeadingParams,
    heading_rad: &mut f64,
    rate_rad_per_sec: &mut f64,
    target_rad: f64,
    frame_time_secs: f64,
) {
    let w = p.natural_freq_rad_per_sec;
    let bound = p.error_bound_rad();
    let vmax = p.max_turn_rate_rad_per_sec;
    let subs = (frame_time_secs * 120.0).ceil().clamp(1.0, 64.0);
    let h = frame_time_secs / subs;
    for _ in 0..subs as usize {
        let e = wrap_angle(target_rad - *heading_rad).clamp(-bound, bound);
        let accel = w * w * e - 2.0 * w * *rate_rad_per_sec;
        *rate_rad_per_sec = (*rate_rad_per_sec + h * accel).clamp(-vmax, vmax);
        *heading_rad += h * *rate_rad_per_sec;
    }
}

/// `v` rotated by `heading` about +Y (the x and z components).
#[inline]
pub(crate) fn rotate_xz(cos_h: f64, sin_h: f64, x: f64, z: f64) -> [f64; 2] {
    [cos_h * x + sin_h * z, -sin_h * x + cos_h * z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_about_y_matches_the_heading_convention() {
        // Heading 90 degrees turns +Z (forward) into +X.
        let (s, c) = std::f64::consts::FRAC_PI_2.sin_cos();
        let w = rotate_xz(c, s, 0.0, 1.0);
        assert!((w[0] - 1.0).abs() < 1e-12 && w[1].abs() < 1e-12);
    }

    fn params() -> HeadingParams {
        HeadingParams {
            natural_freq_rad_per_sec: 2.5,
            max_turn_rate_rad_per_sec: std::f64::consts::FRAC_PI_2,
        }
    }

    #[test]
    fn a_step_settles_without_overshoot_and_within_the_bounds() {
        let p = params();
        let (mut h, mut v) = (0.0, 0.0);
        let target = 1.0;
        let dt = 1.0 / 60.0;
        let mut last_v = 0.0;
        let mut max_h = f64::NEG_INFINITY;
        for _ in 0..600 {
            step(&p, &mut h, &mut v, target, dt);
            assert!(v.abs() <= p.max_turn_rate_rad_per_sec + 1e-12);
            let accel = (v - last_v) / dt;
            assert!(
                accel.abs() <= p.max_turn_accel_rad_per_sec2() + 1e-9,
                "{accel}"
            );
            last_v = v;
            max_h = max_h.max(h);
        }
        assert!((h - target).abs() < 1e-4, "{h}");
        assert!(max_h <= target + 1e-3, "overshoot to {max_h}");
    }

    #[test]
    fn a_command_that_flips_every_frame_does_not_make_the_rate_flip() {
        // A desired heading that jumps between +-17 degrees every frame (a turn-rate limiter
        // alone would turn at its full rate one way, then the other): the second-order
        // system averages it out, its turn rate stays within a few degrees per second.
        let p = params();
        let (mut h, mut v) = (0.0, 0.0);
        let dt = 1.0 / 30.0;
        let mut worst = 0.0f64;
        for f in 0..300 {
            let target = if f % 2 == 0 { 0.3 } else { -0.3 };
            step(&p, &mut h, &mut v, target, dt);
            if f >= 60 {
                worst = worst.max(v.abs());
            }
        }
        assert!(h.abs() < 0.05, "{h}");
        assert!(
            worst < 0.03 * p.max_turn_rate_rad_per_sec,
            "turn rate up to {worst} rad/s"
        );
    }

    #[test]
    fn two_headings_under_one_command_converge_at_the_stated_rate() {
        let p = params();
        let dt = 1.0 / 60.0;
        let (mut h1, mut v1) = (0.2, 0.1);
        let (mut h2, mut v2) = (-0.1, -0.2);
        let w = p.natural_freq_rad_per_sec;
        let dist = |a: f64, b: f64, c: f64, d: f64| {
            let (e, r) = (a - c, b - d);
            (0.5 * w * e).hypot(r + w * e)
        };
        let d0 = dist(h1, v1, h2, v2);
        let secs = 3.0;
        for f in 0..(secs / dt) as usize {
            let target = 0.05 * (f as f64 * dt).sin();
            step(&p, &mut h1, &mut v1, target, dt);
            step(&p, &mut h2, &mut v2, target, dt);
        }
        let d1 = dist(h1, v1, h2, v2);
        let bound = d0 * (-p.contraction_rate() * secs).exp();
        assert!(d1 <= bound * 1.01, "{d1} > {bound}");
    }

    #[test]
    fn the_short_way_round() {
        let p = params();
        let (mut h, mut v) = (3.0, 0.0);
        step(&p, &mut h, &mut v, -3.0, 0.1);
        assert!(v > 0.0, "turns through pi, not back through 0");
        assert!((wrap_angle(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    #[test]
    fn invalid_parameters_are_named() {
        for (w, v, name) in [
            (0.0, 1.0, "natural_freq_rad_per_sec"),
            (f64::NAN, 1.0, "natural_freq_rad_per_sec"),
            (1.0, -1.0, "max_turn_rate_rad_per_sec"),
        ] {
            let e = HeadingParams {
                natural_freq_rad_per_sec: w,
                max_turn_rate_rad_per_sec: v,
            }
            .validate()
            .expect_err("refused")
            .to_string();
            assert!(e.contains(name), "{e}");
        }
        assert!(metric_condition(2.5) > 1.0);
    }
}
