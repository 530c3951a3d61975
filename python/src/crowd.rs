//! `primo.Crowd`: a group of characters playing learned primitives (primo_runtime::Crowd).

use crate::dynamics::build_graph;
use crate::error::{OrRaise, detached, invalid};
use crate::train::Model;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use primo_runtime::scenario::{NAVIGATION, navigation_for};
use primo_runtime::{
    CADENCE_RANGE, CharacterModel, CrowdParams, Formation, Navigation, Primitive, parse_events,
    parse_style_events,
};
use pyo3::exceptions::{PyIndexError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The most memory a crowd may be estimated to need (as the CLI: 4 GiB).
const MAX_MEMORY_BYTES: u64 = 4 << 30;

/// A caller's `out=` array, or a new one.
enum Out<'py> {
    F64(Bound<'py, PyArray2<f64>>),
    F32(Bound<'py, PyArray2<f32>>),
}

/// A group of characters on coupled Hopf oscillators, each playing a learned primitive.
///
/// Character ``i`` plays ``models[i % len(models)]``; with ``leader_alpha`` a leader is
/// added after the ``n`` group members (``len(crowd) == n + 1``) and drives them with that
/// gain. :meth:`step` runs in Rust with the GIL released (RK4 stages and poses on all cores
/// from a few thousand characters, bit-identical to one thread); nothing is allocated per
/// step. Poses are read with :meth:`poses` (a new array, or ``out=`` to fill your own).
/// With ``scenario=`` (``"circle"``, ``"crossing"``, ``"follow-path"``) the characters
/// navigate: they walk to goals or after a leader and keep apart, as ``primo simulate
/// --scenario``.
#[pyclass(module = "primo")]
pub struct Crowd {
    crowd: primo_runtime::Crowd,
    /// The navigation steering every step (a navigation scenario), if any.
    nav: Option<Navigation>,
    /// Columns of `poses()`: the most rotation channels of any model.
    channels: usize,
    /// Buffers of the engine outputs (`local_transforms`).
    scratch: primo_runtime::BindScratch,
}

/// Joint names of `skeleton`.
fn joint_names(skeleton: &[primo_bvh::Joint]) -> Vec<String> {
    skeleton.iter().map(|j| j.name.clone()).collect()
}

/// Rotation channel names of `skeleton`, `JOINT.Xrotation`, in pose order.
fn channel_names(skeleton: &[primo_bvh::Joint]) -> Vec<String> {
    let mut out = Vec::new();
    for j in skeleton {
        for c in &j.channels {
            if c.is_rotation() {
                out.push(format!("{}.{}", j.name, c.name()));
            }
        }
    }
    out
}

fn models_of(models: &Bound<'_, PyAny>) -> PyResult<Vec<Primitive>> {
    let one = |m: &Bound<'_, PyAny>| -> PyResult<Primitive> {
        if let Ok(model) = m.cast::<Model>() {
            return Ok(model.borrow().primitive.clone());
        }
        if let Ok(path) = m.extract::<PathBuf>() {
            return Primitive::read(&path).or_raise();
        }
        Err(PyTypeError::new_err(
            "Crowd(): models must be primo.Model objects or model-file paths",
        ))
    };
    if models.cast::<Model>().is_ok() || models.extract::<PathBuf>().is_ok() {
        return Ok(vec![one(models)?]);
    }
    let items: Vec<Bound<'_, PyAny>> = models.extract().map_err(|_| {
        PyTypeError::new_err("Crowd(): models must be a primo.Model or a list of them")
    })?;
    if items.is_empty() {
        return Err(invalid("models", "at least one model is needed"));
    }
    items.iter().map(one).collect()
}

fn no_navigation() -> PyErr {
    invalid(
        "scenario",
        "this crowd does not navigate: build it with scenario=\"circle\", \"crossing\" or \"follow-path\"",
    )
}

impl Crowd {
    /// Refuse setting an input the navigation sets every step.
    fn not_navigating(&self, name: &str) -> PyResult<()> {
        if self.nav.is_some() {
            return Err(invalid(
                name,
                "the navigation sets every character's cadence and heading each step; steer it with set_waypoints",
            ));
        }
        Ok(())
    }

    fn navigating(&self) -> PyResult<&Navigation> {
        self.nav.as_ref().ok_or_else(no_navigation)
    }

    /// Metres per output unit for `units` (`model` or `metres`).
    fn length_scale(&self, units: &str) -> PyResult<f64> {
        match units {
            "model" => Ok(1.0),
            "metres" | "meters" => Ok(self.crowd.character_model(0).unit().metres_per_unit()),
            other => Err(invalid(
                "units",
                format!("must be \"model\" or \"metres\", got {other:?}"),
            )),
        }
    }

