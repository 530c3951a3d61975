//! Time integration: classic RK4 with automatic step subdivision, and the adaptive
//! Dormand-Prince 5(4) pair.
//!
//! Strong coupling is stiff: the Laplacian term has eigenvalues down to `-k lambda_max(L)`, and
//! an explicit method diverges once `h * |lambda|` leaves its stability region (about 2.78 on
//! the negative real axis for RK4). Before each step the integrator bounds the Jacobian's
//! spectrum ([`Network::stiffness_bound`]: Gershgorin for the Laplacian, plus `mu`, `omega`,
//! `3 r^2` and the leader gains) and splits the step into enough sub-steps that
//! `h * bound <= 2.5`. The state therefore stays finite for any finite coupling. A network
//! so stiff that this needs more than [`MAX_SUBSTEPS`] sub-steps per `max_step_secs` (per
//! 60 Hz frame for crowds) is refused with an error naming `k`, `alpha` and `omega`, instead
//! of running for minutes: at 60 Hz that is a stiffness bound above 1.5e6 per second.

use crate::error::{DynamicsError, finite};
use crate::network::{Network, Scratch};

/// Most RK4 sub-steps for stability per `max_step_secs` (Dormand-Prince: per 1/60 s).
pub const MAX_SUBSTEPS: usize = 10_000;

/// The error for a network that needs more than [`MAX_SUBSTEPS`] sub-steps per step.
fn too_stiff(net: &Network, r2: f64, stiff: f64, per: f64, needed: f64) -> DynamicsError {
    let alpha = net.leaders().iter().fold(0.0f64, |a, l| a.max(l.alpha));
    let omega = net
        .omega_rad_per_sec()
        .iter()
        .fold(0.0f64, |a, w| a.max(w.abs()));
    DynamicsError::param(
        "stiffness",
        format!(
            "k = {:e}, alpha = {alpha:e}, omega up to {omega:e} rad/s (state radius^2 {r2:e}) give a stiffness bound of {stiff:e}/s, which needs {needed:.3e} RK4 sub-steps per {per:.4} s step; at most {MAX_SUBSTEPS} are allowed: lower k, alpha or omega",
            net.k()
        ),
    )
}

/// Which integrator to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Classic fourth-order Runge-Kutta. Each requested step is split into sub-steps no
    /// longer than `max_step_secs` and short enough for stability.
    Rk4 {
        /// Longest sub-step (seconds), for accuracy.
        max_step_secs: f64,
    },
    /// Dormand-Prince 5(4) with error control per component:
    /// `|err| <= abs_tol + rel_tol * |x|`.
    DormandPrince {
        /// Relative tolerance.
        rel_tol: f64,
        /// Absolute tolerance.
        abs_tol: f64,
    },
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::Rk4 {
            max_step_secs: 0.01,
        }
    }
}

/// The shortest RK4 step an [`Integrator::Rk4`] takes, seconds (shorter ones would need more
/// than `1e15` steps for a few seconds).
pub const MIN_STEP_SECS: f64 = 1e-6;
/// The longest RK4 step, seconds (an oscillator of one cycle per second needs steps well
/// below it; longer ones are subdivided by the stiffness bound anyway).
pub const MAX_STEP_SECS: f64 = 1.0;

impl Integrator {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        match *self {
            Integrator::Rk4 { max_step_secs } => {
                finite("max_step_secs", max_step_secs)?;
                if !(MIN_STEP_SECS..=MAX_STEP_SECS).contains(&max_step_secs) {
                    return Err(DynamicsError::param(
                        "max_step_secs",
                        format!(
                            "must be between {MIN_STEP_SECS:e} and {MAX_STEP_SECS} s (RK4 steps of the oscillators; about 1e-3 to 1e-2 s keeps them accurate), got {max_step_secs:e}"
                        ),
                    ));
                }
            }
            Integrator::DormandPrince { rel_tol, abs_tol } => {
                finite("rel_tol", rel_tol)?;
                finite("abs_tol", abs_tol)?;
                if rel_tol <= 0.0 || abs_tol <= 0.0 {
                    return Err(DynamicsError::param("tolerance", "tolerances must be > 0"));
                }
            }
        }
        Ok(())
    }
}

/// Integration buffers, sized once for a network.
#[derive(Debug, Clone)]
pub struct Stepper {
    k: [Vec<[f64; 2]>; 7],
    tmp: Vec<[f64; 2]>,
    scratch: Scratch,
    /// Dormand-Prince's current step estimate.
    dp_step: f64,
    /// Split RK4 stages between threads (the `parallel` feature).
    parallel: bool,
}

type State = [f64; 2];

