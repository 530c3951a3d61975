//! Scenarios: set-ups as library code, so the CLI, the demo, the viewer and embedding apps
//! run the same ones.
//!
//! The paper's nine (section 5): three characters coupled all-to-all or in a chain at, below
//! and against the contraction bound, and four members coupled all-to-all plus a leader, with
//! the coupling switched on at 5 s and a phase perturbation at 12 s in the last two.

use crate::crowd::CrowdParams;
use crate::error::{RuntimeError, param};
use crate::navigation::{AgentPlan, Follow, NavParams};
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

/// The navigation scenario names.
pub const NAVIGATION: [&str; 4] = ["circle", "crossing", "follow-path", "greeting"];

/// A navigation set-up: the crowd, the navigation parameters and every character's plan.
#[derive(Debug, Clone, PartialEq)]
pub struct NavScenario {
    /// Its name (`circle` ...).
    pub name: String,
    /// What it shows.
    pub label: String,
    /// The crowd (graph, gains, start positions and headings).
    pub crowd: CrowdParams,
    /// The navigation parameters.
    pub nav: NavParams,
    /// Per character, its plan.
    pub plans: Vec<AgentPlan>,
}

impl NavScenario {
    /// Characters in it, the leader included.
    pub fn characters(&self) -> usize {
        self.plans.len()
    }
}

/// One of the navigation scenarios, for a model of `metres_per_unit` metres per length unit
/// and `characters` characters (`None`: the scenario's own count, 24 for `circle` and
/// `crossing`, 7 for `follow-path`). Initial phases are random (the crowd's seed).
///
/// * `circle`: characters 2 m apart on a circle (radius at least 8 m) walk to the antipodal
///   point: everyone meets in the middle, the standard avoidance test. Strangers: the graph
///   is all-to-all but `k = 0` (set `k` to couple them; a coupled character walks at its
///   group's cadence and can avoid only by turning, see [`crate::navigation`]).
/// * `crossing`: two groups in blocks 1.5 m apart cross at right angles, each walking 16 m
///   (more for large groups: the blocks and the goals start far enough from the crossing
///   that the two groups' never overlap) to goals spread 1.66 m apart (so the last to arrive
///   can pass between those standing at theirs); uncoupled likewise.
/// * `follow-path`: a leader walks an S-shaped path 30 m long (3 m either side); the members
///   follow in pairs behind it, coupled all-to-all at `k = 1` (six times the contraction
///   bound for six members) with the leader driving them at `alpha = 1`: they walk different
///   paths in step.
///
/// The spacings are for bodies of the navigation's default radius (0.3 m);
/// [`navigation_for`] lays the set-up out for a model's own body.
pub fn navigation(
    name: &str,
    metres_per_unit: f64,
    characters: Option<usize>,
) -> Result<NavScenario, RuntimeError> {
    navigation_sized(
        name,
        metres_per_unit,
        characters,
        crate::navigation::DEFAULT_RADIUS_METRES,
    )
}

/// [`navigation`] laid out for `model`'s body: the spacings (1.5 m in the crossing's blocks
/// and between followers) grow to what two of its bodies need side by side, `w = 2 (r +
/// 0.09 m) + 0.2 m` for a body sweep of `r`, and the circle's (2 m) to `2 w`
/// ([`crate::CharacterModel::body_radius`]; a run's is wider than a walk's).
pub fn navigation_for(
    name: &str,
    model: &crate::model::CharacterModel,
    characters: Option<usize>,
) -> Result<NavScenario, RuntimeError> {
    let mpu = model.unit().metres_per_unit();
    navigation_sized(name, mpu, characters, model.body_radius() * mpu)
}

