//! `primo.decompose` and the `Decomposition` class; the preparation `primo decompose` does.

use crate::error::{OrRaise, detached, invalid};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use primo_anechoic::{AnechoicModel, AnechoicParams, Init, Mode};
use primo_learn::{Clip, ClipParams, TrainParams, prepare_and_locate};
use pyo3::prelude::*;

/// `"periodic"` or `"linear"`.
pub fn parse_mode(mode: &str) -> PyResult<Mode> {
    match mode {
        "periodic" => Ok(Mode::Periodic),
        "linear" => Ok(Mode::Linear),
        other => Err(invalid(
            "mode",
            format!("must be \"periodic\" or \"linear\", got {other:?}"),
        )),
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Periodic => "periodic",
        Mode::Linear => "linear",
    }
}

/// The curves `primo decompose` fits (its preparation and span, every moving channel).
pub struct Prepared {
    pub values: Vec<f64>,
    pub frames: usize,
    pub channels: Vec<String>,
    pub frame_time_secs: f64,
    pub span_start_secs: f64,
    pub span_end_secs: f64,
    pub period_secs: Option<f64>,
    pub cycles: Option<usize>,
    pub span_score: Option<f64>,
}

/// What `primo decompose FILE [--mode M] [--start S] [--end E] [--period P]` fits: the same
/// clip preparation as `primo train`, its moving channels, and the span of whole cycles in
/// periodic mode (crates/primo-cli/src/decompose.rs does the same).
pub fn prepare(
    bvh: &primo_bvh::Bvh,
    name: &str,
    mode: Mode,
    start_secs: Option<f64>,
    end_secs: Option<f64>,
    period_secs: Option<f64>,
) -> PyResult<Prepared> {
    let mut tp = TrainParams::new();
    tp.n_sources = 1;
    tp.start_secs = start_secs;
    tp.end_secs = end_secs;
    tp.period_secs = period_secs;
    tp.validate().or_raise()?;
    let (clip, span) = match mode {
        Mode::Periodic => {
            let (clip, located) = prepare_and_locate(bvh, name, &tp, &|_| {}).or_raise()?;
            (clip, Some(located.span))
        }
        Mode::Linear => (
            Clip::prepare(bvh, name, &ClipParams::default()).or_raise()?,
            None,
        ),
    };
    let dt = clip.frame_time_secs();
    let curves = clip.curves.select(&clip.moving);
    let frames = curves.frames;
    let n = curves.channels.len();
    if n == 0 {
        return Err(crate::error::PrimoError::new_err(format!(
            "{name}: no rotation channel moves"
        )));
    }
    let fs = primo_learn::frame_span(span.as_ref(), frames, dt, start_secs, end_secs, name)
        .or_raise()?;
    let (start, count, period, cycles) = (fs.start_frame, fs.frames, fs.period_secs, fs.cycles);
    let values = curves.values[start * n..(start + count) * n].to_vec();
    Ok(Prepared {
        values,
        frames: count,
        channels: (0..n).map(|c| curves.name(&clip.bvh, c)).collect(),
        frame_time_secs: dt,
        span_start_secs: start as f64 * dt,
        span_end_secs: (start + count) as f64 * dt,
        period_secs: period,
        cycles,
        span_score: span.map(|s| s.score),
    })
}

/// An anechoic decomposition ``x_i(t) = m_i + sum_j w_ij s_j(t - tau_ij)`` (immutable).
/// The arrays are read-only views of the fit's own memory.
#[pyclass(frozen, module = "primo")]
pub struct Decomposition {
    model: AnechoicModel,
}

