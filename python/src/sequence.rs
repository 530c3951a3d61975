//! `primo.play_sequence` and `primo.arbitration_bounds`: a character set's behaviours played
//! in place as commands ask, through the runtime's arbitration (`primo_runtime::sequence`,
//! `primo_runtime::arbiter`), as `primo play SET --commands` does.

use crate::bvh::Bvh;
use crate::error::{OrRaise, PrimoError, detached, invalid};
use primo_runtime::{ArbiterParams, Command};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The arbitration's parameters from keywords (defaults `ArbiterParams::default`).
fn arbiter_params(
    command_rate_per_sec: Option<f64>,
    margin: Option<f64>,
    blend_secs: Option<f64>,
    min_interval_secs: Option<f64>,
) -> ArbiterParams {
    let d = ArbiterParams::default();
    ArbiterParams {
        command_rate_per_sec: command_rate_per_sec.unwrap_or(d.command_rate_per_sec),
        margin: margin.unwrap_or(d.margin),
        blend_secs: blend_secs.unwrap_or(d.blend_secs),
        min_interval_secs: min_interval_secs.unwrap_or(d.min_interval_secs),
    }
}

/// The arbitration's guarantees for these parameters, as ``primo arbitrate --json``'s
/// ``bounds``.
#[pyfunction]
#[pyo3(signature = (*, command_rate_per_sec=None, margin=None, blend_secs=None, min_interval_secs=None))]
pub fn arbitration_bounds<'py>(
    py: Python<'py>,
    command_rate_per_sec: Option<f64>,
    margin: Option<f64>,
    blend_secs: Option<f64>,
    min_interval_secs: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = arbiter_params(command_rate_per_sec, margin, blend_secs, min_interval_secs);
    let b = p.bounds().or_raise()?;
    let d = PyDict::new(py);
    d.set_item("command_rate_per_sec", b.command_rate_per_sec)?;
    d.set_item("weight_rate_per_sec", b.weight_rate_per_sec)?;
    d.set_item("metric_condition", b.metric_condition)?;
    d.set_item("flicker_free_above_hz", b.flicker_free_above_hz)?;
    d.set_item("latency_secs", b.latency_secs)?;
    Ok(d)
}

/// Play a character set's behaviours in place as ``commands`` ask: ``[(time_secs, name),
/// ...]`` in order, ``name`` one of the set's moves and gestures or ``"stand"``. Returns the
/// clip and the transitions (``from``, ``to``, ``chosen_secs``, ``began_secs``), as ``primo
/// play SET --commands`` writes and prints them.
#[pyfunction]
#[pyo3(signature = (path, commands, *, seconds=10.0, fps=30.0, blend_secs=0.4, start=None))]
pub fn play_sequence<'py>(
    py: Python<'py>,
    path: PathBuf,
    commands: Vec<(f64, String)>,
    seconds: f64,
    fps: f64,
    blend_secs: f64,
    start: Option<String>,
) -> PyResult<(Bvh, Vec<Bound<'py, PyDict>>)> {
    let (names, recorded) = detached(py, || {
        let doc = primo_model::Document::read(&path).or_raise()?;
        let primo_model::Document::Set(set) = doc else {
            return Err(PrimoError::new_err(format!(
                "{}: one model, not a character set (play_sequence plays a set's behaviours)",
                path.display()
            )));
        };
        let (behaviours, gaits) = primo_runtime::sequence::set_behaviours(&set).or_raise()?;
        let names: Vec<String> = behaviours.iter().map(|b| b.name.clone()).collect();
        let index = |name: &str, what: &str| -> PyResult<usize> {
            if let Some(i) = names.iter().position(|n| n == name) {
                return Ok(i);
            }
            let why = if gaits.iter().any(|g| g == name) {
                format!("`{name}` is a gait: it travels, so it plays in a crowd")
            } else {
                format!(
                    "`{name}` does not play in place; there are {}",
                    names.join(", ")
                )
            };
            Err(invalid(what, why))
        };
        let cmds = commands
            .iter()
            .map(|(t, n)| {
                Ok(Command {
                    at_secs: *t,
                    behaviour: index(n, "commands")?,
                })
            })
            .collect::<PyResult<Vec<Command>>>()?;
        let start = match &start {
            Some(n) => index(n, "start")?,
            None => 0,
        };
        let recorded = primo_runtime::record_sequence(
            &behaviours,
            &cmds,
            start,
            seconds,
            fps,
            ArbiterParams::default(),
            blend_secs,
        )
        .or_raise()?;
        Ok((names, recorded))
    })?;
    let transitions = recorded
        .transitions
        .iter()
        .map(|t| {
            let d = PyDict::new(py);
            d.set_item("from", &names[t.from])?;
            d.set_item("to", &names[t.to])?;
            d.set_item("chosen_secs", t.chosen_secs)?;
            d.set_item("began_secs", t.began_secs)?;
            Ok(d)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok((Bvh::new(recorded.clip, name), transitions))
}
