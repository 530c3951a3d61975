//! Navigation: characters that walk to goals along waypoints, follow a leader, and avoid
//! each other, as a [`Controller`] of the crowd.
//!
//! Every frame, for every character:
//!
//! 1. **Preferred velocity.** Towards its next waypoint at its preferred speed (a waypoint
//!    counts as passed within twice the turning radius, or walked by within twice that and
//!    nearer the waypoint after it than the waypoint itself is; the last one, the goal, within
//!    [`NavParams::goal_tolerance`]). A waypoint inside one of the character's turning
//!    circles cannot be reached by turning towards it, so the character walks on until it is
//!    outside. A character that follows another walks towards its slot (an offset in the
//!    leader's frame) with the leader's velocity plus a correction of the slot error. Near
//!    its goal a character comes to rest ([`crate::stand`]) from where the stop ends at the
//!    goal (a stop from speed `v` covers `v T / 2`, `T` one gait cycle) and stands; a goal
//!    close by inside a turning circle is not circled: it stops, turns on the spot to face
//!    it and walks the rest. It counts as arrived once it stands within
//!    [`NavParams::goal_tolerance`]; send it elsewhere with [`Navigation::set_waypoints`] and
//!    it starts from standing. A follower stands while its leader does. One without
//!    waypoints walks on.
//! 2. **Keep right.** When the way along the preferred velocity is blocked (a neighbour
//!    within reach before twice the horizon), the preferred velocity turns right by up to
//!    [`NavParams::keep_right_rad`], the more the sooner the contact. A shared convention is
//!    what lets walkers that cannot stop make way for each other: a crowd meeting in the
//!    middle goes round it like a roundabout instead of jamming.
//! 3. **Avoidance.** ORCA ([`crate::avoidance`]) among the nearest [`MAX_NEIGHBOURS`]
//!    neighbours (found through a spatial hash, so the cost is linear in the crowd), with a
//!    time horizon of [`NavParams::horizon_secs`]. A walker is not the holonomic disc ORCA
//!    assumes: it cannot stop and it turns at a bounded rate. So the velocities it may pick
//!    are those it reaches within [`REACTION_SECS`] (a heading the heading dynamics reach in
//!    that time from a straight walk, [`crate::heading::HeadingParams::turn_within_secs`],
//!    and at least its slowest speed forward: hard constraints of the linear program), the
//!    positions it plans with are its root smoothed along the path (the pelvis sways and
//!    surges within a step), and its radius is enlarged by [`SAFETY_MARGIN`] for what is
//!    left of the difference between the velocity asked for and the one the legs deliver.
//!    **Bodies.** Each character's radius is its body's sweep over the gait cycle
//!    ([`crate::CharacterModel::body_radius`]: the widest reach of any joint about the
//!    pelvis, a run's trailing foot included) or [`NavParams::radius`], whichever is wider;
//!    one standing at its goal is avoided at [`NavParams::radius`] (a standing body's reach),
//!    as far as its gait has come to rest. Members of one coupled group (followers and their
//!    leader) keep twice [`NavParams::radius`] between them: their formation is laid out for
//!    their bodies ([`crate::scenario::navigation_for`]), and the sweep discs would push them
//!    out of their slots.
//!    **Giving way**: a walker that would meet a neighbour's body (the two sweeps) within the
//!    time a stop takes, along the velocity ORCA gives it or the one it walks now, stops and
//!    stands ([`crate::stand`]), turns on the spot to the way out (the avoiding velocity
//!    without the walker's reach), and walks on once it faces that way and it is clear for
//!    twice that time, or straight on as soon as the way it faces is clear so long, or after
//!    3 s unless a contact is half that time ahead (two that wait for each other do not wait
//!    forever, and neither walks into the other). For 1 s after, it gives way again only to
//!    a contact a quarter of that time ahead along the way it walks. Already within a
//!    neighbour's sweep (the sweeps are the widest reach in any direction), a contact is
//!    where it would come half as close again, so it can walk out along the other. One that
//!    comes no closer to its goal for 4 s (carried along by a group it cannot turn through,
//!    not while it gives way) stops and turns to it the same way. A standing character does
//!    not avoid: ORCA leaves all of the avoidance to the one that moves, and one standing
//!    beyond a walker's goal is not in its way.
//! 4. **Input.** The new velocity's direction is the heading to turn towards (the heading
//!    dynamics of [`crate::heading`] turn the character there at a bounded rate and
//!    acceleration); its speed along the current heading, divided by the model's ground
//!    speed, is the cadence (clamped to [`CADENCE_RANGE`]). A character slows down while it
//!    turns sharply and walks between 0.75 and 1.25 times its learned speed through the
//!    cadence, with the stride the clip taught.
//!
//! **Coupling and navigation.** The oscillators stay on the coupling graph whatever paths
//! the characters walk, so a character the coupling pulls (see `Network::pull_on`) walks at
//! its group's cadence: its leader's when a leader drives the group (the followers'
//! frequencies change with the leader's, so they stay in step), else the learned one. Its
//! speed changes by the stride instead, up to a tenth either way
//! ([`crate::control::STRIDE_RANGE`]): enough for a member on the outside of a curve, or one
//! catching up with its slot, while the feet stay locked by IK. The groups' phases converge
//! as the contraction bounds say, on any paths
//! (`follow-path`: members on their own paths locked to the leader). Characters that
//! should be free to slow down and speed up to get past each other (strangers crossing a
//! square) are left uncoupled, as the `circle` and `crossing` scenarios are.

use crate::avoidance::{Disc, Grid, MAX_NEIGHBOURS, Reach, avoiding_velocity};
use crate::control::{CADENCE_RANGE, ControlInput, Controller, CrowdView, STRIDE_RANGE};
use crate::crowd::{Crowd, MAX_EXTENT};
use crate::error::{RuntimeError, param};

mod members;
pub use members::add_characters;

/// A character's avoidance radius in metres unless told otherwise.
pub const DEFAULT_RADIUS_METRES: f64 = 0.3;
/// How close to its goal a character counts as arrived, metres (default).
pub const DEFAULT_GOAL_TOLERANCE_METRES: f64 = 0.5;
/// How far a character aims to its right when its way is blocked, radians (default).
pub const DEFAULT_KEEP_RIGHT_RAD: f64 = 0.5;
/// ORCA's time horizon, seconds (default).
pub const DEFAULT_HORIZON_SECS: f64 = 3.0;
/// The avoidance keeps this fraction of the navigation's radius more between characters than
/// their bodies need:
/// the legs deliver the velocity ORCA asks for only after turning (module docs).
pub const SAFETY_MARGIN: f64 = 0.3;
/// A character's velocity is chosen among those it reaches within this time: its heading
/// turns at most this long at the crowd's turn rate.
pub const REACTION_SECS: f64 = 0.5;
/// How quickly the position the avoidance plans with follows the root, seconds.
const PATH_SMOOTHING_SECS: f64 = 0.6;
/// How fast a follower closes the gap to its slot: the slot error's share of the velocity
/// per second.
const SLOT_GAIN_PER_SEC: f64 = 0.8;

