//! What the page asks for when it builds a crowd: the JSON set-up (see the crate docs for the
//! fields), checked with errors naming the field.

use crate::WasmError;
use primo_dynamics::{DynamicsError, Graph};
use serde::Deserialize;

/// Most characters a page may build (a crowd of this size steps in a few milliseconds).
pub const MAX_CHARACTERS: usize = 20_000;
/// Most points a character's path may have.
pub const MAX_PATH_POINTS: usize = 10_000;

/// A crowd set-up, as the page sends it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// Models (ids from `load_model`); character `i` plays `models[i % len]`.
    pub models: Vec<usize>,
    /// `all`, `chain`, `ring` or `star`, or an edge list (`from to [weight]` lines, optional
    /// `directed`; indices below `n`).
    pub graph: String,
    /// Group members (the leader, if any, comes on top).
    pub n: usize,
    /// Group coupling gain.
    pub k: f64,
    /// A leader driving every member with this gain.
    #[serde(default)]
    pub leader_alpha: Option<f64>,
    /// Seed of the random initial phases.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Distance between neighbours, metres.
    #[serde(default = "default_spacing")]
    pub spacing_m: f64,
    /// `line` or `grid` (default: a line up to 12 characters, a grid above).
    #[serde(default)]
    pub formation: Option<String>,
    /// Per character (index order, the leader last; may be shorter than the crowd): what the
    /// viewer draws beside the body.
    #[serde(default)]
    pub characters: Vec<CharacterExtras>,
}

/// Per-character extras. A goal or a path sends the character there (the runtime's
/// [`primo_runtime::Navigation`]: through the path's points in turn, then to the goal); a
/// style is the mix of its model's styles it starts with when the model has several, a label
/// the viewer draws when it has one.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct CharacterExtras {
    /// A mix of the model's styles (`normal=0.7,exhausted=0.3` or `normal`), or with a model
    /// of one style a label shown over the character.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub style: Option<String>,
    /// A goal on the ground `[x, z]`, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<[f64; 2]>,
    /// A path on the ground, `[x, z]` points in metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 2]>>,
}

/// A navigation scenario, as the page sends it: `{"models": [0], "scenario": "circle",
/// "characters": 24, "k": 0, "seed": 1, "radius_m": 0.3}` (all but `models` and `scenario`
/// optional: the scenario's own count and gain, seed 1, the runtime's radius).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavSetup {
    /// Models (ids from `load_model`); character `i` plays `models[i % len]`.
    pub models: Vec<usize>,
    /// `circle`, `crossing` or `follow-path` ([`primo_runtime::scenario::navigation`]).
    pub scenario: String,
    /// Characters in all, the leader included.
    #[serde(default)]
    pub characters: Option<usize>,
    /// Group coupling gain instead of the scenario's.
    #[serde(default)]
    pub k: Option<f64>,
    /// Seed of the random initial phases.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// A character's avoidance radius, metres.
    #[serde(default)]
    pub radius_m: Option<f64>,
}

impl NavSetup {
    /// Parse and check a navigation set-up.
    pub fn parse(text: &str) -> Result<NavSetup, WasmError> {
        let s: NavSetup = serde_json::from_str(text).map_err(|e| bad("set-up", e.to_string()))?;
        if s.models.is_empty() {
            return Err(bad("models", "at least one model id is needed"));
        }
        if !primo_runtime::scenario::NAVIGATION.contains(&s.scenario.as_str()) {
            return Err(bad(
                "scenario",
                format!(
                    "expected circle, crossing or follow-path, got `{}`",
                    s.scenario.chars().take(40).collect::<String>()
                ),
            ));
        }
        if let Some(c) = s.characters
            && !(2..=MAX_CHARACTERS).contains(&c)
        {
            return Err(bad(
                "characters",
                format!("must be between 2 and {MAX_CHARACTERS}, got {c}"),
            ));
        }
        if let Some(k) = s.k
            && !(k.is_finite() && k >= 0.0)
        {
            return Err(bad("k", format!("must be a finite number >= 0, got {k}")));
        }
        if let Some(r) = s.radius_m
            && !(r.is_finite() && r > 0.0 && r <= 10.0)
        {
            return Err(bad(
                "radius_m",
                format!("must be between 0 and 10 m, got {r}"),
            ));
        }
        Ok(s)
    }
}

fn default_seed() -> u64 {
    1
}

fn default_spacing() -> f64 {
    1.2
}

fn bad(field: &str, message: impl Into<String>) -> WasmError {
    WasmError::Setup {
        field: field.to_string(),
        message: message.into(),
    }
}

impl Setup {
    /// Parse and check a set-up.
    pub fn parse(text: &str) -> Result<Setup, WasmError> {
        let s: Setup = serde_json::from_str(text).map_err(|e| bad("set-up", e.to_string()))?;
        s.check()?;
        Ok(s)
    }

    /// Characters in all (members and leader).
    pub fn characters(&self) -> usize {
        self.n + usize::from(self.leader_alpha.is_some())
    }

    /// The follower graph ([`Graph::from_spec`]: a kind of `n` members, or an edge list's
    /// text whose indices are below `n`).
    pub fn graph(&self) -> Result<Graph, WasmError> {
        Graph::from_spec(&self.graph, Some(self.n), 2, None).map_err(|e| match e {
            DynamicsError::InvalidParameter { name, message } => bad(name, message),
            other => bad("graph", other.to_string()),
        })
    }