    /// `out` as a float32 array of `shape` (C-contiguous), or a new one.
    fn target_f32<'py>(
        py: Python<'py>,
        out: Option<Bound<'py, PyAny>>,
        shape: [usize; 2],
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let Some(a) = out else {
            return Ok(PyArray2::zeros(py, shape, false));
        };
        let a = a
            .cast::<PyArray2<f32>>()
            .map_err(|_| {
                invalid(
                    "out",
                    format!("must be a float32 numpy array of shape {shape:?}"),
                )
            })?
            .clone();
        if a.shape() != shape {
            return Err(invalid(
                "out",
                format!("must have shape {shape:?}, got {:?}", a.shape()),
            ));
        }
        if !a.is_c_contiguous() {
            return Err(invalid("out", "must be C-contiguous"));
        }
        Ok(a)
    }

    fn check_index(&self, i: usize) -> PyResult<()> {
        if i >= self.crowd.len() {
            return Err(PyIndexError::new_err(format!(
                "character {i} is out of range: the crowd has {} (0..{})",
                self.crowd.len(),
                self.crowd.len() - 1
            )));
        }
        Ok(())
    }

    /// `names` of the skeleton every character plays, or an error naming `what` when the
    /// characters' skeletons differ (distinct skeletons are few: one per model).
    fn shared(
        &self,
        what: &str,
        names: fn(&[primo_bvh::Joint]) -> Vec<String>,
    ) -> PyResult<Vec<String>> {
        let mut seen: Vec<*const primo_bvh::Joint> = Vec::new();
        let mut first: Option<Vec<String>> = None;
        for i in 0..self.crowd.len() {
            let skeleton = self.crowd.character_model(i).joints();
            if seen.contains(&skeleton.as_ptr()) {
                continue;
            }
            seen.push(skeleton.as_ptr());
            let these = names(skeleton);
            match &first {
                None => first = Some(these),
                Some(f) if *f != these => {
                    return Err(crate::error::PrimoError::new_err(format!(
                        "the characters play skeletons with different {what} (character {i} \
                         differs from character 0): use character_{what}(i)"
                    )));
                }
                Some(_) => {}
            }
        }
        Ok(first.unwrap_or_default())
    }

    /// `out` when given (checked: a float64 or float32 numpy array, C-contiguous, `shape`),
    /// else a new float64 array.
    fn target<'py>(
        py: Python<'py>,
        out: Option<Bound<'py, PyAny>>,
        shape: [usize; 2],
    ) -> PyResult<Out<'py>> {
        let Some(a) = out else {
            return Ok(Out::F64(PyArray2::zeros(py, shape, false)));
        };
        let array = a.cast::<PyUntypedArray>().map_err(|_| {
            let type_name = a
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into());
            invalid("out", format!("must be a numpy array, got {type_name}"))
        })?;
        if array.shape() != shape {
            return Err(invalid(
                "out",
                format!("must have shape {shape:?}, got {:?}", array.shape()),
            ));
        }
        if !array.is_c_contiguous() {
            return Err(invalid("out", "must be C-contiguous"));
        }
        if let Ok(a) = a.cast::<PyArray2<f64>>() {
            Ok(Out::F64(a.clone()))
        } else if let Ok(a) = a.cast::<PyArray2<f32>>() {
            Ok(Out::F32(a.clone()))
        } else {
            Err(invalid(
                "out",
                format!("must be float64 or float32, got {}", array.dtype()),
            ))
        }
    }

    /// Fill `out` (checked by `target`) row by row: `fill(i, row)` for every character (a
    /// float32 array through one row of float64, rounded to nearest).
    fn fill<'py>(
        &self,
        out: Out<'py>,
        fill: impl Fn(usize, &mut [f64]),
    ) -> PyResult<Bound<'py, PyAny>> {
        fn rows<T: numpy::Element>(
            a: &Bound<'_, PyArray2<T>>,
            mut each: impl FnMut(usize, &mut [T]),
        ) -> PyResult<()> {
            let mut rw = a
                .try_readwrite()
                .map_err(|e| invalid("out", format!("cannot be written: {e}")))?;
            let cols = rw.shape()[1];
            let s = rw
                .as_slice_mut()
                .map_err(|_| invalid("out", "must be C-contiguous"))?;
            if cols > 0 {
                for (i, row) in s.chunks_exact_mut(cols).enumerate() {
                    each(i, row);
                }
            }
            Ok(())
        }
        match out {
            Out::F64(a) => {
                rows(&a, &fill)?;
                Ok(a.into_any())
            }
            Out::F32(a) => {
                let mut wide = vec![0.0; a.shape()[1]];
                rows(&a, |i, row| {
                    fill(i, &mut wide);
                    for (d, w) in row.iter_mut().zip(&wide) {
                        *d = *w as f32;
                    }
                })?;
                Ok(a.into_any())
            }
        }
    }

    fn per_character(&self, name: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let n = self.crowd.len();
        if let Ok(x) = v.extract::<f64>() {
            return Ok(vec![x; n]);
        }
        let values: Vec<f64> = v.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{name} must be a number or one number per character"
            ))
        })?;
        if values.len() != n {
            return Err(invalid(
                name,
                format!("{} values for {n} characters", values.len()),
            ));
        }
        Ok(values)
    }
}

