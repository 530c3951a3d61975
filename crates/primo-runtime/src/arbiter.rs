//! Arbitration of behaviours as dynamics: which of a character's behaviours (walk, run, stand,
//! wave, bow, ...) it plays, and how much of each while it changes, as the state of a small
//! dynamical system driven by commands, so commands that flip fast never make it flicker.
//!
//! **State.** For `n` behaviours: the filtered command `c` (a point of the simplex), the
//! active behaviour `a`, and the behaviour weights `w` with their rates `v` (each in `R^n`).
//! The command `u(t)` is one behaviour's index, `e_u` its unit vector.
//!
//! ```text
//! dc/dt = lambda (e_u - c)                                  (command filter)
//! a -> b  when  c_b - c_a >= m,  no transition in progress,  T_min since the last start
//! dw/dt = v,   dv/dt = -k^2 (w - e_a) - 2 k v               (weights, critically damped)
//! ```
//!
//! A transition *starts* when the selection switches `a`, and *completes* when every weight
//! is within [`COMPLETE`] of `e_a` (and every rate within `k` times that); no transition
//! starts while one is in progress, so every transition completes, and none starts within
//! `T_min` ([`ArbiterParams::min_interval_secs`]) of the last start. A caller may also hold
//! the selection while the behaviour playing cannot be left ([`Arbiter::step_holding`]: a
//! move played once plays whole).
//!
//! **Contraction.** Both continuous parts are linear and driven only by the command and the
//! active behaviour. The filter's Jacobian is `-lambda I`: any two filtered commands under
//! the same commands converge as `exp(-lambda t)` in the identity metric. Each weight is the
//! critically damped system of the heading dynamics (`crate::heading`): in the metric
//! `M = Theta^T Theta`, `Theta = [[k/2, 0], [k, 1]]` (`y1 = k dw / 2`, `y2 = dv + k dw`), two
//! weight states under the same active behaviour converge at least as `exp(-3 k t / 4)`;
//! `M`'s condition number in the dimensionless coordinates `(w, v / k)` (18.2 for every `k`)
//! bounds the transient growth of the Euclidean distance there ([`ArbiterBounds`]). The sum of the weights is 1 at
//! all times (it obeys the same equations with target 1 and starts there), and a weight
//! moving from rest to its target never overshoots (critical damping).
//!
//! **No flicker.** For two behaviours, the difference `d = c_b - c_a` obeys
//! `dd/dt = lambda (s - d)` with `s = +1` while `b` is commanded and `-1` while `a` is. Under
//! commands alternating with period `P` (half of it each), `d` settles on a periodic orbit
//! between `-D` and `D`, `D = tanh(lambda P / 4)`. A transition needs `d >= m`, so commands
//! alternating faster than `f* = lambda / (4 artanh m)` never start one once the filter has
//! forgotten its start (contraction: within a few `1 / lambda`; from rest on `a` it never
//! does, the peaks rising to `D` from below). A command held from rest on `a` starts its
//! transition after `ln(2 / (1 - m)) / lambda` ([`ArbiterBounds::latency_secs`]).
//! With more behaviours the commanded ones share the filter the same way and the others decay.
//!
//! **Integration.** Each frame is integrated exactly for the command and the active behaviour
//! it holds (`c <- e_u + (c - e_u) exp(-lambda dt)`; the critically damped step in closed
//! form), so any frame time is stable and the analysis above holds frame by frame.
//! Allocation-free after [`Arbiter::new`].

use crate::error::{RuntimeError, param};

/// A transition completes when every weight is within this of its target (and every weight
/// rate within `k` times this).
pub const COMPLETE: f64 = 1e-3;

/// `x` with `(1 + x) exp(-x) = COMPLETE`: a critically damped weight from rest reaches within
/// [`COMPLETE`] of its target after `x / k` seconds.
const COMPLETE_KT: f64 = 9.233_413_476_451_293;