fn navigation_sized(
    name: &str,
    metres_per_unit: f64,
    characters: Option<usize>,
    body_radius_m: f64,
) -> Result<NavScenario, RuntimeError> {
    if !(metres_per_unit.is_finite() && metres_per_unit > 0.0) {
        return Err(param(
            "unit",
            format!("metres per unit must be > 0, got {metres_per_unit}"),
        ));
    }
    let sizes = Sizes {
        metres_per_unit,
        side_by_side: 2.0
            * (body_radius_m.max(crate::navigation::DEFAULT_RADIUS_METRES)
                + crate::navigation::SAFETY_MARGIN * crate::navigation::DEFAULT_RADIUS_METRES)
            + 0.2,
        between: 2.0
            * (body_radius_m.max(crate::navigation::DEFAULT_RADIUS_METRES)
                + crate::navigation::DEFAULT_RADIUS_METRES
                + 2.0
                    * crate::navigation::SAFETY_MARGIN
                    * crate::navigation::DEFAULT_RADIUS_METRES)
            + 0.5,
    };
    let count = |default: usize, min: usize| -> Result<usize, RuntimeError> {
        let n = characters.unwrap_or(default);
        if n < min {
            return Err(param(
                "characters",
                format!("scenario {name} needs at least {min}, got {n}"),
            ));
        }
        Ok(n)
    };
    let nav = NavParams::for_unit(metres_per_unit);
    let (crowd, plans, label) = match name {
        "circle" => circle_scenario(count(24, 2)?, &sizes)?,
        "crossing" => crossing_scenario(count(24, 2)?, &sizes)?,
        "follow-path" => follow_path_scenario(count(7, 2)?, &sizes)?,
        "greeting" => {
            let n = count(4, 2)?;
            if !n.is_multiple_of(2) {
                return Err(param(
                    "characters",
                    format!("scenario greeting meets in pairs: an even count, got {n}"),
                ));
            }
            greeting_scenario(n, &sizes)?
        }
        other => {
            return Err(param(
                "scenario",
                format!(
                    "unknown navigation scenario `{other}`: expected circle, crossing, follow-path or greeting"
                ),
            ));
        }
    };
    Ok(NavScenario {
        name: name.to_string(),
        label,
        crowd,
        nav,
        plans,
    })
}

/// The distances of the navigation scenarios, for one model.
struct Sizes {
    metres_per_unit: f64,
    /// What two bodies side by side need, metres (the avoidance's margin included).
    side_by_side: f64,
    /// What a walker needs to pass between two standing (the standing body at the default
    /// radius), metres.
    between: f64,
}

impl Sizes {
    /// `metres` in model units.
    fn m(&self, metres: f64) -> f64 {
        metres / self.metres_per_unit
    }

    /// `metres`, or two bodies side by side if they need more, in model units.
    fn apart(&self, metres: f64) -> f64 {
        self.m(metres.max(self.side_by_side))
    }
}

/// The heading that faces `to` from `from`.
fn heading_to(from: [f64; 2], to: [f64; 2]) -> f64 {
    (to[0] - from[0]).atan2(to[1] - from[1])
}

/// One more character, starting at `start` facing `goal`, and walking there.
fn walk_to(p: &mut CrowdParams, plans: &mut Vec<AgentPlan>, start: [f64; 2], goal: [f64; 2]) {
    p.positions.push(start);
    p.headings_rad.push(heading_to(start, goal));
    plans.push(AgentPlan {
        waypoints: vec![goal],
        ..AgentPlan::default()
    });
}

/// How far from the meeting point each of a greeting pair stands, metres.
pub const GREETING_STAND_METRES: f64 = 0.7;
/// How far apart a greeting pair starts, metres.
pub const GREETING_START_METRES: f64 = 12.0;

/// `greeting`: `n / 2` pairs walk towards each other, side by side 3 m apart (or what two
/// bodies need); each pair's goals face each other across its meeting point
/// ([`GREETING_STAND_METRES`] from it). The greeting itself (who waves and bows, and the walk
/// on) is [`crate::greeting::Greeting`]'s.
fn greeting_scenario(
    n: usize,
    size: &Sizes,
) -> Result<(CrowdParams, Vec<AgentPlan>, String), RuntimeError> {
    let lateral = size.apart(3.0);
    let (half, stand) = (
        size.m(0.5 * GREETING_START_METRES),
        size.m(GREETING_STAND_METRES),
    );
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, n)?, 0.0);
    let mut plans = Vec::with_capacity(n);
    for pair in 0..n / 2 {
        let x = lateral * (pair as f64 - 0.5 * (n / 2 - 1) as f64);
        walk_to(&mut p, &mut plans, [x, -half], [x, -stand]);
        walk_to(&mut p, &mut plans, [x, half], [x, stand]);
    }
    Ok((
        p,
        plans,
        format!(
            "{} pairs walk towards each other from {GREETING_START_METRES} m apart, meet, greet and walk on",
            n / 2
        ),
    ))
}

