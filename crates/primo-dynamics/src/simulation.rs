//! A network with its state, clock and event timeline.

use crate::error::DynamicsError;
use crate::events::{Event, EventKind};
use crate::integrate::{Integrator, Stepper};
use crate::network::{Network, rotate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A phase perturbation being spread over time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ramp {
    oscillator: usize,
    rate_rad_per_sec: f64,
    end_secs: f64,
}

/// A running network: parameters, state, time, pending events.
#[derive(Debug, Clone)]
pub struct Simulation {
    net: Network,
    state: Vec<[f64; 2]>,
    time_secs: f64,
    events: Vec<Event>,
    next_event: usize,
    integrator: Integrator,
    stepper: Stepper,
    /// Perturbations in progress (capacity reserved when they are scheduled).
    ramps: Vec<Ramp>,
}

impl Simulation {
    /// Start every oscillator on its limit cycle at phase 0.
    pub fn new(net: Network, integrator: Integrator) -> Result<Simulation, DynamicsError> {
        integrator.validate()?;
        let n = net.len();
        let state = net.mu().iter().map(|m| [m.sqrt(), 0.0]).collect();
        Ok(Simulation {
            net,
            state,
            time_secs: 0.0,
            events: Vec::new(),
            next_event: 0,
            integrator,
            stepper: Stepper::new(n),
            ramps: Vec::new(),
        })
    }

    /// Put every oscillator on its limit cycle at a uniformly random phase (seeded).
    pub fn randomize_phases(&mut self, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for (s, m) in self.state.iter_mut().zip(self.net.mu()) {
            let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let r = m.sqrt();
            *s = [r * phi.cos(), r * phi.sin()];
        }
    }

    /// Set the state of every oscillator.
    pub fn set_state(&mut self, state: &[[f64; 2]]) -> Result<(), DynamicsError> {
        if state.len() != self.state.len() {
            return Err(DynamicsError::param(
                "state",
                format!(
                    "{} values for {} oscillators",
                    state.len(),
                    self.state.len()
                ),
            ));
        }
        if state
            .iter()
            .any(|s| !(s[0].is_finite() && s[1].is_finite()))
        {
            return Err(DynamicsError::param("state", "must be finite"));
        }
        self.state.copy_from_slice(state);
        Ok(())
    }

    /// Schedule events (merged with those already pending, kept in time order). Events at
    /// times already passed are rejected.
    pub fn schedule(&mut self, events: &[Event]) -> Result<(), DynamicsError> {
        for e in events {
            if e.time_secs < self.time_secs {
                return Err(DynamicsError::param(
                    "time_secs",
                    format!(
                        "{} s is before the current time {} s",
                        e.time_secs, self.time_secs
                    ),
                ));
            }
            check_event_target(e, self.state.len())?;
        }
        let mut pending: Vec<Event> = self.events.drain(self.next_event..).collect();
        pending.extend_from_slice(events);
        let ramps = pending
            .iter()
            .filter(|e| matches!(e.kind, EventKind::PerturbPhase { duration_secs, .. } if duration_secs > 0.0))
            .count();
        self.ramps.reserve(ramps);
        pending.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
        self.events = pending;
        self.next_event = 0;
        Ok(())
    }

    /// Advance by `frame_time_secs`, applying every event whose time falls inside the step
    /// at its exact time.
    pub fn step(&mut self, frame_time_secs: f64) -> Result<(), DynamicsError> {
        if !(frame_time_secs.is_finite() && frame_time_secs >= 0.0) {
            return Err(DynamicsError::param(
                "frame_time_secs",
                format!("must be finite and >= 0, got {frame_time_secs}"),
            ));
        }
        let end = self.time_secs + frame_time_secs;
        while self.next_event < self.events.len() && self.events[self.next_event].time_secs <= end {
            let ev = self.events[self.next_event].clone();
            let t = ev.time_secs.max(self.time_secs);
            self.advance_to(t)?;
            self.apply(&ev.kind)?;
            self.next_event += 1;
        }
        self.advance_to(end)
    }

    /// Integrate to `t`, then turn every oscillator under a perturbation by its rate times
    /// the time the step overlapped the perturbation (operator splitting).
    fn advance_to(&mut self, t: f64) -> Result<(), DynamicsError> {
        let from = self.time_secs;
        self.stepper
            .advance(&self.net, self.integrator, &mut self.state, t - from)
            .map_err(|e| self.at_time(e))?;
        self.time_secs = t;
        if t <= from {
            // Nothing overlapped (several events at one time): no work per ramp, so a burst
            // of events costs time linear in its length.
            return Ok(());
        }
        for r in &self.ramps {
            let overlap = (t.min(r.end_secs) - from).max(0.0);
            if overlap > 0.0 {
                self.state[r.oscillator] =
                    rotate(self.state[r.oscillator], r.rate_rad_per_sec * overlap);
            }
        }
        self.ramps.retain(|r| r.end_secs > t);
        Ok(())
    }

    fn at_time(&self, e: DynamicsError) -> DynamicsError {
        match e {
            DynamicsError::NonFinite { .. } => DynamicsError::NonFinite {
                time_secs: self.time_secs,
            },
            other => other,
        }
    }

    fn apply(&mut self, kind: &EventKind) -> Result<(), DynamicsError> {
        match *kind {
            EventKind::Coupling(on) => self.net.set_coupling(on),
            EventKind::SetK(k) => self.net.set_k(k)?,
            EventKind::SetAlpha(a) => self.net.set_alpha(a)?,
            EventKind::PerturbPhase {
                oscillator,
                angle_rad,
                duration_secs,
            } => {
                if duration_secs > 0.0 {
                    let end_secs = self.time_secs + duration_secs;
                    let rate_rad_per_sec = angle_rad / duration_secs;
                    // Perturbations of one oscillator over the same span add up into one.
                    match self.ramps.last_mut() {
                        Some(r) if r.oscillator == oscillator && r.end_secs == end_secs => {
                            r.rate_rad_per_sec += rate_rad_per_sec;
                        }
                        _ => self.ramps.push(Ramp {
                            oscillator,
                            rate_rad_per_sec,
                            end_secs,
                        }),
                    }
                } else {
                    self.state[oscillator] = rotate(self.state[oscillator], angle_rad);
                }
            }
            EventKind::SetState { oscillator, state } => self.state[oscillator] = state,
            EventKind::SetOmega {
                oscillator,
                omega_rad_per_sec,
            } => match oscillator {
                Some(i) => self.net.set_omega(i, omega_rad_per_sec)?,
                None => self.net.set_omega_all(omega_rad_per_sec)?,
            },
        }
        Ok(())
    }

    /// A follower joins the running network ([`Network::add_member`]: where the graph couples
    /// it) with state `state`; the leaders' oscillators, and the events and perturbations
    /// pending for them, move up one index. Returns its index.
    pub fn add_member(
        &mut self,
        mu: f64,
        omega_rad_per_sec: f64,
        state: [f64; 2],
    ) -> Result<usize, DynamicsError> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(DynamicsError::param(
                "state",
                format!("must be finite, got {state:?}"),
            ));
        }
        let at = self.net.add_member(mu, omega_rad_per_sec)?;
        self.state.insert(at, state);
        self.stepper.resize(self.state.len());
        let shift = |i: &mut usize| {
            if *i >= at {
                *i += 1
            }
        };
        for e in &mut self.events[self.next_event..] {
            if let Some(i) = event_target(&mut e.kind) {
                shift(i);
            }
        }
        self.ramps.iter_mut().for_each(|r| shift(&mut r.oscillator));
        Ok(at)
    }

    /// Oscillator `i` leaves the running network ([`Network::remove_oscillator`]); its pending
    /// events and perturbations are dropped, those of the oscillators after it move down one.
    pub fn remove_oscillator(&mut self, i: usize) -> Result<(), DynamicsError> {
        self.net.remove_oscillator(i)?;
        self.state.remove(i);
        self.stepper.resize(self.state.len());
        let mut pending: Vec<Event> = self.events.drain(self.next_event..).collect();
        pending.retain_mut(|e| match event_target(&mut e.kind) {
            Some(j) if *j == i => false,
            Some(j) => {
                if *j > i {
                    *j -= 1;
                }
                true
            }
            None => true,
        });
        self.events.extend(pending);
        self.ramps.retain(|r| r.oscillator != i);
        self.ramps
            .iter_mut()
            .filter(|r| r.oscillator > i)
            .for_each(|r| r.oscillator -= 1);
        Ok(())
    }

    /// The current states.
    pub fn state(&self) -> &[[f64; 2]] {
        &self.state
    }

    /// Oscillator phases `atan2(y, x)` in `(-pi, pi]`, minus each one's desired offset.
    pub fn phases_into(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.state
                .iter()
                .zip(self.net.phase_offsets_rad())
                .map(|(s, p)| s[1].atan2(s[0]) - p),
        );
    }

    /// Split the integration between threads (with the `parallel` feature; otherwise
    /// ignored). The states are bit-identical either way.
    pub fn set_parallel(&mut self, on: bool) {
        self.stepper.set_parallel(on);
    }

    /// Seconds since the start.
    pub fn time_secs(&self) -> f64 {
        self.time_secs
    }

    /// The network (parameters as changed by events so far).
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// The network, mutable (for changes outside the timeline).
    pub fn network_mut(&mut self) -> &mut Network {
        &mut self.net
    }
}

/// The one oscillator an event acts on, if it acts on one.
fn event_target(kind: &mut EventKind) -> Option<&mut usize> {
    match kind {
        EventKind::PerturbPhase { oscillator, .. } | EventKind::SetState { oscillator, .. } => {
            Some(oscillator)
        }
        EventKind::SetOmega { oscillator, .. } => oscillator.as_mut(),
        _ => None,
    }
}

fn check_event_target(e: &Event, n: usize) -> Result<(), DynamicsError> {
    if let EventKind::PerturbPhase {
        angle_rad,
        duration_secs,
        ..
    } = e.kind
        && !(angle_rad.is_finite() && duration_secs.is_finite() && duration_secs >= 0.0)
    {
        return Err(DynamicsError::param(
            "perturbation",
            format!(
                "angle {angle_rad} and duration {duration_secs} s must be finite, the duration >= 0"
            ),
        ));
    }
    let idx = event_target(&mut e.kind.clone()).copied();
    if let Some(i) = idx
        && i >= n
    {
        return Err(DynamicsError::param(
            "oscillator",
            format!("{i} is out of range (the network has {n})"),
        ));
    }
    Ok(())
}
