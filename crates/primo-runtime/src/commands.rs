//! Behaviour commands inside a crowd, chosen by the arbitration ([`crate::arbiter`]): each
//! commanded character has its own [`Arbiter`] over its behaviours, the crowd's gait alone
//! (`gait`, index 0) and the crowd's overlays (gestures and moves played once, in the order
//! added, [`crate::overlay`]), so commands that flip fast never make it flicker.
//!
//! [`crate::Crowd::command`] sets what a character is asked to do; every frame, before the
//! overlays are layered, each commanded character's arbiter steps with it, its selection held
//! while what plays cannot be left (a move plays whole; a gesture's blend in, entry, exit and
//! blend out finish; [`crate::overlay`]). When the selection switches:
//!
//! * from a gesture, its loop ends with the cycle it is in and it exits;
//! * to a gesture, it starts (after what is under way), its loop held for as long as it
//!   stays selected ([`OPEN_HOLD_SECS`] at most);
//! * to a move, it plays once; commanding it again needs another command in between;
//! * to `gait`, nothing more (the crowd's gait plays alone once the overlay is over).
//!
//! The arbitration's guarantees hold per character as for `primo arbitrate`: commands
//! alternating faster than `lambda / (4 artanh m)` (3.2 Hz by default) start no transition,
//! at most one starts per `min_interval_secs`, and every one completes. The overlay blends its
//! layer in and out over its own `blend_secs` (0.4 s); the arbiter's weights are its state
//! and are reported ([`crate::Crowd::behaviour_weights`]). The arbiters are made on a
//! character's first command (the one allocation), and made again, at rest on the same
//! behaviour, when overlays were added since.

use crate::arbiter::{Arbiter, ArbiterEvent, ArbiterParams};
use crate::error::{RuntimeError, param};
use crate::overlay::Overlays;

pub use crate::overlay::GAIT_COMMAND;

/// How long a commanded gesture's loop is held at most, seconds (it exits sooner when another
/// behaviour is selected).
pub const OPEN_HOLD_SECS: f64 = 3600.0;

/// One commanded character: its arbiter and what it is asked to do (a behaviour's index).
#[derive(Debug, Clone, PartialEq)]
struct Commanded {
    arbiter: Arbiter,
    command: usize,
}

/// The crowd's commanded characters (module docs).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Commands {
    params: ArbiterParams,
    characters: Vec<Option<Commanded>>,
    any: bool,
}

impl Commands {
    /// No character commanded yet, of `characters`.
    pub(crate) fn new(characters: usize) -> Commands {
        Commands {
            params: ArbiterParams::default(),
            characters: vec![None; characters],
            any: false,
        }
    }

    /// Whether `name` is a behaviour (`gait` or an overlay), or the error naming them.
    pub(crate) fn check(&self, overlays: &Overlays, name: &str) -> Result<(), RuntimeError> {
        Commands::index(overlays, name).map(|_| ())
    }

    /// A character joined at index `at`, not commanded yet.
    pub(crate) fn insert_character(&mut self, at: usize) {
        self.characters.insert(at, None);
    }

    /// Character `i` left.
    pub(crate) fn remove_character(&mut self, i: usize) {
        self.characters.remove(i);
    }

    /// The arbitration's parameters for characters commanded from now (checked).
    pub(crate) fn set_params(&mut self, params: ArbiterParams) -> Result<(), RuntimeError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    /// The behaviours' names: `gait`, then the overlays'.
    fn index(overlays: &Overlays, name: &str) -> Result<usize, RuntimeError> {
        if name == GAIT_COMMAND {
            return Ok(0);
        }
        overlays.index_of(name).map(|k| k + 1).ok_or_else(|| {
            let mut names = vec![GAIT_COMMAND.to_string()];
            names.extend(overlays.names().iter().cloned());
            param(
                "command",
                format!("no behaviour `{name}`; there are {}", names.join(", ")),
            )
        })
    }

    /// Ask character `i` to do `name` (`gait` or an overlay) from now on.
    pub(crate) fn command(
        &mut self,
        overlays: &Overlays,
        i: usize,
        name: &str,
    ) -> Result<(), RuntimeError> {
        let n = self.characters.len();
        if i >= n {
            return Err(param("character", format!("{i} of {n}")));
        }
        let command = Commands::index(overlays, name)?;
        let behaviours = 1 + overlays.names().len();
        let slot = &mut self.characters[i];
        let stale = slot
            .as_ref()
            .is_none_or(|c| c.arbiter.weights().len() != behaviours);
        if stale {
            let start = slot.as_ref().map_or(0, |c| c.arbiter.active());
            *slot = Some(Commanded {
                arbiter: Arbiter::new(self.params, behaviours, start.min(behaviours - 1))?,
                command,
            });
        }
        if let Some(c) = slot.as_mut() {
            c.command = command;
        }
        self.any = true;
        Ok(())
    }

    /// Character `i`'s behaviour weights (the arbiter's state; `gait` first, then the
    /// overlays), or `None` when it was never commanded.
    pub(crate) fn weights(&self, i: usize) -> Option<&[f64]> {
        self.characters
            .get(i)?
            .as_ref()
            .map(|c| c.arbiter.weights())
    }

    /// Character `i`'s selected behaviour (`0`: the gait), or `None` when never commanded.
    pub(crate) fn active(&self, i: usize) -> Option<usize> {
        self.characters.get(i)?.as_ref().map(|c| c.arbiter.active())
    }

    /// One frame of every commanded character's arbitration, starting and releasing overlays
    /// as the selections switch (module docs).
    pub(crate) fn step(
        &mut self,
        overlays: &mut Overlays,
        now_secs: f64,
        frame_time_secs: f64,
    ) -> Result<(), RuntimeError> {
        if !self.any {
            return Ok(());
        }
        for (i, slot) in self.characters.iter_mut().enumerate() {
            let Some(c) = slot.as_mut() else {
                continue;
            };
            let hold = !overlays.can_leave(i, now_secs);
            let event = c.arbiter.step_holding(c.command, frame_time_secs, hold)?;
            if let Some(ArbiterEvent::Started { from, to }) = event {
                if from > 0 {
                    overlays.release(i, now_secs)?;
                }
                if to > 0 {
                    overlays.start(i, to - 1, OPEN_HOLD_SECS, now_secs)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_name_a_behaviour_and_a_character() {
        let overlays = Overlays::new(2);
        let mut c = Commands::new(2);
        c.command(&overlays, 1, GAIT_COMMAND).unwrap();
        assert_eq!(c.active(1), Some(0));
        assert_eq!(c.weights(1), Some(&[1.0][..]));
        assert_eq!(c.active(0), None);
        let e = c.command(&overlays, 1, "wave").unwrap_err().to_string();
        assert!(e.contains("no behaviour `wave`; there are gait"), "{e}");
        let e = c
            .command(&overlays, 2, GAIT_COMMAND)
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 of 2"), "{e}");
        let bad = ArbiterParams {
            margin: 2.0,
            ..ArbiterParams::default()
        };
        assert!(c.set_params(bad).is_err());
    }
}
