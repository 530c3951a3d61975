//! `primo.train`, `primo.load_model` and the `Model` class.

use crate::bvh::{Bvh, file_name};
use crate::error::{OrRaise, PrimoError, detached, invalid};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use primo_learn::{TrainParams, TrainReport};
use primo_model::Primitive;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;
use std::path::PathBuf;

/// A learned movement primitive: a validated model file, ready to play in a :class:`Crowd`.
#[pyclass(module = "primo")]
pub struct Model {
    pub(crate) primitive: Primitive,
    /// The training report (`primo train --json`'s object), when this model was trained here.
    report: Value,
}

impl Model {
    pub(crate) fn new(primitive: Primitive, report: Value) -> Model {
        Model { primitive, report }
    }
}

/// The object `primo train --json` prints, with `"model"` null (no file written yet): built
/// by the same function as the CLI's.
fn report_json(report: &TrainReport) -> Value {
    primo_learn::report::clip_json(
        None,
        &report.model,
        &report.figures,
        report.channels_used,
        &report.svr_choice,
    )
}

/// The `TrainParams` fields `train` takes as keywords.
const TRAIN_PARAMS: [&str; 15] = [
    "n_sources",
    "start_secs",
    "end_secs",
    "period_secs",
    "feet",
    "samples_per_cycle",
    "kernel_eps_grid",
    "c_grid",
    "loss_eps_grid",
    "min_std_rad",
    "min_vaf",
    "max_cycle_stretch",
    "max_heading_variation_rad",
    "max_turn_rad_per_cycle",
    "period",
];

/// The `PeriodParams` fields `period={...}` takes.
const PERIOD_PARAMS: [&str; 7] = [
    "min_period_secs",
    "max_period_secs",
    "min_strength",
    "min_score",
    "min_cycles",
    "samples_per_cycle",
    "span_tolerance",
];

fn arg<'py, T: pyo3::conversion::FromPyObjectOwned<'py>>(
    name: &str,
    v: &Bound<'py, PyAny>,
) -> PyResult<T> {
    v.extract::<T>()
        .map_err(|e| PyTypeError::new_err(format!("train(): {name}: {}", Into::<PyErr>::into(e))))
}

/// `TrainParams` from keyword arguments named as its fields (unknown names: `TypeError`).
fn train_params(params: Option<&Bound<'_, PyDict>>) -> PyResult<TrainParams> {
    let mut p = TrainParams::new();
    let Some(params) = params else {
        return Ok(p);
    };
    for (key, v) in params.iter() {
        let name: String = key.extract()?;
        match name.as_str() {
            "n_sources" => p.n_sources = arg(&name, &v)?,
            "start_secs" => p.start_secs = arg(&name, &v)?,
            "end_secs" => p.end_secs = arg(&name, &v)?,
            "period_secs" => p.period_secs = arg(&name, &v)?,
            "feet" => {
                p.feet = if v.is_none() {
                    None
                } else {
                    let pair: Vec<String> = arg(&name, &v)?;
                    let [l, r]: [String; 2] = pair.try_into().map_err(|_| {
                        PyTypeError::new_err("train(): feet must be two joint names, (left, right)")
                    })?;
                    Some((l, r))
                }
            }
            "samples_per_cycle" => p.samples_per_cycle = arg(&name, &v)?,
            "kernel_eps_grid" => p.kernel_eps_grid = arg(&name, &v)?,
            "c_grid" => p.c_grid = arg(&name, &v)?,
            "loss_eps_grid" => p.loss_eps_grid = arg(&name, &v)?,
            "min_std_rad" => p.min_std_rad = arg(&name, &v)?,
            "min_vaf" => p.min_vaf = arg(&name, &v)?,
            "max_cycle_stretch" => p.max_cycle_stretch = arg(&name, &v)?,
            "max_heading_variation_rad" => p.max_heading_variation_rad = arg(&name, &v)?,
            "max_turn_rad_per_cycle" => p.max_turn_rad_per_cycle = arg(&name, &v)?,
            "period" => {
                let d = v.cast::<PyDict>().map_err(|_| {
                    PyTypeError::new_err("train(): period must be a dict of PeriodParams fields")
                })?;
                for (key, v) in d.iter() {
                    let name: String = key.extract()?;
                    let q = &mut p.period;
                    match name.as_str() {
                        "min_period_secs" => q.min_period_secs = arg(&name, &v)?,
                        "max_period_secs" => q.max_period_secs = arg(&name, &v)?,
                        "min_strength" => q.min_strength = arg(&name, &v)?,
                        "min_score" => q.min_score = arg(&name, &v)?,
                        "min_cycles" => q.min_cycles = arg(&name, &v)?,
                        "samples_per_cycle" => q.samples_per_cycle = arg(&name, &v)?,
                        "span_tolerance" => q.span_tolerance = arg(&name, &v)?,
                        other => {
                            return Err(PyTypeError::new_err(format!(
                                "train(): period has no field {other:?} (PeriodParams fields: {})",
                                PERIOD_PARAMS.join(", ")
                            )));
                        }
                    }
                }
            }
            other => {
                return Err(PyTypeError::new_err(format!(
                    "train() got an unexpected keyword argument {other:?} (TrainParams fields: {})",
                    TRAIN_PARAMS.join(", ")
                )));
            }
        }
    }
    Ok(p)
}

