//! One clip learned as whatever it is: a gait (periodic), a gesture that enters, loops and
//! leaves, or a move played once; what `primo train CLIP` and each behaviour of a character
//! set run.
//!
//! With [`KindChoice::Auto`] a clip is trained as a gait first. When that fails for want of a
//! period (none found, or one only across a turn) and no period was given, it is tried as a
//! gesture (a loop on the few channels that wave while a part of the body is raised; not when
//! a span was given, since a gesture finds its own), and when that fails too, as a move played
//! once. Every other training error is returned as it is.

use crate::error::LearnError;
use crate::gesture::{GestureReport, train_gesture};
use crate::hyperparams::TrainParams;
use crate::once::train_once;
use crate::train::{TrainReport, train};
use primo_bvh::Bvh;
use primo_model::ModelFile;

/// Which kind of primitive to learn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KindChoice {
    /// Gait, then gesture, then once (see the module docs).
    Auto,
    /// A gait or any periodic movement.
    Periodic,
    /// A move played once.
    Once,
    /// A gesture that enters, loops and leaves.
    Gesture,
}

/// What a clip was learned as.
#[derive(Debug)]
pub enum Learned {
    /// A gait or a move played once (the model's `kind` says which).
    Plain(Box<TrainReport>),
    /// A gesture.
    Gesture(Box<GestureReport>),
}

impl Learned {
    /// The model.
    pub fn model(&self) -> &ModelFile {
        match self {
            Learned::Plain(r) => &r.model,
            Learned::Gesture(g) => &g.model,
        }
    }

    /// The model, taken.
    pub fn into_model(self) -> ModelFile {
        match self {
            Learned::Plain(r) => r.model,
            Learned::Gesture(g) => g.model,
        }
    }
}

/// Whether training failed for want of a period (none found, or one only across a turn).
pub fn has_no_period(e: &LearnError) -> bool {
    match e {
        LearnError::Anechoic {
            error: primo_anechoic::AnechoicError::NoClearPeriod { .. },
            ..
        } => true,
        LearnError::Clip { message, .. } => message.starts_with("no clear period"),
        _ => false,
    }
}

/// Learn the clip (`name`: its file name) as `choice` says. `note` hears, once, what an
/// automatic choice settled on when it is not a gait ("a gesture ...", "a move played once").
pub fn train_any(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    choice: KindChoice,
    progress: &dyn Fn(&str),
    note: &dyn Fn(&str),
) -> Result<Learned, LearnError> {
    let plain = |r: TrainReport| Learned::Plain(Box::new(r));
    match choice {
        KindChoice::Periodic => return train(bvh, name, params, progress).map(plain),
        KindChoice::Once => return train_once(bvh, name, params, progress).map(plain),
        KindChoice::Gesture => {
            return train_gesture(bvh, name, params, progress)
                .map(|g| Learned::Gesture(Box::new(g)));
        }
        KindChoice::Auto => {}
    }
    let gait_error = match train(bvh, name, params, progress) {
        Err(e) if params.period_secs.is_none() && has_no_period(&e) => e,
        other => return other.map(plain),
    };
    let given_span = params.start_secs.is_some() || params.end_secs.is_some();
    if !given_span && let Ok(g) = train_gesture(bvh, name, params, progress) {
        note("a gesture that enters, loops and leaves");
        return Ok(Learned::Gesture(Box::new(g)));
    }
    match train_once(bvh, name, params, progress) {
        Ok(r) => {
            note("a move played once");
            Ok(plain(r))
        }
        // Neither: the gait's error says why it is not one, which is what a user asked.
        Err(once_error) => Err(LearnError::Clip {
            clip: name.to_string(),
            message: format!(
                "{}; nor could it be learned as a move played once: {}",
                strip_clip(&gait_error, name),
                strip_clip(&once_error, name)
            ),
        }),
    }
}

/// An error's message without its leading clip name.
fn strip_clip(e: &LearnError, name: &str) -> String {
    let s = e.to_string();
    s.strip_prefix(&format!("{name}: "))
        .map(str::to_string)
        .unwrap_or(s)
}
