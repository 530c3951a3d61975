//! Scenarios: set-ups as library code, so the CLI, the demo, the viewer and embedding apps
//! run the same ones.
//!
//! The paper's nine (section 5): three characters coupled all-to-all or in a chain at, below
//! and against the contraction bound, and four members coupled all-to-all plus a leader, with
//! the coupling switched on at 5 s and a phase perturbation at 12 s in the last two.

use crate::crowd::CrowdParams;
use crate::error::{RuntimeError, param};
use primo_dynamics::{Event, EventKind, Graph, GraphKind};

/// The paper's scenario names.
pub const PAPER: [&str; 9] = [
    "movie1", "movie2", "movie3", "movie4", "movie5", "movie6", "movie7", "movie8", "movie9",
];

/// How long a scenario's phase perturbations are spread over, seconds (see
/// [`EventKind::PerturbPhase`]). A quarter cycle over 2 s runs a 1.1 s gait cycle about 14 %
/// faster meanwhile, so no joint moves much faster than it does in the walk itself (the
/// knee's swing is the fastest: about 9 degrees per 60 Hz frame in the shared walk).
pub const PERTURBATION_SECS: f64 = 2.0;

/// A set-up: graph, gains, leader and events.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Its name (`movie1` ...).
    pub name: String,
    /// What it shows.
    pub label: String,
    /// The group graph (members only).
    pub graph: Graph,
    /// The group gain.
    pub k: f64,
    /// The leader's gain, when there is a leader.
    pub leader_alpha: Option<f64>,
    /// Events on the timeline.
    pub events: Vec<Event>,
}

impl Scenario {
    /// Crowd parameters for this set-up (seed 1; change the rest as needed).
    pub fn params(&self) -> CrowdParams {
        let mut p = CrowdParams::new(self.graph.clone(), self.k);
        p.leader_alpha = self.leader_alpha;
        p.events = self.events.clone();
        p
    }

    /// Characters in it, the leader included.
    pub fn characters(&self) -> usize {
        self.graph.len() + usize::from(self.leader_alpha.is_some())
    }
}

/// One of the paper's nine scenarios, `movie1` .. `movie9`.
pub fn paper(name: &str) -> Result<Scenario, RuntimeError> {
    let all = |n| Graph::standard(GraphKind::AllToAll, n);
    let chain = |n| Graph::standard(GraphKind::Chain, n);
    let perturb = |who: usize| {
        vec![
            Event {
                time_secs: 0.0,
                kind: EventKind::Coupling(false),
            },
            Event {
                time_secs: 5.0,
                kind: EventKind::Coupling(true),
            },
            Event {
                time_secs: 12.0,
                kind: EventKind::PerturbPhase {
                    oscillator: who,
                    angle_rad: std::f64::consts::FRAC_PI_2,
                    duration_secs: PERTURBATION_SECS,
                },
            },
        ]
    };
    let (graph, k, leader_alpha, events, label) = match name {
        "movie1" => (
            all(3)?,
            0.334,
            None,
            vec![],
            "all-to-all, 3 characters, k = 0.334 (meets k > 1/3)",
        ),
        "movie2" => (
            all(3)?,
            0.111,
            None,
            vec![],
            "all-to-all, 3 characters, k = 0.111 (violates the bound)",
        ),
        "movie3" => (
            all(3)?,
            -2.0,
            None,
            vec![],
            "all-to-all, 3 characters, k = -2.0 (repulsive)",
        ),
        "movie4" => (
            chain(3)?,
            1.0,
            None,
            vec![],
            "chain, 3 characters, k = 1.0 (exactly at the bound k > 1)",
        ),
        "movie5" => (
            chain(3)?,
            0.333,
            None,
            vec![],
            "chain, 3 characters, k = 0.333 (violates the bound)",
        ),
        "movie6" => (
            all(4)?,
            0.01,
            Some(0.0),
            vec![],
            "4 members + leader, k = 0.01, alpha = 0",
        ),
        "movie7" => (
            all(4)?,
            0.01,
            Some(1.0),
            vec![],
            "4 members + leader, k = 0.01, alpha = 1",
        ),
        "movie8" => (
            all(4)?,
            0.2,
            Some(0.25),
            perturb(4),
            "4 members + leader, k = 0.2, alpha = 0.25; coupling on at 5 s, leader perturbed at 12 s",
        ),
        "movie9" => (
            all(4)?,
            0.2,
            Some(0.25),
            perturb(0),
            "4 members + leader, k = 0.2, alpha = 0.25; coupling on at 5 s, member 0 perturbed at 12 s",
        ),
        other => {
            return Err(param(
                "scenario",
                format!("unknown scenario `{other}`: expected movie1 .. movie9"),
            ));
        }
    };
    Ok(Scenario {
        name: name.to_string(),
        label: label.to_string(),
        graph,
        k,
        leader_alpha,
        events,
    })
}