/// The arbitration's parameters (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArbiterParams {
    /// `lambda`: the command filter's rate, 1/s.
    pub command_rate_per_sec: f64,
    /// `m`: how far (in filtered command, 0 to 1) another behaviour must lead the active one
    /// for a transition to start.
    pub margin: f64,
    /// How long a transition takes to complete from rest, seconds (sets `k`).
    pub blend_secs: f64,
    /// `T_min`: the least time between two transitions' starts, seconds.
    pub min_interval_secs: f64,
}

impl Default for ArbiterParams {
    /// `lambda` = 4/s, `m` = 0.3 (a held command starts its transition after 0.26 s;
    /// alternation faster than 3.2 Hz never does), transitions over 0.5 s, at most one start
    /// per 0.5 s.
    fn default() -> ArbiterParams {
        ArbiterParams {
            command_rate_per_sec: 4.0,
            margin: 0.3,
            blend_secs: 0.5,
            min_interval_secs: 0.5,
        }
    }
}

/// What the arbitration guarantees for a set of parameters (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArbiterBounds {
    /// The command filter's contraction rate (`lambda`), 1/s, identity metric.
    pub command_rate_per_sec: f64,
    /// The weights' contraction rate (`3 k / 4`), 1/s, in the metric `Theta^T Theta`.
    pub weight_rate_per_sec: f64,
    /// The condition number of that metric in the coordinates `(w, v / k)` (how much a
    /// Euclidean distance there can grow before it decays: at most its square root).
    pub metric_condition: f64,
    /// `f*`: commands alternating faster than this (Hz, full periods) never start a
    /// transition once the filter has settled.
    pub flicker_free_above_hz: f64,
    /// How long a command held from rest on another behaviour takes to start its transition.
    pub latency_secs: f64,
    /// `k`, rad/s.
    pub weight_freq_rad_per_sec: f64,
}

impl ArbiterParams {
    /// Check the parameters, naming the field: every one finite; `lambda` in (0, 1000],
    /// `m` in (0, 1), `blend_secs` in [0.01, 60], `min_interval_secs` in [0, 3600].
    pub fn validate(&self) -> Result<(), RuntimeError> {
        let checks = [
            (
                "command_rate_per_sec",
                self.command_rate_per_sec,
                self.command_rate_per_sec > 0.0 && self.command_rate_per_sec <= 1e3,
                "in (0, 1000]",
            ),
            (
                "margin",
                self.margin,
                self.margin > 0.0 && self.margin < 1.0,
                "in (0, 1)",
            ),
            (
                "blend_secs",
                self.blend_secs,
                (0.01..=60.0).contains(&self.blend_secs),
                "in [0.01, 60]",
            ),
            (
                "min_interval_secs",
                self.min_interval_secs,
                (0.0..=3600.0).contains(&self.min_interval_secs),
                "in [0, 3600]",
            ),
        ];
        for (name, v, ok, range) in checks {
            if !(v.is_finite() && ok) {
                return Err(param(name, format!("must be {range}, got {v}")));
            }
        }
        Ok(())
    }

    /// `k`, rad/s: a transition from rest completes in `blend_secs`.
    pub fn weight_freq_rad_per_sec(&self) -> f64 {
        COMPLETE_KT / self.blend_secs
    }

    /// The guarantees (module docs); the parameters checked first.
    pub fn bounds(&self) -> Result<ArbiterBounds, RuntimeError> {
        self.validate()?;
        let k = self.weight_freq_rad_per_sec();
        let lambda = self.command_rate_per_sec;
        Ok(ArbiterBounds {
            command_rate_per_sec: lambda,
            weight_rate_per_sec: 0.75 * k,
            metric_condition: metric_condition(),
            flicker_free_above_hz: lambda / (4.0 * self.margin.atanh()),
            latency_secs: (2.0 / (1.0 - self.margin)).ln() / lambda,
            weight_freq_rad_per_sec: k,
        })
    }
}

