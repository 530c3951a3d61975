//! The page's engine as plain Rust: models, one live crowd, its points, the stability
//! numbers and the measured rates. The exported C functions ([`crate`]) are thin calls into
//! an [`App`]; native tests call it directly.

use crate::WasmError;
use crate::rate::{MAX_RECORD, Record, measure_trials, sync_params};
use crate::setup::{CharacterExtras, NavSetup, Setup};
use nalgebra::{Isometry3, Point3};
use primo_dynamics::{Graph, GraphKind, LeaderSpec, StabilityReport, analyse};
use primo_model::ModelFile;
use primo_runtime::{
    AgentPlan, CharacterModel, Crowd, CrowdParams, Event, EventKind, Formation, MAX_BLEND,
    NavParams, Navigation, RuntimeError, StyleMix,
};
use serde_json::{Value, json};
use std::sync::Arc;

/// Most models a page loads.
pub const MAX_MODELS: usize = 16;
/// Most steps one call advances (10 minutes at 60 Hz).
pub const MAX_STEPS_PER_CALL: u32 = 36_000;
/// Samples of dispersion history kept for the plot (two minutes at 60 Hz).
pub const HISTORY: usize = 7_200;
/// `(style, weight)` pairs per character in [`App::style_weights`]: the most styles a mix
/// holds ([`primo_runtime::MAX_BLEND`]).
pub const STYLE_SLOTS: usize = MAX_BLEND;
/// Longest style morph, seconds.
pub const MAX_MORPH_SECS: f64 = 600.0;

/// A loaded model: its runtime form and what the viewer needs to draw it.
struct Loaded {
    model: Arc<CharacterModel>,
    metres_per_unit: f64,
    points: usize,
    /// The model's style names (one, the clip's, for a model of one style).
    styles: Vec<String>,
    /// A character set's gestures and moves played once, by name (empty for a model file):
    /// a crowd of this model gets them as overlays.
    overlays: Vec<(String, ModelFile)>,
    info: Value,
}

/// The live crowd.
struct Live {
    crowd: Crowd,
    graph: Graph,
    /// The graph's kind, the group size, the gains as last set, the model ids and the
    /// per-character extras of the set-up.
    graph_name: Option<&'static str>,
    followers: usize,
    k: f64,
    leader_alpha: Option<f64>,
    models: Vec<usize>,
    extras: Vec<CharacterExtras>,
    /// Where characters walk: a navigation scenario, or goals and paths in the set-up.
    steering: Option<Steering>,
    /// Per character: the model id it plays and its first point's index / 3 in `positions`.
    model_of: Vec<usize>,
    offsets: Vec<usize>,
    world: Vec<Isometry3<f64>>,
}

/// The navigation of a live crowd.
struct Steering {
    nav: Navigation,
    /// The scenario's name and label (`None`: goals and paths of the set-up).
    scenario: Option<(String, String)>,
    /// Model units to metres (the first model's).
    metres_per_unit: f64,
    /// Every character's start `(x, z)`, model units.
    starts: Vec<[f64; 2]>,
}

/// One crowd to build: what [`App::crowd_new`] and [`App::nav_new`] both end in.
struct Build {
    models: Vec<usize>,
    params: CrowdParams,
    graph_name: Option<&'static str>,
    extras: Vec<CharacterExtras>,
    nav: Option<NavBuild>,
}

/// Navigation to build: parameters, plans and the scenario's name and label.
struct NavBuild {
    params: NavParams,
    plans: Vec<AgentPlan>,
    scenario: Option<(String, String)>,
}

/// Everything the page talks to.
#[derive(Default)]
pub struct App {
    models: Vec<Loaded>,
    live: Option<Live>,
    positions: Vec<f32>,
    phases: Vec<f32>,
    /// Per character `(x, z)` metres of the waypoint it walks to (NaN: none).
    targets: Vec<f32>,
    record: Record,
    /// (time, dispersion) pairs, the last [`HISTORY`].
    history: Vec<f64>,
    /// Per character [`STYLE_SLOTS`] pairs (style index, weight); unused pairs `(-1, 0)`.
    style_weights: Vec<f32>,
    /// The weights changed since they were last written, or may change until this time
    /// (the end of the latest morph), seconds; when they were last written.
    styles_dirty: bool,
    styles_until_secs: f64,
    styles_written_secs: f64,
}

