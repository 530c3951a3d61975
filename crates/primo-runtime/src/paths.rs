//! The paths file: where every character starts, which way it faces and where it goes, as
//! JSON (what `primo simulate --paths FILE` reads).
//!
//! ```json
//! {
//!   "format": "primo-paths",
//!   "version": 1,
//!   "radius": 30,
//!   "characters": [
//!     { "start": [0, 0], "heading_deg": 90, "waypoints": [[500, 0], [800, 300]] },
//!     { "start": [0, 200], "heading_deg": 90, "waypoints": [[500, 200]], "speed": 110 },
//!     { "start": [-150, 0], "follow": { "leader": 0, "offset": [0, -150] } }
//!   ]
//! }
//! ```
//!
//! Lengths are in the model's unit (a CMU model: centimetres), on the ground plane `(x, z)`.
//! Per character:
//!
//! * `start` (required): the root's ground position `[x, z]`;
//! * `heading_deg`: the heading about +Y in degrees, 0 facing +Z, 90 facing +X (default:
//!   facing the first waypoint, or the leader's heading for a follower, else 0);
//! * `waypoints`: `[x, z]` points to walk through in turn, the last being the goal (default:
//!   none, walk straight on);
//! * `speed`: the preferred ground speed in units per second (default: the model's own; it
//!   must lie within 0.75 to 1.25 times that);
//! * `speed_scale`: the preferred speed as a multiple of the model's own instead (0.75 to
//!   1.25), so that one file fits models of any size and pace (not both with `speed`);
//! * `follow`: `{ "leader": INDEX, "offset": [right, forward] }` to walk in a slot of another
//!   character's frame instead of waypoints;
//! * `at_goal`: the name of a gesture or move of the character set simulated, played once the
//!   character stands at its goal (`"bow"`; [`crate::greeting::AtGoal`]).
//!
//! `format` and `version` are optional; given, they must be `primo-paths` and 1. `radius`
//! (optional) is every character's avoidance radius (`--radius` overrides it). Unknown keys,
//! missing or malformed fields and numbers out of range are refused naming the character
//! and the field.

use crate::error::RuntimeError;
use crate::navigation::{AgentPlan, Follow};
use serde_json::Value;

/// The `format` of a paths file.
pub const PATHS_FORMAT: &str = "primo-paths";
/// The version this runtime reads.
pub const PATHS_VERSION: u64 = 1;

/// A paths file, read.
#[derive(Debug, Clone, PartialEq)]
pub struct Paths {
    /// The avoidance radius, if the file gives one.
    pub radius: Option<f64>,
    /// Per character, the root's start on the ground.
    pub starts: Vec<[f64; 2]>,
    /// Per character, its start heading in radians.
    pub headings_rad: Vec<f64>,
    /// Per character, where it goes.
    pub plans: Vec<AgentPlan>,
    /// Per character, the gesture or move it plays once it stands at its goal (`at_goal`).
    pub at_goal: Vec<Option<String>>,
}

fn file_error(message: impl Into<String>) -> RuntimeError {
    RuntimeError::PathsFile(message.into())
}

fn field_error(index: usize, field: &str, message: impl Into<String>) -> RuntimeError {
    RuntimeError::Character {
        index,
        field: field.to_owned(),
        message: message.into(),
    }
}

/// What a non-finite number in the text (`NaN`, `Infinity`, `-Infinity`, or a literal too
/// large for an `f64` such as `1e999`) is read as, so that the field holding it can be named.
/// JSON has no such numbers, but Python's `json.dump` writes the first three by default.
const NON_FINITE: &str = "\u{0}primo-non-finite";

/// The text with every non-finite number outside strings replaced by the string
/// [`NON_FINITE`]; everything else is left byte for byte.
fn mark_non_finite(text: &str) -> std::borrow::Cow<'_, str> {
    let bytes = text.as_bytes();
    let mut out: Option<String> = None;
    let mut copied = 0;
    let mut i = 0;
    let mut in_string = false;
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            match b {
                b'\\' => i += 2,
                b'"' => {
                    in_string = false;
                    i += 1;
                }
                _ => i += 1,
            }
            continue;
        }
        if b == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        let starts_token =
            i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'.');
        if !starts_token || !(b == b'-' || b == b'N' || b == b'I' || b.is_ascii_digit()) {
            i += 1;
            continue;
        }
        let end = (i + 1..bytes.len())
            .find(|&j| {
                !(bytes[j].is_ascii_alphanumeric() || matches!(bytes[j], b'.' | b'+' | b'-'))
            })
            .unwrap_or(bytes.len());
        let token = &text[i..end];
        let non_finite = matches!(token, "NaN" | "Infinity" | "-Infinity" | "-NaN")
            || (token.bytes().any(|c| c.is_ascii_digit())
                && token.parse::<f64>().is_ok_and(|x| !x.is_finite()));
        if non_finite {
            let o = out.get_or_insert_with(String::new);
            o.push_str(&text[copied..i]);
            o.push('"');
            o.push_str(&NON_FINITE.replace('\u{0}', "\\u0000"));
            o.push('"');
            copied = end;
        }
        i = end;
    }
    match out {
        None => std::borrow::Cow::Borrowed(text),
        Some(mut o) => {
            o.push_str(&text[copied..]);
            std::borrow::Cow::Owned(o)
        }
    }
}