/// The condition number of the weights' metric in the dimensionless coordinates
/// `(w, v / k)`: `M = Theta^T Theta`, `Theta = [[1/2, 0], [1, 1]]` (the module's `Theta`
/// divided by `k`, with `v` measured in units of `k`), the ratio of its eigenvalues; the
/// same for every `k`.
fn metric_condition() -> f64 {
    // M = [[1/4 + 1, 1], [1, 1]].
    let (m11, m12, m22) = (1.25f64, 1.0f64, 1.0f64);
    let tr = m11 + m22;
    let det = m11 * m22 - m12 * m12;
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    (0.5 * tr + disc) / (0.5 * tr - disc)
}

/// The distance of two weight states `(w, v)` of one behaviour in the metric of
/// [`ArbiterBounds::metric_condition`] for `k` (`y1 = dw / 2`, `y2 = dw + dv / k`): what
/// [`ArbiterBounds::weight_rate_per_sec`] says decays.
pub fn weight_metric_distance(k: f64, a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dw, dv) = (a.0 - b.0, a.1 - b.1);
    let y1 = 0.5 * dw;
    let y2 = dw + dv / k;
    (y1 * y1 + y2 * y2).sqrt()
}

/// What a frame of [`Arbiter::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArbiterEvent {
    /// A transition started from one behaviour to another.
    Started {
        /// The behaviour that was active.
        from: usize,
        /// The behaviour that is now.
        to: usize,
    },
    /// The transition to this behaviour completed.
    Completed {
        /// The behaviour now fully played.
        to: usize,
    },
}

/// One character's arbitration (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Arbiter {
    params: ArbiterParams,
    k: f64,
    command: Vec<f64>,
    weights: Vec<f64>,
    rates: Vec<f64>,
    active: usize,
    in_transition: bool,
    since_start_secs: f64,
}

impl Arbiter {
    /// An arbiter of `behaviours` behaviours (1 to 64) at rest on `start`: its command,
    /// weights and selection all on it.
    pub fn new(
        params: ArbiterParams,
        behaviours: usize,
        start: usize,
    ) -> Result<Arbiter, RuntimeError> {
        params.validate()?;
        if !(1..=64).contains(&behaviours) {
            return Err(param(
                "behaviours",
                format!("must be 1 to 64, got {behaviours}"),
            ));
        }
        if start >= behaviours {
            return Err(param(
                "start",
                format!("is behaviour {start}; there are {behaviours}"),
            ));
        }
        let mut unit = vec![0.0; behaviours];
        unit[start] = 1.0;
        Ok(Arbiter {
            params,
            k: params.weight_freq_rad_per_sec(),
            command: unit.clone(),
            weights: unit,
            rates: vec![0.0; behaviours],
            active: start,
            in_transition: false,
            since_start_secs: f64::INFINITY,
        })
    }

    /// The behaviour selected (the target of the weights).
    pub fn active(&self) -> usize {
        self.active
    }

    /// Whether a transition is in progress.
    pub fn in_transition(&self) -> bool {
        self.in_transition
    }

    /// Each behaviour's weight (they sum to 1).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Each weight's rate, 1/s.
    pub fn weight_rates(&self) -> &[f64] {
        &self.rates
    }

    /// The filtered command (a point of the simplex).
    pub fn filtered_command(&self) -> &[f64] {
        &self.command
    }

    /// The parameters.
    pub fn params(&self) -> &ArbiterParams {
        &self.params
    }

    /// One frame of `frame_time_secs` (finite, > 0) with `command` (a behaviour's index)
    /// held: the filter, the selection, the weights (module docs). Returns what started or
    /// completed this frame. An error names `command` or `frame_time_secs` and leaves the
    /// state as it was.
    pub fn step(
        &mut self,
        command: usize,
        frame_time_secs: f64,
    ) -> Result<Option<ArbiterEvent>, RuntimeError> {
        self.step_holding(command, frame_time_secs, false)
    }