impl App {
    /// Load a model file's JSON text; returns its id, skeleton, body and period.
    pub fn load_model(&mut self, text: &str) -> Result<Value, WasmError> {
        if self.models.len() >= MAX_MODELS {
            return Err(WasmError::Setup {
                field: "models".into(),
                message: format!("at most {MAX_MODELS} models can be loaded"),
            });
        }
        // A character set plays its first gait; its gestures and moves become overlays.
        let loaded = primo_runtime::build::load_document(primo_model::Document::from_json(text)?)?;
        let overlays = loaded.overlays;
        let model = Arc::new(loaded.model);
        // The bind skeleton every output is expressed on (the points are its joints).
        let skeleton = model.bind_skeleton().clone();
        let metres_per_unit = model.unit().metres_per_unit();
        let points = primo_gltf::body::point_count(&skeleton);
        let parents: Vec<i64> = primo_gltf::body::point_parents(&skeleton)
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64))
            .collect();
        let capsules = primo_gltf::body::viewer_capsules(&skeleton, metres_per_unit);
        let mut names: Vec<String> = skeleton.joints.iter().map(|j| j.name.clone()).collect();
        for j in &skeleton.joints {
            for e in 0..j.end_sites.len() {
                names.push(format!("{}_end{e}", j.name));
            }
        }
        let id = self.models.len();
        let file = &model.primitive().file;
        let info = json!({
            "model": id,
            "clip": file.clip.name,
            "period_secs": file.period_secs,
            "points": points,
            "joints": skeleton.joints.len(),
            "names": names,
            "parents": parents,
            "capsules": capsules,
            "styles": model.style_names(),
            "behaviours": overlays.iter().map(|o| o.0.clone()).collect::<Vec<_>>(),
        });
        self.models.push(Loaded {
            styles: model.style_names().to_vec(),
            overlays,
            model,
            metres_per_unit,
            points,
            info: info.clone(),
        });
        Ok(info)
    }

    /// Build the live crowd from a set-up (JSON, see the crate docs); returns its layout,
    /// extras and stability numbers. Characters with a goal or a path walk there.
    pub fn crowd_new(&mut self, text: &str) -> Result<Value, WasmError> {
        let setup = Setup::parse(text)?;
        let graph = setup.graph()?;
        self.check_models(&setup.models)?;
        let mpu = self.models[setup.models[0]].metres_per_unit;
        let mut params = CrowdParams::new(graph, setup.k);
        params.leader_alpha = setup.leader_alpha;
        params.seed = setup.seed;
        params.spacing = setup.spacing_m / mpu;
        params.formation = if setup.grid()? {
            Formation::Grid
        } else {
            Formation::Line
        };
        let steered = setup
            .characters
            .iter()
            .any(|c| c.goal.is_some() || c.path.is_some());
        let nav = steered.then(|| {
            let units = |p: &[f64; 2]| [p[0] / mpu, p[1] / mpu];
            let plans = (0..setup.characters())
                .map(|i| {
                    let extras = setup.characters.get(i);
                    let mut waypoints: Vec<[f64; 2]> = extras
                        .and_then(|c| c.path.as_ref())
                        .map(|p| p.iter().map(units).collect())
                        .unwrap_or_default();
                    if let Some(g) = extras.and_then(|c| c.goal.as_ref()) {
                        waypoints.push(units(g));
                    }
                    AgentPlan {
                        waypoints,
                        ..AgentPlan::default()
                    }
                })
                .collect();
            NavBuild {
                params: NavParams::for_unit(mpu),
                plans,
                scenario: None,
            }
        });
        let graph_name = Some(GraphKind::parse(&setup.graph).map_or("edge-list", |g| g.name()));
        self.build(Build {
            models: setup.models,
            params,
            graph_name,
            extras: setup.characters,
            nav,
        })
    }

    /// Build the live crowd of a navigation scenario (JSON: [`NavSetup`]); returns what
    /// [`App::crowd_new`] does, each character's waypoints and goal as its `path` and `goal`.
    pub fn nav_new(&mut self, text: &str) -> Result<Value, WasmError> {
        let setup = NavSetup::parse(text)?;
        self.check_models(&setup.models)?;
        let mpu = self.models[setup.models[0]].metres_per_unit;
        let s = primo_runtime::scenario::navigation_for(
            &setup.scenario,
            &self.models[setup.models[0]].model,
            setup.characters,
        )?;
        let mut params = s.crowd;
        if let Some(k) = setup.k {
            params.k = k;
        }
        params.seed = setup.seed;
        let mut nav = s.nav;
        if let Some(r) = setup.radius_m {
            nav.radius = r / mpu;
        }
        self.build(Build {
            models: setup.models,
            params,
            graph_name: Some(GraphKind::AllToAll.name()),
            extras: Vec::new(),
            nav: Some(NavBuild {
                params: nav,
                plans: s.plans,
                scenario: Some((s.name, s.label)),
            }),
        })
    }

    fn check_models(&self, models: &[usize]) -> Result<(), WasmError> {
        if models.is_empty() {
            return Err(WasmError::Setup {
                field: "models".into(),
                message: "at least one model id is needed".into(),
            });
        }
        for &m in models {
            if m >= self.models.len() {
                return Err(WasmError::Setup {
                    field: "models".into(),
                    message: format!("no model {m} (loaded: {})", self.models.len()),
                });
            }
        }
        Ok(())
    }

    fn build(&mut self, b: Build) -> Result<Value, WasmError> {
        let mpu = self.models[b.models[0]].metres_per_unit;
        let graph = b.params.graph.clone();
        let (k, leader_alpha) = (b.params.k, b.params.leader_alpha);
        let starts = b.params.positions.clone();
        let crowd_models: Vec<Arc<CharacterModel>> = b
            .models
            .iter()
            .map(|&m| self.models[m].model.clone())
            .collect();
        let mut crowd = Crowd::with_models(crowd_models, b.params)?;
        let n = crowd.len();
        // The gestures and moves of the character sets played, as overlays.
        for &m in &b.models {
            for (name, file) in &self.models[m].overlays {
                if !crowd.overlay_names().contains(name) {
                    crowd.add_overlay(name, file)?;
                }
            }
        }
        // A style in the set-up is a mix of the character's model's styles when it has
        // several; with one style it stays a label.
        for (i, extras) in b.extras.iter().enumerate().take(n) {
            let names = &self.models[b.models[i % b.models.len()]].styles;
            if let Some(text) = &extras.style
                && names.len() > 1
            {
                let mix = parse_mix(text, names, &format!("characters[{i}].style"))?;
                crowd.set_style(i, mix)?;
            }
        }
        let steering = match b.nav {
            None => None,
            Some(NavBuild {
                params,
                plans,
                scenario,
            }) => Some(Steering {
                nav: Navigation::new(&crowd, params, plans)?,
                scenario,
                metres_per_unit: mpu,
                starts,
            }),
        };
        let model_of: Vec<usize> = (0..n).map(|i| b.models[i % b.models.len()]).collect();
        let mut offsets = Vec::with_capacity(n);
        let mut total = 0;
        for &m in &model_of {
            offsets.push(total);
            total += self.models[m].points;
        }
        self.positions = vec![0.0; 3 * total];
        self.phases = vec![0.0; n];
        self.targets = vec![f32::NAN; 2 * n];
        self.record = Record::starting(0.0);
        self.history.clear();
        self.style_weights = vec![0.0; 2 * STYLE_SLOTS * n];
        self.styles_dirty = true;
        self.styles_until_secs = 0.0;
        self.live = Some(Live {
            crowd,
            followers: graph.len(),
            graph,
            graph_name: b.graph_name,
            k,
            leader_alpha,
            models: b.models,
            extras: b.extras,
            steering,
            model_of,
            offsets,
            world: Vec::new(),
        });
        self.sample();
        self.update_points();
        self.describe()
    }

    fn live(&self) -> Result<&Live, WasmError> {
        self.live.as_ref().ok_or(WasmError::NoCrowd)
    }

    fn live_mut(&mut self) -> Result<&mut Live, WasmError> {
        self.live.as_mut().ok_or(WasmError::NoCrowd)
    }

    /// The crowd's layout, extras and stability numbers.
    pub fn describe(&self) -> Result<Value, WasmError> {
        let live = self.live()?;
        let n = live.crowd.len();
        let characters: Vec<Value> = (0..n)
            .map(|i| {
                let extras = live
                    .extras
                    .get(i)
                    .cloned()
                    .unwrap_or_else(CharacterExtras::default);
                let mut v = serde_json::to_value(extras).unwrap_or_else(|_| json!({}));
                v["model"] = json!(live.model_of[i]);
                v["offset"] = json!(live.offsets[i]);
                v["leader"] = json!(live.crowd.is_leader(i));
                if let Some(s) = &live.steering {
                    let plan = s.nav.plan(i);
                    let m = |p: &[f64; 2]| [p[0] * s.metres_per_unit, p[1] * s.metres_per_unit];
                    v["waypoints"] = json!(plan.waypoints.iter().map(m).collect::<Vec<_>>());
                    v["follow"] = json!(plan.follow.as_ref().map(|f| f.leader));
                    if s.scenario.is_some() && !plan.waypoints.is_empty() {
                        let path: Vec<[f64; 2]> = std::iter::once(&s.starts[i])
                            .chain(&plan.waypoints)
                            .map(m)
                            .collect();
                        v["goal"] = json!(path.last());
                        v["path"] = json!(path);
                    }
                }
                v
            })
            .collect();
        let navigation = live.steering.as_ref().map(|s| {
            json!({
                "scenario": s.scenario.as_ref().map(|(name, _)| name),
                "label": s.scenario.as_ref().map(|(_, label)| label),
                "radius_m": s.nav.params().radius * s.metres_per_unit,
                "goals": s.nav.goals(),
            })
        });
        Ok(json!({
            "characters": characters,
            "followers": live.followers,
            "graph": live.graph_name,
            "positions_len": self.positions.len(),
            "models": live.models.iter().map(|&m| self.models[m].info.clone()).collect::<Vec<_>>(),
            "stability": self.stability()?,
            "navigation": navigation,
        }))
    }

    /// `primo stability --json`'s numbers for the crowd's set-up (`mu = 1`; gains as last
    /// set, applied from the next step on).
    pub fn stability(&self) -> Result<Value, WasmError> {
        let live = self.live()?;
        let leader = live.leader_alpha.map(|alpha| LeaderSpec {
            alpha,
            targets: None,
        });
        let r = analyse(&live.graph, 1.0, Some(live.k), leader.as_ref())?;
        Ok(stability_json(&r))
    }

    /// Change the group gain now (the phases go on; the live record restarts).
    pub fn set_k(&mut self, k: f64) -> Result<Value, WasmError> {
        check_gain("k", k)?;
        let live = self.live_mut()?;
        let now = live.crowd.time_secs();
        live.crowd.schedule(&[Event {
            time_secs: now,
            kind: EventKind::SetK(k),
        }])?;
        live.k = k;
        // The event is applied at the next step; the record starts there.
        self.record = Record::starting(now);
        self.stability()
    }

    /// Change the leader's gain now (only with a leader).
    pub fn set_alpha(&mut self, alpha: f64) -> Result<Value, WasmError> {
        check_gain("alpha", alpha)?;
        let live = self.live_mut()?;
        if live.leader_alpha.is_none() {
            return Err(WasmError::Setup {
                field: "alpha".into(),
                message: "the crowd has no leader".into(),
            });
        }
        let now = live.crowd.time_secs();
        live.crowd.schedule(&[Event {
            time_secs: now,
            kind: EventKind::SetAlpha(alpha),
        }])?;
        live.leader_alpha = Some(alpha);
        self.record = Record::starting(now);
        self.stability()
    }

    /// Rotate character `i`'s phase by `angle_rad`, spread over `duration_secs` from now; the
    /// live record restarts when the rotation is done.
    pub fn perturb(
        &mut self,
        i: usize,
        angle_rad: f64,
        duration_secs: f64,
    ) -> Result<(), WasmError> {
        let live = self.live_mut()?;
        if i >= live.crowd.len() {
            return Err(WasmError::Setup {
                field: "character".into(),
                message: format!("{i} is out of range (0..{})", live.crowd.len()),
            });
        }
        if !(angle_rad.is_finite() && angle_rad.abs() <= 100.0) {
            return Err(WasmError::Setup {
                field: "angle".into(),
                message: format!("must be finite radians within 100, got {angle_rad}"),
            });
        }
        if !(duration_secs.is_finite() && (0.0..=60.0).contains(&duration_secs)) {
            return Err(WasmError::Setup {
                field: "duration".into(),
                message: format!("must be between 0 and 60 s, got {duration_secs}"),
            });
        }
        let now = live.crowd.time_secs();
        live.crowd.schedule(&[Event {
            time_secs: now,
            kind: EventKind::PerturbPhase {
                oscillator: i,
                angle_rad,
                duration_secs,
            },
        }])?;
        self.record = Record::starting(now + duration_secs);
        Ok(())
    }

    /// Advance `steps` frames of `frame_time_secs` each, sampling the dispersion every step,
    /// then update every character's points and phase.
    pub fn step(&mut self, frame_time_secs: f64, steps: u32) -> Result<(), WasmError> {
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0 && frame_time_secs <= 1.0) {
            return Err(WasmError::Setup {
                field: "frame_time_secs".into(),
                message: format!("must be in (0, 1] s, got {frame_time_secs}"),
            });
        }
        if steps > MAX_STEPS_PER_CALL {
            return Err(WasmError::Setup {
                field: "steps".into(),
                message: format!("at most {MAX_STEPS_PER_CALL} per call, got {steps}"),
            });
        }
        for _ in 0..steps {
            let live = self.live_mut()?;
            match &mut live.steering {
                Some(s) => live.crowd.step_with(frame_time_secs, &mut s.nav)?,
                None => live.crowd.step(frame_time_secs)?,
            }
            self.sample();
        }
        self.update_points();
        Ok(())
    }

    /// Ask character `i` for the behaviour `name` (`gait` or one of the crowd's gestures and
    /// moves) through its arbitration ([`primo_runtime::commands`]).
    pub fn command(&mut self, i: usize, name: &str) -> Result<(), WasmError> {
        let live = self.live_mut()?;
        let n = live.crowd.len();
        if i >= n {
            return Err(WasmError::Setup {
                field: "character".into(),
                message: format!("{i} of {n}"),
            });
        }
        live.crowd.command(i, name.trim())?;
        Ok(())
    }

    /// Hold character `i` standing where it is (`true`) or let it walk on (`false`)
    /// ([`primo_runtime::Crowd::hold_standing`]).
    pub fn hold_standing(&mut self, i: usize, hold: bool) -> Result<(), WasmError> {
        self.live_mut()?.crowd.hold_standing(i, hold)?;
        Ok(())
    }

    /// Per character, what it plays now and what its arbitration has selected (`null`:
    /// nothing, never commanded), and the behaviours a command may name.
    pub fn behaviours(&self) -> Result<Value, WasmError> {
        let live = self.live()?;
        let n = live.crowd.len();
        let mut names = vec![primo_runtime::commands::GAIT_COMMAND.to_string()];
        names.extend(live.crowd.overlay_names().iter().cloned());
        Ok(json!({
            "behaviours": names,
            "playing": (0..n).map(|i| live.crowd.playing(i)).collect::<Vec<_>>(),
            "selected": (0..n).map(|i| live.crowd.selected_behaviour(i)).collect::<Vec<_>>(),
            "standing": (0..n).map(|i| live.crowd.locomotion(i).is_standing()).collect::<Vec<_>>(),
            "held": (0..n).map(|i| live.crowd.is_held_standing(i)).collect::<Vec<_>>(),
        }))
    }

    fn sample(&mut self) {
        let Some(live) = &self.live else { return };
        let (t, d) = (live.crowd.time_secs(), live.crowd.dispersion());
        self.record.push(t, d);
        if self.history.len() >= 2 * 2 * HISTORY {
            self.history.drain(..2 * HISTORY);
        }
        self.history.extend_from_slice(&[t, d]);
    }

    /// Every character's points (joints, then End Sites; metres, +Y up) and phases, and
    /// their style weights while they may have changed.
    fn update_points(&mut self) {
        self.update_style_weights();
        let Some(live) = &mut self.live else { return };
        for i in 0..live.crowd.len() {
            let loaded = &self.models[live.model_of[i]];
            let s = loaded.metres_per_unit;
            live.crowd.world_from_joint(i, &mut live.world);
            let mut o = 3 * live.offsets[i];
            for w in &live.world {
                let p = w.translation.vector * s;
                self.positions[o..o + 3].copy_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
                o += 3;
            }
            for (w, j) in live.world.iter().zip(&live.crowd.bind_skeleton(i).joints) {
                for e in &j.end_sites {
                    let p = (w * Point3::from(*e)).coords * s;
                    self.positions[o..o + 3].copy_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
                    o += 3;
                }
            }
            self.phases[i] = live.crowd.phases()[i] as f32;
            if let Some(s) = &live.steering {
                let [x, z] = s
                    .nav
                    .current_waypoint(i)
                    .map_or([f64::NAN; 2], |p| p.map(|v| v * s.metres_per_unit));
                self.targets[2 * i] = x as f32;
                self.targets[2 * i + 1] = z as f32;
            }
        }
    }

    fn update_style_weights(&mut self) {
        let Some(live) = &self.live else { return };
        let now = live.crowd.time_secs();
        if !(self.styles_dirty || self.styles_written_secs <= self.styles_until_secs) {
            return;
        }
        self.styles_dirty = false;
        self.styles_written_secs = now;
        for i in 0..live.crowd.len() {
            let slots = &mut self.style_weights[2 * STYLE_SLOTS * i..2 * STYLE_SLOTS * (i + 1)];
            slots.fill(0.0);
            for pair in slots.chunks_mut(2) {
                pair[0] = -1.0;
            }
            for (q, (k, w)) in live.crowd.style_weights(i).iter().enumerate() {
                slots[2 * q] = k as f32;
                slots[2 * q + 1] = w as f32;
            }
        }
    }

    /// Set the style weights of character `i` (`None`: every character whose model has
    /// several styles) to the mix `text` (`name=w,name=w` or `name`, against the model's
    /// style names), at once (`duration_secs` 0) or by a morph over `duration_secs` from the
    /// current weights. Nothing changes when any of it is refused. Returns
    /// `{characters: how many, mix: [[name, weight], ...]}` (the last model's reading).
    pub fn set_style(
        &mut self,
        i: Option<usize>,
        text: &str,
        duration_secs: f64,
    ) -> Result<Value, WasmError> {
        if !(duration_secs.is_finite() && (0.0..=MAX_MORPH_SECS).contains(&duration_secs)) {
            return Err(WasmError::Setup {
                field: "duration_secs".into(),
                message: format!("must be between 0 and {MAX_MORPH_SECS} s, got {duration_secs}"),
            });
        }
        if text.chars().count() > 256 {
            return Err(WasmError::Setup {
                field: "style".into(),
                message: "at most 256 characters".into(),
            });
        }
        let live = self.live.as_ref().ok_or(WasmError::NoCrowd)?;
        let n = live.crowd.len();
        let targets: Vec<usize> = match i {
            Some(i) if i >= n => {
                return Err(WasmError::Setup {
                    field: "character".into(),
                    message: format!("{i} is out of range (0..{n})"),
                });
            }
            Some(i) => {
                let names = &self.models[live.model_of[i]].styles;
                if names.len() < 2 {
                    return Err(WasmError::Setup {
                        field: "character".into(),
                        message: format!(
                            "character {i}'s model has one style (`{}`): there is nothing to blend",
                            names.join("")
                        ),
                    });
                }
                vec![i]
            }
            None => (0..n)
                .filter(|&i| self.models[live.model_of[i]].styles.len() > 1)
                .collect(),
        };
        if targets.is_empty() {
            return Err(WasmError::Setup {
                field: "character".into(),
                message: "no character's model has several styles".into(),
            });
        }
        // Read the mix against every model concerned before anything changes.
        let mut mixes: Vec<(usize, StyleMix)> = Vec::new();
        for &c in &targets {
            let m = live.model_of[c];
            if !mixes.iter().any(|e| e.0 == m) {
                mixes.push((m, parse_mix(text, &self.models[m].styles, "style")?));
            }
        }
        let live = self.live.as_mut().ok_or(WasmError::NoCrowd)?;
        for &c in &targets {
            let mix = mixes
                .iter()
                .find(|e| e.0 == live.model_of[c])
                .map(|e| e.1)
                .ok_or(WasmError::NoCrowd)?;
            if duration_secs > 0.0 {
                live.crowd.morph_style(c, mix, duration_secs)?;
            } else {
                live.crowd.set_style(c, mix)?;
            }
        }
        let now = live.crowd.time_secs();
        self.styles_until_secs = self.styles_until_secs.max(now + duration_secs);
        self.styles_dirty = true;
        self.update_style_weights();
        let (m, mix) = mixes[mixes.len() - 1];
        let names = &self.models[m].styles;
        Ok(json!({
            "characters": targets.len(),
            "mix": mix.iter().map(|(k, w)| json!([names[k], w])).collect::<Vec<_>>(),
        }))
    }

    /// Per character [`STYLE_SLOTS`] pairs `(style index, weight)` of its weights now (indices
    /// into its model's `styles`; unused pairs `(-1, 0)`; a model of one style: `(0, 1)`).
    pub fn style_weights(&self) -> &[f32] {
        &self.style_weights
    }

    /// Points of every character, 3 floats each (layout: [`App::describe`]'s offsets).
    pub fn positions(&self) -> &[f32] {
        &self.positions
    }

    /// Per character `(x, z)` metres of the waypoint it walks to now (NaN: none, or no
    /// navigation).
    pub fn targets(&self) -> &[f32] {
        &self.targets
    }

    /// What the navigation has done so far: goals, goals reached, the closest two characters
    /// came (metres; `null` while none were near) and each character's arrival time.
    pub fn navigation(&self) -> Result<Value, WasmError> {
        let live = self.live()?;
        let Some(s) = &live.steering else {
            return Ok(Value::Null);
        };
        // Observing changes what the controller keeps between frames: a copy looks.
        let mut nav = s.nav.clone();
        nav.observe(&live.crowd);
        Ok(json!({
            "goals": nav.goals(),
            "goals_reached": nav.goals_reached(),
            "min_distance_m": nav.min_distance().map(|d| d * s.metres_per_unit),
            "radius_m": nav.params().radius * s.metres_per_unit,
            "arrival_secs": (0..live.crowd.len()).map(|i| nav.arrival_secs(i)).collect::<Vec<_>>(),
        }))
    }

    /// Send character `i` to the goal `(x, z)` in metres (its only waypoint): a character
    /// standing at its goal starts again from standing; a follower stops following.
    pub fn set_goal(&mut self, i: usize, x_m: f64, z_m: f64) -> Result<(), WasmError> {
        let live = self.live_mut()?;
        let n = live.crowd.len();
        let Some(s) = &mut live.steering else {
            return Err(WasmError::Setup {
                field: "goal".into(),
                message: "the crowd has no navigation (start a navigation scenario)".into(),
            });
        };
        if i >= n {
            return Err(WasmError::Setup {
                field: "character".into(),
                message: format!("{i} is out of range (0..{n})"),
            });
        }
        if !(x_m.is_finite() && z_m.is_finite()) {
            return Err(WasmError::Setup {
                field: "goal".into(),
                message: format!("coordinates must be finite metres, got ({x_m}, {z_m})"),
            });
        }
        let u = s.metres_per_unit;
        s.nav
            .set_waypoints(i, vec![[x_m / u, z_m / u]])
            .map_err(|e| WasmError::Setup {
                field: "goal".into(),
                message: e.to_string(),
            })
    }

    /// Every character's phase, radians.
    pub fn phases(&self) -> &[f32] {
        &self.phases
    }

    /// (time, dispersion) pairs of the last [`HISTORY`] steps or more.
    pub fn history(&self) -> &[f64] {
        &self.history
    }

    /// Crowd time, seconds.
    pub fn time_secs(&self) -> f64 {
        self.live.as_ref().map_or(0.0, |l| l.crowd.time_secs())
    }

    /// Dispersion of the group members now.
    pub fn dispersion(&self) -> f64 {
        self.live.as_ref().map_or(0.0, |l| l.crowd.dispersion())
    }

    /// The live decay rate: `primo sync-rate`'s fit on the record since the last change.
    pub fn rate(&self) -> Value {
        let fit = self.record.fit();
        json!({
            "since_secs": self.record.start_secs,
            "samples": self.record.len(),
            "full": self.record.len() >= MAX_RECORD,
            "fit": fit.map(|f| json!({
                "rate_per_sec": f.rate_per_sec,
                "offset_secs": finite_or_null(f.offset_secs),
                "window_secs": [f.window_start_secs, f.window_end_secs],
                "r_squared": f.r_squared,
                "converged": f.converged,
            })),
        })
    }

    /// `primo sync-rate --trials T --seconds S` for the crowd's graph, k and leader (`mu = 1`,
    /// `omega = 2 pi`, seed 1), computed here.
    pub fn sync_rate(&self, trials: usize, seconds: f64) -> Result<Value, WasmError> {
        let live = self.live()?;
        if live.graph.len() > 200 || trials > 1000 {
            return Err(WasmError::Setup {
                field: "trials".into(),
                message: "the page measures groups of at most 200 over at most 1000 trials".into(),
            });
        }
        let p = sync_params(
            live.graph.clone(),
            live.k,
            live.leader_alpha,
            trials,
            seconds,
        );
        let (fit, ends) = measure_trials(&p)?;
        Ok(json!({
            "trials": trials,
            "seconds": seconds,
            "k": live.k,
            "initial_log_dispersion": ends[0],
            "final_log_dispersion": ends[1],
            "rate_per_sec": fit.map(|f| f.rate_per_sec),
            "offset_secs": fit.and_then(|f| finite_or_null(f.offset_secs).as_f64()),
            "converged": fit.is_some_and(|f| f.converged),
            "fit_window_secs": fit.map(|f| [f.window_start_secs, f.window_end_secs]),
        }))
    }
}

/// A mix text read against a model's style names; errors name `field`.
fn parse_mix(text: &str, names: &[String], field: &str) -> Result<StyleMix, WasmError> {
    StyleMix::parse(text, names).map_err(|e| WasmError::Setup {
        field: field.into(),
        message: match e {
            RuntimeError::InvalidParameter { message, .. } => message,
            other => other.to_string(),
        },
    })
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn check_gain(name: &str, v: f64) -> Result<(), WasmError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(WasmError::Setup {
            field: name.into(),
            message: format!("must be a finite number >= 0, got {v}"),
        })
    }
}

/// The keys and values of `primo stability --json` (with `--k`, and a leader if any):
/// [`StabilityReport::to_json`], the builder the CLI uses.
pub fn stability_json(r: &StabilityReport) -> Value {
    r.to_json()
}
