//! `primo.stability` and `primo.sync_rate`: the CLI's `stability --json` and
//! `sync-rate --json` objects (crates/primo-cli/src/stability.rs, sync_rate.rs), from the
//! same library calls.

use crate::error::{OrRaise, PrimoError, detached, invalid};
use numpy::IntoPyArray;
use primo_dynamics::{
    Averaging, Graph, GraphKind, GraphSource, Integrator, LeaderSpec, SyncParams, analyse,
    measure_sync,
};
use pyo3::prelude::*;
use serde_json::json;

/// Largest edge-list file read (as the CLI: 256 MiB).
const MAX_EDGE_FILE_BYTES: u64 = 256 << 20;

/// The graph from its kind name (`all`, `chain`, `ring`, `star`) and group size, or from an
/// edge-list file (`from to [weight]` lines, optional `directed`), read here: the CLI's
/// [`Graph::from_spec`]. `min_n` is the fewest members accepted.
pub fn build_graph(graph: &str, n: Option<i64>, min_n: i64) -> PyResult<Graph> {
    let min = usize::try_from(min_n).map_err(|e| invalid("min_n", e))?;
    let n = match n {
        // The library's count is unsigned; its words for any count below the minimum.
        Some(v) if v < 0 => {
            return Err(invalid(
                "n",
                format!("must be at least {min_n} (the group size), got {v}"),
            ));
        }
        Some(v) => Some(usize::try_from(v).map_err(|e| invalid("n", e))?),
        None => None,
    };
    match GraphSource::locate(graph).or_raise()? {
        GraphSource::Kind(_) => Graph::from_spec(graph, n, min, None).or_raise(),
        GraphSource::File(path) => {
            let bytes =
                primo_bvh::read_capped(path, MAX_EDGE_FILE_BYTES, "an edge list").or_raise()?;
            let text = String::from_utf8(bytes).map_err(|e| {
                PrimoError::new_err(format!(
                    "{}: not UTF-8 text (byte {})",
                    path.display(),
                    e.utf8_error().valid_up_to()
                ))
            })?;
            Graph::from_spec(&text, n, min, Some(path)).or_raise()
        }
    }
}

/// The graph's name as the CLI prints it.
pub fn graph_name(graph: &str) -> String {
    GraphKind::parse(graph)
        .map(|k| k.name().to_string())
        .unwrap_or_else(|| graph.to_string())
}

fn finite(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(name, format!("must be a finite number, got {v}")))
    }
}

/// Contraction bounds of a coupled Hopf network: the dict ``primo stability --json`` prints
/// (``lambda2``, ``k_min``, ``contracting``, ``rate_bound_per_sec``, ``at_bound``,
/// ``follower_joins``, the leader conditions, ...). ``graph`` is ``"all"``, ``"chain"``,
/// ``"ring"``, ``"star"`` or an edge-list file; ``n`` the group size (followers, without the
/// leader); ``leader_targets`` the followers a leader drives (default all).
#[pyfunction]
#[pyo3(signature = (graph, n = None, k = None, *, mu = 1.0, leader_alpha = None, leader_targets = None))]
pub fn stability<'py>(
    py: Python<'py>,
    graph: &str,
    n: Option<i64>,
    k: Option<f64>,
    mu: f64,
    leader_alpha: Option<f64>,
    leader_targets: Option<Vec<usize>>,
) -> PyResult<Bound<'py, PyAny>> {
    let g = build_graph(graph, n, 2)?;
    if !(mu.is_finite() && mu > 0.0) {
        return Err(invalid(
            "mu",
            format!("must be a finite number > 0, got {mu}"),
        ));
    }
    if let Some(k) = k {
        finite("k", k)?;
    }
    let leader = match leader_alpha {
        None => {
            if leader_targets.is_some() {
                return Err(invalid("leader_targets", "needs leader_alpha"));
            }
            None
        }
        Some(alpha) => {
            if !(alpha.is_finite() && alpha >= 0.0) {
                return Err(invalid(
                    "leader_alpha",
                    format!("must be a finite number >= 0, got {alpha}"),
                ));
            }
            if let Some(t) = &leader_targets
                && let Some(bad) = t.iter().find(|&&i| i >= g.len())
            {
                return Err(invalid(
                    "leader_targets",
                    format!(
                        "follower {bad} is out of range (the group has {}, 0..{})",
                        g.len(),
                        g.len() - 1
                    ),
                ));
            }
            Some(LeaderSpec {
                alpha,
                targets: leader_targets,
            })
        }
    };
    if leader.is_some() && k.is_none() {
        return Err(invalid(
            "leader_alpha",
            "needs k (the group gain) to evaluate the leader conditions",
        ));
    }
    let r = detached(py, || analyse(&g, mu, k, leader.as_ref()).or_raise())?;
    let mut v = r.to_json();
    v["graph"] = json!(graph_name(graph));
    crate::json::to_py(py, &v)
}