    /// [`Arbiter::step`], with the selection held when `hold` (the behaviour playing cannot
    /// be left this frame: a move played once, a gesture's entry or exit): the command is
    /// filtered and the weights move as always, but no transition starts.
    pub fn step_holding(
        &mut self,
        command: usize,
        frame_time_secs: f64,
        hold: bool,
    ) -> Result<Option<ArbiterEvent>, RuntimeError> {
        let n = self.command.len();
        if command >= n {
            return Err(param(
                "command",
                format!("is behaviour {command}; there are {n}"),
            ));
        }
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
            return Err(param(
                "frame_time_secs",
                format!("must be finite and > 0, got {frame_time_secs}"),
            ));
        }
        let dt = frame_time_secs;
        // The filter, exactly for a command held over the frame.
        let keep = (-self.params.command_rate_per_sec * dt).exp();
        for (i, c) in self.command.iter_mut().enumerate() {
            let target = if i == command { 1.0 } else { 0.0 };
            *c = target + (*c - target) * keep;
        }
        self.since_start_secs += dt;
        // The selection: only between transitions, and not within `T_min` of the last start.
        let mut event = None;
        if !hold && !self.in_transition && self.since_start_secs >= self.params.min_interval_secs {
            let (best, lead) = self.command.iter().enumerate().fold(
                (self.active, f64::NEG_INFINITY),
                |acc, (i, &c)| {
                    if c > acc.1 { (i, c) } else { acc }
                },
            );
            if best != self.active && lead - self.command[self.active] >= self.params.margin {
                event = Some(ArbiterEvent::Started {
                    from: self.active,
                    to: best,
                });
                self.active = best;
                self.in_transition = true;
                self.since_start_secs = 0.0;
            }
        }
        // The weights: the critically damped step in closed form, towards `e_a`.
        let k = self.k;
        let decay = (-k * dt).exp();
        for (i, (w, v)) in self.weights.iter_mut().zip(&mut self.rates).enumerate() {
            let target = if i == self.active { 1.0 } else { 0.0 };
            let z0 = *w - target;
            let b = *v + k * z0;
            *w = target + (z0 + b * dt) * decay;
            *v = (*v - k * b * dt) * decay;
        }
        if self.in_transition && event.is_none() {
            let done = self
                .weights
                .iter()
                .zip(&self.rates)
                .enumerate()
                .all(|(i, (w, v))| {
                    let target = if i == self.active { 1.0 } else { 0.0 };
                    (w - target).abs() <= COMPLETE && v.abs() <= k * COMPLETE
                });
            if done {
                self.in_transition = false;
                event = Some(ArbiterEvent::Completed { to: self.active });
            }
        }
        Ok(event)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FPS: f64 = 60.0;

    /// Run `arbiter` over `secs` at 60 fps with the command `command_at(t)`; the events with
    /// their times.
    fn run(
        arbiter: &mut Arbiter,
        secs: f64,
        command_at: impl Fn(f64) -> usize,
    ) -> Vec<(f64, ArbiterEvent)> {
        let mut events = Vec::new();
        for f in 0..(secs * FPS).round() as usize {
            let t = f as f64 / FPS;
            if let Some(e) = arbiter.step(command_at(t), 1.0 / FPS).unwrap() {
                events.push((t, e));
            }
            let sum: f64 = arbiter.weights().iter().sum();
            assert!((sum - 1.0).abs() < 1e-9, "weights sum to {sum} at {t}");
            assert!(
                arbiter
                    .weights()
                    .iter()
                    .all(|w| (-1e-9..=1.0 + 1e-9).contains(w)),
                "{:?} at {t}",
                arbiter.weights()
            );
        }
        events
    }

    fn starts(events: &[(f64, ArbiterEvent)]) -> Vec<f64> {
        events
            .iter()
            .filter(|(_, e)| matches!(e, ArbiterEvent::Started { .. }))
            .map(|(t, _)| *t)
            .collect()
    }