    /// Whether characters stand in a grid.
    pub fn grid(&self) -> Result<bool, WasmError> {
        match self.formation.as_deref() {
            None => Ok(self.characters() > 12),
            Some("line") => Ok(false),
            Some("grid") => Ok(true),
            Some(other) => Err(bad(
                "formation",
                format!(
                    "expected line or grid, got `{}`",
                    other.chars().take(40).collect::<String>()
                ),
            )),
        }
    }

    fn check(&self) -> Result<(), WasmError> {
        if self.models.is_empty() {
            return Err(bad("models", "at least one model id is needed"));
        }
        if self.characters() > MAX_CHARACTERS {
            return Err(bad(
                "n",
                format!(
                    "{} characters; the page builds at most {MAX_CHARACTERS}",
                    self.characters()
                ),
            ));
        }
        // `n` at least 2, the kind or the edge list.
        self.graph()?;
        if !self.k.is_finite() || self.k < 0.0 {
            return Err(bad(
                "k",
                format!("must be a finite number >= 0, got {}", self.k),
            ));
        }
        if let Some(a) = self.leader_alpha
            && !(a.is_finite() && a >= 0.0)
        {
            return Err(bad(
                "leader_alpha",
                format!("must be a finite number >= 0, got {a}"),
            ));
        }
        if !(self.spacing_m.is_finite() && (0.0..=1000.0).contains(&self.spacing_m)) {
            return Err(bad(
                "spacing_m",
                format!("must be between 0 and 1000 m, got {}", self.spacing_m),
            ));
        }
        if self.characters.len() > self.characters() {
            return Err(bad(
                "characters",
                format!(
                    "{} entries for {} characters",
                    self.characters.len(),
                    self.characters()
                ),
            ));
        }
        for (i, c) in self.characters.iter().enumerate() {
            let finite = |p: &[f64; 2]| p.iter().all(|v| v.is_finite() && v.abs() <= 1e7);
            if c.goal.as_ref().is_some_and(|g| !finite(g)) {
                return Err(bad(
                    &format!("characters[{i}].goal"),
                    "must be finite metres (|x| <= 1e7)",
                ));
            }
            if let Some(p) = &c.path {
                if p.len() > MAX_PATH_POINTS {
                    return Err(bad(
                        &format!("characters[{i}].path"),
                        format!("{} points; at most {MAX_PATH_POINTS}", p.len()),
                    ));
                }
                if !p.iter().all(finite) {
                    return Err(bad(
                        &format!("characters[{i}].path"),
                        "points must be finite metres (|x| <= 1e7)",
                    ));
                }
            }
            if c.style.as_ref().is_some_and(|s| s.chars().count() > 256) {
                return Err(bad(
                    &format!("characters[{i}].style"),
                    "at most 256 characters",
                ));
            }
        }
        self.grid()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_minimal_setup_gets_defaults() {
        let s = Setup::parse(r#"{"models":[0],"graph":"all","n":5,"k":0.6}"#).unwrap();
        assert_eq!((s.seed, s.spacing_m, s.leader_alpha), (1, 1.2, None));
        assert_eq!(s.characters(), 5);
        assert!(!s.grid().unwrap());
    }

    #[test]
    fn the_graph_may_be_an_edge_list() {
        let s = Setup::parse(r#"{"models":[0],"graph":"0 1\n1 2\n","n":4,"k":1}"#).unwrap();
        assert_eq!(s.graph().unwrap().len(), 4);
        let e = Setup::parse(r#"{"models":[0],"graph":"0 1\n1 7\n","n":4,"k":1}"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("graph: line 2: edge 1 -> 7 is out of range"),
            "{e}"
        );
    }

    #[test]
    fn bad_fields_are_named() {
        for (text, field) in [
            (r#"{"models":[0],"graph":"all","n":1,"k":0.6}"#, "n"),
            (r#"{"models":[0],"graph":"tree","n":5,"k":0.6}"#, "graph"),
            (r#"{"models":[0],"graph":"ring","n":2,"k":0.6}"#, "n"),
            (r#"{"models":[0],"graph":"all","n":5,"k":-1}"#, "k"),
            (
                r#"{"models":[0],"graph":"all","n":5,"k":1,"leader_alpha":-2}"#,
                "leader_alpha",
            ),
            (r#"{"models":[],"graph":"all","n":5,"k":1}"#, "models"),
            (r#"{"models":[0],"graph":"all","n":99999,"k":1}"#, "n"),
            (
                r#"{"models":[0],"graph":"all","n":2,"k":1,"characters":[{"goal":[1e300,0]}]}"#,
                "characters[0].goal",
            ),
            (
                r#"{"models":[0],"graph":"all","n":2,"k":1,"characters":[{},{},{}]}"#,
                "characters",
            ),
            (
                r#"{"models":[0],"graph":"all","n":2,"k":1,"formation":"circle"}"#,
                "formation",
            ),
            (
                r#"{"models":[0],"graph":"all","n":2,"k":1,"speed":3}"#,
                "set-up",
            ),
        ] {
            let e = Setup::parse(text).unwrap_err().to_string();
            assert!(e.starts_with(&format!("{field}: ")), "{text}: {e}");
        }
    }
}
