//! `primo.read_bvh`, `primo.parse_bvh` and the `Bvh` class.

use crate::error::{OrRaise, detached, invalid};
use numpy::ndarray::{Array2, Array3, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;

/// A BVH clip (immutable). Angles are degrees in the file and radians in every curve this
/// class returns; lengths are in the file's unit (centimetres unless the file says otherwise).
#[pyclass(frozen, module = "primo")]
pub struct Bvh {
    pub(crate) bvh: primo_bvh::Bvh,
    /// The clip's name in messages and models (its file name).
    pub(crate) name: String,
}

impl Bvh {
    pub(crate) fn new(bvh: primo_bvh::Bvh, name: String) -> Bvh {
        Bvh { bvh, name }
    }
}

/// The file name of a path, as the CLI names clips.
pub(crate) fn file_name(path: &std::path::Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Read a BVH file.
///
/// Any skeleton, channel count and order per joint, CRLF/LF/CR line endings, wrapped motion
/// rows. A malformed file raises ``PrimoError`` naming the file, line and column; a missing
/// file raises ``FileNotFoundError``.
#[pyfunction]
pub fn read_bvh(py: Python<'_>, path: PathBuf) -> PyResult<Bvh> {
    let bvh = detached(py, || primo_bvh::read_file(&path).or_raise())?;
    Ok(Bvh::new(bvh, file_name(&path)))
}

/// Parse BVH text (``str`` or ``bytes``); ``name`` is the clip's name in messages.
#[pyfunction]
#[pyo3(signature = (data, name = "<text>".to_string()))]
pub fn parse_bvh(data: &Bound<'_, PyAny>, name: String) -> PyResult<Bvh> {
    let bytes: Vec<u8> = if let Ok(b) = data.cast::<PyBytes>() {
        b.as_bytes().to_vec()
    } else if let Ok(s) = data.extract::<String>() {
        s.into_bytes()
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "parse_bvh(): data must be str or bytes",
        ));
    };
    let bvh = primo_bvh::parse(&bytes)
        .map_err(|e| e.with_path(&name))
        .or_raise()?;
    Ok(Bvh::new(bvh, name))
}

