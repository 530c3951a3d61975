//! Coupled Andronov-Hopf oscillators.
//!
//! Each oscillator `i` has the state `x_i = (x, y)` and follows
//!
//! ```text
//! dx/dt = (mu_i - r^2) x - omega_i y
//! dy/dt = (mu_i - r^2) y + omega_i x,        r^2 = x^2 + y^2
//! ```
//!
//! whose limit cycle is the circle of radius `sqrt(mu_i)` travelled at `omega_i` rad/s. The
//! followers (group members) are coupled diffusively over a [`Graph`] with gain `k`, and
//! leaders feed unidirectionally into followers with gain `alpha` (paper eq. 20):
//!
//! ```text
//! dx_i/dt = f_i(x_i) + k sum_j w_ij (R(psi_i - psi_j) x_j - x_i) + sum_l alpha_l (R(psi_i - psi_l) x_l - x_i)
//! ```
//!
//! `R(psi)` is a rotation by the difference of the desired phase offsets (all zero unless set),
//! so the synchronised solution is `x_i = R(psi_i) x_common`. Leaders receive nothing.
//! Oscillators `0..n` are the followers (the graph's indices); leaders come after them.

use crate::error::{DynamicsError, finite};
use crate::graph::Graph;

/// A leader: an autonomous oscillator that drives some or all followers.
#[derive(Debug, Clone, PartialEq)]
pub struct Leader {
    /// Coupling strength from the leader into each target follower.
    pub alpha: f64,
    /// Followers it drives; `None` for all of them.
    pub targets: Option<Vec<usize>>,
}

/// The coupled network's parameters (the state lives in [`crate::Simulation`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    graph: Graph,
    k: f64,
    coupling_on: bool,
    leaders: Vec<Leader>,
    mu: Vec<f64>,
    omega_rad_per_sec: Vec<f64>,
    phase_offsets_rad: Vec<f64>,
    /// Per follower: the summed alpha of the leaders driving it (cached).
    alpha_in: Vec<f64>,
}

impl Network {
    /// Followers coupled over `graph` with gain `k`; every oscillator has `mu = 1` and
    /// `omega = 2 pi` rad/s (one cycle per second) until set otherwise.
    ///
    /// ```
    /// use primo_dynamics::{Graph, GraphKind, Network};
    /// let net = Network::new(Graph::standard(GraphKind::AllToAll, 3).unwrap(), 0.334).unwrap();
    /// assert_eq!(net.len(), 3);
    /// assert!(Network::new(Graph::standard(GraphKind::Chain, 3).unwrap(), f64::NAN).is_err());
    /// ```
    pub fn new(graph: Graph, k: f64) -> Result<Network, DynamicsError> {
        finite("k", k)?;
        let n = graph.len();
        if n == 0 {
            return Err(DynamicsError::param(
                "n",
                "the network needs at least one oscillator",
            ));
        }
        Ok(Network {
            graph,
            k,
            coupling_on: true,
            leaders: Vec::new(),
            mu: vec![1.0; n],
            omega_rad_per_sec: vec![std::f64::consts::TAU; n],
            phase_offsets_rad: vec![0.0; n],
            alpha_in: vec![0.0; n],
        })
    }

    /// Add a leader (appended after the followers and any earlier leader); returns its index.
    pub fn add_leader(&mut self, leader: Leader) -> Result<usize, DynamicsError> {
        finite("alpha", leader.alpha)?;
        if leader.alpha < 0.0 {
            return Err(DynamicsError::param(
                "alpha",
                format!("must be >= 0, got {}", leader.alpha),
            ));
        }
        let n = self.followers();
        if let Some(t) = &leader.targets
            && let Some(bad) = t.iter().find(|&&i| i >= n)
        {
            return Err(DynamicsError::param(
                "leader target",
                format!(
                    "follower {bad} is out of range (the group has {n} members, 0..{})",
                    n - 1
                ),
            ));
        }
        let mu = self.mu.first().copied().unwrap_or(1.0);
        let omega = self
            .omega_rad_per_sec
            .first()
            .copied()
            .unwrap_or(std::f64::consts::TAU);
        self.leaders.push(leader);
        self.mu.push(mu);
        self.omega_rad_per_sec.push(omega);
        self.phase_offsets_rad.push(0.0);
        self.recompute_alpha();
        Ok(self.len() - 1)
    }

