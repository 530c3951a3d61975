//! Control: what each character is asked to do this frame, and the hook that asks.
//!
//! Every character has a [`ControlInput`]: a heading to turn towards (at most at the crowd's
//! turn rate, [`crate::CrowdParams::max_turn_rate_rad_per_sec`]), a cadence, a stride scale
//! and whether to come to rest and stand ([`crate::stand`]). Speed changes
//! go through the cadence: it scales the character's oscillator frequency, and with the stride
//! fixed by the legs the ground speed scales with it. The cadence is kept within
//! [`CADENCE_RANGE`] (a quarter either way of the learned frequency; a single clip teaches
//! one stride, so faster or slower walking than that would need the legs to change too).
//!
//! Inputs are set directly ([`crate::Crowd::inputs_mut`]) or by a [`Controller`] that
//! [`crate::Crowd::step_with`] calls before the dynamics step; navigation
//! ([`crate::Navigation`]) is one.

use crate::locomotion::Locomotion;
use primo_dynamics::Network;

/// The cadence range, as multiples of the learned frequency.
pub const CADENCE_RANGE: (f64, f64) = (0.75, 1.25);
/// The range [`ControlInput::stride_scale`] is clamped to: a tenth either way of the
/// learned stride, within what the leg IK reaches without the knee locking.
pub const STRIDE_RANGE: (f64, f64) = (0.9, 1.1);

/// What one character is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// The heading to turn towards, radians about +Y (0 faces +Z). `None`: keep the current
    /// heading, turning only as the model's own gait turns.
    pub heading_rad: Option<f64>,
    /// The oscillator frequency as a multiple of the learned one (clamped to
    /// [`CADENCE_RANGE`]); 1 walks as the clip did.
    pub cadence: f64,
    /// The stride as a multiple of the learned one (clamped to [`STRIDE_RANGE`]); 1 walks as
    /// the clip did. A character the coupling holds to its group's cadence changes its speed
    /// this way (a member on the outside of a curve, or one catching up with its slot): the
    /// root moves that much further per cycle and the feet, locked by IK, reach for it.
    pub stride_scale: f64,
    /// Come to rest and stand ([`crate::stand`]): the gait goes to rest over one cycle (two
    /// steps) and the character stands; `false` again starts it walking from standing.
    pub stand: bool,
}

impl Default for ControlInput {
    fn default() -> Self {
        ControlInput {
            heading_rad: None,
            cadence: 1.0,
            stride_scale: 1.0,
            stand: false,
        }
    }
}

/// What a [`Controller`] sees of the crowd before a step ([`crate::Crowd::view`]): read
/// only, one entry per character in every slice.
#[derive(Debug, Clone, Copy)]
pub struct CrowdView<'a> {
    /// Seconds since the start.
    pub time_secs: f64,
    /// Every character's oscillator phase, radians (`(-pi, pi]`).
    pub phases_rad: &'a [f64],
    /// Every character's place: root position on the ground, heading, turn rate, gait level
    /// and feet.
    pub locomotion: &'a [Locomotion],
    /// The oscillator network as it is now (who pulls on whom, with which gains).
    pub network: &'a Network,
}

/// Decides every character's input before each step. It sees the crowd as it is (a
/// [`CrowdView`]: phases, positions, headings, the network) and writes `inputs` (one per
/// character).
pub trait Controller {
    /// Set `inputs` for the coming step of `frame_time_secs`.
    fn control(&mut self, crowd: &CrowdView<'_>, frame_time_secs: f64, inputs: &mut [ControlInput]);
}
