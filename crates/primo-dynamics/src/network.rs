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
    /// Whether any phase offset is non-zero (cached).
    offsets_nonzero: bool,
    /// The graph's `lambda_max_bound` (cached; recomputed when members join or leave).
    lambda_max: f64,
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
    /// let e = Network::new(Graph::standard(GraphKind::Chain, 3).unwrap(), f64::NAN).unwrap_err();
    /// assert_eq!(e.to_string(), "invalid k: must be finite, got NaN");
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
            lambda_max: graph.lambda_max_bound(),
            graph,
            k,
            coupling_on: true,
            leaders: Vec::new(),
            mu: vec![1.0; n],
            omega_rad_per_sec: vec![std::f64::consts::TAU; n],
            phase_offsets_rad: vec![0.0; n],
            offsets_nonzero: false,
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
                "targets",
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

    /// A follower joins the group (at index [`Network::followers`], before the leaders,
    /// whose indices move up one), coupled as [`Graph::add_member`] says for the graph's
    /// kind, with `mu` and `omega_rad_per_sec`; leaders driving every follower drive it too,
    /// leaders with a target list do not. Returns its index.
    pub fn add_member(&mut self, mu: f64, omega_rad_per_sec: f64) -> Result<usize, DynamicsError> {
        check_mu(mu)?;
        finite("omega_rad_per_sec", omega_rad_per_sec)?;
        let at = self.graph.add_member()?;
        self.mu.insert(at, mu);
        self.omega_rad_per_sec.insert(at, omega_rad_per_sec);
        self.phase_offsets_rad.insert(at, 0.0);
        self.lambda_max = self.graph.lambda_max_bound();
        self.recompute_alpha();
        Ok(at)
    }

    /// Oscillator `i` leaves: a follower leaves the graph ([`Graph::remove_member`]: who its
    /// neighbours become, per kind) and every leader's target list; a leader leaves the
    /// leaders. The oscillators after it move down one index. Refuses the last follower.
    pub fn remove_oscillator(&mut self, i: usize) -> Result<(), DynamicsError> {
        let followers = self.followers();
        if i >= self.len() {
            return Err(DynamicsError::param(
                "oscillator",
                format!("{i} is not one of the {} oscillators", self.len()),
            ));
        }
        if i < followers {
            self.graph.remove_member(i)?;
            for l in &mut self.leaders {
                if let Some(t) = &mut l.targets {
                    t.retain(|&j| j != i);
                    t.iter_mut().filter(|j| **j > i).for_each(|j| *j -= 1);
                }
            }
            self.lambda_max = self.graph.lambda_max_bound();
        } else {
            self.leaders.remove(i - followers);
        }
        self.mu.remove(i);
        self.omega_rad_per_sec.remove(i);
        self.phase_offsets_rad.remove(i);
        self.offsets_nonzero = self.phase_offsets_rad.iter().any(|&p| p != 0.0);
        self.recompute_alpha();
        Ok(())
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

    /// How strongly oscillator `i` is pulled by the others now: `k` times its in-degree plus
    /// the gains of the leaders that drive it (0 for a leader, or with the coupling off). A
    /// pulled oscillator keeps the group's frequency whatever its own, so a character on it
    /// cannot walk faster or slower than the group for long.
    pub fn pull_on(&self, i: usize) -> f64 {
        if !self.coupling_on || i >= self.followers() {
            return 0.0;
        }
        self.k.abs() * self.graph.in_degree(i) + self.alpha_in[i]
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
                "offsets_rad",
                format!("{} given for {} oscillators", offsets_rad.len(), self.len()),
            ));
        }
        for &o in offsets_rad {
            finite("offsets_rad", o)?;
        }
        self.phase_offsets_rad = offsets_rad.to_vec();
        self.offsets_nonzero = offsets_rad.iter().any(|&p| p != 0.0);
        Ok(())
    }

    /// The desired phase offsets (radians).
    pub fn phase_offsets_rad(&self) -> &[f64] {
        &self.phase_offsets_rad
    }

    /// An upper bound on the magnitude of the Jacobian's eigenvalues at states with
    /// `r^2 <= r2_max`: what limits an explicit integrator's step.
    pub fn stiffness_bound(&self, r2_max: f64) -> f64 {
        let (mu_max, w_max) = self
            .mu
            .iter()
            .zip(&self.omega_rad_per_sec)
            .fold((0.0f64, 0.0f64), |(m, w), (&mi, &wi)| {
                (m.max(mi.abs()), w.max(wi.abs()))
            });
        let coupling = if self.coupling_on {
            self.k.abs() * self.lambda_max + self.alpha_in.iter().fold(0.0f64, |a, &x| a.max(x))
        } else {
            0.0
        };
        mu_max + 3.0 * r2_max + w_max + coupling
    }

    /// The vector field: `out = f(state)`. `scratch` holds the rotated states when phase
    /// offsets are set.
    pub fn derivative(&self, state: &[[f64; 2]], out: &mut [[f64; 2]], scratch: &mut Scratch) {
        let z: &[[f64; 2]] = if self.has_phase_offsets() {
            let rotated = &mut scratch.rotated[..self.len()];
            self.common_frame_range(state, 0, rotated);
            rotated
        } else {
            state
        };
        let global = self.global_sum(z);
        self.derivative_range(state, z, global, 0, &mut out[..self.len()]);
    }

    /// Whether any desired phase offset is non-zero (then the coupling works on the states
    /// in the common frame, see [`Network::common_frame_range`]).
    pub fn has_phase_offsets(&self) -> bool {
        self.offsets_nonzero
    }

    /// `out[i - start] = R(-psi_i) state[i]`: the states in the common frame.
    pub fn common_frame_range(&self, state: &[[f64; 2]], start: usize, out: &mut [[f64; 2]]) {
        for (o, i) in out.iter_mut().zip(start..) {
            *o = rotate(state[i], -self.phase_offsets_rad[i]);
        }
    }

    /// The graph's shared sum ([`Graph::global_sum`]) of the common-frame states `z`, or zero
    /// when the group coupling is off.
    pub fn global_sum(&self, z: &[[f64; 2]]) -> [f64; 2] {
        if self.coupling_on && self.k != 0.0 {
            self.graph.global_sum(&z[..self.followers()])
        } else {
            [0.0, 0.0]
        }
    }

    /// The vector field for oscillators `start..start + out.len()`: `state` and `z` (the
    /// common-frame states: `state` itself without phase offsets) are whole, `global` is
    /// [`Network::global_sum`] of `z`. Rows are independent, so callers may split them
    /// between threads; the result does not depend on the split.
    pub fn derivative_range(
        &self,
        state: &[[f64; 2]],
        z: &[[f64; 2]],
        global: [f64; 2],
        start: usize,
        out: &mut [[f64; 2]],
    ) {
        let n = self.followers();
        let end = start + out.len();
        let group = self.coupling_on && self.k != 0.0;
        let follower_end = end.min(n).max(start);
        if group && follower_end > start {
            self.graph.neighbour_sums_range(
                &z[..n],
                global,
                start,
                &mut out[..follower_end - start],
            );
        }
        let offsets = group && self.has_phase_offsets();
        for (o, i) in out.iter_mut().zip(start..end) {
            let [x, y] = state[i];
            let a = self.mu[i] - (x * x + y * y);
            let w = self.omega_rad_per_sec[i];
            let mut d = [a * x - w * y, a * y + w * x];
            if group && i < n {
                let s = if offsets {
                    rotate(*o, self.phase_offsets_rad[i])
                } else {
                    *o
                };
                let deg = self.graph.in_degree(i);
                d[0] += self.k * (s[0] - deg * x);
                d[1] += self.k * (s[1] - deg * y);
            }
            *o = d;
        }
        if !self.coupling_on {
            return;
        }
        let offsets = self.has_phase_offsets();
        for (l, leader) in self.leaders.iter().enumerate() {
            if leader.alpha == 0.0 {
                continue;
            }
            let zl = z[n + l];
            let mut drive = |i: usize| {
                let target = if offsets {
                    rotate(zl, self.phase_offsets_rad[i])
                } else {
                    zl
                };
                let o = &mut out[i - start];
                o[0] += leader.alpha * (target[0] - state[i][0]);
                o[1] += leader.alpha * (target[1] - state[i][1]);
            };
            match &leader.targets {
                None => (start..follower_end).for_each(&mut drive),
                Some(t) => t
                    .iter()
                    .copied()
                    .filter(|i| (start..follower_end).contains(i))
                    .for_each(&mut drive),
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
    pub(crate) rotated: Vec<[f64; 2]>,
}

impl Scratch {
    /// Buffers for `n` oscillators.
    pub fn new(n: usize) -> Scratch {
        Scratch {
            rotated: vec![[0.0; 2]; n],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::GraphKind;

    /// Eq. 20 written out with the dense Laplacian (`w_ij = -L_ij`).
    fn reference(net: &Network, x: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let n = net.followers();
        let lap = net.graph().laplacian();
        let psi = net.phase_offsets_rad();
        (0..net.len())
            .map(|i| {
                let [a, b] = x[i];
                let g = net.mu()[i] - (a * a + b * b);
                let w = net.omega_rad_per_sec()[i];
                let mut d = [g * a - w * b, g * b + w * a];
                if i < n {
                    for j in 0..n {
                        if j != i && lap[(i, j)] != 0.0 {
                            let t = rotate(x[j], psi[i] - psi[j]);
                            d[0] += net.k() * -lap[(i, j)] * (t[0] - a);
                            d[1] += net.k() * -lap[(i, j)] * (t[1] - b);
                        }
                    }
                    for (l, leader) in net.leaders().iter().enumerate() {
                        let drives = leader.targets.as_ref().is_none_or(|t| t.contains(&i));
                        if drives {
                            let t = rotate(x[n + l], psi[i] - psi[n + l]);
                            d[0] += leader.alpha * (t[0] - a);
                            d[1] += leader.alpha * (t[1] - b);
                        }
                    }
                }
                d
            })
            .collect()
    }

    #[test]
    fn derivative_matches_the_dense_formula() {
        let n = 7;
        let mut graphs: Vec<Graph> = GraphKind::ALL
            .iter()
            .map(|&k| Graph::standard(k, n).unwrap())
            .collect();
        graphs.push(Graph::parse_edges("0 1 0.5\n2 0\n3 4 2\n6 5\n5 6\n1 3", Some(n)).unwrap());
        for graph in graphs {
            let mut net = Network::new(graph, 0.7).unwrap();
            net.add_leader(Leader {
                alpha: 0.3,
                targets: Some(vec![1, 4]),
            })
            .unwrap();
            net.add_leader(Leader {
                alpha: 0.2,
                targets: None,
            })
            .unwrap();
            net.set_omega(2, 5.0).unwrap();
            let x: Vec<[f64; 2]> = (0..net.len())
                .map(|i| [(i as f64 * 1.3).cos() * 1.1, (i as f64 * 0.7).sin()])
                .collect();
            let offsets: Vec<f64> = (0..net.len()).map(|i| 0.3 * i as f64).collect();
            for with_offsets in [false, true] {
                if with_offsets {
                    net.set_phase_offsets(&offsets).unwrap();
                }
                let mut out = vec![[0.0; 2]; net.len()];
                net.derivative(&x, &mut out, &mut Scratch::new(net.len()));
                for (a, b) in out.iter().zip(reference(&net, &x)) {
                    assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
                }
                // Any split of the rows gives the same bits.
                let z: Vec<[f64; 2]> = if with_offsets {
                    let mut z = vec![[0.0; 2]; net.len()];
                    net.common_frame_range(&x, 0, &mut z);
                    z
                } else {
                    x.clone()
                };
                let g = net.global_sum(&z);
                let mut split = vec![[0.0; 2]; net.len()];
                let (lo, hi) = split.split_at_mut(3);
                net.derivative_range(&x, &z, g, 0, lo);
                net.derivative_range(&x, &z, g, 3, hi);
                assert_eq!(split, out);
            }
        }
    }
}