    fn recompute_alpha(&mut self) {
        let n = self.followers();
        self.alpha_in = vec![0.0; n];
        for l in &self.leaders {
            match &l.targets {
                None => self.alpha_in.iter_mut().for_each(|a| *a += l.alpha),
                Some(t) => t.iter().for_each(|&i| self.alpha_in[i] += l.alpha),
            }
        }
    }

    /// Total number of oscillators (followers and leaders).
    pub fn len(&self) -> usize {
        self.mu.len()
    }

    /// Never true (a network has at least one oscillator).
    pub fn is_empty(&self) -> bool {
        self.mu.is_empty()
    }

    /// Number of followers (the graph's size).
    pub fn followers(&self) -> usize {
        self.graph.len()
    }

    /// The leaders.
    pub fn leaders(&self) -> &[Leader] {
        &self.leaders
    }

    /// True when oscillator `i` is a leader.
    pub fn is_leader(&self, i: usize) -> bool {
        i >= self.followers()
    }

    /// The follower graph.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The group coupling gain.
    pub fn k(&self) -> f64 {
        self.k
    }

    /// Set the group coupling gain (finite; negative gains repel).
    pub fn set_k(&mut self, k: f64) -> Result<(), DynamicsError> {
        self.k = finite("k", k)?;
        Ok(())
    }

    /// Set every leader's alpha.
    pub fn set_alpha(&mut self, alpha: f64) -> Result<(), DynamicsError> {
        finite("alpha", alpha)?;
        if alpha < 0.0 {
            return Err(DynamicsError::param(
                "alpha",
                format!("must be >= 0, got {alpha}"),
            ));
        }
        if self.leaders.is_empty() {
            return Err(DynamicsError::param("alpha", "the network has no leader"));
        }
        self.leaders.iter_mut().for_each(|l| l.alpha = alpha);
        self.recompute_alpha();
        Ok(())
    }

    /// Switch all coupling (group and leaders) on or off.
    pub fn set_coupling(&mut self, on: bool) {
        self.coupling_on = on;
    }

    /// Whether coupling is on.
    pub fn coupling_on(&self) -> bool {
        self.coupling_on
    }

    /// `mu` of every oscillator (> 0: the squared limit-cycle radius).
    pub fn set_mu_all(&mut self, mu: f64) -> Result<(), DynamicsError> {
        check_mu(mu)?;
        self.mu.iter_mut().for_each(|m| *m = mu);
        Ok(())
    }

    /// `mu` of one oscillator.
    pub fn set_mu(&mut self, i: usize, mu: f64) -> Result<(), DynamicsError> {
        check_mu(mu)?;
        let n = self.len();
        *self.mu.get_mut(i).ok_or_else(|| {
            DynamicsError::param("oscillator", format!("{i} out of range (0..{})", n - 1))
        })? = mu;
        Ok(())
    }

    /// The `mu` values.
    pub fn mu(&self) -> &[f64] {
        &self.mu
    }

    /// Eigenfrequency of every oscillator, rad/s.
    pub fn set_omega_all(&mut self, omega_rad_per_sec: f64) -> Result<(), DynamicsError> {
        finite("omega", omega_rad_per_sec)?;
        self.omega_rad_per_sec
            .iter_mut()
            .for_each(|w| *w = omega_rad_per_sec);
        Ok(())
    }

    /// Eigenfrequency of one oscillator, rad/s.
    pub fn set_omega(&mut self, i: usize, omega_rad_per_sec: f64) -> Result<(), DynamicsError> {
        finite("omega", omega_rad_per_sec)?;
        let n = self.len();
        *self.omega_rad_per_sec.get_mut(i).ok_or_else(|| {
            DynamicsError::param("oscillator", format!("{i} out of range (0..{})", n - 1))
        })? = omega_rad_per_sec;
        Ok(())
    }

    /// The eigenfrequencies, rad/s.
    pub fn omega_rad_per_sec(&self) -> &[f64] {
        &self.omega_rad_per_sec
    }