#[pymethods]
impl Crowd {
    /// Build a crowd. ``graph``: ``"all"`` (the default), ``"chain"``, ``"ring"``, ``"star"``
    /// or an edge-list file over the group members; ``n``: group members (without the
    /// leader; optional for an edge list); ``k``: group coupling gain (default 1);
    /// ``leader_alpha``: add a leader with this gain. ``seed`` draws the random initial
    /// phases unless ``initial_phases_rad`` gives them; ``events`` is events-file text (see
    /// :meth:`apply`); ``omega_scale`` multiplies each character's frequency; characters
    /// start ``spacing`` model units apart (default 100) in a ``formation`` (``"line"``, the
    /// default, or ``"grid"``) or at ``positions`` (``(x, z)`` each), facing ``heading_rad``
    /// (default 0, or ``headings_rad``). ``parallel`` steps on all cores (bit-identical
    /// results).
    ///
    /// ``scenario``: a navigation scenario of ``primo simulate --scenario`` (``"circle"``,
    /// ``"crossing"`` or ``"follow-path"``); it sets the graph, the leader and where
    /// everyone starts itself, so ``graph``, ``leader_alpha``, ``spacing``, ``formation``,
    /// ``positions``, ``heading_rad`` and ``headings_rad`` are refused with it; ``n`` is
    /// then the number of characters, the leader included (as ``--characters``; default the
    /// scenario's own), ``k`` overrides its gain, and ``radius`` (model units) is a
    /// character's least avoidance radius (default 0.3 m; each one's is at least its body's
    /// sweep over the gait cycle).
    #[new]
    #[pyo3(signature = (models, graph = None, n = None, k = None, leader_alpha = None, *, scenario = None, radius = None, seed = 1, events = None, initial_phases_rad = None, omega_scale = None, spacing = None, formation = None, positions = None, heading_rad = None, headings_rad = None, max_turn_rate_rad_per_sec = None, parallel = true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        models: &Bound<'_, PyAny>,
        graph: Option<&str>,
        n: Option<i64>,
        k: Option<f64>,
        leader_alpha: Option<f64>,
        scenario: Option<&str>,
        radius: Option<f64>,
        seed: u64,
        events: Option<&str>,
        initial_phases_rad: Option<Vec<f64>>,
        omega_scale: Option<Vec<f64>>,
        spacing: Option<f64>,
        formation: Option<&str>,
        positions: Option<Vec<[f64; 2]>>,
        heading_rad: Option<f64>,
        headings_rad: Option<Vec<f64>>,
        max_turn_rate_rad_per_sec: Option<f64>,
        parallel: bool,
    ) -> PyResult<Crowd> {
        let models = models_of(models)?;
        if let Some(k) = k
            && !k.is_finite()
        {
            return Err(invalid("k", format!("must be finite, got {k}")));
        }
        if let Some(r) = radius
            && !(r.is_finite() && r > 0.0)
        {
            return Err(invalid("radius", format!("must be > 0, got {r}")));
        }
        let check_memory = |total: usize| -> PyResult<()> {
            let bytes = primo_runtime::Crowd::estimate_bytes(&models, total);
            if bytes > MAX_MEMORY_BYTES {
                return Err(invalid(
                    "n",
                    format!(
                        "a crowd of {total} characters would need about {:.1} GB; at most {:.1} GB are allowed",
                        bytes as f64 / 1e9,
                        MAX_MEMORY_BYTES as f64 / 1e9
                    ),
                ));
            }
            Ok(())
        };
        // Built once (the tables are the slow part): the scenarios lay themselves out for the
        // first model's body.
        let built = detached(py, || {
            models
                .iter()
                .map(|m| CharacterModel::new(m.clone()).map(std::sync::Arc::new))
                .collect::<Result<Vec<_>, _>>()
                .or_raise()
        })?;
        let (mut p, nav) = match scenario {
            Some(name) => {
                let given = [
                    ("graph", graph.is_some()),
                    ("leader_alpha", leader_alpha.is_some()),
                    ("spacing", spacing.is_some()),
                    ("formation", formation.is_some()),
                    ("positions", positions.is_some()),
                    ("heading_rad", heading_rad.is_some()),
                    ("headings_rad", headings_rad.is_some()),
                ];
                if let Some((field, _)) = given.iter().find(|g| g.1) {
                    return Err(invalid(
                        field,
                        format!("scenario {name:?} sets it itself; leave {field} out"),
                    ));
                }
                if name == "greeting" {
                    return Err(invalid(
                        "scenario",
                        "\"greeting\" plays a character set's gestures between the steps; run it \
                         with `primo simulate SET --scenario greeting` (or steer a crowd with \
                         set_waypoints and play)",
                    ));
                }
                if !NAVIGATION.contains(&name) {
                    return Err(invalid(
                        "scenario",
                        format!("expected one of {}, got {name:?}", NAVIGATION.join(", ")),
                    ));
                }
                let count = match n {
                    Some(c) if c < 1 => {
                        return Err(invalid("n", format!("must be at least 1, got {c}")));
                    }
                    Some(c) => Some(usize::try_from(c).unwrap_or(usize::MAX)),
                    None => None,
                };
                if let Some(c) = count {
                    check_memory(c)?;
                }
                let s = navigation_for(name, &built[0], count).or_raise()?;
                let mut p = s.crowd;
                if let Some(k) = k {
                    p.k = k;
                }
                let mut nav = s.nav;
                if let Some(r) = radius {
                    nav.radius = r;
                }
                (p, Some((nav, s.plans)))
            }
            None => {
                if radius.is_some() {
                    return Err(invalid(
                        "radius",
                        "needs navigation: a scenario (\"circle\", \"crossing\" or \"follow-path\")",
                    ));
                }
                let graph = build_graph(graph.unwrap_or("all"), n, 1)?;
                let total = graph
                    .len()
                    .saturating_add(usize::from(leader_alpha.is_some()));
                // Graphs of the standard kinds are implicit, so this is checked before
                // anything big is allocated.
                check_memory(total)?;
                let formation = match formation.unwrap_or("line") {
                    "line" => Formation::Line,
                    "grid" => Formation::Grid,
                    other => {
                        return Err(invalid(
                            "formation",
                            format!("must be \"line\" or \"grid\", got {other:?}"),
                        ));
                    }
                };
                let mut p = CrowdParams::new(graph, k.unwrap_or(1.0));
                p.leader_alpha = leader_alpha;
                if let Some(s) = spacing {
                    p.spacing = s;
                }
                p.formation = formation;
                if let Some(h) = heading_rad {
                    p.heading_rad = h;
                }
                p.positions = positions.unwrap_or_default();
                p.headings_rad = headings_rad.unwrap_or_default();
                (p, None)
            }
        };
        let total = p
            .graph
            .len()
            .saturating_add(usize::from(p.leader_alpha.is_some()));
        p.seed = seed;
        if let Some(rate) = max_turn_rate_rad_per_sec {
            p.max_turn_rate_rad_per_sec = rate;
        }
        p.initial_phases_rad = initial_phases_rad.unwrap_or_default();
        p.omega_scale = omega_scale.unwrap_or_default();
        // Style lines (`8.0 all run`) are the crowd's; `play`, `command`, `stop` and `go`
        // lines need its overlays, added after it is made.
        let mut style_events = Vec::new();
        if let Some(text) = events {
            let styles = built
                .first()
                .map(|m| m.style_names().to_vec())
                .unwrap_or_default();
            let (styled, rest) = parse_style_events(text, total, &styles).or_raise()?;
            if let Some((ln, _)) = rest
                .lines()
                .enumerate()
                .find(|(_, l)| primo_runtime::is_play_line(l))
            {
                return Err(invalid(
                    "events",
                    format!(
                        "line {}: play, command, stop and go lines need the crowd's overlays: add them with add_overlay, then give these lines to crowd.apply",
                        ln + 1
                    ),
                ));
            }
            p.events = parse_events(&rest, total).or_raise()?;
            style_events = styled;
        }
        let channels = models.iter().map(|m| m.n_channels()).max().unwrap_or(0);
        let (mut crowd, mut nav) = detached(py, || {
            let crowd = primo_runtime::Crowd::with_models(built, p).or_raise()?;
            let nav = match nav {
                Some((params, plans)) => Some(Navigation::new(&crowd, params, plans).or_raise()?),
                None => None,
            };
            Ok((crowd, nav))
        })?;
        crowd.schedule_styles(&style_events).or_raise()?;
        crowd.set_parallel(parallel);
        if let Some(nav) = &mut nav {
            nav.set_parallel(parallel);
        }
        Ok(Crowd {
            crowd,
            nav,
            channels,
            scratch: primo_runtime::BindScratch::default(),
        })
    }

    /// Advance ``frames`` frames of ``frame_time_secs`` each (seconds; the crowd integrates
    /// one RK4 step per 1/60 s at most) with the inputs as set, updating every pose. The
    /// loop runs in Rust with the GIL released.
    #[pyo3(signature = (frame_time_secs, frames = 1))]
    fn step(&mut self, py: Python<'_>, frame_time_secs: f64, frames: usize) -> PyResult<()> {
        let crowd = &mut self.crowd;
        let nav = &mut self.nav;
        detached(py, || {
            for _ in 0..frames {
                match nav {
                    Some(n) => crowd.step_with(frame_time_secs, n),
                    None => crowd.step(frame_time_secs),
                }
                .or_raise()?;
            }
            Ok(())
        })
    }

    /// What the navigation measured so far (the frame shown now included), with the keys
    /// of ``primo simulate --scenario ... --json``: ``radius`` (model units), ``goals``
    /// (characters with a goal), ``goals_reached``, ``min_distance`` (the smallest distance
    /// between two characters' roots, model units; ``None`` while no two came near). ``None``
    /// without navigation.
    fn navigation<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(nav) = &self.nav else {
            return Ok(None);
        };
        // As the CLI after its last frame: observe that frame too (on a copy, so that
        // asking changes nothing).
        let mut nav = nav.clone();
        nav.observe(&self.crowd);
        let d = PyDict::new(py);
        d.set_item("radius", nav.params().radius)?;
        d.set_item("goals", nav.goals())?;
        d.set_item("goals_reached", nav.goals_reached())?;
        d.set_item("min_distance", nav.min_distance())?;
        Ok(Some(d))
    }

    /// When each character reached its goal, seconds from the start (NaN: not yet, or it
    /// has no goal). Needs navigation.
    fn arrival_secs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let nav = self.navigating()?;
        Ok((0..self.crowd.len())
            .map(|i| nav.arrival_secs(i).unwrap_or(f64::NAN))
            .collect::<Vec<_>>()
            .into_pyarray(py))
    }

    /// Send character ``i`` along new waypoints (``(x, z)`` each, model units; the last is
    /// its goal; empty: it walks on). It no longer counts as arrived, and a follower stops
    /// following. Needs navigation.
    fn set_waypoints(&mut self, i: usize, waypoints: Vec<[f64; 2]>) -> PyResult<()> {
        self.check_index(i)?;
        self.nav
            .as_mut()
            .ok_or_else(no_navigation)?
            .set_waypoints(i, waypoints)
            .or_raise()
    }

    /// Every character's rotation channels (radians, the model's BVH row order; the
    /// heading is kept apart, see :meth:`headings`): ``len(crowd) x channels``, where
    /// ``channels`` is the most of any model (shorter rows are padded with NaN).
    ///
    /// The crowd keeps each character's pose in its own buffer, so this is a copy, not a
    /// view. Without ``out`` a new float64 array is returned; ``out=array`` (float64 or
    /// float32, C-contiguous, that shape) is filled in place and returned, allocating
    /// nothing for float64 (one row for float32): preallocate it once and pass it every
    /// frame.
    #[pyo3(signature = (out = None))]
    fn poses<'py>(
        &self,
        py: Python<'py>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = Crowd::target(py, out, [self.crowd.len(), self.channels])?;
        self.fill(a, |i, row| {
            let r = &self.crowd.pose(i).rotations_rad;
            let m = r.len().min(row.len());
            row[..m].copy_from_slice(&r[..m]);
            row[m..].fill(f64::NAN);
        })
    }

    /// Every character's local transforms on its bind skeleton, what a skinned mesh is
    /// driven from: float32, one row per joint of every character (character ``i``'s from
    /// :meth:`joint_start`), ``x y z`` translation then the quaternion ``x y z w``. Lengths in
    /// model units, or metres with ``units="metres"``. The roots are in the world, or relative
    /// to each character's frame after ``set_root_motion("reported")``. ``out=`` a float32
    /// C-contiguous array of that shape is filled in place.
    #[pyo3(signature = (out = None, units = "model"))]
    fn local_transforms<'py>(
        &mut self,
        py: Python<'py>,
        out: Option<Bound<'py, PyAny>>,
        units: &str,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let scale = self.length_scale(units)?;
        let shape = [
            self.crowd.joint_start(self.crowd.len()),
            primo_runtime::TRANSFORM_FLOATS,
        ];
        let a = Crowd::target_f32(py, out, shape)?;
        {
            let mut w = a.readwrite();
            let buf = w
                .as_slice_mut()
                .map_err(|_| invalid("out", "must be C-contiguous"))?;
            self.crowd
                .write_local_transforms(scale, &mut self.scratch, buf)
                .or_raise()?;
        }
        Ok(a)
    }

    /// Every character's root motion over the last step: float32 ``len(crowd) x 4``, the
    /// displacement ``x y z`` in its frame before the step (model units, or metres with
    /// ``units="metres"``), then its turn about +Y in radians: what an engine that moves the
    /// characters itself applies (:meth:`set_root_motion`).
    #[pyo3(signature = (units = "model"))]
    fn root_motion<'py>(
        &self,
        py: Python<'py>,
        units: &str,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let scale = self.length_scale(units)?;
        let n = self.crowd.len();
        let mut v = vec![0f32; n * primo_runtime::ROOT_MOTION_FLOATS];
        self.crowd.write_root_motion(scale, &mut v).or_raise()?;
        Array2::from_shape_vec((n, primo_runtime::ROOT_MOTION_FLOATS), v)
            .map(|a| a.into_pyarray(py))
            .map_err(|e| invalid("root_motion", e.to_string()))
    }

    /// Who moves the characters: ``"integrated"`` (primo, the default: outputs in the world)
    /// or ``"reported"`` (your engine, by :meth:`root_motion`: outputs relative to each
    /// character's frame on the ground).
    fn set_root_motion(&mut self, mode: &str) -> PyResult<()> {
        let mode = match mode {
            "integrated" => primo_runtime::RootMotion::Integrated,
            "reported" => primo_runtime::RootMotion::Reported,
            other => {
                return Err(invalid(
                    "mode",
                    format!("must be \"integrated\" or \"reported\", got {other:?}"),
                ));
            }
        };
        self.crowd.set_root_motion(mode);
        Ok(())
    }

    /// Character ``i``'s first row in :meth:`local_transforms` (``i = len(crowd)``: all rows).
    fn joint_start(&self, i: usize) -> PyResult<usize> {
        if i > self.crowd.len() {
            return Err(PyIndexError::new_err(format!(
                "character {i} is out of range: the crowd has {}",
                self.crowd.len()
            )));
        }
        Ok(self.crowd.joint_start(i))
    }

    /// Teleport character ``i`` to the ground point ``(x, z)`` (model units), turned to
    /// ``heading_rad`` when given: its pose and held feet move with it, and the next
    /// :meth:`root_motion` does not contain the jump.
    #[pyo3(signature = (i, x, z, heading_rad = None))]
    fn teleport(&mut self, i: usize, x: f64, z: f64, heading_rad: Option<f64>) -> PyResult<()> {
        self.check_index(i)?;
        self.crowd.set_position(i, x, z).or_raise()?;
        if let Some(h) = heading_rad {
            self.crowd.set_heading(i, h).or_raise()?;
        }
        Ok(())
    }

    /// Add a character between steps and return its handle (an ``int`` that stays valid
    /// while others join and leave; its index does not: :meth:`index_of`). It plays the
    /// crowd's model ``model``, stands at ``(x, z)`` (model units) facing ``heading_rad``,
    /// in ``style`` (``"run"``, ``"walk=0.5,run=0.5"``; its model's first style by default)
    /// at ``phase_rad`` (by default drawn from the crowd's seed), and is commanded
    /// ``behaviour`` when given. It joins the coupling graph (all: coupled to everyone;
    /// chain: after the last; ring: between the last and the first; star: a leaf of the
    /// centre; edge list: no edges) before the leader, which stays last. Under navigation
    /// it walks on until given waypoints (:meth:`set_waypoints`).
    #[pyo3(signature = (x, z, heading_rad = 0.0, model = 0, style = None, phase_rad = None, omega_scale = 1.0, behaviour = None))]
    #[allow(clippy::too_many_arguments)]
    fn add_character(
        &mut self,
        x: f64,
        z: f64,
        heading_rad: f64,
        model: usize,
        style: Option<&str>,
        phase_rad: Option<f64>,
        omega_scale: f64,
        behaviour: Option<String>,
    ) -> PyResult<u64> {
        let mut c = primo_runtime::NewCharacter::new(model, [x, z], heading_rad);
        c.phase_rad = phase_rad;
        c.omega_scale = omega_scale;
        c.behaviour = behaviour;
        if let Some(text) = style {
            let m = self.crowd.model(model).ok_or_else(|| {
                invalid(
                    "model",
                    format!(
                        "{model} is not one of the crowd's {} models",
                        self.crowd.model_count()
                    ),
                )
            })?;
            let names = m.style_names().to_vec();
            c.style = Some(primo_runtime::StyleMix::parse(text, &names).or_raise()?);
        }
        let ids = primo_runtime::navigation::add_characters(
            &mut self.crowd,
            self.nav.as_mut(),
            std::slice::from_ref(&c),
        )
        .map_err(|(_, e)| e)
        .or_raise()?;
        Ok(ids[0].0)
    }

    /// Remove the character with handle ``id`` between steps: in a chain or ring its
    /// neighbours are joined, a star's centre is replaced by the next member, the leader may
    /// leave; the group's last member may not.
    fn remove_character(&mut self, id: u64) -> PyResult<()> {
        self.crowd
            .remove_character(primo_runtime::CharacterId(id))
            .or_raise()?;
        if let Some(nav) = self.nav.as_mut() {
            nav.sync(&self.crowd).or_raise()?;
        }
        Ok(())
    }

    /// The index now of the character with handle ``id``, or ``None`` once it left.
    fn index_of(&self, id: u64) -> Option<usize> {
        self.crowd.index_of(primo_runtime::CharacterId(id))
    }

    /// Every character's handle, in index order (a new list).
    fn ids(&self) -> Vec<u64> {
        self.crowd.ids().iter().map(|i| i.0).collect()
    }

    /// Every character's root (pelvis) position in the world, model units:
    /// ``len(crowd) x 3`` (x, y up, z). ``out=`` as in :meth:`poses`.
    #[pyo3(signature = (out = None))]
    fn root_positions<'py>(
        &self,
        py: Python<'py>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = Crowd::target(py, out, [self.crowd.len(), 3])?;
        self.fill(a, |i, row| {
            row.copy_from_slice(self.crowd.pose(i).root_position.as_slice());
        })
    }

    /// Every character's heading, radians about +Y (a new array).
    fn headings<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        (0..self.crowd.len())
            .map(|i| self.crowd.pose(i).heading_rad)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    /// Every character's oscillator phase, radians in ``(-pi, pi]`` (a new array).
    fn phases<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.crowd.phases().to_vec().into_pyarray(py)
    }

    /// Kuramoto dispersion of the group members' phases (leader excluded): 0 when they are
    /// in phase.
    fn dispersion(&self) -> f64 {
        self.crowd.dispersion()
    }

    /// Seconds since the start.
    #[getter]
    fn time_secs(&self) -> f64 {
        self.crowd.time_secs()
    }

    /// Schedule events, in the events-file format (one a line, ``#`` comments; angles in
    /// radians unless suffixed ``deg``); the time may be ``now``::
    ///
    ///     crowd.apply("now perturb 2 90deg over 0")   # kick character 2 at once
    ///     crowd.apply("12.0 coupling off\n15.0 k 0.2")
    ///
    /// Actions: ``coupling on|off``, ``k K``, ``alpha A``, ``perturb I ANGLE [over SECS]``
    /// (0.5 s unless ``over`` says otherwise), ``omega all|I W``, ``state I X Y``; a style
    /// switch ``I|all NAME [over SECS]`` (``now all run``: a walk turns into a run over a
    /// second) or ``style I|all NAME=W,... [over SECS]``; ``play I|all NAME [for SECS]`` of an
    /// overlay (:meth:`add_overlay`). Times before now are refused.
    fn apply(&mut self, event: &str) -> PyResult<()> {
        self.crowd.apply_events(event).or_raise()?;
        Ok(())
    }

    /// The style names of character ``i``'s model (a gait trained on several clips, e.g.
    /// ``["walk", "run"]``; empty for a model of one style).
    #[pyo3(signature = (i = 0))]
    fn style_names(&self, i: usize) -> PyResult<Vec<String>> {
        self.check_index(i)?;
        Ok(self.crowd.character_model(i).style_names().to_vec())
    }

    /// Character ``i``'s style weights now, ``{name: weight}``.
    fn style_weights(&self, i: usize) -> PyResult<std::collections::BTreeMap<String, f64>> {
        self.check_index(i)?;
        let names = self.crowd.character_model(i).style_names();
        Ok(self
            .crowd
            .style_weights(i)
            .iter()
            .filter_map(|(k, w)| names.get(k).map(|n| (n.clone(), w)))
            .collect())
    }

    /// Turn character ``index`` (every character when ``None``) to the style ``style``
    /// (``"run"``, or weights ``"walk=0.5,run=0.5"``) over ``over_secs``, from now: cadence,
    /// stride and the pose pass through the styles in between, the feet locked (a walk turns
    /// into a run).
    #[pyo3(signature = (style, over_secs = primo_runtime::GAIT_SWITCH_SECS, index = None))]
    fn morph_style(&mut self, style: &str, over_secs: f64, index: Option<usize>) -> PyResult<()> {
        let who: Vec<usize> = match index {
            Some(i) => {
                self.check_index(i)?;
                vec![i]
            }
            None => (0..self.crowd.len()).collect(),
        };
        for i in who {
            let names = self.crowd.character_model(i).style_names().to_vec();
            let mix = primo_runtime::StyleMix::parse(style, &names).or_raise()?;
            self.crowd.morph_style(i, mix, over_secs).or_raise()?;
        }
        Ok(())
    }

    /// Give the crowd a gesture or a move played once (a :class:`Model`, e.g.
    /// ``primo.load_model(set, "wave")``), named ``name``, that its characters can play over
    /// their arms (:meth:`play`). It must be on the crowd's skeleton.
    fn add_overlay(&mut self, name: &str, model: &Model) -> PyResult<()> {
        self.crowd
            .add_overlay(name, &model.primitive.file)
            .or_raise()
    }

    /// Give the crowd every gesture and move of the character set at ``path`` as overlays
    /// named as in the set (what ``primo simulate SET`` does); returns their names.
    fn add_overlays(&mut self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<Vec<String>> {
        let set = detached(py, || {
            primo_model::CharacterSet::read(&path)
                .map_err(|e| e.with_path(&path))
                .or_raise()
        })?;
        let mut added = Vec::new();
        for b in set
            .behaviours
            .iter()
            .filter(|b| !b.model.kind.is_periodic())
        {
            self.crowd.add_overlay(&b.name, &b.model).or_raise()?;
            added.push(b.name.clone());
        }
        Ok(added)
    }

    /// Character ``i`` plays the overlay ``name`` over its arms from now, a gesture's loop held
    /// for ``hold_secs`` (whole cycles, at least one); it walks or stands on as before. After
    /// the overlay it plays, if one is under way.
    #[pyo3(signature = (i, name, hold_secs = 0.0))]
    fn play(&mut self, i: usize, name: &str, hold_secs: f64) -> PyResult<()> {
        self.check_index(i)?;
        self.crowd.play(i, name, hold_secs).or_raise()
    }

    /// Ask character ``i`` to do ``name`` from now on: ``"gait"`` (the crowd's gait alone) or
    /// an overlay, chosen by the character's arbitration (commands that flip faster than about
    /// 3 Hz start nothing; a held one starts after about 0.26 s; a gesture's loop holds while
    /// it stays selected).
    fn command(&mut self, i: usize, name: &str) -> PyResult<()> {
        self.check_index(i)?;
        self.crowd.command(i, name).or_raise()
    }

    /// Hold character ``i`` standing (``True``: it stops where it is and stands, whatever its
    /// navigation asks; a move played while it stands takes its whole body) or let it go
    /// (``False``).
    fn hold_standing(&mut self, i: usize, hold: bool) -> PyResult<()> {
        self.check_index(i)?;
        self.crowd.hold_standing(i, hold).or_raise()
    }

    /// Character ``i``'s behaviour weights, the state of its arbitration (``{"gait": w,
    /// overlay: w, ...}``), or ``None`` when it was never commanded.
    fn behaviour_weights(
        &self,
        i: usize,
    ) -> PyResult<Option<std::collections::BTreeMap<String, f64>>> {
        self.check_index(i)?;
        let names: Vec<String> = std::iter::once("gait".to_string())
            .chain(self.crowd.overlay_names().iter().cloned())
            .collect();
        Ok(self
            .crowd
            .behaviour_weights(i)
            .map(|w| names.iter().cloned().zip(w.iter().copied()).collect()))
    }

    /// The behaviour character ``i``'s arbitration has selected, or ``None`` when it was never
    /// commanded.
    fn selected_behaviour(&self, i: usize) -> PyResult<Option<String>> {
        self.check_index(i)?;
        Ok(self.crowd.selected_behaviour(i).map(str::to_owned))
    }

    /// The overlay character ``i`` plays now, or ``None``.
    fn playing(&self, i: usize) -> PyResult<Option<String>> {
        self.check_index(i)?;
        Ok(self.crowd.playing(i).map(str::to_owned))
    }

    /// The overlays added (:meth:`add_overlay`).
    #[getter]
    fn overlays(&self) -> Vec<String> {
        self.crowd.overlay_names().to_vec()
    }

    /// Set the cadence input (1 = the clip's; 0.75..1.25, others are refused): one number for every
    /// character, one per character, or one for character ``index``. The stride is kept,
    /// so the speed follows the cadence. Refused with navigation (it sets the inputs itself).
    #[pyo3(signature = (cadence, index = None))]
    fn set_cadence(&mut self, cadence: &Bound<'_, PyAny>, index: Option<usize>) -> PyResult<()> {
        self.not_navigating("cadence")?;
        let values = match index {
            Some(i) => {
                self.check_index(i)?;
                vec![(i, cadence.extract::<f64>()?)]
            }
            None => self
                .per_character("cadence", cadence)?
                .into_iter()
                .enumerate()
                .collect(),
        };
        let (lo, hi) = CADENCE_RANGE;
        if let Some((_, c)) = values.iter().find(|(_, c)| !(lo..=hi).contains(c)) {
            return Err(invalid(
                "cadence",
                format!(
                    "{c} is outside {lo}..{hi}, the cadences a crowd plays (a quarter either \
                     way of the clip's)"
                ),
            ));
        }
        let inputs = self.crowd.inputs_mut();
        for (i, c) in values {
            inputs[i].cadence = c;
        }
        Ok(())
    }

    /// Set the heading to turn towards (radians about +Y; at most
    /// ``max_turn_rate_rad_per_sec``): one number for every character, one per character,
    /// or one for character ``index``; ``None`` clears it (the character walks on as its
    /// model does). Refused with navigation (it sets the inputs itself).
    #[pyo3(signature = (heading_rad, index = None))]
    fn set_heading(
        &mut self,
        heading_rad: &Bound<'_, PyAny>,
        index: Option<usize>,
    ) -> PyResult<()> {
        self.not_navigating("heading_rad")?;
        let values: Vec<(usize, Option<f64>)> = if heading_rad.is_none() {
            match index {
                Some(i) => {
                    self.check_index(i)?;
                    vec![(i, None)]
                }
                None => (0..self.crowd.len()).map(|i| (i, None)).collect(),
            }
        } else {
            match index {
                Some(i) => {
                    self.check_index(i)?;
                    vec![(i, Some(heading_rad.extract::<f64>()?))]
                }
                None => self
                    .per_character("heading_rad", heading_rad)?
                    .into_iter()
                    .map(Some)
                    .enumerate()
                    .collect(),
            }
        };
        if let Some(h) = values.iter().filter_map(|v| v.1).find(|h| !h.is_finite()) {
            return Err(invalid("heading_rad", format!("must be finite, got {h}")));
        }
        let inputs = self.crowd.inputs_mut();
        for (i, h) in values {
            inputs[i].heading_rad = h;
        }
        Ok(())
    }

    /// Character ``i``'s BVH motion row for its portable skeleton (degrees; positions in
    /// model units; heading and translation included): what ``primo simulate`` writes.
    fn bvh_row<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.check_index(i)?;
        let mut row = Vec::new();
        self.crowd.bvh_row(i, &mut row);
        Ok(row.into_pyarray(py))
    }

    /// World positions of character ``i``'s joints (joints x 3, model units).
    fn world_positions<'py>(
        &self,
        py: Python<'py>,
        i: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.check_index(i)?;
        let mut world = Vec::new();
        self.crowd.world_from_joint(i, &mut world);
        Ok(
            Array2::from_shape_fn((world.len(), 3), |(j, k)| world[j].translation.vector[k])
                .into_pyarray(py),
        )
    }

    /// Joint names of the skeleton character ``i`` plays.
    #[pyo3(signature = (i = 0))]
    fn character_joints(&self, i: usize) -> PyResult<Vec<String>> {
        self.check_index(i)?;
        Ok(joint_names(self.crowd.character_model(i).joints()))
    }

    /// The names of :meth:`poses`'s columns for character ``i``, ``JOINT.Xrotation``.
    #[pyo3(signature = (i = 0))]
    fn character_channels(&self, i: usize) -> PyResult<Vec<String>> {
        self.check_index(i)?;
        Ok(channel_names(self.crowd.character_model(i).joints()))
    }

    /// Joint names of the skeleton every character plays (as :attr:`Model.joints`); a crowd
    /// of models with different skeletons raises ``PrimoError`` (use
    /// :meth:`character_joints`).
    #[getter]
    fn joints(&self) -> PyResult<Vec<String>> {
        self.shared("joints", joint_names)
    }

    /// The names of :meth:`poses`'s columns, ``JOINT.Xrotation`` (as :attr:`Model.channels`),
    /// when every character plays the same channels; a crowd of models with different
    /// skeletons raises ``PrimoError`` (use :meth:`character_channels`).
    #[getter]
    fn channels(&self) -> PyResult<Vec<String>> {
        self.shared("channels", channel_names)
    }

    /// Whether character ``i`` is the leader.
    fn is_leader(&self, i: usize) -> PyResult<bool> {
        self.check_index(i)?;
        Ok(self.crowd.is_leader(i))
    }

    /// A copy of the crowd in its current state (it steps exactly as this one would).
    fn copy(&self) -> Crowd {
        Crowd {
            crowd: self.crowd.clone(),
            nav: self.nav.clone(),
            channels: self.channels,
            scratch: primo_runtime::BindScratch::default(),
        }
    }

    fn __len__(&self) -> usize {
        self.crowd.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "<primo.Crowd: {} characters at t = {:.3} s, dispersion {:.3e}>",
            self.crowd.len(),
            self.crowd.time_secs(),
            self.crowd.dispersion()
        )
    }
}
