//! Events on a timeline: coupling switches, gain changes, perturbations, frequency changes.
//!
//! Text format (one event a line, `#` comments, times in seconds, angles in radians unless
//! suffixed with `deg`):
//!
//! ```text
//! 0.0   coupling off
//! 5.0   coupling on
//! 6.0   k 0.2
//! 6.0   alpha 0.25
//! 8.0   perturb 4 1.5708        # rotate oscillator 4's state by 1.5708 rad over 0.5 s
//! 8.0   perturb 2 90deg over 0  # ... at once (a kick, as in the paper)
//! 8.0   perturb 3 -45deg over 1.5
//! 9.0   omega all 7.0           # rad/s; or `omega 3 7.0`
//! 9.5   state 1 0.5 -0.2        # set oscillator 1's (x, y)
//! ```

use crate::error::DynamicsError;

/// How long a `perturb` line's rotation is spread over unless it says `over SECS`: half a
/// second, so a character's joints move smoothly through the phase change.
pub const DEFAULT_PERTURBATION_SECS: f64 = 0.5;
/// The largest phase perturbation an events file may give, radians (larger values lose
/// the phase's precision: `1e300` rad is no angle at all).
pub const MAX_PERTURBATION_RAD: f64 = 1e6;

/// What happens.
#[derive(Debug, Clone, PartialEq)]
pub enum EventKind {
    /// Switch all coupling on or off.
    Coupling(bool),
    /// Set the group gain `k`.
    SetK(f64),
    /// Set every leader's `alpha`.
    SetAlpha(f64),
    /// Rotate one oscillator's state by an angle (a phase perturbation), at a constant rate
    /// over `duration_secs` from the event's time (0: at once). Spread over time, the phase
    /// moves continuously and so does every pose computed from it.
    PerturbPhase {
        /// The oscillator.
        oscillator: usize,
        /// The rotation, radians.
        angle_rad: f64,
        /// Over how long, seconds (>= 0).
        duration_secs: f64,
    },
    /// Set one oscillator's state.
    SetState {
        /// The oscillator.
        oscillator: usize,
        /// The new `(x, y)`.
        state: [f64; 2],
    },
    /// Change the eigenfrequency of one oscillator (`None`: all).
    SetOmega {
        /// The oscillator, or all.
        oscillator: Option<usize>,
        /// The new frequency, rad/s.
        omega_rad_per_sec: f64,
    },
}

/// An event at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// When, seconds from the start.
    pub time_secs: f64,
    /// What.
    pub kind: EventKind,
}

