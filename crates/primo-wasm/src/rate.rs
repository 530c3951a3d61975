//! Measured decay rates, the way `primo sync-rate` measures them (`primo_dynamics::sync`):
//!
//! * live ([`Record`]): the dispersion `R` of the crowd on the page, one sample per step from
//!   the last change (a new crowd, a new `k` or `alpha`, the end of a perturbation), fitted by
//!   [`fit_exponential`] on `ln R`: the same window (from 2 below the initial log-level to 12
//!   below it or `ln 1e-9`) and least squares. One run, so the initial level is that run's.
//! * over random starts ([`measure_trials`]): `primo sync-rate` itself, the library's
//!   [`measure_sync`] with one thread (the browser has no threads for its workers): the same
//!   networks, seeds, integrator and sampling, `R` averaged over trials and then logged.

use primo_dynamics::{Graph, RateFit, SyncParams, fit_exponential, measure_sync};

/// Most samples a live record keeps (10 minutes at 60 Hz); later samples are not fitted.
pub const MAX_RECORD: usize = 36_000;

/// The live record since the last change.
#[derive(Debug, Clone, Default)]
pub struct Record {
    /// When the record starts, seconds of crowd time (samples before it are not taken: a
    /// perturbation still being applied).
    pub start_secs: f64,
    times: Vec<f64>,
    logs: Vec<f64>,
}

impl Record {
    /// A record that starts at `start_secs`.
    pub fn starting(start_secs: f64) -> Record {
        Record {
            start_secs,
            times: Vec::new(),
            logs: Vec::new(),
        }
    }

    /// Add the dispersion at crowd time `time_secs`.
    pub fn push(&mut self, time_secs: f64, dispersion: f64) {
        if time_secs + 1e-9 < self.start_secs || self.times.len() >= MAX_RECORD {
            return;
        }
        self.times.push(time_secs - self.start_secs);
        self.logs.push(dispersion.max(1e-300).ln());
    }

    /// Samples so far.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// No samples yet.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The fit so far (`None` below 8 samples).
    pub fn fit(&self) -> Option<RateFit> {
        fit_exponential(&self.times, &self.logs)
    }
}

/// `primo sync-rate`'s measurement of the dispersion rate ([`measure_sync`], in this thread:
/// `p.threads` is taken as 1): the log of the dispersion averaged over `p.trials` seeded
/// random starts, fitted. Returns the fit and the averaged log-curve's first and last values.
pub fn measure_trials(p: &SyncParams) -> Result<(Option<RateFit>, [f64; 2]), crate::WasmError> {
    let mut p = p.clone();
    p.threads = 1;
    let m = measure_sync(&p)?;
    let curve = m.fitted_dispersion();
    let ends = [curve[0], curve[curve.len() - 1]];
    Ok((m.fit, ends))
}

/// `primo sync-rate`'s defaults for a set-up (`mu = 1`, `omega = 2 pi`, RK4 at 5 ms, samples
/// every 10 ms, seed 1) with `trials` random starts of `seconds` each.
pub fn sync_params(
    graph: Graph,
    k: f64,
    leader_alpha: Option<f64>,
    trials: usize,
    seconds: f64,
) -> SyncParams {
    let mut p = SyncParams::new(graph, k);
    p.leader_alpha = leader_alpha;
    p.trials = trials;
    p.seconds = seconds;
    p.threads = 1;
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use primo_dynamics::GraphKind;

    /// The single-threaded measurement is `primo sync-rate`'s on several threads, to the last
    /// bit.
    #[test]
    fn trials_match_measure_sync() {
        for (kind, n, k, alpha) in [
            (GraphKind::AllToAll, 5, 0.6, None),
            (GraphKind::Ring, 6, 1.0, None),
            (GraphKind::Chain, 4, 0.3, Some(1.5)),
        ] {
            let graph = Graph::standard(kind, n).unwrap();
            let p = sync_params(graph, k, alpha, 12, 8.0);
            let (ours, ends) = measure_trials(&p).unwrap();
            let mut threaded = p.clone();
            threaded.threads = 3;
            let theirs = measure_sync(&threaded).unwrap();
            assert_eq!(ours, theirs.fit, "{kind:?}");
            let curve = &theirs.log_mean_dispersion;
            assert_eq!(ends, [curve[0], curve[curve.len() - 1]], "{kind:?}");
        }
    }

    #[test]
    fn the_record_fits_a_known_decay_from_its_start() {
        let mut r = Record::starting(2.0);
        for i in 0..1200 {
            let t = i as f64 / 60.0;
            // Before the start: ignored. After: R = 0.5 exp(-3 (t - 2)).
            let d = if t < 2.0 {
                1.0
            } else {
                0.5 * (-3.0 * (t - 2.0)).exp()
            };
            r.push(t, d);
        }
        let f = r.fit().unwrap();
        assert!((f.rate_per_sec - 3.0).abs() < 1e-9, "{f:?}");
        assert!(f.converged);
        assert_eq!(r.len(), 1200 - 120);
    }
}