/// One clip given to `train`: a path or a `Bvh`.
enum ClipArg {
    Path(PathBuf),
    Bvh(Py<Bvh>),
}

fn clip_arg(v: &Bound<'_, PyAny>) -> PyResult<Option<ClipArg>> {
    if let Ok(b) = v.cast::<Bvh>() {
        return Ok(Some(ClipArg::Bvh(b.clone().unbind())));
    }
    if let Ok(p) = v.extract::<PathBuf>() {
        return Ok(Some(ClipArg::Path(p)));
    }
    Ok(None)
}

/// Learn a movement primitive from a clip, as ``primo train`` does.
///
/// ``path_or_paths`` is a BVH path, a :class:`Bvh`, or a list of them. Training on several
/// clips (styles) does not exist yet: a list must hold exactly one clip, otherwise
/// ``PrimoError`` says that only one clip is supported. Keywords are
/// ``primo_learn::TrainParams`` fields (``n_sources``, ``start_secs``, ``end_secs``,
/// ``period_secs``, ``feet=(left, right)``, ``min_vaf``, ...; ``period`` takes a dict of
/// ``PeriodParams`` fields); errors name them. Deterministic; the GIL is released while
/// training. The model's :attr:`Model.report` holds ``primo train --json``'s keys.
#[pyfunction]
#[pyo3(signature = (path_or_paths, **params))]
pub fn train(
    py: Python<'_>,
    path_or_paths: &Bound<'_, PyAny>,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<Model> {
    let p = train_params(params)?;
    let clip = match clip_arg(path_or_paths)? {
        Some(c) => c,
        None => {
            let items: Vec<Bound<'_, PyAny>> = path_or_paths.extract().map_err(|_| {
                PyTypeError::new_err(
                    "train(): path_or_paths must be a path, a primo.Bvh or a list of them",
                )
            })?;
            match items.len() {
                0 => return Err(invalid("path_or_paths", "no clip given")),
                1 => clip_arg(&items[0])?.ok_or_else(|| {
                    PyTypeError::new_err("train(): a clip must be a path or a primo.Bvh")
                })?,
                n => {
                    return Err(PrimoError::new_err(format!(
                        "only one clip is supported: training on several clips (multi-style primitives) does not exist yet, got {n}"
                    )));
                }
            }
        }
    };
    let (owned, shared, name) = match clip {
        ClipArg::Path(path) => {
            let bvh = detached(py, || primo_bvh::read_file(&path).or_raise())?;
            (Some(bvh), None, file_name(&path))
        }
        ClipArg::Bvh(b) => {
            let name = b.get().name.clone();
            (None, Some(b), name)
        }
    };
    let bvh = match (&owned, &shared) {
        (Some(b), _) => b,
        (None, Some(s)) => &s.get().bvh,
        (None, None) => return Err(invalid("path_or_paths", "no clip given")),
    };
    let (primitive, report) = detached(py, || {
        let report = primo_learn::train(bvh, &name, &p, &|_| {}).or_raise()?;
        let json = report_json(&report);
        let primitive = Primitive::new(report.model).or_raise()?;
        Ok((primitive, json))
    })?;
    Ok(Model::new(primitive, report))
}