/// Parse an events file. `oscillators` is the network size, used to check indices.
pub fn parse_events(text: &str, oscillators: usize) -> Result<Vec<Event>, DynamicsError> {
    let mut events = Vec::new();
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let err = |message: String| DynamicsError::Syntax {
            path: None,
            line,
            message,
        };
        let body = raw.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let parts: Vec<&str> = body.split_whitespace().collect();
        let num = |s: &str, what: &str| -> Result<f64, DynamicsError> {
            let v: f64 = s
                .parse()
                .map_err(|_| err(format!("{what} `{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(format!("{what} must be finite, found `{s}`")));
            }
            Ok(v)
        };
        let angle = |s: &str| -> Result<f64, DynamicsError> {
            match s.strip_suffix("deg") {
                Some(d) => Ok(num(d, "angle")?.to_radians()),
                None => num(s, "angle"),
            }
        };
        let index = |s: &str| -> Result<usize, DynamicsError> {
            let i: usize = s
                .parse()
                .map_err(|_| err(format!("oscillator `{s}` is not a whole number")))?;
            if i >= oscillators {
                return Err(err(format!(
                    "oscillator {i} is out of range: the network has {oscillators} (0..{})",
                    oscillators.saturating_sub(1)
                )));
            }
            Ok(i)
        };
        let want = |n: usize, usage: &str| -> Result<(), DynamicsError> {
            if parts.len() != n {
                Err(err(format!("expected `{usage}`, found `{body}`")))
            } else {
                Ok(())
            }
        };
        if parts.len() < 2 {
            return Err(err(format!("expected `TIME ACTION ...`, found `{body}`")));
        }
        let time_secs = num(parts[0], "time")?;
        if time_secs < 0.0 {
            return Err(err(format!("time must be >= 0, found {time_secs}")));
        }
        let kind = match parts[1].to_ascii_lowercase().as_str() {
            "coupling" => {
                want(3, "TIME coupling on|off")?;
                match parts[2] {
                    "on" => EventKind::Coupling(true),
                    "off" => EventKind::Coupling(false),
                    other => return Err(err(format!("expected `on` or `off`, found `{other}`"))),
                }
            }
            "k" => {
                want(3, "TIME k VALUE")?;
                EventKind::SetK(num(parts[2], "k")?)
            }
            "alpha" => {
                want(3, "TIME alpha VALUE")?;
                let a = num(parts[2], "alpha")?;
                if a < 0.0 {
                    return Err(err(format!("alpha must be >= 0, found {a}")));
                }
                EventKind::SetAlpha(a)
            }
            "perturb" => {
                let usage = "TIME perturb OSCILLATOR ANGLE [over SECS]";
                let duration_secs = match parts.len() {
                    4 => DEFAULT_PERTURBATION_SECS,
                    6 if parts[4].eq_ignore_ascii_case("over") => {
                        let d = num(parts[5], "duration")?;
                        if d < 0.0 {
                            return Err(err(format!("duration must be >= 0, found {d}")));
                        }
                        d
                    }
                    _ => return Err(err(format!("expected `{usage}`, found `{body}`"))),
                };
                let angle_rad = angle(parts[3])?;
                if angle_rad.abs() > MAX_PERTURBATION_RAD {
                    return Err(err(format!(
                        "angle {angle_rad:e} rad is too large: a phase perturbation is at most {MAX_PERTURBATION_RAD:e} rad (a phase is only defined modulo 2 pi)"
                    )));
                }
                EventKind::PerturbPhase {
                    oscillator: index(parts[2])?,
                    angle_rad,
                    duration_secs,
                }
            }
            "state" => {
                want(5, "TIME state OSCILLATOR X Y")?;
                EventKind::SetState {
                    oscillator: index(parts[2])?,
                    state: [num(parts[3], "x")?, num(parts[4], "y")?],
                }
            }
            "omega" => {
                want(4, "TIME omega OSCILLATOR|all RAD_PER_SEC")?;
                let oscillator = if parts[2] == "all" {
                    None
                } else {
                    Some(index(parts[2])?)
                };
                EventKind::SetOmega {
                    oscillator,
                    omega_rad_per_sec: num(parts[3], "omega")?,
                }
            }
            other => {
                return Err(err(format!(
                    "unknown action `{other}`: expected coupling, k, alpha, perturb, state or omega"
                )));
            }
        };
        events.push(Event { time_secs, kind });
    }
    events.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_sorts() {
        let ev = parse_events(
            "# demo\n5 coupling on\n0 coupling off\n6 perturb 2 90deg\n7 omega all 6.0\n8 state 1 0.5 -0.5\n",
            3,
        )
        .unwrap();
        assert_eq!(ev.len(), 5);
        assert_eq!(ev[0].kind, EventKind::Coupling(false));
        match ev[2].kind {
            EventKind::PerturbPhase {
                oscillator,
                angle_rad,
                duration_secs,
            } => {
                assert_eq!(oscillator, 2);
                assert!((angle_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
                assert_eq!(duration_secs, DEFAULT_PERTURBATION_SECS);
            }
            _ => panic!(),
        }
    }

    #[test]
    fn errors_name_the_line() {
        for (text, line, needle) in [
            ("1 coupling on\n2 coupling maybe\n", 2, "`on` or `off`"),
            ("1 perturb 7 0.5\n", 1, "out of range"),
            ("x k 1\n", 1, "time `x`"),
            ("1 k nan\n", 1, "finite"),
            ("-1 k 1\n", 1, ">= 0"),
            ("\n\n1 jump 2\n", 3, "unknown action"),
            ("1 alpha -2\n", 1, ">= 0"),
            ("1 perturb 1\n", 1, "TIME perturb"),
        ] {
            match parse_events(text, 3) {
                Err(DynamicsError::Syntax {
                    line: l, message, ..
                }) => {
                    assert_eq!(l, line, "{text:?}");
                    assert!(message.contains(needle), "{text:?}: {message}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }
}