/// `circle`: `n` characters on a circle walk to the antipodal point.
fn circle_scenario(
    n: usize,
    size: &Sizes,
) -> Result<(CrowdParams, Vec<AgentPlan>, String), RuntimeError> {
    // Two side-by-side widths apart: as much room about each body as the paper's set-up
    // gives a 0.3 m disc at 2 m (a run's sweep would stand shoulder to shoulder at 2 m,
    // and 24 of them meeting in the middle could not pass).
    let radius = (size.apart(2.0).max(size.m(2.0 * size.side_by_side)) * n as f64
        / std::f64::consts::TAU)
        .max(size.m(8.0));
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, n)?, 0.0);
    let mut plans = Vec::with_capacity(n);
    for i in 0..n {
        let t = std::f64::consts::TAU * i as f64 / n as f64;
        let start = [radius * t.cos(), radius * t.sin()];
        let goal = [-start[0], -start[1]];
        walk_to(&mut p, &mut plans, start, goal);
    }
    Ok((
        p,
        plans,
        format!(
            "{n} characters on a circle of radius {:.1} m walk to the antipodal point",
            radius * size.metres_per_unit
        ),
    ))
}

/// `crossing`: two groups cross at right angles.
fn crossing_scenario(
    n: usize,
    size: &Sizes,
) -> Result<(CrowdParams, Vec<AgentPlan>, String), RuntimeError> {
    let groups = [n / 2 + n % 2, n / 2];
    let spacing = size.apart(1.5);
    // The goals are spread so that the last to arrive can pass between those who
    // stand at theirs: two bodies' widths and the avoidance's margins.
    let goal_spacing = size.m(size.between).max(spacing);
    // Each group a block of `cols x rows` (the first group's is the larger); the
    // blocks start `half` from the crossing, and so do the goals: far enough that
    // neither the blocks nor the goals of the two groups overlap, whatever the count
    // (8 m at least: 24 characters keep the layout of the paper's set-up).
    let block = |size: usize| {
        let cols = (size as f64).sqrt().ceil() as usize;
        (cols, size.div_ceil(cols.max(1)))
    };
    let (cols0, rows0) = block(groups[0]);
    let extent = (rows0.saturating_sub(1) + cols0.saturating_sub(1)) as f64 / 2.0 + 1.0;
    let half = size.m(8.0).max(extent * spacing.max(goal_spacing));
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, n)?, 0.0);
    let mut plans = Vec::with_capacity(n);
    for (g, &size) in groups.iter().enumerate() {
        let (cols, rows) = block(size);
        for k in 0..size {
            // Across and along the group's direction, centred on its start.
            let across = (k % cols) as f64 - (cols - 1) as f64 / 2.0;
            let along = -((k / cols) as f64 - (rows - 1) as f64 / 2.0);
            let (a, b) = (across * spacing, along * spacing);
            let (ga, gb) = (across * goal_spacing, along * goal_spacing);
            let (start, goal) = if g == 0 {
                ([-half + b, a], [half + gb, ga])
            } else {
                ([a, -half + b], [ga, half + gb])
            };
            walk_to(&mut p, &mut plans, start, goal);
        }
    }
    Ok((
        p,
        plans,
        format!(
            "two groups of {} and {} cross at right angles",
            groups[0], groups[1]
        ),
    ))
}

