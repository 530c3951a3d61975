//! A character set (format version 7): several behaviours of one skeleton in one file.
//!
//! Each behaviour is a named model of one of the kinds the other versions hold: a gait (one
//! style or several, versions 1-4; its standing pose is built from it, so every gait can stop
//! and stand), a move played once (version 5), or a gesture that enters, loops and leaves
//! (version 6). The set checks what makes them one character: names are unique, every model is
//! valid on its own (errors name `behaviours[i]` and the behaviour), and all share one skeleton
//! (joint names, parents and offsets, unit and up axis; a joint may be learned in another Euler
//! order by one behaviour than by another, since each writes its rotations in the skeleton's
//! own order).

use crate::file::{
    FORMAT_NAME, JointData, ModelError, ModelFile, MotionKind, SkeletonData, read_text,
};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use crate::file::FORMAT_VERSION_SET;
/// The most behaviours one set may hold.
pub const MAX_BEHAVIOURS: usize = 64;
/// The longest behaviour name, bytes.
pub const MAX_BEHAVIOUR_NAME: usize = 64;
/// The `kind` of a character set.
pub const SET_KIND: &str = "character_set";

/// One behaviour: its name and its model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Behaviour {
    /// Letters, digits, `_`, `-` and `.`, at most [`MAX_BEHAVIOUR_NAME`] bytes, unique in
    /// the set (`walk`, `wave`, `bow`).
    pub name: String,
    /// The model (format versions 1 to 6).
    pub model: ModelFile,
}

/// A character set: several behaviours of one skeleton.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CharacterSet {
    /// Always `"primo-model"`.
    pub format: String,
    /// Always [`FORMAT_VERSION_SET`].
    pub format_version: u32,
    /// Always [`SET_KIND`].
    pub kind: String,
    /// The program and version that wrote it.
    pub producer: String,
    /// The behaviours, in the order they were given (the first gait is the one a crowd walks
    /// by default).
    pub behaviours: Vec<Behaviour>,
}

fn invalid(field: impl Into<String>, message: impl Into<String>) -> ModelError {
    ModelError::Invalid {
        path: None,
        field: field.into(),
        message: message.into(),
    }
}

/// Whether two skeletons are one: names, parents, offsets (to a millionth of the longest
/// bone; an offset component under a position channel is not compared, the channel replaces
/// it), unit and up axis.
pub fn same_skeleton(a: &SkeletonData, b: &SkeletonData) -> Result<(), String> {
    if a.unit != b.unit || a.up_axis != b.up_axis {
        return Err(format!(
            "its unit and up axis are {} and {}, the first behaviour's {} and {}",
            b.unit, b.up_axis, a.unit, a.up_axis
        ));
    }
    if a.joints.len() != b.joints.len() {
        return Err(format!(
            "it has {} joints, the first behaviour {}",
            b.joints.len(),
            a.joints.len()
        ));
    }
    let scale = a
        .joints
        .iter()
        .flat_map(|j| j.offset)
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-9);
    for (ja, jb) in a.joints.iter().zip(&b.joints) {
        if ja.name != jb.name || ja.parent != jb.parent {
            return Err(format!(
                "joint `{}` (parent {:?}) where the first behaviour has `{}` (parent {:?})",
                jb.name, jb.parent, ja.name, ja.parent
            ));
        }
        // A position channel replaces its OFFSET component (rigs such as the Bandai Namco
        // one store the actor's start position in the pelvis's offset): not compared.
        let placed = |j: &JointData, axis: char| {
            j.channels
                .iter()
                .any(|c| c.len() == 9 && c.ends_with("position") && c.starts_with(axis))
        };
        let far = ja
            .offset
            .iter()
            .zip(&jb.offset)
            .zip(['X', 'Y', 'Z'])
            .any(|((x, y), axis)| {
                !placed(ja, axis) && !placed(jb, axis) && (x - y).abs() > 1e-6 * scale
            });
        if far {
            return Err(format!(
                "joint `{}` has offset {:?}, the first behaviour {:?}",
                jb.name, jb.offset, ja.offset
            ));
        }
    }
    Ok(())
}