#[pymethods]
impl Bvh {
    /// Joint names, in file (hierarchy) order: a parent precedes its children.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.bvh
            .skeleton
            .joints
            .iter()
            .map(|j| j.name.clone())
            .collect()
    }

    /// Parent index of every joint (``None`` for a root).
    #[getter]
    fn parents(&self) -> Vec<Option<usize>> {
        self.bvh.skeleton.joints.iter().map(|j| j.parent).collect()
    }

    /// Every joint's OFFSET (joints x 3), in the file's length unit.
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let j = &self.bvh.skeleton.joints;
        Array2::from_shape_fn((j.len(), 3), |(i, k)| j[i].offset[k]).into_pyarray(py)
    }

    /// Every motion column's name, ``JOINT.Xrotation``, ``JOINT.Yposition``, ... in row order.
    #[getter]
    fn channels(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.bvh.skeleton.channel_count());
        for j in &self.bvh.skeleton.joints {
            for c in &j.channels {
                out.push(format!("{}.{}", j.name, c.name()));
            }
        }
        out
    }

    /// The rotation channels' names, ``JOINT.Xrotation``, in the column order of
    /// :meth:`rotation_curves`.
    #[getter]
    fn rotation_channels(&self) -> Vec<String> {
        let mut out = Vec::new();
        for j in &self.bvh.skeleton.joints {
            for c in &j.channels {
                if c.is_rotation() {
                    out.push(format!("{}.{}", j.name, c.name()));
                }
            }
        }
        out
    }

    /// Number of frames.
    #[getter]
    fn frames(&self) -> usize {
        self.bvh.frames()
    }

    /// Seconds between frames (the file's ``Frame Time``).
    #[getter]
    fn frame_time_secs(&self) -> f64 {
        self.bvh.frame_time_secs()
    }

    /// ``frames * frame_time_secs``.
    #[getter]
    fn duration_secs(&self) -> f64 {
        self.bvh.duration_secs()
    }

    /// The clip's name (its file name).
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }

    /// The vertical axis, ``"y"`` or ``"z"``, detected from the legs of the rest skeleton.
    #[getter]
    fn up_axis(&self) -> &'static str {
        self.bvh.detect_up_axis().as_str()
    }

    /// The length unit assumed (``"cm"``: BVH does not store one).
    #[getter]
    fn unit(&self) -> &'static str {
        self.bvh.unit.as_str()
    }

    /// What the reader tolerated (a frame count that disagrees with the rows, ...).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.bvh.warnings.clone()
    }

    /// The motion rows as they are in the file (frames x channels; degrees and the length
    /// unit): a read-only view of the clip's memory, not a copy.
    #[getter]
    fn motion<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::views::readonly(slf, |b| {
            let m = &b.bvh.motion;
            ArrayView2::from_shape(
                (m.frames(), m.channels),
                &m.values[..m.frames() * m.channels],
            )
            .map_err(|e| invalid("motion", e))
        })
    }

    /// Joint-angle curves of every rotation channel (frames x rotation channels, radians,
    /// each channel unwrapped over time so that consecutive frames differ by at most pi).
    /// Columns are named by :attr:`rotation_channels`. A new array (computed).
    fn rotation_curves<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.bvh.rotation_curves();
        let n = c.channels.len();
        let a =
            Array2::from_shape_vec((c.frames, n), c.values).map_err(|e| invalid("curves", e))?;
        Ok(a.into_pyarray(py))
    }

    /// World positions of every joint in every frame (frames x joints x 3), by forward
    /// kinematics (position channels replace OFFSET components). A new array (computed).
    fn world_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let bvh = &self.bvh;
        let joints = bvh.skeleton.joints.len();
        let frames = bvh.frames();
        let values = detached(py, || {
            let mut values = Vec::with_capacity(frames * joints * 3);
            let mut world = Vec::new();
            for f in 0..frames {
                bvh.world_from_joint_into(f, &mut world).or_raise()?;
                for w in &world {
                    values.extend_from_slice(w.translation.vector.as_slice());
                }
            }
            Ok(values)
        })?;
        let a = Array3::from_shape_vec((frames, joints, 3), values)
            .map_err(|e| invalid("world positions", e))?;
        Ok(a.into_pyarray(py))
    }

    /// Write the clip as BVH (LF, tabs, ``decimals`` decimals, every joint's channel order),
    /// atomically: a temporary file beside ``path``, then a rename. ``portable=True`` writes
    /// primo's portable layout (position channels on the root only, root OFFSET 0; what
    /// ``primo convert`` writes unless ``--keep-channels``).
    #[pyo3(signature = (path, *, decimals = 6, portable = false))]
    fn write(
        &self,
        py: Python<'_>,
        path: PathBuf,
        decimals: usize,
        portable: bool,
    ) -> PyResult<()> {
        if decimals > 17 {
            return Err(invalid(
                "decimals",
                format!("{decimals} is too many (at most 17)"),
            ));
        }
        let bvh = &self.bvh;
        detached(py, || {
            let options = primo_bvh::WriteOptions { decimals };
            let text = if portable {
                primo_bvh::write_string(&bvh.to_portable().or_raise()?, options)
            } else {
                primo_bvh::write_string(bvh, options)
            }
            .or_raise()?;
            primo_bvh::write_atomic(&path, text.as_bytes()).or_raise()
        })
    }

    /// The curves ``primo decompose`` analyses, prepared exactly as it and ``primo train`` do:
    /// a converter's T-pose first frame dropped, Z-up converted to Y-up, the heading taken out
    /// of the pelvis, only the moving rotation channels (radians), and in ``"periodic"`` mode
    /// only the span of whole cycles that period detection finds (``start_secs``,
    /// ``end_secs`` and ``period_secs`` as in :func:`train`). In ``"linear"`` mode the whole
    /// clip, or ``start_secs..end_secs``.
    ///
    /// Returns a dict: ``curves`` (frames x channels), ``channels`` (names),
    /// ``frame_time_secs``, ``span_start_secs``, ``span_end_secs``, ``period_secs`` and
    /// ``cycles`` (``None`` in linear mode), ``span_score`` (``None`` in linear mode).
    /// ``primo.decompose(d["curves"], d["frame_time_secs"])`` equals ``primo decompose``.
    #[pyo3(signature = (mode = "periodic", *, start_secs = None, end_secs = None, period_secs = None))]
    fn prepared_curves<'py>(
        &self,
        py: Python<'py>,
        mode: &str,
        start_secs: Option<f64>,
        end_secs: Option<f64>,
        period_secs: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mode = crate::decompose::parse_mode(mode)?;
        let p = detached(py, || {
            crate::decompose::prepare(
                &self.bvh,
                &self.name,
                mode,
                start_secs,
                end_secs,
                period_secs,
            )
        })?;
        let d = PyDict::new(py);
        let frames = p.frames;
        let n = p.channels.len();
        let curves =
            Array2::from_shape_vec((frames, n), p.values).map_err(|e| invalid("curves", e))?;
        d.set_item("curves", curves.into_pyarray(py))?;
        d.set_item("channels", p.channels)?;
        d.set_item("frame_time_secs", p.frame_time_secs)?;
        d.set_item("span_start_secs", p.span_start_secs)?;
        d.set_item("span_end_secs", p.span_end_secs)?;
        d.set_item("period_secs", p.period_secs)?;
        d.set_item("cycles", p.cycles)?;
        d.set_item("span_score", p.span_score)?;
        Ok(d)
    }

    /// Frame times (seconds from the first frame), ``frames`` values.
    fn times_secs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let dt = self.bvh.frame_time_secs();
        (0..self.bvh.frames())
            .map(|f| f as f64 * dt)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    /// The number of frames (``len(bvh) == bvh.frames``).
    fn __len__(&self) -> usize {
        self.bvh.frames()
    }

    fn __repr__(&self) -> String {
        format!(
            "<primo.Bvh {:?}: {} joints, {} frames at {} s>",
            self.name,
            self.bvh.skeleton.joints.len(),
            self.bvh.frames(),
            self.bvh.frame_time_secs()
        )
    }
}
