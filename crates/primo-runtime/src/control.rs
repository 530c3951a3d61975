//! Control: what each character is asked to do this frame, and the hook that asks.
//!
//! Every character has a [`ControlInput`]: a heading to turn towards (at most at the crowd's
//! turn rate, [`crate::CrowdParams::max_turn_rate_rad_per_sec`]) and a cadence. Speed changes
//! go through the cadence: it scales the character's oscillator frequency, and with the stride
//! fixed by the legs the ground speed scales with it. The cadence is kept within
//! [`CADENCE_RANGE`] (a quarter either way of the learned frequency; a single clip teaches
//! one stride, so faster or slower walking than that would need the legs to change too).
//!
//! Inputs are set directly ([`crate::Crowd::inputs_mut`]) or by a [`Controller`] that
//! [`crate::Crowd::step_with`] calls before the dynamics step; navigation
//! ([`crate::Navigation`]) is one.

use crate::crowd::Crowd;

/// The cadence range, as multiples of the learned frequency.
pub const CADENCE_RANGE: (f64, f64) = (0.75, 1.25);

/// What one character is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// The heading to turn towards, radians about +Y (0 faces +Z). `None`: keep the current
    /// heading, turning only as the model's own gait turns.
    pub heading_rad: Option<f64>,
    /// The oscillator frequency as a multiple of the learned one (clamped to
    /// [`CADENCE_RANGE`]); 1 walks as the clip did.
    pub cadence: f64,
}

impl Default for ControlInput {
    fn default() -> Self {
        ControlInput {
            heading_rad: None,
            cadence: 1.0,
        }
    }
}

/// Decides every character's input before each step. It sees the crowd as it is (poses,
/// positions, headings, phases) and writes `inputs` (one per character).
pub trait Controller {
    /// Set `inputs` for the coming step of `frame_time_secs`.
    fn control(&mut self, crowd: &Crowd, frame_time_secs: f64, inputs: &mut [ControlInput]);
}