#[pymethods]
impl Decomposition {
    /// Sources ``s_j(t)`` (frames x sources), unit variance, one sample per input frame.
    #[getter]
    fn sources<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::views::readonly(slf, |d| Ok(d.model.sources.view()))
    }

    /// Weights ``w_ij`` (channels x sources).
    #[getter]
    fn weights<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::views::readonly(slf, |d| Ok(d.model.weights.view()))
    }

    /// Delays ``tau_ij`` in seconds (channels x sources).
    #[getter]
    fn delays_secs<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::views::readonly(slf, |d| Ok(d.model.delays_secs.view()))
    }

    /// Channel means ``m_i`` (channels).
    #[getter]
    fn means<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::views::readonly(slf, |d| Ok(d.model.means.view()))
    }

    /// Variance accounted for over all channels (1 is a perfect fit).
    #[getter]
    fn vaf(&self) -> f64 {
        self.model.vaf
    }

    /// Variance accounted for per channel.
    #[getter]
    fn channel_vaf<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.channel_vaf.clone().into_pyarray(py)
    }

    /// Seconds between samples.
    #[getter]
    fn frame_time_secs(&self) -> f64 {
        self.model.frame_time_secs
    }

    /// ``"periodic"`` or ``"linear"``.
    #[getter]
    fn mode(&self) -> &'static str {
        mode_name(self.model.mode)
    }

    /// Iterations of the best start.
    #[getter]
    fn iterations(&self) -> usize {
        self.model.iterations
    }

    /// Whether the fit met its convergence criterion (``stop_reason == "converged"``).
    #[getter]
    fn converged(&self) -> bool {
        self.model.converged
    }

    /// What ended the fit: ``"converged"``, ``"max_iterations"`` or ``"solver_stopped"``.
    #[getter]
    fn stop_reason(&self) -> &'static str {
        self.model.stop_reason.as_str()
    }

    /// The relative change of the error in the last alternating iteration, if it ended there.
    #[getter]
    fn last_relative_change(&self) -> Option<f64> {
        self.model.last_relative_change
    }

    /// The model's reconstruction of the curves (frames x channels). A new array.
    fn reconstruct<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.model.reconstruct().into_pyarray(py)
    }

    /// Every source at the given times (seconds from the first frame; trigonometric
    /// interpolation, periodic with the model's length): ``len(times) x sources``.
    fn sources_at<'py>(&self, py: Python<'py>, times_secs: Vec<f64>) -> Bound<'py, PyArray2<f64>> {
        let j = self.model.n_sources();
        let mut out = Array2::zeros((times_secs.len(), j));
        let mut row = vec![0.0; j];
        for (k, t) in times_secs.iter().enumerate() {
            self.model.sources_at(*t, &mut row);
            for (s, v) in row.iter().enumerate() {
                out[[k, s]] = *v;
            }
        }
        out.into_pyarray(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "<primo.Decomposition: {} sources, {} channels, VAF {:.4}>",
            self.model.n_sources(),
            self.model.means.len(),
            self.model.vaf
        )
    }
}

/// Anechoic source separation of joint-angle curves (``frames x channels``, radians):
/// ``x_i(t) = m_i + sum_j w_ij s_j(t - tau_ij)``, fitted as ``primo decompose`` fits
/// (``mode="periodic"``: the curves span whole cycles and delays wrap around; ``"linear"``:
/// bounded delays). ``restarts``/``seed`` add seeded starts; ``channel_starts`` runs the
/// thorough (slow) search for large delays from that many channel sets, with
/// ``period_secs`` the curves' period (default: their length over ``cycles``, or detected).
/// The GIL is released while fitting.
#[pyfunction]
#[pyo3(signature = (curves, frame_time_secs, sources = 3, mode = "periodic", *, restarts = 0, seed = 1, channel_starts = None, period_secs = None, cycles = None, max_iterations = 100))]
#[allow(clippy::too_many_arguments)]
pub fn decompose(
    py: Python<'_>,
    curves: &Bound<'_, PyAny>,
    frame_time_secs: f64,
    sources: usize,
    mode: &str,
    restarts: usize,
    seed: u64,
    channel_starts: Option<usize>,
    period_secs: Option<f64>,
    cycles: Option<usize>,
    max_iterations: usize,
) -> PyResult<Decomposition> {
    let mode = parse_mode(mode)?;
    let x = as_matrix(py, curves)?;
    let channels = x.ncols();
    if sources == 0 {
        return Err(invalid("sources", "must be at least 1"));
    }
    if sources > channels {
        return Err(invalid(
            "sources",
            format!("{sources} is more than the {channels} channels (columns) of curves"),
        ));
    }
    let mut params = AnechoicParams::new(sources);
    params.mode = mode;
    params.restarts = restarts;
    params.seed = seed;
    params.max_iterations = max_iterations;
    params.period_secs = period_secs;
    if let Some(candidates) = channel_starts {
        if candidates == 0 {
            return Err(invalid("channel_starts", "must be at least 1"));
        }
        params.init = Init::ChannelStarts { candidates };
        if params.period_secs.is_none()
            && let Some(c) = cycles
        {
            if c == 0 {
                return Err(invalid("cycles", "must be at least 1"));
            }
            params.period_secs = Some(x.nrows() as f64 * frame_time_secs / c as f64);
        }
    }
    let model = detached(py, || params.fit(x.view(), frame_time_secs).or_raise())?;
    Ok(Decomposition { model })
}