/// Read a model file (``primo train``'s output; any version other than the one this build
/// reads is refused with ``PrimoError`` naming both). A character set gives its behaviour
/// ``behaviour`` (default: its first gait).
#[pyfunction]
#[pyo3(signature = (path, behaviour = None))]
pub fn load_model(py: Python<'_>, path: PathBuf, behaviour: Option<String>) -> PyResult<Model> {
    let primitive = detached(py, || {
        let file = primo_model::Document::read(&path)
            .and_then(|d| d.pick(behaviour.as_deref()))
            .map_err(|e| e.with_path(&path))
            .or_raise()?;
        Primitive::new(file).or_raise()
    })?;
    let report = primo_learn::report::file_json(Some(&path.display().to_string()), &primitive.file);
    Ok(Model::new(primitive, report))
}

#[pymethods]
impl Model {
    /// Build a model from model-file JSON text (validated as :func:`load_model` does).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Model> {
        let file = primo_model::ModelFile::from_json(text).or_raise()?;
        let report = primo_learn::report::file_json(None, &file);
        Ok(Model::new(Primitive::new(file).or_raise()?, report))
    }

    /// Write the model file atomically (a temporary file beside ``path``, then a rename); the
    /// bytes ``primo train -o`` writes for the same clip and parameters.
    fn save(&mut self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let file = &self.primitive.file;
        detached(py, || file.write(&path).or_raise())?;
        if let Value::Object(r) = &mut self.report {
            r.insert("model".into(), Value::String(path.display().to_string()));
        }
        Ok(())
    }

    /// The model file's JSON text.
    fn to_json(&self) -> String {
        self.primitive.file.to_json()
    }

    /// The training report, with the keys of ``primo train --json`` (``"model"`` is the path
    /// last saved to or loaded from, ``None`` before). A model loaded from a file (or JSON
    /// text) has the keys the file holds: the period, cycles, span, VAFs, support vectors,
    /// RMS error, root-motion figures, feet and re-expressed joints; the period search's and
    /// the clip preparation's figures exist only where the model was trained.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::json::to_py(py, &self.report)
    }

    /// Seconds per cycle.
    #[getter]
    fn period_secs(&self) -> f64 {
        self.primitive.file.period_secs
    }

    /// The oscillator's eigenfrequency, radians per second.
    #[getter]
    fn omega_rad_per_sec(&self) -> f64 {
        self.primitive.file.omega_rad_per_sec
    }

    /// Number of anechoic sources.
    #[getter]
    fn n_sources(&self) -> usize {
        self.primitive.n_sources()
    }

    /// Joint names of the model's skeleton.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.primitive
            .file
            .skeleton
            .joints
            .iter()
            .map(|j| j.name.clone())
            .collect()
    }

    /// The rotation channels the model drives, ``JOINT.Xrotation``, in the column order of
    /// :meth:`joint_angles`.
    #[getter]
    fn channels(&self) -> Vec<String> {
        let f = &self.primitive.file;
        f.channels
            .iter()
            .map(|c| format!("{}.{}", f.skeleton.joints[c.joint].name, c.channel))
            .collect()
    }

    /// The model file's format version.
    #[getter]
    fn format_version(&self) -> u32 {
        self.primitive.file.format_version
    }

    /// Joint angles (radians) on the limit cycle at the given phases (radians; phase 0 is
    /// the start of the training span): ``len(phases_rad) x channels``, exact evaluation of
    /// the SVR sources and their delayed mixture.
    fn joint_angles<'py>(
        &self,
        py: Python<'py>,
        phases_rad: Vec<f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if let Some(p) = phases_rad.iter().find(|p| !p.is_finite()) {
            return Err(invalid("phases_rad", format!("must be finite, got {p}")));
        }
        let c = self.primitive.n_channels();
        let mut out = Array2::zeros((phases_rad.len(), c));
        let mut row = vec![0.0; c];
        for (k, phi) in phases_rad.iter().enumerate() {
            self.primitive
                .joint_angles([phi.cos(), phi.sin()], &mut row);
            for (i, v) in row.iter().enumerate() {
                out[[k, i]] = *v;
            }
        }
        Ok(out.into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        let f = &self.primitive.file;
        format!(
            "<primo.Model {:?}: {} joints, {} sources, period {:.3} s>",
            f.clip.name,
            f.skeleton.joints.len(),
            self.primitive.n_sources(),
            f.period_secs
        )
    }
}