/// How the navigation works, in the model's length unit.
#[derive(Debug, Clone, PartialEq)]
pub struct NavParams {
    /// The least avoidance radius of a character: each one's is this or its model's body
    /// sweep ([`crate::CharacterModel::body_radius`]: the widest reach of its arms and legs
    /// about the pelvis over the cycle), whichever is larger; two characters' roots stay at
    /// least the sum of theirs apart.
    pub radius: f64,
    /// ORCA's time horizon: velocities are chosen to stay clear for this long.
    pub horizon_secs: f64,
    /// How close to its goal a character counts as arrived.
    pub goal_tolerance: f64,
    /// Keep to one side: when the way to its waypoint is blocked within twice the horizon, a
    /// character aims this many radians to its right (negative: to its left), fading out as
    /// the way clears. A shared convention is what lets walkers that cannot stop make way
    /// for each other (a crowd meeting in the middle goes round it like a roundabout) instead
    /// of all slowing down in front of each other.
    pub keep_right_rad: f64,
    /// Neighbours further away than this are not considered (`0`: as far as two
    /// characters at their fastest can close within the horizon).
    pub neighbour_distance: f64,
}

impl NavParams {
    /// The defaults for a character of `unit_metres` metres per model unit: radius 0.3 m,
    /// horizon 3 s, goal tolerance 0.5 m, keep right 0.5 rad, neighbour distance automatic.
    pub fn for_unit(metres_per_unit: f64) -> NavParams {
        NavParams {
            radius: DEFAULT_RADIUS_METRES / metres_per_unit,
            horizon_secs: DEFAULT_HORIZON_SECS,
            goal_tolerance: DEFAULT_GOAL_TOLERANCE_METRES / metres_per_unit,
            keep_right_rad: DEFAULT_KEEP_RIGHT_RAD,
            neighbour_distance: 0.0,
        }
    }

    /// Check every field (finite, positive where it must be, within [`MAX_EXTENT`]); the
    /// error names the field. [`Navigation::new`] calls it.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= MAX_EXTENT {
                Ok(())
            } else {
                Err(param(name, format!("must be finite and > 0, got {v}")))
            }
        };
        positive("radius", self.radius)?;
        positive("horizon", self.horizon_secs)?;
        positive("goal tolerance", self.goal_tolerance)?;
        if !(self.keep_right_rad.is_finite() && self.keep_right_rad.abs() <= 1.0) {
            return Err(param(
                "keep right",
                format!(
                    "must be between -1 and 1 radians, got {}",
                    self.keep_right_rad
                ),
            ));
        }
        if !(self.neighbour_distance.is_finite()
            && self.neighbour_distance >= 0.0
            && self.neighbour_distance <= MAX_EXTENT)
        {
            return Err(param(
                "neighbour distance",
                format!("must be finite and >= 0, got {}", self.neighbour_distance),
            ));
        }
        Ok(())
    }
}

/// A character following another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Follow {
    /// The character followed.
    pub leader: usize,
    /// The slot: `(right, forward)`, model units. Behind the leader (`forward < 0`) the slot
    /// is on the leader's trail, `-forward` back along the way it walked and `right` to the
    /// side of it there, so a follower walks the leader's path (and as far as the leader on
    /// a bend, which matters: in step, it walks at the leader's speed); level with or ahead
    /// of the leader, the slot is in the leader's frame.
    pub offset: [f64; 2],
}

/// Spacing of the points of a leader's trail, metres.
const TRAIL_STEP_METRES: f64 = 0.1;

/// The way a leader walked: points at least [`TRAIL_STEP_METRES`] apart, oldest first, as
/// long as its furthest follower is behind it plus a little. Sized at build time.
#[derive(Debug, Clone)]
struct Trail {
    points: std::collections::VecDeque<[f64; 2]>,
    /// Arc length from the oldest point to the newest.
    length: f64,
    keep: f64,
    step: f64,
}

impl Trail {
    /// A trail that came straight along `heading` to `at`, `keep` long.
    fn new(at: [f64; 2], heading: f64, keep: f64, step: f64) -> Trail {
        let (s, c) = heading.sin_cos();
        let count = (keep / step).ceil() as usize + 1;
        let mut points = std::collections::VecDeque::with_capacity(count + 4);
        for k in (0..count).rev() {
            let d = k as f64 * step;
            points.push_back([at[0] - s * d, at[1] - c * d]);
        }
        Trail {
            points,
            length: (count - 1) as f64 * step,
            keep,
            step,
        }
    }

    fn push(&mut self, p: [f64; 2]) {
        let Some(&last) = self.points.back() else {
            return;
        };
        let d = length(p[0] - last[0], p[1] - last[1]);
        if d < self.step {
            return;
        }
        self.points.push_back(p);
        self.length += d;
        while self.points.len() > 2 {
            let (a, b) = (self.points[0], self.points[1]);
            let first = length(b[0] - a[0], b[1] - a[1]);
            if self.length - first < self.keep {
                break;
            }
            self.points.pop_front();
            self.length -= first;
        }
    }

    /// The point `back` behind `head` along the trail, and the unit direction of travel
    /// there.
    fn behind(&self, head: [f64; 2], back: f64) -> ([f64; 2], [f64; 2]) {
        let mut to = head;
        let mut left = back;
        for k in (0..self.points.len()).rev() {
            let from = self.points[k];
            let seg = length(to[0] - from[0], to[1] - from[1]);
            if seg > 1e-12 {
                let t = [(to[0] - from[0]) / seg, (to[1] - from[1]) / seg];
                if seg >= left {
                    return ([to[0] - t[0] * left, to[1] - t[1] * left], t);
                }
                left -= seg;
                if k == 0 {
                    return ([from[0] - t[0] * left, from[1] - t[1] * left], t);
                }
            }
            to = from;
        }
        (head, [0.0, 1.0])
    }
}

/// Where one character goes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AgentPlan {
    /// Ground points `(x, z)` to walk through in turn; the last is the goal. Empty: walk on
    /// (as the heading input says, straight ahead by default).
    pub waypoints: Vec<[f64; 2]>,
    /// Preferred ground speed, model units per second (`None`: the model's own walking
    /// speed). Must lie within what the cadence range allows.
    pub speed_per_sec: Option<f64>,
    /// Preferred ground speed as a multiple of the model's own (0.75 to 1.25, the cadence
    /// range), for plans that fit any model; `speed_per_sec` wins when both are given.
    pub speed_scale: Option<f64>,
    /// Follow another character instead of waypoints.
    pub follow: Option<Follow>,
}

/// Per character, what the navigation keeps between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AgentState {
    /// Index of the waypoint walked to.
    next: usize,
    /// When the character stood at its goal.
    arrived_secs: Option<f64>,
    /// Coming to rest at the goal (committed: it stands, then counts as arrived if within
    /// the goal tolerance, else walks on to it).
    stopping: bool,
    /// The cadence it was walking at when it began to stop (kept while it stops, so the
    /// stop covers the distance it was started for).
    stop_cadence: f64,
    /// Standing short of the goal: turning on the spot to face it before walking on.
    facing: bool,
    /// The closest it has come to its goal, and when.
    best_distance: f64,
    best_secs: f64,
    /// Giving way (standing until the way is clear) for this long, seconds.
    yield_secs: Option<f64>,
    /// Walking on after giving way: how long it gives way again only to a close contact.
    walk_on_secs: f64,
    /// The smallest distance to a neighbour seen this frame.
    nearest: f64,
}

/// Per character, what the navigation reads each frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Agent {
    /// Slowest and fastest ground speed, and the speed at cadence 1.
    min_speed: f64,
    max_speed: f64,
    unit_speed: f64,
    preferred: f64,
    /// Ground distance per cycle.
    stride: f64,
    /// Radius of the tightest turn at the slowest speed.
    turn_radius: f64,
    /// How long the gait takes to come to rest, seconds ([`crate::stand`]).
    ramp_secs: f64,
    /// Its avoidance radius: the navigation's, or its body's sweep if wider.
    radius: f64,
}