/// Measured synchronisation rate over seeded random starts: the dict ``primo sync-rate
/// --json`` prints (``rate_per_sec``, ``offset_secs``, ``lambda2``, ``rate_bound_per_sec``,
/// ...), from the same measurement (``average="r"``: the paper's Fig. 4, ln of the mean
/// dispersion; ``"log-r"``: the mean of ln R). ``curves=True`` adds the averaged curves as
/// arrays (``times_secs``, ``mean_log_dispersion``, ``log_mean_dispersion`` and with a
/// leader ``mean_log_leader_error``, ``log_mean_leader_error``), what ``--csv`` writes. The
/// GIL is released while measuring; results do not depend on the thread count.
#[pyfunction]
#[pyo3(signature = (graph, n = None, k = None, *, leader_alpha = None, trials = 100, seconds = 20.0, seed = 1, mu = 1.0, omega_rad_per_sec = std::f64::consts::TAU, step_secs = 0.005, sample_secs = 0.01, average = "r", curves = false))]
#[allow(clippy::too_many_arguments)]
pub fn sync_rate<'py>(
    py: Python<'py>,
    graph: &str,
    n: Option<i64>,
    k: Option<f64>,
    leader_alpha: Option<f64>,
    trials: usize,
    seconds: f64,
    seed: u64,
    mu: f64,
    omega_rad_per_sec: f64,
    step_secs: f64,
    sample_secs: f64,
    average: &str,
    curves: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let g = build_graph(graph, n, 2)?;
    let Some(k) = k else {
        return Err(invalid("k", "is needed (the coupling gain)"));
    };
    finite("k", k)?;
    if !(mu.is_finite() && mu > 0.0) {
        return Err(invalid(
            "mu",
            format!("must be a finite number > 0, got {mu}"),
        ));
    }
    if trials == 0 {
        return Err(invalid("trials", "must be at least 1"));
    }
    let Ok(averaging) = Averaging::parse(average) else {
        return Err(invalid(
            "average",
            format!("must be \"r\" or \"log-r\", got {average:?}"),
        ));
    };
    let mut p = SyncParams::new(g.clone(), k);
    p.mu = mu;
    p.omega_rad_per_sec = finite("omega_rad_per_sec", omega_rad_per_sec)?;
    p.leader_alpha = leader_alpha;
    p.trials = trials;
    p.seconds = seconds;
    p.seed = seed;
    p.sample_interval_secs = sample_secs;
    p.averaging = averaging;
    p.integrator = Integrator::Rk4 {
        max_step_secs: step_secs,
    };
    p.validate().or_raise()?;
    let leader = leader_alpha.map(|alpha| LeaderSpec {
        alpha,
        targets: None,
    });
    let (bound, m) = detached(py, || {
        let bound = analyse(&g, mu, Some(k), leader.as_ref()).or_raise()?;
        let m = measure_sync(&p).or_raise()?;
        Ok((bound, m))
    })?;
    let v = m.to_json(&p, &bound, &graph_name(graph));
    let d = crate::json::to_py(py, &v)?;
    if curves {
        d.set_item("times_secs", m.times_secs.into_pyarray(py))?;
        d.set_item(
            "mean_log_dispersion",
            m.mean_log_dispersion.into_pyarray(py),
        )?;
        d.set_item(
            "log_mean_dispersion",
            m.log_mean_dispersion.into_pyarray(py),
        )?;
        if let Some(e) = m.mean_log_leader_error {
            d.set_item("mean_log_leader_error", e.into_pyarray(py))?;
        }
        if let Some(e) = m.log_mean_leader_error {
            d.set_item("log_mean_leader_error", e.into_pyarray(py))?;
        }
    }
    Ok(d)
}