/// Rows per parallel work item.
#[cfg(feature = "parallel")]
const PAR_CHUNK: usize = 2048;

/// The per-chunk update of an RK4 stage: `(first row, k, acc, next)`.
type StageUpdate<'a> = dyn Fn(usize, &[State], &mut [State], &mut [State]) + Sync + 'a;

/// One RK4 stage: `k = f(input)` for every oscillator, then `update` on each chunk of rows.
/// Rows are independent and the graph's shared sum is added up in a fixed order, so the
/// result has the same bits with or without threads.
#[allow(clippy::too_many_arguments)]
fn stage(
    net: &Network,
    parallel: bool,
    input: &[State],
    rotated: &mut [State],
    k: &mut [State],
    acc: &mut [State],
    next: &mut [State],
    update: &StageUpdate<'_>,
) {
    let n = input.len();
    #[cfg(feature = "parallel")]
    if parallel && n >= 2 * PAR_CHUNK {
        use rayon::prelude::*;
        let z: &[State] = if net.has_phase_offsets() {
            rotated[..n]
                .par_chunks_mut(PAR_CHUNK)
                .enumerate()
                .for_each(|(c, r)| net.common_frame_range(input, c * PAR_CHUNK, r));
            &rotated[..n]
        } else {
            input
        };
        let global = net.global_sum(z);
        k[..n]
            .par_chunks_mut(PAR_CHUNK)
            .zip(acc[..n].par_chunks_mut(PAR_CHUNK))
            .zip(next[..n].par_chunks_mut(PAR_CHUNK))
            .enumerate()
            .for_each(|(c, ((k, acc), next))| {
                let start = c * PAR_CHUNK;
                net.derivative_range(input, z, global, start, k);
                update(start, k, acc, next);
            });
        return;
    }
    let _ = parallel;
    let z: &[State] = if net.has_phase_offsets() {
        net.common_frame_range(input, 0, &mut rotated[..n]);
        &rotated[..n]
    } else {
        input
    };
    let global = net.global_sum(z);
    net.derivative_range(input, z, global, 0, &mut k[..n]);
    update(0, &k[..n], &mut acc[..n], &mut next[..n]);
}

impl Stepper {
    /// Buffers for `n` oscillators.
    pub fn new(n: usize) -> Stepper {
        Stepper {
            k: std::array::from_fn(|_| vec![[0.0; 2]; n]),
            tmp: vec![[0.0; 2]; n],
            scratch: Scratch::new(n),
            dp_step: 0.0,
            parallel: false,
        }
    }

    /// Buffers for `n` oscillators after members joined or left (the step-size control and
    /// the threading choice are kept).
    pub fn resize(&mut self, n: usize) {
        self.k.iter_mut().for_each(|k| k.resize(n, [0.0; 2]));
        self.tmp.resize(n, [0.0; 2]);
        self.scratch = Scratch::new(n);
    }

    /// Split each RK4 stage between threads when there are enough oscillators (with the
    /// `parallel` feature; otherwise ignored). Results are bit-identical either way.
    pub fn set_parallel(&mut self, on: bool) {
        self.parallel = on;
    }

    /// Advance `state` by `duration_secs` (>= 0).
    pub fn advance(
        &mut self,
        net: &Network,
        integrator: Integrator,
        state: &mut [[f64; 2]],
        duration_secs: f64,
    ) -> Result<(), DynamicsError> {
        if duration_secs <= 0.0 {
            return Ok(());
        }
        match integrator {
            Integrator::Rk4 { max_step_secs } => {
                let r2 = state
                    .iter()
                    .fold(0.0f64, |a, s| a.max(s[0] * s[0] + s[1] * s[1]));
                // The bound holds for r^2 up to max(r^2 now, mu): states inside the cycle
                // move out to it.
                let mu_max = net.mu().iter().fold(0.0f64, |a, &m| a.max(m));
                let stiff = net.stiffness_bound(r2.max(mu_max));
                let per_step = max_step_secs * stiff / 2.5;
                if per_step.is_nan() || per_step > MAX_SUBSTEPS as f64 {
                    return Err(too_stiff(net, r2, stiff, max_step_secs, per_step));
                }
                let h_stable = 2.5 / stiff.max(1e-12);
                let h = max_step_secs.min(h_stable);
                let steps = (duration_secs / h).ceil().max(1.0);
                if steps.is_nan() || steps > 1e15 {
                    return Err(DynamicsError::param(
                        "duration",
                        format!("{duration_secs:e} s is too long for one step"),
                    ));
                }
                let steps = steps as usize;
                let h = duration_secs / steps as f64;
                for _ in 0..steps {
                    self.rk4(net, state, h);
                }
            }
            Integrator::DormandPrince { rel_tol, abs_tol } => {
                let r2 = state
                    .iter()
                    .fold(0.0f64, |a, s| a.max(s[0] * s[0] + s[1] * s[1]));
                let mu_max = net.mu().iter().fold(0.0f64, |a, &m| a.max(m));
                let stiff = net.stiffness_bound(r2.max(mu_max));
                let per_frame = stiff / 60.0 / 2.5;
                if per_frame.is_nan() || per_frame > MAX_SUBSTEPS as f64 {
                    return Err(too_stiff(net, r2, stiff, 1.0 / 60.0, per_frame));
                }
                self.dopri(net, state, duration_secs, rel_tol, abs_tol)?;
            }
        }
        if state
            .iter()
            .any(|s| !(s[0].is_finite() && s[1].is_finite()))
        {
            return Err(DynamicsError::NonFinite {
                time_secs: f64::NAN,
            });
        }
        Ok(())
    }

