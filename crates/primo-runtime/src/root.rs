//! Root motion: the pelvis moves over the ground as the actor's pelvis moved.
//!
//! Training learns, over the time-normalised gait cycle and in the heading frame (x lateral,
//! z forward), the pelvis's stride `S` per cycle and its sway `W(s) = D(s) - s S`, where
//! `D(s)` is its ground displacement from the cycle's start at phase `s` (the model file's
//! `root_motion.stride_per_cycle` and `root_motion.ground_sway`), and its height `H(s)` above
//! the clip's floor. The runtime bakes them onto [`GAIT_BINS`] phase bins ([`RootTrack`])
//! and moves each character, frame by frame, by
//!
//! ```text
//! delta = a * R(heading) (d S + W(s1) - W(s0)),   d = s1 - s0 (wrapped into [-1/2, 1/2))
//! height = H_mean + a (H(s1) - H_mean)
//! ```
//!
//! where `s0` and `s1` are the phases (cycles) before and after the step and `a` the
//! oscillator's amplitude on its limit cycle (1 as it walks, towards 0 as it comes to rest:
//! the stride and the bob shrink with the pose). The root therefore follows the phase:
//! at a cadence of `c` times the learned one the character covers `c` times the ground per
//! second with the actor's stride, and the speed profile within a cycle (the pelvis is fastest
//! at mid-stance, slowest at heel strike; a run's flight is a ballistic arc) is the actor's.
//! A phase that steps back (a strong coupling pulling a character back into step, a
//! perturbation) takes the root back with it, as it takes the legs back: root and legs stay
//! one motion, so the held feet do not have to absorb the difference. In steady walking the
//! phase only advances.
//!
//! Models of format versions 1 and 2 carry no track: their stride is the one the pinned
//! supporting points give (as before version 3), with no sway, and their heights are the
//! gait table's.
//!
//! This is a job over one character's numbers; it reads nothing of the crowd.

/// Phase bins of the gait tables (the root track, the support masks, the gait heights).
pub(crate) const GAIT_BINS: usize = 512;

/// A model's baked root motion (module docs).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RootTrack {
    /// Stride per cycle in the heading frame, `[x, z]`, model units.
    pub stride: [f64; 2],
    /// Sway per phase bin, `[x, z]` (periodic, 0 at bin 0).
    pub sway: Vec<[f64; 2]>,
    /// Pelvis height above the floor per phase bin.
    pub height: Vec<f64>,
    /// The mean of `height`.
    pub height_mean: f64,
}

impl RootTrack {
    /// A track from a stride, `samples` of the sway at evenly spaced phases (empty: none) and
    /// the pelvis heights per [`GAIT_BINS`] bin.
    pub fn new(stride: [f64; 2], samples: &[[f64; 2]], height: Vec<f64>) -> RootTrack {
        let sway = (0..GAIT_BINS)
            .map(|b| {
                let n = samples.len();
                if n == 0 {
                    return [0.0; 2];
                }
                let f = b as f64 * n as f64 / GAIT_BINS as f64;
                let k = (f as usize).min(n - 1);
                let a = f - k as f64;
                let (p, q) = (samples[k], samples[(k + 1) % n]);
                [p[0] + a * (q[0] - p[0]), p[1] + a * (q[1] - p[1])]
            })
            .collect();
        let height_mean = if height.is_empty() {
            0.0
        } else {
            height.iter().sum::<f64>() / height.len() as f64
        };
        RootTrack {
            stride,
            sway,
            height,
            height_mean,
        }
    }

    /// The ground distance per cycle.
    pub fn stride_length(&self) -> f64 {
        self.stride[0].hypot(self.stride[1])
    }

    /// The sway at phase `s` (cycles, `[0, 1)`), interpolated between bins.
    #[inline]
    pub fn sway_at(&self, s: f64) -> [f64; 2] {
        let (k, next, a) = bin_of(s);
        let (p, q) = (self.sway[k], self.sway[next]);
        [p[0] + a * (q[0] - p[0]), p[1] + a * (q[1] - p[1])]
    }

    /// The pelvis position `[x, height, z]` (heading 0) `cycles` cycles of the track along:
    /// `cycles` strides and the sway and height of its fraction (a move's root at the
    /// fraction `cycles` of it).
    #[inline]
    pub fn position_at(&self, cycles: f64) -> [f64; 3] {
        let s = cycles - cycles.floor();
        let sway = self.sway_at(s);
        [
            cycles * self.stride[0] + sway[0],
            self.height_at(s, 1.0),
            cycles * self.stride[1] + sway[1],
        ]
    }

