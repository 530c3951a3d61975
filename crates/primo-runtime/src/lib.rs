//! # primo-runtime
//!
//! What a game or another app links: load model files, build a [`Crowd`] of characters on a
//! coupling graph, [`Crowd::step`] it every frame, read each character's [`Pose`]. An
//! embedding app needs this crate only: it re-exports the model ([`Primitive`]), graph
//! ([`Graph`], [`GraphKind`]) and event ([`Event`], [`EventKind`], [`parse_events`]) types.
//!
//! The runtime is laid out in stages, each a module with one job (as in ozz-animation: built
//! once, then small allocation-free jobs per frame over buffers sized at build time):
//!
//! * [`model`]: [`CharacterModel`], a model's immutable runtime form (data and accessors
//!   only; every job reads it): every rotation channel and contact point baked onto a polar
//!   grid of the oscillator state, the gait tables (supporting point and pelvis height per
//!   phase) and the portable BVH output layout. [`build`] makes it from a model file.
//! * [`control`]: per-character inputs (heading to turn towards, cadence) and the
//!   [`Controller`] hook that sets them before each step, seeing the crowd as a read-only
//!   [`CrowdView`].
//! * dynamics (primo-dynamics): one Andronov-Hopf oscillator per character, coupled over the
//!   graph, with optional leaders and an event timeline.
//! * [`pose`]: one table lookup per character gives every rotation channel (a delay is a
//!   rotation of the state, so the whole delayed mixture `m_i + sum_j w_ij s_j(R(-omega
//!   tau_ij) z)` is a function of `(r, phi)`); quaternions, world transforms and BVH rows on
//!   request.
//! * [`heading`]: the heading as a state with its turn rate, a critically damped
//!   second-order system towards the desired heading (bounded rate and acceleration,
//!   contracting; rate and metric in the module docs).
//! * root motion (`root`): the pelvis moves by the learned stride and sway of each phase
//!   step (the actor's speed over the cycle, a run's flight) at the learned height.
//! * [`footlock`]: a foot on the ground is held where it landed and the leg reaches it by
//!   two-bone inverse kinematics with a soft knee (the IK blends out over a few frames in
//!   swing, and a swinging foot clears the floor).
//! * [`stand`]: a gait taken to rest over two steps and started again (the gait level
//!   scales the root motion and blends the pose to a standing pose built from the gait;
//!   both feet held, settling steps put them side by side).
//! * [`locomotion`]: the character's place (root, heading, feet) that these jobs move.
//! * the crowd's stages (`stages.rs`): per character, `sample_pose -> steer -> move_root ->
//!   lock_character_feet`, each calling the jobs above; [`Crowd`] owns the buffers and chains
//!   them. The modules import only downward (`tools/check-modules.py`, in CI).
//! * [`navigation`]: a [`Controller`] that walks characters along waypoints or after a
//!   leader and keeps them apart (ORCA among the nearest neighbours, found through a spatial
//!   hash: [`avoidance`]); [`paths`] reads where each goes from JSON.
//! * [`style`]: per-character style weights over a model's styles (format version 2), set
//!   through [`Crowd::set_style`], morphed by [`Crowd::morph_style`] and [`StyleEvent`]s.
//! * behaviours: [`once`] (moves played once), [`gesture`] (enter, loop, leave), [`plant`]
//!   (feet planted while they play in place), [`sequence`] (one character's behaviours in
//!   place), [`arbiter`] (arbitration as a contracting dynamical system), [`overlay`]
//!   (gestures over a crowd's walkers' arms, moves over a standing character's whole body:
//!   [`Crowd::play`]) and [`commands`] (each character's arbitration in a crowd:
//!   [`Crowd::command`]); [`Crowd::hold_standing`] stops a walker where it is;
//!   [`greeting`] drives the greeting scenario and paths files' `at_goal`.
//! * [`record`](mod@record): a run as BVH clips in the model's length unit, phases, and glTF input.
//! * [`scenario`]: the paper's set-ups and the navigation ones as library code.
//!
//! Threads: with the `parallel` feature, [`Crowd::set_parallel`] splits the oscillators' RK4
//! stages, the poses and the overlays between cores; results are bit-identical to one thread. A blend of
//! styles asks for the table cells of the characters a few places on while it works on one
//! (their phases are scattered, so its several tables' lookups would otherwise wait on
//! memory), and on x86-64 processors with AVX2 it runs a copy compiled for it (the same
//! operations in the same order, so the same bits).
#![warn(missing_docs)]
// Jobs stay small (issue 31): no function over 120 lines of code (clippy.toml), parsers excepted.
#![warn(clippy::too_many_lines)]

pub mod arbiter;
pub mod avoidance;
mod baked;
pub mod bind;
mod blend;
pub mod build;
pub mod commands;
mod contact;
pub mod control;
mod crowd;
mod error;
mod footik;
pub mod footlock;
pub mod gesture;
pub mod greeting;
pub mod heading;
pub mod layer;
mod legfk;
pub mod locomotion;
pub mod model;
pub mod navigation;
pub mod once;
pub mod overlay;
pub mod paths;
pub mod plant;
pub mod pose;
pub mod record;
mod root;
pub mod scenario;
pub mod sequence;
mod stages;
pub mod stand;
pub mod style;

pub use arbiter::{Arbiter, ArbiterBounds, ArbiterEvent, ArbiterParams};
pub use baked::{BakedPrimitive, table_bytes};
pub use bind::{
    BindScratch, MATRIX_FLOATS, ROOT_JOINT, ROOT_MOTION_FLOATS, RootMotion, TRANSFORM_FLOATS,
};
pub use contact::MAX_CONTACT_POINTS;
pub use control::{CADENCE_RANGE, ControlInput, Controller, CrowdView};
pub use crowd::{CharacterId, Crowd, CrowdParams, Formation, MAX_EXTENT, NewCharacter};
pub use error::RuntimeError;
pub use gesture::{GesturePlayer, record_gesture};
pub use greeting::{AtGoal, Greeting, PairState};
pub use layer::{arm_joints, layer_clips, layer_row};
pub use locomotion::Locomotion;
pub use model::{CharacterModel, ContactPointInfo};
pub use navigation::{AgentPlan, Follow, NavParams, Navigation};
pub use once::{once_duration_secs, once_pose, record_once};
pub use overlay::{PlayEvent, PlayKind, is_play_line, parse_play_events};
pub use plant::PlantedFeet;
pub use pose::Pose;
pub use primo_dynamics::{Event, EventKind, Graph, GraphKind, parse_events};
pub use primo_model::{ModelFile, Primitive};
pub use record::{Take, TakeCharacter, record};
pub use scenario::{NavScenario, Scenario};
pub use sequence::{Command, NamedBehaviour, RecordedSequence, SequenceBehaviour, record_sequence};
pub use style::{GAIT_SWITCH_SECS, MAX_BLEND, StyleEvent, StyleMix, parse_style_events};

/// The README's examples, compiled as doc tests so that they stay true.
#[doc = include_str!("../../../README.md")]
#[doc(hidden)]
pub struct ReadmeExamples;