    /// Desired phase offset of each oscillator in the synchronised state (radians).
    pub fn set_phase_offsets(&mut self, offsets_rad: &[f64]) -> Result<(), DynamicsError> {
        if offsets_rad.len() != self.len() {
            return Err(DynamicsError::param(
                "phase offsets",
                format!("{} given for {} oscillators", offsets_rad.len(), self.len()),
            ));
        }
        for &o in offsets_rad {
            finite("phase offset", o)?;
        }
        self.phase_offsets_rad = offsets_rad.to_vec();
        Ok(())
    }

    /// The desired phase offsets (radians).
    pub fn phase_offsets_rad(&self) -> &[f64] {
        &self.phase_offsets_rad
    }

    /// An upper bound on the magnitude of the Jacobian's eigenvalues at states with
    /// `r^2 <= r2_max`: what limits an explicit integrator's step.
    pub fn stiffness_bound(&self, r2_max: f64) -> f64 {
        let mu_max = self.mu.iter().fold(0.0f64, |a, &m| a.max(m.abs()));
        let w_max = self
            .omega_rad_per_sec
            .iter()
            .fold(0.0f64, |a, &w| a.max(w.abs()));
        let coupling = if self.coupling_on {
            self.k.abs() * self.graph.lambda_max_bound()
                + self.alpha_in.iter().fold(0.0f64, |a, &x| a.max(x))
        } else {
            0.0
        };
        mu_max + 3.0 * r2_max + w_max + coupling
    }

    /// The vector field: `out = f(state)`. `scratch` needs two buffers of `len()` entries.
    pub fn derivative(&self, state: &[[f64; 2]], out: &mut [[f64; 2]], scratch: &mut Scratch) {
        let n = self.followers();
        for (i, (s, o)) in state.iter().zip(out.iter_mut()).enumerate() {
            let [x, y] = *s;
            let a = self.mu[i] - (x * x + y * y);
            let w = self.omega_rad_per_sec[i];
            *o = [a * x - w * y, a * y + w * x];
        }
        if !self.coupling_on {
            return;
        }
        let offsets = self.phase_offsets_rad.iter().any(|&p| p != 0.0);
        // z_j = R(-psi_j) x_j, the states in the common frame.
        let z: &[[f64; 2]] = if offsets {
            for (j, zj) in scratch.rotated.iter_mut().enumerate().take(self.len()) {
                *zj = rotate(state[j], -self.phase_offsets_rad[j]);
            }
            &scratch.rotated
        } else {
            state
        };
        if self.k != 0.0 {
            self.graph.neighbour_sums(&z[..n], &mut scratch.sums[..n]);
            for i in 0..n {
                let s = if offsets {
                    rotate(scratch.sums[i], self.phase_offsets_rad[i])
                } else {
                    scratch.sums[i]
                };
                let d = self.graph.in_degree(i);
                out[i][0] += self.k * (s[0] - d * state[i][0]);
                out[i][1] += self.k * (s[1] - d * state[i][1]);
            }
        }
        for (l, leader) in self.leaders.iter().enumerate() {
            if leader.alpha == 0.0 {
                continue;
            }
            let li = n + l;
            let zl = z[li];
            let mut drive = |i: usize| {
                let target = if offsets {
                    rotate(zl, self.phase_offsets_rad[i])
                } else {
                    zl
                };
                out[i][0] += leader.alpha * (target[0] - state[i][0]);
                out[i][1] += leader.alpha * (target[1] - state[i][1]);
            };
            match &leader.targets {
                None => (0..n).for_each(&mut drive),
                Some(t) => t.iter().copied().for_each(&mut drive),
            }
        }
    }
}

fn check_mu(mu: f64) -> Result<f64, DynamicsError> {
    if !(mu.is_finite() && mu > 0.0) {
        return Err(DynamicsError::param(
            "mu",
            format!("must be a finite number > 0, got {mu}"),
        ));
    }
    Ok(mu)
}

/// Rotate a 2-vector by `angle` radians.
#[inline]
pub fn rotate(v: [f64; 2], angle: f64) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Work buffers for [`Network::derivative`], sized once.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    rotated: Vec<[f64; 2]>,
    sums: Vec<[f64; 2]>,
}

impl Scratch {
    /// Buffers for `n` oscillators.
    pub fn new(n: usize) -> Scratch {
        Scratch {
            rotated: vec![[0.0; 2]; n],
            sums: vec![[0.0; 2]; n],
        }
    }
}