    /// Every start is followed by its completion before the next start, and at most one
    /// starts in any 0.5 s.
    fn assert_orderly(events: &[(f64, ArbiterEvent)], what: &str) {
        let mut open: Option<usize> = None;
        for (t, e) in events {
            match *e {
                ArbiterEvent::Started { to, .. } => {
                    assert!(open.is_none(), "{what}: a start at {t} while one is open");
                    open = Some(to);
                }
                ArbiterEvent::Completed { to } => {
                    assert_eq!(open, Some(to), "{what}: completion at {t}");
                    open = None;
                }
            }
        }
        for pair in starts(events).windows(2) {
            assert!(
                pair[1] - pair[0] >= 0.5 - 1e-9,
                "{what}: starts at {pair:?}"
            );
        }
    }

    #[test]
    fn impossible_parameters_are_refused_naming_the_field() {
        let good = ArbiterParams::default();
        for (field, bad) in [
            (
                "command_rate_per_sec",
                ArbiterParams {
                    command_rate_per_sec: 0.0,
                    ..good
                },
            ),
            (
                "command_rate_per_sec",
                ArbiterParams {
                    command_rate_per_sec: f64::NAN,
                    ..good
                },
            ),
            (
                "margin",
                ArbiterParams {
                    margin: 1.0,
                    ..good
                },
            ),
            (
                "margin",
                ArbiterParams {
                    margin: -0.1,
                    ..good
                },
            ),
            (
                "blend_secs",
                ArbiterParams {
                    blend_secs: 0.0,
                    ..good
                },
            ),
            (
                "min_interval_secs",
                ArbiterParams {
                    min_interval_secs: f64::INFINITY,
                    ..good
                },
            ),
        ] {
            let e = Arbiter::new(bad, 2, 0).unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
            assert!(bad.bounds().is_err(), "{field}");
        }
        for (n, start, field) in [(0, 0, "behaviours"), (65, 0, "behaviours"), (2, 2, "start")] {
            let e = Arbiter::new(good, n, start).unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        let mut a = Arbiter::new(good, 2, 0).unwrap();
        let before = a.clone();
        for (command, ft, field) in [
            (2, 0.01, "command"),
            (1, 0.0, "frame_time_secs"),
            (1, f64::NAN, "frame_time_secs"),
        ] {
            let e = a.step(command, ft).unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        assert_eq!(a, before, "a refused step changed the state");
    }

    #[test]
    fn commands_flipping_at_10_hz_never_make_a_character_flicker() {
        // Two behaviours, then three in turn, then a seeded random command every 0.05 s.
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut random: Vec<usize> = Vec::new();
        for _ in 0..100 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            random.push((rng % 3) as usize);
        }
        type Commands = Box<dyn Fn(f64) -> usize>;
        let cases: [(&str, Commands); 3] = [
            ("walk/wave", Box::new(|t| ((t * 20.0) as usize) % 2)),
            ("walk/wave/bow", Box::new(|t| ((t * 20.0) as usize) % 3)),
            (
                "random",
                Box::new(move |t| random[((t * 20.0) as usize).min(99)]),
            ),
        ];
        for (what, command) in cases {
            let mut a = Arbiter::new(ArbiterParams::default(), 3, 0).unwrap();
            let events = run(&mut a, 5.0, command);
            assert_orderly(&events, what);
            eprintln!(
                "{what}: {} transitions started in 5 s",
                starts(&events).len()
            );
            // Then the last command held: every transition completes.
            let events = run(&mut a, 3.0, |_| 1);
            assert!(!a.in_transition(), "{what}: {events:?}");
            assert_eq!(a.active(), 1, "{what}");
        }
    }

    #[test]
    fn the_flicker_bound_separates_ignored_from_followed_alternation() {
        let p = ArbiterParams::default();
        let b = p.bounds().unwrap();
        // Faster than f*: no transition at all over 10 s (the filter starts at rest on 0).
        let fast = 1.2 * b.flicker_free_above_hz;
        let mut a = Arbiter::new(p, 2, 0).unwrap();
        let events = run(&mut a, 10.0, |t| ((2.0 * fast * t) as usize) % 2);
        assert!(starts(&events).is_empty(), "{fast} Hz: {events:?}");
        // A little slower than f*: the peaks pass the margin and the character follows (the
        // bound is tight).
        let near = 0.8 * b.flicker_free_above_hz;
        let mut a = Arbiter::new(p, 2, 0).unwrap();
        let events = run(&mut a, 10.0, |t| ((2.0 * near * t) as usize) % 2);
        assert_orderly(&events, "0.8 f*");
        assert!(!starts(&events).is_empty(), "{near} Hz: no transition");
        // Well below: the character follows, one orderly transition per half period.
        let slow = 0.5;
        let mut a = Arbiter::new(p, 2, 0).unwrap();
        let events = run(&mut a, 10.0, |t| ((2.0 * slow * t) as usize) % 2);
        assert_orderly(&events, "0.5 Hz");
        assert!(starts(&events).len() >= 9, "{events:?}");
    }

    #[test]
    fn a_held_command_starts_after_the_latency_and_completes_in_the_blend() {
        let p = ArbiterParams::default();
        let b = p.bounds().unwrap();
        let mut a = Arbiter::new(p, 4, 2).unwrap();
        let events = run(&mut a, 2.0, |_| 3);
        let started = starts(&events);
        assert_eq!(started.len(), 1, "{events:?}");
        // The step that starts it is the first whose filter passes the margin.
        assert!(
            (started[0] + 1.0 / FPS - b.latency_secs).abs() <= 1.0 / FPS,
            "started at {} against {}",
            started[0],
            b.latency_secs
        );
        let done = events
            .iter()
            .find(|(_, e)| *e == ArbiterEvent::Completed { to: 3 })
            .map(|(t, _)| *t)
            .unwrap();
        let took = done - started[0];
        assert!(
            (took - p.blend_secs).abs() <= 2.0 / FPS,
            "took {took} s against {}",
            p.blend_secs
        );
    }

    #[test]
    fn weights_contract_at_the_stated_rate() {
        let p = ArbiterParams::default();
        let b = p.bounds().unwrap();
        // Two characters on the same behaviour from different weight states.
        let mut x = Arbiter::new(p, 2, 0).unwrap();
        let mut y = Arbiter::new(p, 2, 0).unwrap();
        y.weights = vec![0.4, 0.6];
        y.rates = vec![3.0, -3.0];
        let k = b.weight_freq_rad_per_sec;
        let d0 = weight_metric_distance(k, (x.weights[0], x.rates[0]), (y.weights[0], y.rates[0]));
        let mut worst_rate = f64::INFINITY;
        for f in 1..=30 {
            x.step(0, 1.0 / FPS).unwrap();
            y.step(0, 1.0 / FPS).unwrap();
            let t = f as f64 / FPS;
            let d =
                weight_metric_distance(k, (x.weights[0], x.rates[0]), (y.weights[0], y.rates[0]));
            assert!(
                d <= d0 * (-b.weight_rate_per_sec * t).exp() * (1.0 + 1e-9),
                "at {t}: {d} against {d0} exp(-{} t)",
                b.weight_rate_per_sec
            );
            worst_rate = worst_rate.min(-(d / d0).ln() / t);
        }
        assert!(worst_rate >= b.weight_rate_per_sec, "{worst_rate}");
        // The command filters of two characters converge at lambda exactly.
        let mut u = Arbiter::new(p, 3, 0).unwrap();
        let mut w = Arbiter::new(p, 3, 2).unwrap();
        for _ in 0..6 {
            u.step(1, 1.0 / FPS).unwrap();
            w.step(1, 1.0 / FPS).unwrap();
        }
        let gap = |a: &Arbiter, b: &Arbiter| {
            a.filtered_command()
                .iter()
                .zip(b.filtered_command())
                .map(|(p, q)| (p - q).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let expected = 2f64.sqrt() * (-b.command_rate_per_sec * 0.1).exp();
        assert!((gap(&u, &w) - expected).abs() < 1e-12, "{}", gap(&u, &w));
        assert!(b.metric_condition > 1.0 && b.metric_condition.is_finite());
    }
}