    fn rk4(&mut self, net: &Network, y: &mut [State], h: f64) {
        let parallel = self.parallel;
        let [kk, acc, a, b, ..] = &mut self.k;
        let rotated = &mut self.scratch.rotated;
        {
            let y: &[State] = y;
            // k1 = f(y): acc = k1, a = y + h/2 k1.
            stage(net, parallel, y, rotated, kk, acc, a, &|s, k, acc, next| {
                for i in 0..k.len() {
                    let yi = y[s + i];
                    acc[i] = k[i];
                    next[i] = [yi[0] + 0.5 * h * k[i][0], yi[1] + 0.5 * h * k[i][1]];
                }
            });
            // k2 = f(a): acc += 2 k2, b = y + h/2 k2.
            stage(net, parallel, a, rotated, kk, acc, b, &|s, k, acc, next| {
                for i in 0..k.len() {
                    let yi = y[s + i];
                    acc[i] = [acc[i][0] + 2.0 * k[i][0], acc[i][1] + 2.0 * k[i][1]];
                    next[i] = [yi[0] + 0.5 * h * k[i][0], yi[1] + 0.5 * h * k[i][1]];
                }
            });
            // k3 = f(b): acc += 2 k3, a = y + h k3.
            stage(net, parallel, b, rotated, kk, acc, a, &|s, k, acc, next| {
                for i in 0..k.len() {
                    let yi = y[s + i];
                    acc[i] = [acc[i][0] + 2.0 * k[i][0], acc[i][1] + 2.0 * k[i][1]];
                    next[i] = [yi[0] + h * k[i][0], yi[1] + h * k[i][1]];
                }
            });
        }
        // k4 = f(a): y += h/6 (acc + k4).
        let h6 = h / 6.0;
        stage(net, parallel, a, rotated, kk, acc, y, &|_, k, acc, y| {
            for i in 0..k.len() {
                for c in 0..2 {
                    y[i][c] += h6 * (acc[i][c] + k[i][c]);
                }
            }
        });
    }