/// The navigation controller: see the module docs. Build it for a crowd with
/// [`Navigation::new`], then step the crowd with [`Crowd::step_with`].
#[derive(Debug, Clone)]
pub struct Navigation {
    params: NavParams,
    plans: Vec<AgentPlan>,
    agents: Vec<Agent>,
    state: Vec<AgentState>,
    positions: Vec<[f64; 2]>,
    velocities: Vec<[f64; 2]>,
    headings: Vec<f64>,
    /// Per character: the sine and cosine of its heading (its forward direction, `[x, z]`).
    forwards: Vec<[f64; 2]>,
    speeds: Vec<f64>,
    /// The speed each would walk at its full gait level (the legs' pace).
    paces: Vec<f64>,
    /// Each one's gait ramp ([`crate::stand`]; the gait level is its smoothstep).
    ramps: Vec<f64>,
    /// Whether each was asked to stand last frame (it then does not avoid: the others
    /// take all of the avoidance).
    resting: Vec<bool>,
    /// Each one's body radius as the others avoid it this frame ([`Frame::body_radius`]).
    body_radii: Vec<f64>,
    /// The cadence each was asked for last frame.
    cadences: Vec<f64>,
    /// The trails of the characters followed from behind, and per character its trail.
    trails: Vec<Trail>,
    trail_of: Vec<Option<usize>>,
    /// The roots where they are (`positions` are smoothed along the gait).
    roots: Vec<[f64; 2]>,
    pulled: Vec<bool>,
    /// Per character, its coupling group (a connected component of the graph, with the
    /// leader that drives it).
    group: Vec<usize>,
    /// Per group: the leader that sets its pace, and the cadence this frame.
    pace_setter: Vec<Option<usize>>,
    group_pace: Vec<f64>,
    last_phases: Vec<f64>,
    /// Per character: its handle in the crowd ([`Navigation::sync`]).
    ids: Vec<crate::crowd::CharacterId>,
    last_time_secs: f64,
    grid: Grid,
    neighbour_distance: f64,
    turn_rate: f64,
    /// How far a character turns within [`REACTION_SECS`] by the crowd's heading dynamics.
    reach_turn_rad: f64,
    /// How long the heading dynamics lag behind a steady turn (`2 / w`), seconds.
    heading_lag_secs: f64,
    min_distance: f64,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    parallel: bool,
}

fn character(index: usize, field: &str, message: impl Into<String>) -> RuntimeError {
    RuntimeError::Character {
        index,
        field: field.to_owned(),
        message: message.into(),
    }
}

fn finite_point(p: [f64; 2]) -> bool {
    p.iter().all(|v| v.is_finite() && v.abs() <= MAX_EXTENT)
}

impl AgentState {
    /// A character at its start: heading for its first waypoint, nowhere near anyone yet.
    fn start() -> AgentState {
        AgentState {
            next: 0,
            arrived_secs: None,
            stopping: false,
            stop_cadence: 1.0,
            facing: false,
            best_distance: f64::INFINITY,
            best_secs: 0.0,
            yield_secs: None,
            walk_on_secs: 0.0,
            nearest: f64::INFINITY,
        }
    }
}

impl Navigation {
    /// Navigation for `crowd`, one plan per character. Refuses (naming the character and
    /// the field) a plan with a non-finite waypoint, a speed the model cannot walk, a leader
    /// that does not exist or a circle of followers, and characters that start closer than
    /// two radii.
    pub fn new(
        crowd: &Crowd,
        params: NavParams,
        plans: Vec<AgentPlan>,
    ) -> Result<Navigation, RuntimeError> {
        params.validate()?;
        let n = crowd.len();
        if plans.len() != n {
            return Err(param(
                "plans",
                format!("{} plans for {n} characters", plans.len()),
            ));
        }
        let agents = (0..n)
            .map(|i| Navigation::agent(crowd, &params, &plans[i], n, i))
            .collect::<Result<Vec<Agent>, RuntimeError>>()?;
        let body_radii = agents.iter().map(|a| a.radius).collect();
        Navigation::check_followers(&plans)?;
        let reach =
            2.0 * agents.iter().map(|a| a.max_speed).fold(0.0, f64::max) * params.horizon_secs;
        let neighbour_distance = if params.neighbour_distance > 0.0 {
            params.neighbour_distance
        } else {
            reach
                + 2.0 * agents.iter().map(|a| a.radius).fold(0.0, f64::max)
                + 2.0 * SAFETY_MARGIN * params.radius
        };
        let (group, pace_setter) = coupling_groups(crowd.network());
        let (trails, trail_of) = Navigation::trails(crowd, &plans);
        let mut nav = Navigation {
            trails,
            trail_of,
            group_pace: vec![1.0; pace_setter.len()],
            group,
            pace_setter,
            grid: Grid::new(n, neighbour_distance),
            params,
            plans,
            agents,
            state: vec![AgentState::start(); n],
            positions: vec![[0.0; 2]; n],
            velocities: vec![[0.0; 2]; n],
            headings: vec![0.0; n],
            forwards: vec![[0.0, 1.0]; n],
            speeds: vec![0.0; n],
            paces: vec![0.0; n],
            ramps: vec![1.0; n],
            resting: vec![false; n],
            body_radii,
            cadences: vec![1.0; n],
            pulled: vec![false; n],
            roots: vec![[0.0; 2]; n],
            last_phases: vec![f64::NAN; n],
            ids: crowd.ids().to_vec(),
            last_time_secs: f64::NEG_INFINITY,
            neighbour_distance,
            turn_rate: crowd.max_turn_rate_rad_per_sec(),
            reach_turn_rad: crowd
                .heading_params()
                .turn_within_secs(REACTION_SECS)
                .min(1.4),
            heading_lag_secs: 2.0 / crowd.heading_params().natural_freq_rad_per_sec,
            min_distance: f64::INFINITY,
            parallel: false,
        };
        nav.gather(&crowd.view(), crowd.inputs());
        nav.check_start()?;
        Ok(nav)
    }

    /// Character `i`'s walker from its plan and model, or the error naming the plan's field.
    fn agent(
        crowd: &Crowd,
        params: &NavParams,
        plan: &AgentPlan,
        n: usize,
        i: usize,
    ) -> Result<Agent, RuntimeError> {
        if let Some(k) = plan.waypoints.iter().position(|w| !finite_point(*w)) {
            return Err(character(
                i,
                "waypoints",
                format!(
                    "waypoint {k} is {:?}; coordinates must be finite and within {MAX_EXTENT:e}",
                    plan.waypoints[k]
                ),
            ));
        }
        let m = crowd.character_model(i);
        let unit_speed = m.ground_speed_per_sec();
        if !(unit_speed.is_finite() && unit_speed > 0.0) {
            return Err(character(
                i,
                "model",
                "its model does not walk (no ground speed with the feet planted); it cannot navigate",
            ));
        }
        let (min_speed, max_speed) = (unit_speed * CADENCE_RANGE.0, unit_speed * CADENCE_RANGE.1);
        if let Some(scale) = plan.speed_scale
            && !(scale.is_finite()
                && scale >= CADENCE_RANGE.0 * (1.0 - 1e-9)
                && scale <= CADENCE_RANGE.1 * (1.0 + 1e-9))
        {
            return Err(character(
                i,
                "speed_scale",
                format!(
                    "{scale} is outside {} to {} (multiples of the model's own speed, {unit_speed:.4} units/s)",
                    CADENCE_RANGE.0, CADENCE_RANGE.1
                ),
            ));
        }
        let preferred = plan
            .speed_per_sec
            .unwrap_or(unit_speed * plan.speed_scale.unwrap_or(1.0));
        if !(preferred.is_finite()
            && preferred >= min_speed * (1.0 - 1e-9)
            && preferred <= max_speed * (1.0 + 1e-9))
        {
            return Err(character(
                i,
                "speed",
                format!(
                    "{preferred} is outside what its model walks: {min_speed:.4} to {max_speed:.4} units/s (0.75 to 1.25 times its learned speed)"
                ),
            ));
        }
        if let Some(f) = plan.follow {
            if f.leader >= n || f.leader == i {
                return Err(character(
                    i,
                    "follow",
                    format!(
                        "leader {} is not another character (there are {n})",
                        f.leader
                    ),
                ));
            }
            if !finite_point(f.offset) {
                return Err(character(i, "follow", "the offset must be finite"));
            }
        }
        let turn_rate = crowd.max_turn_rate_rad_per_sec();
        Ok(Agent {
            min_speed,
            max_speed,
            unit_speed,
            preferred,
            stride: m.stride_per_cycle(),
            turn_radius: min_speed / turn_rate,
            ramp_secs: std::f64::consts::TAU / m.omega_rad_per_sec().max(1e-9),
            // Its body's sweep (members of one group keep less between them: `reach`).
            radius: params.radius.max(m.body_radius()),
        })
    }

