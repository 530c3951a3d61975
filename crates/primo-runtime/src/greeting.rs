//! Behaviours the navigation sets off: the `greeting` scenario's pairs (walkers meet in pairs,
//! stop, one waves, the other bows, and both walk on; issue 29) and paths files' `at_goal`
//! ([`AtGoal`]: a gesture or move played once a character stands at its goal).
//!
//! The set-up ([`crate::scenario::navigation`], `greeting`) sends each pair towards each
//! other to goals facing across their meeting point; the navigation stops them there. Each
//! frame, before the crowd steps, [`Greeting::update`] moves every pair through three
//! states: *walking* until both stand at their goals (stopped: gait level 0); *greeting*:
//! the first plays the wave over its arms, the second the bow with its whole body, the feet
//! held ([`crate::Crowd::play`], [`crate::overlay`]); when both
//! have finished, *walking on*: each is sent on to where the other started (past each other;
//! the avoidance takes them round). It reads and sets only the crowd's and the navigation's
//! public state.

use crate::crowd::Crowd;
use crate::error::{RuntimeError, param};
use crate::navigation::Navigation;

/// Where a greeting pair is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairState {
    /// Walking to the meeting point.
    Walking,
    /// Standing face to face, greeting.
    Greeting,
    /// Walking on past each other.
    WalkingOn,
}

/// The greeting of a `greeting` scenario's pairs (module docs).
#[derive(Debug, Clone)]
pub struct Greeting {
    wave: String,
    bow: String,
    /// How long the wave's loop is held, seconds.
    wave_secs: f64,
    pairs: Vec<([usize; 2], PairState, [[f64; 2]; 2])>,
}

impl Greeting {
    /// The greeting of the pairs `(0, 1), (2, 3), ...` of `crowd` (a `greeting` scenario's),
    /// the first of each waving overlay `wave` (its loop held `wave_secs`), the second playing
    /// `bow`; both must be overlays of the crowd ([`Crowd::add_overlay`]). Each walks on to
    /// where the other starts.
    pub fn new(
        crowd: &Crowd,
        wave: &str,
        bow: &str,
        wave_secs: f64,
    ) -> Result<Greeting, RuntimeError> {
        for name in [wave, bow] {
            if !crowd.overlay_names().iter().any(|n| n == name) {
                return Err(param(
                    "greeting",
                    format!(
                        "the crowd has no gesture or move `{name}` (it has {})",
                        crowd.overlay_names().join(", ")
                    ),
                ));
            }
        }
        if crowd.len() < 2 || !crowd.len().is_multiple_of(2) {
            return Err(param(
                "greeting",
                format!(
                    "pairs need an even number of characters, got {}",
                    crowd.len()
                ),
            ));
        }
        if !(wave_secs.is_finite() && (0.0..=3600.0).contains(&wave_secs)) {
            return Err(param(
                "wave_secs",
                format!("must be between 0 and 3600, got {wave_secs}"),
            ));
        }
        let start = |i: usize| {
            let p = crowd.pose(i).root_position;
            [p.x, p.z]
        };
        let pairs = (0..crowd.len() / 2)
            .map(|k| {
                let (a, b) = (2 * k, 2 * k + 1);
                ([a, b], PairState::Walking, [start(b), start(a)])
            })
            .collect();
        Ok(Greeting {
            wave: wave.to_string(),
            bow: bow.to_string(),
            wave_secs,
            pairs,
        })
    }

    /// Every pair's state, in order.
    pub fn states(&self) -> Vec<PairState> {
        self.pairs.iter().map(|p| p.1).collect()
    }

    /// Pairs that have greeted (are greeting or walking on).
    pub fn greeted(&self) -> usize {
        self.pairs
            .iter()
            .filter(|p| p.1 != PairState::Walking)
            .count()
    }

    /// Pairs walking on.
    pub fn walked_on(&self) -> usize {
        self.pairs
            .iter()
            .filter(|p| p.1 == PairState::WalkingOn)
            .count()
    }

    /// Move every pair on (module docs); call before each step.
    pub fn update(&mut self, crowd: &mut Crowd, nav: &mut Navigation) -> Result<(), RuntimeError> {
        for ([a, b], state, on) in &mut self.pairs {
            match state {
                PairState::Walking => {
                    let stands = |i: usize| {
                        nav.arrival_secs(i).is_some() && crowd.locomotion(i).is_standing()
                    };
                    if stands(*a) && stands(*b) {
                        crowd.play(*a, &self.wave, self.wave_secs)?;
                        crowd.play(*b, &self.bow, 0.0)?;
                        *state = PairState::Greeting;
                    }
                }
                PairState::Greeting => {
                    if crowd.playing(*a).is_none() && crowd.playing(*b).is_none() {
                        nav.set_waypoints(*a, vec![on[0]])?;
                        nav.set_waypoints(*b, vec![on[1]])?;
                        *state = PairState::WalkingOn;
                    }
                }
                PairState::WalkingOn => {}
            }
        }
        Ok(())
    }
}

/// Paths files' `at_goal`: each character named plays its gesture or move once, when it
/// stands at its goal ([`crate::paths`]); call [`AtGoal::update`] before each step.
#[derive(Debug, Clone)]
pub struct AtGoal {
    plays: Vec<Option<String>>,
    played: Vec<bool>,
}

impl AtGoal {
    /// What each of `crowd`'s characters plays at its goal (`None`: nothing); every name
    /// must be an overlay of the crowd (an error names the character and the name).
    pub fn new(crowd: &Crowd, plays: Vec<Option<String>>) -> Result<AtGoal, RuntimeError> {
        if plays.len() != crowd.len() {
            return Err(param(
                "at_goal",
                format!("{} entries for {} characters", plays.len(), crowd.len()),
            ));
        }
        for (i, name) in plays.iter().enumerate() {
            if let Some(name) = name
                && !crowd.overlay_names().iter().any(|n| n == name)
            {
                return Err(RuntimeError::Character {
                    index: i,
                    field: "at_goal".into(),
                    message: format!(
                        "no gesture or move `{name}` (the crowd has {})",
                        if crowd.overlay_names().is_empty() {
                            "none: at_goal needs a character set".to_string()
                        } else {
                            crowd.overlay_names().join(", ")
                        }
                    ),
                });
            }
        }
        let played = vec![false; plays.len()];
        Ok(AtGoal { plays, played })
    }

    /// How many characters have something to play, and how many have played it.
    pub fn counts(&self) -> (usize, usize) {
        (
            self.plays.iter().filter(|p| p.is_some()).count(),
            self.played.iter().filter(|p| **p).count(),
        )
    }

    /// Start the play of every character that stands at its goal and has not played yet.
    pub fn update(&mut self, crowd: &mut Crowd, nav: &Navigation) -> Result<(), RuntimeError> {
        for (i, (name, played)) in self.plays.iter().zip(&mut self.played).enumerate() {
            if let Some(name) = name
                && !*played
                && nav.arrival_secs(i).is_some()
                && crowd.locomotion(i).is_standing()
            {
                crowd.play(i, name, 1.5)?;
                *played = true;
            }
        }
        Ok(())
    }
}