impl CharacterSet {
    /// A set of these behaviours, validated.
    pub fn new(producer: &str, behaviours: Vec<Behaviour>) -> Result<CharacterSet, ModelError> {
        let set = CharacterSet {
            format: FORMAT_NAME.to_string(),
            format_version: FORMAT_VERSION_SET,
            kind: SET_KIND.to_string(),
            producer: producer.to_string(),
            behaviours,
        };
        set.validate()?;
        Ok(set)
    }

    /// Parse and validate a set's JSON. A single model's file is refused with an error that
    /// says so (read it with [`ModelFile::from_json`], or use [`Document::from_json`]).
    pub fn from_json(text: &str) -> Result<CharacterSet, ModelError> {
        match Document::from_json(text)? {
            Document::Set(s) => Ok(s),
            Document::Model(m) => Err(invalid(
                "format_version",
                format!(
                    "{} is one model (kind {}), not a character set (format_version {FORMAT_VERSION_SET})",
                    m.format_version,
                    m.kind.as_str()
                ),
            )),
        }
    }

    /// Read a set's file; errors name the file.
    pub fn read(path: impl AsRef<Path>) -> Result<CharacterSet, ModelError> {
        let path = path.as_ref();
        let text = read_text(path)?;
        CharacterSet::from_json(&text).map_err(|e| e.with_path(path))
    }

    /// Validate, then write atomically (temporary file, then rename).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        self.validate()?;
        crate::file::write_text(path.as_ref(), &self.to_json())
    }

    /// The JSON text (pretty, deterministic).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// The behaviour of this name.
    pub fn behaviour(&self, name: &str) -> Option<&Behaviour> {
        self.behaviours.iter().find(|b| b.name == name)
    }

    /// The behaviour of that name's model (`None`: the first gait), cloned; the error names
    /// the behaviours the set holds.
    pub fn pick(&self, behaviour: Option<&str>) -> Result<ModelFile, ModelError> {
        let names = || self.names().join(", ");
        match behaviour {
            Some(name) => self
                .behaviour(name)
                .map(|b| b.model.clone())
                .ok_or_else(|| {
                    invalid(
                        "behaviour",
                        format!("`{name}` is not in the set; it holds {}", names()),
                    )
                }),
            None => self
                .behaviours
                .iter()
                .find(|b| b.model.kind == MotionKind::Periodic)
                .map(|b| b.model.clone())
                .ok_or_else(|| {
                    invalid(
                        "behaviour",
                        format!(
                            "the set has no gait to play by default: name one of {}",
                            names()
                        ),
                    )
                }),
        }
    }

    /// The behaviours' names, in order.
    pub fn names(&self) -> Vec<&str> {
        self.behaviours.iter().map(|b| b.name.as_str()).collect()
    }

    /// The first periodic behaviour (the gait a crowd walks by default), if any.
    pub fn first_gait(&self) -> Option<&Behaviour> {
        self.behaviours.iter().find(|b| b.model.kind.is_periodic())
    }

    /// Check the set: its format, kind and version, 1 to [`MAX_BEHAVIOURS`] behaviours with
    /// unique well-formed names, each model valid, one skeleton.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.format != FORMAT_NAME {
            return Err(ModelError::Format {
                path: None,
                found: self.format.clone(),
            });
        }
        if self.format_version != FORMAT_VERSION_SET {
            return Err(invalid(
                "format_version",
                format!(
                    "a character set is format_version {FORMAT_VERSION_SET}, got {}",
                    self.format_version
                ),
            ));
        }
        if self.kind != SET_KIND {
            return Err(invalid(
                "kind",
                format!("must be \"{SET_KIND}\", got {:?}", self.kind),
            ));
        }
        let n = self.behaviours.len();
        if n == 0 || n > MAX_BEHAVIOURS {
            return Err(invalid(
                "behaviours",
                format!("has {n} behaviours; a set holds 1 to {MAX_BEHAVIOURS}"),
            ));
        }
        for (i, b) in self.behaviours.iter().enumerate() {
            let here = |f: &str| format!("behaviours[{i}] ({}).{f}", b.name);
            check_name(&b.name).map_err(|m| invalid(format!("behaviours[{i}].name"), m))?;
            if let Some(k) = self.behaviours[..i].iter().position(|o| o.name == b.name) {
                return Err(invalid(
                    format!("behaviours[{i}].name"),
                    format!("`{}` is also behaviours[{k}]'s name", b.name),
                ));
            }
            b.model.validate().map_err(|e| match e {
                ModelError::Invalid { field, message, .. } => {
                    invalid(here(&format!("model.{field}")), message)
                }
                other => invalid(here("model"), other.to_string()),
            })?;
            if i > 0 {
                same_skeleton(&self.behaviours[0].model.skeleton, &b.model.skeleton).map_err(
                    |m| {
                        invalid(
                            here("model.skeleton"),
                            format!(
                                "is not the first behaviour's ({}): {m}",
                                self.behaviours[0].name
                            ),
                        )
                    },
                )?;
            }
        }
        Ok(())
    }
}