    /// Followers must end at someone who does not follow.
    fn check_followers(plans: &[AgentPlan]) -> Result<(), RuntimeError> {
        let n = plans.len();
        for i in 0..n {
            let mut at = i;
            for _ in 0..=n {
                match plans[at].follow {
                    Some(f) => at = f.leader,
                    None => break,
                }
                if at == i {
                    return Err(character(i, "follow", "the followers form a circle"));
                }
            }
        }
        Ok(())
    }

    /// Trails for leaders followed from behind, as long as the furthest follower's slot plus
    /// a metre and a half; per character, its trail's index.
    fn trails(crowd: &Crowd, plans: &[AgentPlan]) -> (Vec<Trail>, Vec<Option<usize>>) {
        let n = plans.len();
        let metres = crowd.character_model(0).unit().metres_per_unit();
        let mut keep = vec![0.0f64; n];
        for plan in plans {
            if let Some(f) = plan.follow
                && f.offset[1] < 0.0
            {
                keep[f.leader] = keep[f.leader].max(-f.offset[1] + 1.5 / metres);
            }
        }
        let mut trails = Vec::new();
        let mut trail_of = vec![None; n];
        for (i, k) in keep.iter().enumerate() {
            if *k > 0.0 {
                let l = crowd.locomotion(i);
                trail_of[i] = Some(trails.len());
                trails.push(Trail::new(
                    l.root_xz,
                    l.heading_rad,
                    *k,
                    TRAIL_STEP_METRES / metres,
                ));
            }
        }
        (trails, trail_of)
    }