fn describe(v: &Value) -> &'static str {
    match v {
        Value::String(s) if s == NON_FINITE => "a number that is not finite (NaN or infinite)",
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A point `[x, z]`.
fn point(v: &Value) -> Result<[f64; 2], String> {
    match v.as_array().map(Vec::as_slice) {
        Some([x, z]) => match (x.as_f64(), z.as_f64()) {
            (Some(x), Some(z))
                if x.is_finite()
                    && z.is_finite()
                    && x.abs().max(z.abs()) <= crate::crowd::MAX_EXTENT =>
            {
                Ok([x, z])
            }
            (Some(x), Some(z)) if x.is_finite() && z.is_finite() => Err(format!(
                "[{x:e}, {z:e}] is beyond {:e} units from the origin, where a crowd may stand",
                crate::crowd::MAX_EXTENT
            )),
            _ => Err(format!(
                "expected two numbers [x, z], got [{}, {}]",
                describe(x),
                describe(z)
            )),
        },
        Some(other) => Err(format!(
            "expected two numbers [x, z], got {} values",
            other.len()
        )),
        None => Err(format!("expected [x, z], got {}", describe(v))),
    }
}

fn number(v: &Value) -> Result<f64, String> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("expected a number, got {}", describe(v)))
}

/// Read a paths file's text.
#[allow(clippy::too_many_lines)] // a parser: one arm per key of the file, read top to bottom
pub fn parse_paths(text: &str) -> Result<Paths, RuntimeError> {
    let root: Value =
        serde_json::from_str(&mark_non_finite(text)).map_err(|e| file_error(e.to_string()))?;
    let Value::Object(top) = &root else {
        return Err(file_error(format!(
            "expected an object with `characters`, got {}",
            describe(&root)
        )));
    };
    for key in top.keys() {
        if !["format", "version", "radius", "characters"].contains(&key.as_str()) {
            return Err(file_error(format!(
                "unknown key `{key}` (expected format, version, radius, characters)"
            )));
        }
    }
    if let Some(f) = top.get("format")
        && f.as_str() != Some(PATHS_FORMAT)
    {
        return Err(file_error(format!(
            "format is {f}, expected \"{PATHS_FORMAT}\""
        )));
    }
    if let Some(v) = top.get("version")
        && v.as_u64() != Some(PATHS_VERSION)
    {
        return Err(file_error(format!(
            "version {v} is not one this primo reads (it reads version {PATHS_VERSION})"
        )));
    }
    let radius = match top.get("radius") {
        None => None,
        Some(v) => {
            let r = number(v).map_err(|m| file_error(format!("radius: {m}")))?;
            if r <= 0.0 {
                return Err(file_error(format!("radius must be > 0, got {r}")));
            }
            Some(r)
        }
    };
    let list = match top.get("characters") {
        Some(Value::Array(list)) if !list.is_empty() => list,
        Some(Value::Array(_)) => return Err(file_error("`characters` is empty")),
        Some(other) => {
            return Err(file_error(format!(
                "`characters` must be an array, got {}",
                describe(other)
            )));
        }
        None => return Err(file_error("missing `characters`")),
    };
    let mut out = Paths {
        radius,
        starts: Vec::with_capacity(list.len()),
        headings_rad: Vec::with_capacity(list.len()),
        plans: Vec::with_capacity(list.len()),
        at_goal: Vec::with_capacity(list.len()),
    };
    let mut explicit_heading = Vec::with_capacity(list.len());
    for (i, c) in list.iter().enumerate() {
        let Value::Object(c) = c else {
            return Err(field_error(
                i,
                "entry",
                format!("expected an object, got {}", describe(c)),
            ));
        };
        for key in c.keys() {
            if ![
                "start",
                "heading_deg",
                "waypoints",
                "speed",
                "speed_scale",
                "follow",
                "at_goal",
            ]
            .contains(&key.as_str())
            {
                return Err(field_error(
                    i,
                    key,
                    "unknown key (expected start, heading_deg, waypoints, speed, speed_scale, follow, at_goal)",
                ));
            }
        }
        out.at_goal.push(match c.get("at_goal") {
            None | Some(Value::Null) => None,
            Some(Value::String(name)) if !name.is_empty() => Some(name.clone()),
            Some(v) => {
                return Err(field_error(
                    i,
                    "at_goal",
                    format!(
                        "expected the name of a gesture or move, got {}",
                        describe(v)
                    ),
                ));
            }
        });
        let start = point(
            c.get("start")
                .ok_or_else(|| field_error(i, "start", "missing"))?,
        )
        .map_err(|m| field_error(i, "start", m))?;
        let heading_deg = c
            .get("heading_deg")
            .map(number)
            .transpose()
            .map_err(|m| field_error(i, "heading_deg", m))?;
        let waypoints = match c.get("waypoints") {
            None => Vec::new(),
            Some(Value::Array(w)) => w
                .iter()
                .enumerate()
                .map(|(k, p)| point(p).map_err(|m| format!("waypoint {k}: {m}")))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|m| field_error(i, "waypoints", m))?,
            Some(other) => {
                return Err(field_error(
                    i,
                    "waypoints",
                    format!("expected an array of [x, z], got {}", describe(other)),
                ));
            }
        };
        let speed_per_sec = match c.get("speed") {
            None => None,
            Some(v) => {
                let s = number(v).map_err(|m| field_error(i, "speed", m))?;
                if s <= 0.0 {
                    return Err(field_error(i, "speed", format!("must be > 0, got {s}")));
                }
                Some(s)
            }
        };
        let speed_scale = match c.get("speed_scale") {
            None => None,
            Some(v) => {
                let s = number(v).map_err(|m| field_error(i, "speed_scale", m))?;
                if s <= 0.0 {
                    return Err(field_error(
                        i,
                        "speed_scale",
                        format!("must be > 0, got {s}"),
                    ));
                }
                if speed_per_sec.is_some() {
                    return Err(field_error(
                        i,
                        "speed_scale",
                        "give speed (units per second) or speed_scale (a multiple of the model's own), not both",
                    ));
                }
                Some(s)
            }
        };
        let follow = match c.get("follow") {
            None => None,
            Some(Value::Object(f)) => {
                if let Some(k) = f.keys().find(|k| *k != "leader" && *k != "offset") {
                    return Err(field_error(
                        i,
                        "follow",
                        format!("unknown key `{k}` (expected leader, offset)"),
                    ));
                }
                let leader = f
                    .get("leader")
                    .ok_or_else(|| field_error(i, "follow", "missing `leader`"))?;
                let leader = leader.as_u64().ok_or_else(|| {
                    field_error(
                        i,
                        "follow",
                        format!(
                            "`leader` must be a character index, got {}",
                            describe(leader)
                        ),
                    )
                })?;
                let offset = match f.get("offset") {
                    None => [0.0, 0.0],
                    Some(o) => {
                        point(o).map_err(|m| field_error(i, "follow", format!("offset: {m}")))?
                    }
                };
                if !waypoints.is_empty() {
                    return Err(field_error(
                        i,
                        "follow",
                        "a character follows a leader or walks waypoints, not both",
                    ));
                }
                Some(Follow {
                    leader: usize::try_from(leader).unwrap_or(usize::MAX),
                    offset,
                })
            }
            Some(other) => {
                return Err(field_error(
                    i,
                    "follow",
                    format!(
                        "expected {{\"leader\": INDEX, \"offset\": [right, forward]}}, got {}",
                        describe(other)
                    ),
                ));
            }
        };
        if let Some(f) = follow
            && f.leader >= list.len()
        {
            return Err(field_error(
                i,
                "follow",
                format!(
                    "leader {} does not exist (there are {} characters)",
                    f.leader,
                    list.len()
                ),
            ));
        }
        let heading = match (heading_deg, waypoints.first()) {
            (Some(h), _) => h.to_radians(),
            (None, Some(w)) if (w[0] - start[0]).hypot(w[1] - start[1]) > 0.0 => {
                (w[0] - start[0]).atan2(w[1] - start[1])
            }
            _ => 0.0,
        };
        explicit_heading.push(heading_deg.is_some() || !waypoints.is_empty());
        out.starts.push(start);
        out.headings_rad.push(heading);
        out.plans.push(AgentPlan {
            waypoints,
            speed_per_sec,
            speed_scale,
            follow,
        });
    }
    // A follower without a heading of its own faces its leader's way.
    for i in 0..out.plans.len() {
        if !explicit_heading[i]
            && let Some(f) = out.plans[i].follow
        {
            out.headings_rad[i] = out.headings_rad[f.leader];
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse_paths(text).unwrap_err().to_string()
    }

    #[test]
    fn a_file_reads_with_defaults() {
        let p = parse_paths(
            r#"{"format": "primo-paths", "version": 1, "radius": 30, "characters": [
                {"start": [0, 0], "waypoints": [[100, 0]]},
                {"start": [0, 100], "heading_deg": 180, "speed": 90},
                {"start": [-50, 0], "follow": {"leader": 0, "offset": [0, -50]}}]}"#,
        )
        .unwrap();
        assert_eq!(p.radius, Some(30.0));
        assert!((p.headings_rad[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((p.headings_rad[1] - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(p.headings_rad[2], p.headings_rad[0]);
        assert_eq!(p.plans[1].speed_per_sec, Some(90.0));
        assert_eq!(p.plans[2].follow.unwrap().leader, 0);
        let p = parse_paths(r#"{"characters": [{"start": [0, 0], "speed_scale": 1.1}]}"#).unwrap();
        assert_eq!(
            (p.plans[0].speed_scale, p.plans[0].speed_per_sec),
            (Some(1.1), None)
        );
        assert_eq!(p.at_goal, vec![None]);
        let p = parse_paths(
            r#"{"characters": [{"start": [0, 0], "at_goal": "bow"}, {"start": [1, 0], "at_goal": null}]}"#,
        )
        .unwrap();
        assert_eq!(p.at_goal, vec![Some("bow".to_string()), None]);
        for bad in [r#""at_goal": 3"#, r#""at_goal": """#] {
            let e = err(&format!(
                r#"{{"characters": [{{"start": [0, 0], {bad}}}]}}"#
            ));
            assert!(
                e.contains("character 0") && e.contains("at_goal"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn bad_files_name_the_character_and_the_field() {
        let e = err(r#"{"characters": [{"start": [0, 0]}, {"start": [1, 1], "speeed": 3}]}"#);
        assert!(e.contains("character 1") && e.contains("speeed"), "{e}");
        let e = err(r#"{"characters": [{"heading_deg": 3}]}"#);
        assert!(e.contains("character 0: start: missing"), "{e}");
        let e = err(r#"{"characters": [{"start": [0, NaN]}]}"#);
        assert!(
            e.contains("character 0: start") && e.contains("not finite"),
            "{e}"
        );
        let e = err(
            r#"{"characters": [{"start": [0, 0]}, {"start": [0, 2], "heading_deg": -Infinity}]}"#,
        );
        assert!(
            e.contains("character 1: heading_deg") && e.contains("not finite"),
            "{e}"
        );
        // Inside strings nothing is touched; a key called NaN is still an unknown key.
        let e = err(r#"{"characters": [{"start": [0, 0], "NaN": "Infinity 1e999"}]}"#);
        assert!(e.contains("character 0: NaN: unknown key"), "{e}");
        assert_eq!(
            mark_non_finite(r#"[1e5, -2.5E-3, "1e999"]"#),
            r#"[1e5, -2.5E-3, "1e999"]"#
        );
        let e = err(r#"{"characters": [{"start": [0, 0], "waypoints": [[1, 2], [3, null]]}]}"#);
        assert!(e.contains("character 0: waypoints: waypoint 1"), "{e}");
        let e = err(r#"{"characters": [{"start": [0, 0], "speed": 1e999}]}"#);
        assert!(
            e.contains("character 0: speed") && e.contains("not finite"),
            "{e}"
        );
        let e = err(r#"{"characters": [{"start": [0, 0], "speed": 90, "speed_scale": 1}]}"#);
        assert!(
            e.contains("character 0: speed_scale: give speed") && e.contains("not both"),
            "{e}"
        );
        let e = err(r#"{"characters": [{"start": [0, 0], "speed_scale": -1}]}"#);
        assert!(
            e.contains("character 0: speed_scale: must be > 0, got -1"),
            "{e}"
        );
        let e = err(r#"{"version": 2, "characters": [{"start": [0, 0]}]}"#);
        assert!(e.contains("version 2") && e.contains("version 1"), "{e}");
        let e = err(r#"{"characters": [{"start": [0, 0], "follow": {"leader": 4}}]}"#);
        assert!(e.contains("character 0: follow: leader 4"), "{e}");
        let e = err(r#"{"characters": []}"#);
        assert!(e.contains("empty"), "{e}");
    }
}