/// `follow-path`: a leader walks an S-shaped path and the others follow it in pairs.
fn follow_path_scenario(
    n: usize,
    size: &Sizes,
) -> Result<(CrowdParams, Vec<AgentPlan>, String), RuntimeError> {
    let members = n - 1;
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, members)?, 1.0);
    p.leader_alpha = Some(1.0);
    let path: Vec<[f64; 2]> = (0..=30)
        .map(|z| {
            let z = z as f64;
            [
                size.m(3.0 * (std::f64::consts::TAU * z / 20.0).sin()),
                size.m(z),
            ]
        })
        .collect();
    let start = path[0];
    let heading = heading_to(path[0], path[1]);
    let (s, c) = heading.sin_cos();
    let mut plans = Vec::with_capacity(n);
    for k in 0..members {
        let offset = [
            if k % 2 == 0 { -0.5 } else { 0.5 } * size.apart(1.5),
            -size.apart(1.5) * (k / 2 + 1) as f64,
        ];
        // In the leader's frame: right (-c, s), forward (s, c), as the slots are.
        p.positions.push([
            start[0] - offset[0] * c + offset[1] * s,
            start[1] + offset[0] * s + offset[1] * c,
        ]);
        p.headings_rad.push(heading);
        plans.push(AgentPlan {
            follow: Some(Follow {
                leader: members,
                offset,
            }),
            ..AgentPlan::default()
        });
    }
    p.positions.push(start);
    p.headings_rad.push(heading);
    plans.push(AgentPlan {
        waypoints: path[1..].to_vec(),
        ..AgentPlan::default()
    });
    Ok((
        p,
        plans,
        format!(
            "a leader walks an S-shaped path; {members} members follow it in pairs, coupled to it"
        ),
    ))
}

/// The styles demo: a group of six walking in mixed styles, all-to-all at `k = 0.5`, and one
/// character (0) morphing from `normal` to `exhausted` over 5 s from t = 3 s while staying in
/// step; needs a model of several styles with those two (`primo train` on the style set's
/// walks).
#[derive(Debug, Clone, PartialEq)]
pub struct StyleScenario {
    /// A one-line description.
    pub label: String,
    /// The crowd's parameters.
    pub params: CrowdParams,
    /// Each character's starting weights.
    pub mixes: Vec<crate::style::StyleMix>,
    /// The morph.
    pub events: Vec<crate::style::StyleEvent>,
}

/// The name `primo simulate --scenario` knows the styles demo by.
pub const STYLE_SCENARIO: &str = "styles-morph";

/// The styles demo for a model whose styles are `names` ([`StyleScenario`]).
pub fn styles_morph(names: &[String]) -> Result<StyleScenario, RuntimeError> {
    use crate::style::{StyleEvent, StyleMix};
    let find = |s: &str| {
        names.iter().position(|n| n == s).ok_or_else(|| {
            param(
                "scenario",
                format!(
                    "{STYLE_SCENARIO} needs styles `normal` and `exhausted`; the model has {}",
                    names.join(", ")
                ),
            )
        })
    };
    let (normal, exhausted) = (find("normal")?, find("exhausted")?);
    let n = 6;
    let graph = Graph::standard(GraphKind::AllToAll, n)?;
    let mut params = CrowdParams::new(graph, 0.5);
    params.spacing = 120.0;
    params.initial_phases_rad = (0..n).map(|i| 0.4 * i as f64).collect();
    let others: Vec<usize> = (0..names.len())
        .filter(|&k| k != normal && k != exhausted)
        .collect();
    let mut mixes = vec![StyleMix::pure(normal)];
    for i in 1..n {
        let mix = match others.get(i - 1) {
            Some(&k) if i % 2 == 1 => StyleMix::pure(k),
            Some(&k) => StyleMix::new(&[(k, 0.5), (normal, 0.5)])?,
            None => StyleMix::pure(normal),
        };
        mixes.push(mix);
    }
    Ok(StyleScenario {
        label: format!(
            "{n} characters in mixed styles, all-to-all k = 0.5; character 0 morphs from normal to exhausted over 5 s from t = 3 s"
        ),
        params,
        mixes,
        events: vec![StyleEvent {
            time_secs: 3.0,
            character: Some(0),
            mix: StyleMix::pure(exhausted),
            duration_secs: 5.0,
        }],
    })
}