    /// The pelvis height at phase `s` (cycles) and amplitude `amplitude`.
    #[inline]
    pub fn height_at(&self, s: f64, amplitude: f64) -> f64 {
        let (k, next, a) = bin_of(s);
        let h = self.height[k] + a * (self.height[next] - self.height[k]);
        self.height_mean + amplitude * (h - self.height_mean)
    }

    /// The ground displacement in the heading frame, `[x, z]`, from phase `s0` to `s1`
    /// (cycles, `[0, 1)`; `s0` NaN: the first frame, no motion) at `amplitude` (module docs).
    #[inline]
    pub fn step(&self, s0: f64, s1: f64, amplitude: f64, stride_scale: f64) -> [f64; 2] {
        if !s0.is_finite() || !s1.is_finite() {
            return [0.0; 2];
        }
        let d = (s1 - s0 + 0.5).rem_euclid(1.0) - 0.5;
        let (w0, w1) = (self.sway_at(s0), self.sway_at(s1));
        [
            amplitude * (d * stride_scale * self.stride[0] + w1[0] - w0[0]),
            amplitude * (d * stride_scale * self.stride[1] + w1[1] - w0[1]),
        ]
    }
}

/// The bin of phase `s` (cycles), the next bin (around the cycle) and the fraction between.
#[inline]
fn bin_of(s: f64) -> (usize, usize, f64) {
    let f = s.rem_euclid(1.0) * GAIT_BINS as f64;
    let k = (f as usize).min(GAIT_BINS - 1);
    let next = if k + 1 == GAIT_BINS { 0 } else { k + 1 };
    (k, next, f - k as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track() -> RootTrack {
        // A sway that speeds the pelvis up in the first half of the cycle.
        let n = 64;
        let samples: Vec<[f64; 2]> = (0..n)
            .map(|t| {
                let s = t as f64 / n as f64;
                [
                    2.0 * (std::f64::consts::TAU * s).sin(),
                    5.0 * (std::f64::consts::TAU * s).sin(),
                ]
            })
            .collect();
        RootTrack::new([0.0, 100.0], &samples, vec![90.0; GAIT_BINS])
    }

    #[test]
    fn a_whole_cycle_covers_the_stride() {
        let t = track();
        let mut pos = [0.0f64; 2];
        let frames = 97;
        let mut s0 = 0.0;
        for f in 1..=frames {
            let s1 = (f as f64 / frames as f64).rem_euclid(1.0);
            let d = t.step(s0, s1, 1.0, 1.0);
            pos[0] += d[0];
            pos[1] += d[1];
            s0 = s1;
        }
        assert!(pos[0].abs() < 1e-9, "{pos:?}");
        assert!((pos[1] - 100.0).abs() < 1e-9, "{pos:?}");
    }

    #[test]
    fn the_speed_follows_the_sway() {
        let t = track();
        // Near phase 0 the sway adds forward speed (d/ds of 5 sin(2 pi s) > 0); near 1/2 it
        // takes some away.
        let early = t.step(0.0, 0.01, 1.0, 1.0)[1];
        let mid = t.step(0.5, 0.51, 1.0, 1.0)[1];
        assert!(early > 1.0 && mid < 1.0 && mid > 0.0, "{early} {mid}");
    }

    #[test]
    fn a_phase_that_steps_back_takes_the_root_back() {
        let t = track();
        let fwd = t.step(0.29, 0.30, 1.0, 1.0);
        let back = t.step(0.30, 0.29, 1.0, 1.0);
        assert!(
            back[1] < 0.0 && (back[1] + fwd[1]).abs() < 1e-12,
            "{fwd:?} {back:?}"
        );
        assert_eq!(t.step(f64::NAN, 0.29, 1.0, 1.0), [0.0, 0.0]);
        // Across the end of the cycle it moves forwards.
        assert!(t.step(0.99, 0.01, 1.0, 1.0)[1] > 0.0);
    }

    #[test]
    fn amplitude_scales_the_motion() {
        let t = track();
        let full = t.step(0.1, 0.2, 1.0, 1.0);
        let half = t.step(0.1, 0.2, 0.5, 1.0);
        assert!((half[1] - 0.5 * full[1]).abs() < 1e-12);
        assert_eq!(t.step(0.1, 0.2, 0.0, 1.0), [0.0, 0.0]);
    }
}