/// A name a command line and an events file can carry: 1 to [`MAX_BEHAVIOUR_NAME`] bytes of
/// ASCII letters, digits, `_`, `-` and `.`.
pub fn check_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > MAX_BEHAVIOUR_NAME {
        return Err(format!(
            "`{name}` must have 1 to {MAX_BEHAVIOUR_NAME} characters"
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(format!(
            "`{name}` has {c:?}: a behaviour's name takes letters, digits, `_`, `-` and `.`"
        ));
    }
    Ok(())
}

/// What a model file holds: one model (versions 1-6) or a character set (version 7).
#[derive(Debug, Clone, PartialEq)]
pub enum Document {
    /// One model.
    Model(Box<ModelFile>),
    /// Several behaviours.
    Set(CharacterSet),
}

impl Document {
    /// Parse and validate either kind of file (the version decides).
    pub fn from_json(text: &str) -> Result<Document, ModelError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelError::Json {
                path: None,
                line: e.line(),
                column: e.column(),
                message: e.to_string(),
            })?;
        let is_set = value.get("format") == Some(&serde_json::Value::from(FORMAT_NAME))
            && value
                .get("format_version")
                .and_then(serde_json::Value::as_u64)
                == Some(u64::from(FORMAT_VERSION_SET));
        if !is_set {
            return ModelFile::from_json(text).map(|m| Document::Model(Box::new(m)));
        }
        let set: CharacterSet = serde_json::from_str(text).map_err(|e| ModelError::Json {
            path: None,
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        set.validate()?;
        Ok(Document::Set(set))
    }

    /// Read either kind of file; errors name the file.
    pub fn read(path: impl AsRef<Path>) -> Result<Document, ModelError> {
        let path = path.as_ref();
        let text = read_text(path)?;
        Document::from_json(&text).map_err(|e| e.with_path(path))
    }

    /// The model to play: a single model's file itself (`behaviour` must then be `None` or
    /// the model's own kind), or the set's behaviour of that name (`None`: its first gait).
    pub fn pick(self, behaviour: Option<&str>) -> Result<ModelFile, ModelError> {
        match (self, behaviour) {
            (Document::Model(m), None) => Ok(*m),
            (Document::Model(_), Some(name)) => Err(invalid(
                "behaviour",
                format!("`{name}`: this file is one model, not a character set (drop --behaviour)"),
            )),
            (Document::Set(s), behaviour) => s.pick(behaviour),
        }
    }
}