/// A 2-D float64 array (copied into Rust-owned memory, so the fit runs without the GIL and
/// no Python thread can change it meanwhile).
fn as_matrix(py: Python<'_>, curves: &Bound<'_, PyAny>) -> PyResult<Array2<f64>> {
    let np = py.import("numpy")?;
    let a = np.call_method1("asarray", (curves, np.getattr("float64")?))?;
    let a = a.cast_into::<numpy::PyArrayDyn<f64>>()?;
    if a.ndim() != 2 {
        return Err(invalid(
            "curves",
            format!(
                "must be a 2-D array (frames x channels), got {} dimensions",
                a.ndim()
            ),
        ));
    }
    let shape = (a.shape()[0], a.shape()[1]);
    let view = a.readonly();
    let v = view.as_array();
    let owned: Array1<f64> = v.iter().copied().collect();
    let x = owned
        .into_shape_with_order(shape)
        .map_err(|e| invalid("curves", e))?;
    if looks_transposed(&x) {
        let message = format!(
            "curves ({} x {}) look transposed: successive rows change as much as unrelated \
             values while successive columns change smoothly; curves are frames x channels, \
             so if yours is channels x frames pass curves.T",
            shape.0, shape.1
        );
        let message = std::ffi::CString::new(message).map_err(|e| invalid("curves", e))?;
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        PyErr::warn(py, category.as_any(), &message, 2)?;
    }
    Ok(x)
}

/// Whether `x` looks like channels x frames: the squared differences of successive rows,
/// over the variance about each column's mean, are above 1 (as for unrelated values: about
/// 2), while those of successive columns, over the variance about each row's mean, are below
/// 0.5. On every shared clip the ratio along frames is 0.002-0.21 and along channels
/// 1.6-2.1, so a clip the right way round never warns, however few frames it has.
fn looks_transposed(x: &Array2<f64>) -> bool {
    let ratio = |x: numpy::ndarray::ArrayView2<'_, f64>| -> f64 {
        let means = x.mean_axis(numpy::ndarray::Axis(0));
        let Some(means) = means else { return 0.0 };
        let variance: f64 = x
            .rows()
            .into_iter()
            .map(|r| {
                r.iter()
                    .zip(&means)
                    .map(|(v, m)| (v - m).powi(2))
                    .sum::<f64>()
            })
            .sum();
        let diffs: f64 = x
            .rows()
            .into_iter()
            .zip(x.rows().into_iter().skip(1))
            .map(|(a, b)| a.iter().zip(&b).map(|(p, q)| (q - p).powi(2)).sum::<f64>())
            .sum();
        if variance > 0.0 {
            diffs / variance
        } else {
            0.0
        }
    };
    x.nrows() >= 3 && x.ncols() >= 3 && ratio(x.view()) > 1.0 && ratio(x.t()) < 0.5
}