    /// Refuses characters that start closer than two radii.
    fn check_start(&self) -> Result<(), RuntimeError> {
        let n = self.positions.len();
        let two_r = 2.0 * self.params.radius;
        for i in 0..n {
            let p = self.positions[i];
            let mut clash = None;
            self.grid.near(p, |j| {
                if j > i && clash.is_none() {
                    let q = self.positions[j];
                    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                    if d < two_r {
                        clash = Some((j, d));
                    }
                }
            });
            if let Some((j, d)) = clash {
                return Err(character(
                    i,
                    "start",
                    format!(
                        "starts {d:.4} units from character {j}, closer than two radii ({two_r:.4})"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Plan the avoidance on all cores (with the `parallel` feature; otherwise ignored), once
    /// there are a few thousand characters. Results are identical to one thread.
    pub fn set_parallel(&mut self, on: bool) {
        self.parallel = on;
    }

    /// The parameters.
    pub fn params(&self) -> &NavParams {
        &self.params
    }

    /// Character `i`'s plan.
    pub fn plan(&self, i: usize) -> &AgentPlan {
        &self.plans[i]
    }

    /// The waypoint character `i` walks to now (`None`: it has no waypoints or follows).
    pub fn current_waypoint(&self, i: usize) -> Option<[f64; 2]> {
        let w = &self.plans[i].waypoints;
        w.get(self.state[i].next.min(w.len().saturating_sub(1)))
            .copied()
    }

    /// When character `i` reached its goal, seconds from the start.
    pub fn arrival_secs(&self, i: usize) -> Option<f64> {
        self.state[i].arrived_secs
    }

    /// Characters that have reached their goal.
    pub fn goals_reached(&self) -> usize {
        self.state
            .iter()
            .filter(|s| s.arrived_secs.is_some())
            .count()
    }

    /// Characters that have a goal (waypoints and no leader).
    pub fn goals(&self) -> usize {
        self.plans
            .iter()
            .filter(|p| p.follow.is_none() && !p.waypoints.is_empty())
            .count()
    }

    /// The smallest distance between two characters' roots seen so far (over the frames the
    /// controller saw, and the last one [`Navigation::observe`] was given); `None` while no
    /// two were within the neighbour distance.
    pub fn min_distance(&self) -> Option<f64> {
        self.min_distance.is_finite().then_some(self.min_distance)
    }

    /// Send character `i` along new waypoints (its goal is the last; empty: walk on). It no
    /// longer counts as arrived; a follower stops following. Refuses non-finite points.
    pub fn set_waypoints(
        &mut self,
        i: usize,
        waypoints: Vec<[f64; 2]>,
    ) -> Result<(), RuntimeError> {
        if i >= self.plans.len() {
            return Err(param(
                "character",
                format!("{i} is out of range: there are {}", self.plans.len()),
            ));
        }
        if let Some(k) = waypoints.iter().position(|w| !finite_point(*w)) {
            return Err(character(
                i,
                "waypoints",
                format!(
                    "waypoint {k} is {:?}; coordinates must be finite and within {MAX_EXTENT:e}",
                    waypoints[k]
                ),
            ));
        }
        self.plans[i].waypoints = waypoints;
        self.plans[i].follow = None;
        self.state[i].next = 0;
        self.state[i].arrived_secs = None;
        self.state[i].stopping = false;
        self.state[i].facing = false;
        self.state[i].best_distance = f64::INFINITY;
        Ok(())
    }

    /// Character `i`'s preferred ground speed, model units per second.
    pub fn preferred_speed(&self, i: usize) -> f64 {
        self.agents[i].preferred
    }

    /// Take in the crowd's current state: goals reached and the smallest distance between
    /// characters. [`Controller::control`] does this every frame; call it once after the last
    /// step so the last frame counts too.
    pub fn observe(&mut self, crowd: &Crowd) {
        if crowd.len() != self.state.len() {
            return;
        }
        self.gather(&crowd.view(), crowd.inputs());
        let time = crowd.time_secs();
        for i in 0..self.state.len() {
            let nearest = self.nearest_distance(i);
            self.state[i].nearest = nearest;
            self.arrive(i, time);
        }
        self.fold_distance();
    }

    /// Positions and velocities of everyone, and the grid over them.
    fn gather(&mut self, crowd: &CrowdView<'_>, inputs: &[ControlInput]) {
        let time = crowd.time_secs;
        let elapsed = time - self.last_time_secs;
        let phases = crowd.phases_rad;
        for i in 0..self.positions.len() {
            let loco = &crowd.locomotion[i];
            self.roots[i] = loco.root_xz;
            // The position the avoidance plans with: the root smoothed along the path (the
            // pelvis sways and surges within a step; a prediction along the velocity, pulled
            // towards the root with a time constant of half a second or so).
            if elapsed > 0.0 && self.last_phases[i].is_finite() {
                let prev = self.positions[i];
                let v = self.velocities[i];
                let pred = [prev[0] + v[0] * elapsed, prev[1] + v[1] * elapsed];
                let a = (elapsed / PATH_SMOOTHING_SECS).min(1.0);
                self.positions[i] = [
                    pred[0] + a * (loco.root_xz[0] - pred[0]),
                    pred[1] + a * (loco.root_xz[1] - pred[1]),
                ];
            } else if !self.last_phases[i].is_finite() {
                self.positions[i] = loco.root_xz;
            }
            // The speed the legs give: the stride times the phase's actual rate (which the
            // coupling may hold away from the cadence asked for); at the start, the cadence.
            if elapsed > 0.0 && self.last_phases[i].is_finite() {
                let turned = (phases[i] - self.last_phases[i] + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                self.paces[i] = (self.agents[i].stride * turned / std::f64::consts::TAU / elapsed)
                    .clamp(0.0, self.agents[i].max_speed);
            } else if !self.last_phases[i].is_finite() {
                let cadence = inputs
                    .get(i)
                    .map(|c| {
                        if c.cadence.is_finite() {
                            c.cadence.clamp(CADENCE_RANGE.0, CADENCE_RANGE.1)
                        } else {
                            1.0
                        }
                    })
                    .unwrap_or(1.0);
                self.paces[i] = self.agents[i].unit_speed * cadence;
            }
            self.ramps[i] = loco.gait_ramp;
            self.speeds[i] = self.paces[i] * loco.gait();
            let input = inputs.get(i).copied().unwrap_or_default();
            self.resting[i] = input.stand;
            self.body_radii[i] = body_radius(
                &self.agents[i],
                &self.params,
                self.state[i].arrived_secs.is_some(),
                self.ramps[i],
            );
            self.cadences[i] = if input.cadence.is_finite() {
                input.cadence.clamp(CADENCE_RANGE.0, CADENCE_RANGE.1)
            } else {
                1.0
            };
            self.last_phases[i] = phases[i];
            self.pulled[i] = crowd.network.pull_on(i) > 0.0;
            let speed = self.speeds[i];
            // Kept with the heading by the crowd (the same bits as `heading_rad.sin_cos()`).
            let (s, c) = loco.heading_sin_cos;
            self.forwards[i] = [s, c];
            self.velocities[i] = [s * speed, c * speed];
            self.headings[i] = loco.heading_rad;
        }
        self.last_time_secs = time;
        for (i, t) in self.trail_of.iter().enumerate() {
            if let Some(t) = t {
                self.trails[*t].push(self.positions[i]);
            }
        }
        self.grid.build(&self.positions);
    }

    fn nearest_distance(&self, i: usize) -> f64 {
        let p = self.roots[i];
        let mut best = f64::INFINITY;
        self.grid.near(p, |j| {
            if j != i {
                let q = self.roots[j];
                best = best.min(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt());
            }
        });
        best
    }

    fn arrive(&mut self, i: usize, time_secs: f64) {
        let plan = &self.plans[i];
        let s = &mut self.state[i];
        if plan.follow.is_some() || plan.waypoints.is_empty() || s.arrived_secs.is_some() {
            return;
        }
        let last = plan.waypoints.len() - 1;
        let p = self.roots[i];
        let a = &self.agents[i];
        // Pass waypoints within the turning radius (a tighter pass would need a tighter turn),
        // or walked by: within twice that, and nearer the waypoint after it than the waypoint
        // itself is. Without the second rule a walker that avoidance (or its followers)
        // pushed just outside the pass radius turned back and walked a loop to touch it.
        while s.next < last {
            let w = plan.waypoints[s.next];
            let after = plan.waypoints[s.next + 1];
            let d = length(w[0] - p[0], w[1] - p[1]);
            let pass = self.params.goal_tolerance.max(2.0 * a.turn_radius);
            let walked_by = d <= 2.0 * pass
                && length(after[0] - p[0], after[1] - p[1])
                    < length(after[0] - w[0], after[1] - w[1]);
            if d <= pass || walked_by {
                s.next += 1;
            } else {
                break;
            }
        }
        if s.next == last {
            let w = plan.waypoints[last];
            let dist = length(w[0] - p[0], w[1] - p[1]);
            if s.stopping {
                // At rest: arrived if at the goal, else on to it again.
                if self.ramps[i] == 0.0 {
                    if dist <= self.params.goal_tolerance {
                        s.arrived_secs = Some(time_secs);
                    } else {
                        s.stopping = false;
                        s.facing = true;
                    }
                }
            } else if s.facing {
                // Turned to the goal: walk the rest.
                let to = (w[0] - p[0]).atan2(w[1] - p[1]);
                if wrap_angle(to - self.headings[i]).abs() <= FACING_RAD {
                    s.facing = false;
                }
            } else {
                // Carried along by others (a group it cannot turn through) and no closer to
                // its goal for `STALL_SECS`: it stops, turns to the goal on the spot and walks
                // on (as for a goal it cannot turn to).
                // Giving way is not being carried along: its clock starts again after.
                if dist < s.best_distance - 0.1 * self.params.radius || s.yield_secs.is_some() {
                    s.best_distance = dist;
                    s.best_secs = time_secs;
                } else if time_secs - s.best_secs >= STALL_SECS {
                    s.best_distance = dist;
                    s.best_secs = time_secs;
                    s.stopping = true;
                    s.stop_cadence = self.cadences[i];
                    return;
                }
                let stop =
                    crate::stand::stopping_distance(self.paces[i], a.ramp_secs, self.ramps[i]);
                // Come to rest where the stop ends: at the goal. A goal close by that the
                // walker cannot turn to (inside one of its turning circles) is not circled:
                // it stops, and from standing, where it turns on the spot, walks the rest.
                let forward = self.forwards[i];
                let radius = self.speeds[i] / self.turn_rate;
                if dist <= stop.max(0.5 * self.params.goal_tolerance)
                    || (self.ramps[i] >= 1.0
                        && dist <= 2.0 * radius.max(stop)
                        && inside_turn(p, forward, w, radius))
                {
                    s.stopping = true;
                    s.stop_cadence = self.cadences[i];
                }
            }
        }
    }

    /// Characters the coupling holds together walk at one cadence, so that no speed change
    /// pulls them out of step: their leader's, when the group follows one, else the learned
    /// one.
    fn group_cadence(&mut self, inputs: &mut [ControlInput]) {
        if !self.pulled.iter().any(|&p| p) {
            return;
        }
        self.group_pace.iter_mut().for_each(|c| *c = f64::INFINITY);
        for (i, input) in inputs.iter().enumerate() {
            let g = self.group[i];
            match self.pace_setter[g] {
                Some(l) if l == i => self.group_pace[g] = input.cadence,
                Some(_) => {}
                None => self.group_pace[g] = 1.0,
            }
        }
        for (i, input) in inputs.iter_mut().enumerate() {
            let c = self.group_pace[self.group[i]];
            if self.pulled[i] && c.is_finite() {
                // The speed asked for at the group's cadence: by the stride.
                input.stride_scale = (input.cadence / c).clamp(STRIDE_RANGE.0, STRIDE_RANGE.1);
                input.cadence = c;
            }
        }
    }

    /// A follower stands while the one it follows stands (down to the head of the line), and
    /// starts again with it: a group coupled in step stops and starts in step.
    fn followers_rest(&self, inputs: &mut [ControlInput]) {
        for i in 0..inputs.len() {
            let mut at = i;
            let mut hops = 0;
            while let Some(f) = self.plans[at].follow {
                at = f.leader;
                hops += 1;
                if hops > inputs.len() {
                    break;
                }
            }
            if at != i && inputs[at].stand {
                inputs[i].stand = true;
                inputs[i].heading_rad = None;
            }
        }
    }

    fn fold_distance(&mut self) {
        let m = self
            .state
            .iter()
            .map(|s| s.nearest)
            .fold(f64::INFINITY, f64::min);
        if m <= self.neighbour_distance {
            self.min_distance = self.min_distance.min(m);
        }
    }
}

/// Per character its coupling group; per group the leader that drives it, if one does.
/// Followers group by the graph's connected components; a leader joins the groups it drives
/// (the first leader with a gain sets their pace); a leader that drives no one is alone.
fn coupling_groups(net: &primo_dynamics::Network) -> (Vec<usize>, Vec<Option<usize>>) {
    let followers = net.followers();
    let (mut group, count) = net.graph().components();
    let mut pace: Vec<Option<usize>> = vec![None; count];
    for (l, leader) in net.leaders().iter().enumerate() {
        let me = followers + l;
        let driven: Vec<usize> = match &leader.targets {
            None => (0..followers).map(|i| group[i]).collect(),
            Some(t) => t.iter().map(|&i| group[i]).collect(),
        };
        let mut mine = None;
        if leader.alpha > 0.0 {
            for g in driven {
                if pace[g].is_none() {
                    pace[g] = Some(me);
                    mine.get_or_insert(g);
                }
            }
        }
        match mine {
            Some(g) => group.push(g),
            None => {
                group.push(pace.len());
                pace.push(None);
            }
        }
    }
    (group, pace)
}

/// Everything one character's plan reads.
struct Frame<'a> {
    params: &'a NavParams,
    plans: &'a [AgentPlan],
    agents: &'a [Agent],
    positions: &'a [[f64; 2]],
    velocities: &'a [[f64; 2]],
    headings: &'a [f64],
    forwards: &'a [[f64; 2]],
    speeds: &'a [f64],
    resting: &'a [bool],
    body_radii: &'a [f64],
    trails: &'a [Trail],
    trail_of: &'a [Option<usize>],
    roots: &'a [[f64; 2]],
    pulled: &'a [bool],
    grid: &'a Grid,
    neighbour_distance: f64,
    /// The reach's widest turn (its direction and speed set per character).
    reach_turn: Reach,
    heading_lag_secs: f64,
    turn_rate: f64,
    frame_time_secs: f64,
}

impl Frame<'_> {
    /// Character `i`'s input for this frame, and its nearest neighbour's distance.
    fn plan_one(&self, i: usize, state: &mut AgentState) -> (ControlInput, f64) {
        let a = &self.agents[i];
        let p = self.positions[i];
        let heading = self.headings[i];
        let forward = self.forwards[i];
        let preferred = self.preferred_velocity(i, state, forward);
        let (near, count, nearest) = self.neighbours(i, state);
        // Short of the goal at rest: turn on the spot to face it.
        if state.facing
            && let Some(goal) = self.plans[i].waypoints.last()
        {
            return (
                ControlInput {
                    heading_rad: Some((goal[0] - p[0]).atan2(goal[1] - p[1])),
                    cadence: 1.0,
                    stride_scale: 1.0,
                    stand: true,
                },
                nearest.sqrt(),
            );
        }
        // Coming to rest at the goal, or standing there: no more steering.
        if state.stopping || state.arrived_secs.is_some() {
            return (
                ControlInput {
                    heading_rad: None,
                    cadence: state.stop_cadence,
                    stride_scale: 1.0,
                    stand: true,
                },
                nearest.sqrt(),
            );
        }
        let margin = SAFETY_MARGIN * self.params.radius;
        let radius = a.radius + margin;
        let preferred = self.keep_right(i, preferred, &near[..count], radius);
        let mut discs = [Disc {
            position: [0.0; 2],
            velocity: [0.0; 2],
            radius,
            avoids: true,
        }; MAX_NEIGHBOURS];
        for (d, &(_, j)) in discs.iter_mut().zip(&near[..count]) {
            d.radius = (self.reach(i, j, radius) - radius).max(0.0);
            d.position = self.positions[j];
            d.velocity = self.velocities[j];
            d.avoids = !self.resting[j];
        }
        let me = Disc {
            position: p,
            velocity: self.velocities[i],
            radius,
            avoids: true,
        };
        // A character the coupling holds to the group's cadence walks at the speed it walks.
        let pulled = self.pulled[i];
        // A character the coupling holds to its group's cadence walks at the group's speed.
        let (min_speed, max_speed) = if pulled {
            let s = self.speeds[i].clamp(a.min_speed, a.max_speed);
            (s * 0.97 * STRIDE_RANGE.0, s * 1.03 * STRIDE_RANGE.1)
        } else {
            (a.min_speed, a.max_speed)
        };
        let reach = self.reach_turn.at(forward, min_speed);
        let v = avoiding_velocity(
            &me,
            &discs[..count],
            preferred,
            max_speed,
            Some(&reach),
            self.params.horizon_secs,
            self.frame_time_secs,
        );
        let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
        let heading_rad = if speed > 1e-9 * a.max_speed {
            Some(v[0].atan2(v[1]))
        } else {
            Some(heading)
        };
        // The speed along the heading the legs walk now.
        let along = v[0] * forward[0] + v[1] * forward[1];
        let cadence = (along / a.unit_speed).clamp(CADENCE_RANGE.0, CADENCE_RANGE.1);
        // Give way: a walker that cannot keep clear (the velocities it can reach all meet a
        // neighbour's body within the time a stop takes) stops and stands, turned the way out;
        // it walks on once a way is clear for twice that time (or, after `MAX_YIELD_SECS`,
        // half of it straight ahead). Standing, it leaves the avoidance to the others.
        let yields =
            !pulled && self.plans[i].follow.is_none() && !self.plans[i].waypoints.is_empty();
        if yields
            && let Some(input) = self.give_way(
                i,
                state,
                &me,
                &discs[..count],
                &near[..count],
                preferred,
                max_speed,
                v,
                cadence,
            )
        {
            return (input, nearest.sqrt());
        }
        (
            ControlInput {
                heading_rad,
                cadence,
                stride_scale: 1.0,
                stand: yields && state.yield_secs.is_some(),
            },
            nearest.sqrt(),
        )
    }

    /// Character `i`'s nearest neighbours (closest first, at most [`MAX_NEIGHBOURS`] within
    /// the neighbour distance), how many, and the squared distance of the nearest root.
    /// Heading for its goal, a character stops there: one standing beyond the goal is not in
    /// its way (ORCA would keep it off a goal among others standing at theirs).
    fn neighbours(
        &self,
        i: usize,
        state: &AgentState,
    ) -> ([(f64, usize); MAX_NEIGHBOURS], usize, f64) {
        let p = self.positions[i];
        let mut near = [(f64::INFINITY, 0usize); MAX_NEIGHBOURS];
        let mut count = 0;
        let mut nearest = f64::INFINITY;
        let limit_sq = self.neighbour_distance * self.neighbour_distance;
        let plan = &self.plans[i];
        let to_goal = match plan.waypoints.last() {
            Some(g) if plan.follow.is_none() && state.next + 1 >= plan.waypoints.len() => {
                length(g[0] - p[0], g[1] - p[1])
            }
            _ => f64::INFINITY,
        };
        self.grid.near_points(p, |j, q| {
            if j == i {
                return;
            }
            let d_sq = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if d_sq > limit_sq {
                return;
            }
            let (r, t) = (self.roots[i], self.roots[j]);
            let root_sq = (r[0] - t[0]).powi(2) + (r[1] - t[1]).powi(2);
            nearest = nearest.min(root_sq);
            if self.resting[j]
                && root_sq.sqrt() > to_goal + self.agents[i].radius + self.body_radius(j)
            {
                return;
            }
            if count < MAX_NEIGHBOURS || d_sq < near[count - 1].0 {
                let mut at = count.min(MAX_NEIGHBOURS - 1);
                while at > 0 && near[at - 1].0 > d_sq {
                    near[at] = near[at - 1];
                    at -= 1;
                }
                near[at] = (d_sq, j);
                count = (count + 1).min(MAX_NEIGHBOURS);
            }
        });
        (near, count, nearest)
    }

    /// Whether `i`, moving at any of `velocities`, would touch one of its neighbours `near`
    /// within `secs` (its own followers, who keep their slots behind it, do not count). One
    /// pass over the neighbours for all the velocities, stopping at the first contact.
    fn contact_within(
        &self,
        i: usize,
        near: &[(f64, usize)],
        velocities: &[[f64; 2]],
        secs: f64,
    ) -> bool {
        let a = &self.agents[i];
        let r = self.roots[i];
        for &(_, j) in near {
            if self.plans[j].follow.is_some_and(|f| f.leader == i) {
                continue;
            }
            let (q, vj) = (self.roots[j], self.velocities[j]);
            let w = [q[0] - r[0], q[1] - r[1]];
            let mut reach = a.radius + self.body_radius(j);
            // Within reach already (the sweeps are the widest reach in any direction: bodies
            // that close may still be apart): a contact where it would come half as close
            // again, so that it can walk out of it along the other.
            let d_sq = w[0] * w[0] + w[1] * w[1];
            if d_sq <= reach * reach {
                reach = 0.5 * d_sq.sqrt();
            }
            for v in velocities {
                if time_to_contact(w, [v[0] - vj[0], v[1] - vj[1]], reach) < secs {
                    return true;
                }
            }
        }
        false
    }

    /// Give way (module docs): a walker that cannot keep clear stands, turned the way out,
    /// and walks on once a way is clear. `Some` is its input while it stands; `None` walks on
    /// with the avoiding velocity `v`.
    #[allow(clippy::too_many_arguments)]
    fn give_way(
        &self,
        i: usize,
        state: &mut AgentState,
        me: &Disc,
        discs: &[Disc],
        near: &[(f64, usize)],
        preferred: [f64; 2],
        max_speed: f64,
        v: [f64; 2],
        cadence: f64,
    ) -> Option<ControlInput> {
        let a = &self.agents[i];
        let heading = self.headings[i];
        let forward = self.forwards[i];
        if let Some(waited) = state.yield_secs {
            // Standing, it can turn on the spot: the way out is the avoiding velocity
            // without the walker's reach, and it walks on once it faces it and the way is
            // clear for twice the time a stop takes.
            let out = avoiding_velocity(
                me,
                discs,
                preferred,
                max_speed,
                None,
                self.params.horizon_secs,
                self.frame_time_secs,
            );
            let s_out = length(out[0], out[1]);
            let dir = if s_out > 1e-9 * a.max_speed {
                out[0].atan2(out[1])
            } else {
                heading
            };
            let go = [dir.sin() * a.min_speed, dir.cos() * a.min_speed];
            let waited = waited + self.frame_time_secs;
            let faces = wrap_angle(dir - heading).abs() <= FACING_RAD;
            // It walks on along the way out once it faces it, or straight on as soon as the
            // way it faces is clear (a turn on the spot to a way out behind it is slow).
            let ahead = [forward[0] * a.min_speed, forward[1] * a.min_speed];
            // After `MAX_YIELD_SECS` it walks on along the way it faces unless a contact is
            // close at hand there (two that wait for each other do not wait forever, and
            // neither walks into the other, who stands).
            let clear =
                |v: [f64; 2], secs: f64| !self.contact_within(i, near, &[v], secs * a.ramp_secs);
            if (faces && clear(go, 2.0))
                || clear(ahead, 2.0)
                || (waited >= MAX_YIELD_SECS && clear(ahead, 0.5))
            {
                state.yield_secs = None;
                state.walk_on_secs = YIELD_COOLDOWN_SECS;
            } else {
                state.yield_secs = Some(waited);
                return Some(ControlInput {
                    heading_rad: Some(dir),
                    cadence,
                    stride_scale: 1.0,
                    stand: true,
                });
            }
        } else {
            // Just walked on: it gives way again only to a contact close at hand.
            let within = if state.walk_on_secs > 0.0 {
                0.25 * a.ramp_secs
            } else {
                a.ramp_secs
            };
            let walking_on = state.walk_on_secs > 0.0;
            state.walk_on_secs = (state.walk_on_secs - self.frame_time_secs).max(0.0);
            // Both where it is asked to go and where it goes now (the heading turns there only
            // at its bounded rate); just walked on, only where it goes (it walked on because
            // that way was clear: the velocity asked for may still be the one that was not).
            let now = self.velocities[i];
            let along: &[[f64; 2]] = if walking_on { &[now] } else { &[now, v] };
            if self.contact_within(i, near, along, within) {
                state.yield_secs = Some(0.0);
            }
        }
        None
    }

    /// How close `i` (whose avoidance radius is `radius`, margin included) keeps to `j`'s
    /// root: the sum of their radii, their bodies' sweeps with the margins; members of one
    /// group walk in a formation laid out for their bodies, at twice the navigation's radius
    /// (the sweep discs would push them out of their slots, and a leader off its path).
    fn reach(&self, i: usize, j: usize, radius: f64) -> f64 {
        let margin = SAFETY_MARGIN * self.params.radius;
        if self.same_group(i, j) {
            2.0 * (self.params.radius + margin)
        } else {
            radius + self.body_radius(j) + margin
        }
    }

    /// Whether `i` and `j` walk in one group: one follows the other, or both the same leader.
    fn same_group(&self, i: usize, j: usize) -> bool {
        let leader = |k: usize| self.plans[k].follow.map(|f| f.leader);
        leader(i) == Some(j)
            || leader(j) == Some(i)
            || (leader(i).is_some() && leader(i) == leader(j))
    }

    /// Character `j`'s body radius as others avoid it (computed once a frame by
    /// [`body_radius`]).
    #[inline]
    fn body_radius(&self, j: usize) -> f64 {
        self.body_radii[j]
    }

    /// `preferred` turned to the right as far as the way along it is blocked (see
    /// [`NavParams::keep_right_rad`]).
    fn keep_right(
        &self,
        i: usize,
        preferred: [f64; 2],
        near: &[(f64, usize)],
        radius: f64,
    ) -> [f64; 2] {
        let bias = self.params.keep_right_rad;
        if bias == 0.0 {
            return preferred;
        }
        let window = 2.0 * self.params.horizon_secs;
        let p = self.positions[i];
        let mut ttc = f64::INFINITY;
        for &(_, j) in near {
            let q = self.positions[j];
            let w = [q[0] - p[0], q[1] - p[1]];
            let vj = self.velocities[j];
            let v = [preferred[0] - vj[0], preferred[1] - vj[1]];
            ttc = ttc.min(time_to_contact(w, v, self.reach(i, j, radius)));
        }
        if ttc >= window {
            return preferred;
        }
        // Right of the heading is a negative heading change: a positive rotation in (x, z).
        let angle = bias * (1.0 - ttc / window);
        let (s, c) = angle.sin_cos();
        [
            c * preferred[0] - s * preferred[1],
            s * preferred[0] + c * preferred[1],
        ]
    }

    fn preferred_velocity(&self, i: usize, state: &AgentState, forward: [f64; 2]) -> [f64; 2] {
        let a = &self.agents[i];
        let plan = &self.plans[i];
        let p = self.positions[i];
        if let Some(f) = plan.follow {
            let lp = self.positions[f.leader];
            let (slot, lv) = match self.trail_of[f.leader] {
                Some(t) if f.offset[1] < 0.0 => {
                    // The slot where it will be once the heading has turned: a critically
                    // damped heading lags a steady turn by `2 / w` seconds.
                    let lead = self.speeds[f.leader] * self.heading_lag_secs;
                    let (q, dir) = self.trails[t].behind(lp, (-f.offset[1] - lead).max(0.0));
                    // Right of the direction of travel (x, z) -> (-z, x).
                    let right = [-dir[1], dir[0]];
                    let speed = self.speeds[f.leader];
                    (
                        [q[0] + right[0] * f.offset[0], q[1] + right[1] * f.offset[0]],
                        [dir[0] * speed, dir[1] * speed],
                    )
                }
                _ => {
                    let (s, c) = self.headings[f.leader].sin_cos();
                    // (right, forward) in the leader's frame: forward (s, c), right (-c, s).
                    (
                        [
                            lp[0] - f.offset[0] * c + f.offset[1] * s,
                            lp[1] + f.offset[0] * s + f.offset[1] * c,
                        ],
                        self.velocities[f.leader],
                    )
                }
            };
            let v = [
                lv[0] + SLOT_GAIN_PER_SEC * (slot[0] - p[0]),
                lv[1] + SLOT_GAIN_PER_SEC * (slot[1] - p[1]),
            ];
            return clamp_speed(v, a.max_speed);
        }
        if plan.waypoints.is_empty() {
            return [forward[0] * a.preferred, forward[1] * a.preferred];
        }
        let goal = plan.waypoints[state.next.min(plan.waypoints.len() - 1)];
        let d = [goal[0] - p[0], goal[1] - p[1]];
        let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
        // The tightest turn at the speed walked now (a character starting from standing
        // turns on the spot).
        let turn_radius = self.speeds[i] / self.turn_rate;
        if state.arrived_secs.is_none() {
            if dist <= 1e-12 {
                return [forward[0] * a.preferred, forward[1] * a.preferred];
            }
            // A waypoint inside one of the turning circles cannot be reached by turning
            // towards it (the walker would circle it): walk on until it is outside.
            if inside_turn(p, forward, goal, turn_radius) {
                return [forward[0] * a.preferred, forward[1] * a.preferred];
            }
            return [d[0] / dist * a.preferred, d[1] / dist * a.preferred];
        }
        // Arrived: walk on, as a character without waypoints does.
        [forward[0] * a.preferred, forward[1] * a.preferred]
    }
}

/// A character's body radius as others avoid it: its gait's sweep, and once it stands at its
/// goal (`settled`) the navigation's radius (a standing body's reach: feet under the hips,
/// arms hanging), as far as its gait has come to rest (`ramp`). One that only gives way keeps
/// its sweep: it walks on, and its first steps would meet those a standing body's reach let
/// come close.
fn body_radius(agent: &Agent, params: &NavParams, settled: bool, ramp: f64) -> f64 {
    let gait = agent.radius;
    if !settled {
        return gait;
    }
    let stand = params.radius.min(gait);
    stand + crate::stand::gait_level(ramp) * (gait - stand)
}

/// A character that comes no closer to its goal for this long stops and turns to it, seconds.
const STALL_SECS: f64 = 4.0;
/// How long a character gives way before it walks on unless a contact is close ahead, s.
const MAX_YIELD_SECS: f64 = 3.0;
/// After giving way, how long a character gives way again only to a contact close at hand.
const YIELD_COOLDOWN_SECS: f64 = 1.0;

/// How closely a character standing short of its goal faces it before it walks on, radians.
const FACING_RAD: f64 = 0.25;

/// `sqrt(x^2 + z^2)`: the length of a ground vector (`hypot` without its guard against
/// overflow, which distances in a scene never need; several times cheaper).
#[inline]
fn length(x: f64, z: f64) -> f64 {
    (x * x + z * z).sqrt()
}

fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Whether `goal` lies inside one of the two turning circles of radius `radius` of a walker
/// at `p` heading along the unit vector `forward`.
fn inside_turn(p: [f64; 2], forward: [f64; 2], goal: [f64; 2], radius: f64) -> bool {
    let right = [-forward[1], forward[0]];
    [1.0, -1.0].iter().any(|side| {
        let c = [
            p[0] + side * right[0] * radius,
            p[1] + side * right[1] * radius,
        ];
        length(goal[0] - c[0], goal[1] - c[1]) < radius
    })
}

/// When a point moving at `v` from the origin first comes within `reach` of `w` (infinite
/// if never; 0 if already).
fn time_to_contact(w: [f64; 2], v: [f64; 2], reach: f64) -> f64 {
    let c = w[0] * w[0] + w[1] * w[1] - reach * reach;
    if c <= 0.0 {
        return 0.0;
    }
    let a = v[0] * v[0] + v[1] * v[1];
    let b = w[0] * v[0] + w[1] * v[1];
    if b <= 0.0 || a == 0.0 {
        return f64::INFINITY;
    }
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return f64::INFINITY;
    }
    (b - disc.sqrt()) / a
}

fn clamp_speed(v: [f64; 2], max: f64) -> [f64; 2] {
    let s = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if s > max {
        [v[0] / s * max, v[1] / s * max]
    } else {
        v
    }
}

impl Controller for Navigation {
    fn control(
        &mut self,
        crowd: &CrowdView<'_>,
        frame_time_secs: f64,
        inputs: &mut [ControlInput],
    ) {
        if inputs.len() != self.state.len() || crowd.locomotion.len() != self.state.len() {
            // Characters joined or left and `sync` was not called: steer no one.
            return;
        }
        self.gather(crowd, inputs);
        let time = crowd.time_secs;
        for i in 0..self.state.len() {
            self.arrive(i, time);
        }
        let frame = Frame {
            params: &self.params,
            plans: &self.plans,
            agents: &self.agents,
            positions: &self.positions,
            velocities: &self.velocities,
            headings: &self.headings,
            forwards: &self.forwards,
            speeds: &self.speeds,
            resting: &self.resting,
            body_radii: &self.body_radii,
            trails: &self.trails,
            trail_of: &self.trail_of,
            roots: &self.roots,
            pulled: &self.pulled,
            grid: &self.grid,
            neighbour_distance: self.neighbour_distance,
            reach_turn: Reach::new([0.0, 1.0], 0.0, self.reach_turn_rad),
            heading_lag_secs: self.heading_lag_secs,
            turn_rate: self.turn_rate,
            frame_time_secs,
        };
        #[cfg(feature = "parallel")]
        if self.parallel && inputs.len() >= 2048 {
            use rayon::prelude::*;
            inputs
                .par_iter_mut()
                .zip(self.state.par_iter_mut())
                .enumerate()
                .with_min_len(256)
                .for_each(|(i, (input, s))| {
                    let (inp, near) = frame.plan_one(i, s);
                    *input = inp;
                    s.nearest = near;
                });
            self.fold_distance();
            self.group_cadence(inputs);
            self.followers_rest(inputs);
            return;
        }
        for (i, (input, s)) in inputs.iter_mut().zip(self.state.iter_mut()).enumerate() {
            let (inp, near) = frame.plan_one(i, s);
            *input = inp;
            s.nearest = near;
        }
        self.fold_distance();
        self.group_cadence(inputs);
        self.followers_rest(inputs);
    }
}