    fn dopri(
        &mut self,
        net: &Network,
        y: &mut [[f64; 2]],
        duration: f64,
        rtol: f64,
        atol: f64,
    ) -> Result<(), DynamicsError> {
        const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
        const A: [[f64; 6]; 7] = [
            [0.0; 6],
            [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
            [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
            [
                19372.0 / 6561.0,
                -25360.0 / 2187.0,
                64448.0 / 6561.0,
                -212.0 / 729.0,
                0.0,
                0.0,
            ],
            [
                9017.0 / 3168.0,
                -355.0 / 33.0,
                46732.0 / 5247.0,
                49.0 / 176.0,
                -5103.0 / 18656.0,
                0.0,
            ],
            [
                35.0 / 384.0,
                0.0,
                500.0 / 1113.0,
                125.0 / 192.0,
                -2187.0 / 6784.0,
                11.0 / 84.0,
            ],
        ];
        // Fifth-order weights minus fourth-order weights.
        const E: [f64; 7] = [
            71.0 / 57600.0,
            0.0,
            -71.0 / 16695.0,
            71.0 / 1920.0,
            -17253.0 / 339200.0,
            22.0 / 525.0,
            -1.0 / 40.0,
        ];
        let _ = C;
        let n = y.len();
        let mut t = 0.0;
        let mut h = if self.dp_step > 0.0 {
            self.dp_step
        } else {
            let r2 = y
                .iter()
                .fold(0.0f64, |a, s| a.max(s[0] * s[0] + s[1] * s[1]));
            (1.0 / net.stiffness_bound(r2.max(1.0))).min(duration)
        };
        let mut guard = 0usize;
        while t < duration {
            guard += 1;
            if guard > 50_000_000 {
                return Err(DynamicsError::param(
                    "tolerance",
                    "Dormand-Prince took too many steps",
                ));
            }
            let last = t + h >= duration;
            let hh = if last { duration - t } else { h };
            net.derivative(y, &mut self.k[0], &mut self.scratch);
            for s in 1..7 {
                for i in 0..n {
                    let mut v = y[i];
                    for (r, a) in A[s].iter().enumerate().take(s) {
                        if *a != 0.0 {
                            v[0] += hh * a * self.k[r][i][0];
                            v[1] += hh * a * self.k[r][i][1];
                        }
                    }
                    self.tmp[i] = v;
                }
                let (before, after) = self.k.split_at_mut(s);
                let _ = before;
                net.derivative(&self.tmp, &mut after[0], &mut self.scratch);
            }
            // tmp now holds the 5th-order solution (stage 7 is evaluated at it).
            let mut err2 = 0.0;
            for i in 0..n {
                for c in 0..2 {
                    let mut e = 0.0;
                    for (s, w) in E.iter().enumerate() {
                        e += w * self.k[s][i][c];
                    }
                    e *= hh;
                    let scale = atol + rtol * y[i][c].abs().max(self.tmp[i][c].abs());
                    err2 += (e / scale) * (e / scale);
                }
            }
            let err = (err2 / (2 * n) as f64).sqrt();
            if err <= 1.0 || !err.is_finite() && hh < 1e-12 {
                t += hh;
                y.copy_from_slice(&self.tmp);
                let factor = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                if !last {
                    h = hh * factor;
                }
            } else {
                let factor = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).clamp(0.1, 0.9)
                } else {
                    0.1
                };
                h = hh * factor;
            }
        }
        self.dp_step = h;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Graph, GraphKind, Leader, Simulation};

    fn sim(k: f64, alpha: Option<f64>, omega: f64) -> Simulation {
        let mut net = Network::new(Graph::standard(GraphKind::AllToAll, 3).unwrap(), k).unwrap();
        if let Some(alpha) = alpha {
            net.add_leader(Leader {
                alpha,
                targets: None,
            })
            .unwrap();
        }
        net.set_omega_all(omega).unwrap();
        Simulation::new(
            net,
            Integrator::Rk4 {
                max_step_secs: 1.0 / 60.0,
            },
        )
        .unwrap()
    }

    /// Issue 20: `--k 1e9`, `--leader-alpha 1e9`, `omega 1e308` and `k 1e308` ran for
    /// minutes (or forever: the step count saturated). Now refused at the first step, naming
    /// k, alpha and omega; a stiff network within the cap still runs.
    #[test]
    fn stiffness_beyond_the_sub_step_cap_is_refused() {
        for (k, alpha, omega) in [
            (1e9, None, 6.0),
            (0.1, Some(1e9), 6.0),
            (0.1, None, 1e308),
            (1e308, None, 6.0),
            (f64::MAX, Some(f64::MAX), f64::MAX),
        ] {
            let mut s = sim(k, alpha, omega);
            let e = s.step(1.0 / 60.0).unwrap_err().to_string();
            assert!(
                e.contains("k = ") && e.contains("alpha = ") && e.contains("omega up to"),
                "{e}"
            );
            assert!(e.contains(&MAX_SUBSTEPS.to_string()), "{e}");
            let mut s = sim(k, alpha, omega);
            s.set_parallel(false);
            let mut dp = Stepper::new(s.state().len());
            let mut st = s.state().to_vec();
            let e = dp
                .advance(
                    s.network(),
                    Integrator::DormandPrince {
                        rel_tol: 1e-6,
                        abs_tol: 1e-9,
                    },
                    &mut st,
                    0.1,
                )
                .unwrap_err();
            assert!(e.to_string().contains("stiffness"), "{e}");
        }
        // 3e5 / s needs ~2000 sub-steps per frame: allowed, and the state stays finite.
        let mut s = sim(1e5, None, 6.0);
        s.step(1.0 / 60.0).unwrap();
        assert!(
            s.state()
                .iter()
                .all(|z| z[0].is_finite() && z[1].is_finite())
        );
        // An event raising k past the cap fails at that event's step.
        let mut s = sim(1.0, None, 6.0);
        s.schedule(&crate::parse_events("0.5 k 1e300\n", 3).unwrap())
            .unwrap();
        for _ in 0..29 {
            s.step(1.0 / 60.0).unwrap();
        }
        let mut failed = false;
        for _ in 0..5 {
            failed |= s.step(1.0 / 60.0).is_err();
        }
        assert!(failed);
    }
}
