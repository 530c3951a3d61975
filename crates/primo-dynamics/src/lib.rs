//! # primo-dynamics
//!
//! Networks of coupled Andronov-Hopf oscillators, the contraction-theory bounds that
//! guarantee their synchrony, and measurements of how fast they really synchronise.
//!
//! * [`Network`]: per-oscillator `mu` and `omega`, a follower [`Graph`] (all-to-all through
//!   the mean field, chain, ring, star, weighted or directed edge lists) with gain `k`,
//!   leaders with gain `alpha`, optional desired phase offsets. Cost is linear in oscillators
//!   plus edges.
//! * [`Graph::from_spec`]: the graph a front end names, a kind and a group size or an edge
//!   list's text, checked alike for the command line, Python and the browser
//!   ([`GraphSource::locate`] tells a kind from an edge-list file).
//! * [`Simulation`]: state, clock and an [`Event`] timeline; RK4 with automatic sub-stepping
//!   for stiff coupling, or adaptive Dormand-Prince 5(4) ([`Integrator`]).
//! * [`analyse`]: `lambda_2`, `k_min = mu / lambda_2`, the guaranteed rate, the two leader
//!   conditions (group synchrony, tracking the leader), the follower-joins-group condition
//!   ([`follower_condition`]), and whether a set-up sits exactly at a bound.
//! * [`measure_sync`]: Kuramoto dispersion over seeded random starts (averaged as in the
//!   paper's Fig. 4, or as a mean of logs), the exponential rate and the offset time.
//!
//! This crate is part of the runtime: it depends on nalgebra and rand only.
#![warn(missing_docs)]

mod analysis;
mod error;
mod events;
mod graph;
mod integrate;
mod network;
mod simulation;
mod spec;
mod sync;

pub use analysis::{
    AT_BOUND_ULPS, DENSE_LIMIT, FollowerReport, GainReport, LeaderReport, LeaderSpec, Method,
    Spectrum, StabilityReport, analyse, closed_form, dense_spectrum, follower_condition,
    lanczos_spectrum, spectrum,
};
pub use error::DynamicsError;
pub use events::{Event, EventKind, parse_events};
pub use graph::{EdgeGraph, Graph, GraphKind, MAX_EDGE_OSCILLATORS};
pub use integrate::{Integrator, MAX_SUBSTEPS, Stepper};
pub use network::{Leader, Network, Scratch, rotate};
pub use simulation::Simulation;
pub use spec::GraphSource;
pub use sync::{
    Averaging, LOG_FLOOR, MAX_SYNC_BYTES, RateFit, SyncMeasurement, SyncParams, WINDOW_END_DROP,
    WINDOW_START_DROP, fit_exponential, kuramoto_dispersion, measure_slope, measure_sync,
    measure_sync_with_progress, trial_seed, wrap_angle,
};
