//! The saved form: `format: "primo-model"`, `format_version: 1`.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field of every primo model file.
pub const FORMAT_NAME: &str = "primo-model";
/// The format version this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Errors loading, validating or saving a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The text is not valid JSON, or a field has the wrong type.
    #[error("{}line {line}, column {column}: {message}", prefix(.path))]
    Json {
        /// The file, when known.
        path: Option<String>,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde's description (names the field).
        message: String,
    },
    /// Not a primo model file.
    #[error("{}not a primo model: `format` is {found:?}, expected \"{FORMAT_NAME}\"", prefix(.path))]
    Format {
        /// The file, when known.
        path: Option<String>,
        /// What the file says.
        found: String,
    },
    /// A format version this build does not read.
    #[error("{}unsupported format_version {found}: this primo reads format_version {supported}", prefix(.path))]
    Version {
        /// The file, when known.
        path: Option<String>,
        /// The file's version.
        found: String,
        /// The version this build reads.
        supported: u32,
    },
    /// A field has an impossible value.
    #[error("{}invalid {field}: {message}", prefix(.path))]
    Invalid {
        /// The file, when known.
        path: Option<String>,
        /// The field path, e.g. `channels[3].weights[1]`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
}

fn prefix(path: &Option<String>) -> String {
    path.as_ref().map(|p| format!("{p}: ")).unwrap_or_default()
}

impl ModelError {
    fn with_path(self, p: &str) -> Self {
        let path = Some(p.to_string());
        match self {
            ModelError::Json {
                line,
                column,
                message,
                ..
            } => ModelError::Json {
                path,
                line,
                column,
                message,
            },
            ModelError::Format { found, .. } => ModelError::Format { path, found },
            ModelError::Version {
                found, supported, ..
            } => ModelError::Version {
                path,
                found,
                supported,
            },
            ModelError::Invalid { field, message, .. } => ModelError::Invalid {
                path,
                field,
                message,
            },
            other => other,
        }
    }
}

/// Where the model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipInfo {
    /// The source clip's file name.
    pub name: String,
    /// Start of the training span in the clip, seconds.
    pub start_secs: f64,
    /// End of the training span, seconds.
    pub end_secs: f64,
    /// Whole cycles in the span.
    pub cycles: usize,
    /// Whether a converter's T-pose first frame was dropped.
    pub dropped_tpose_frame: bool,
}

/// One joint of the skeleton.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointData {
    /// Name.
    pub name: String,
    /// Parent index (`null` for the root); parents precede children.
    pub parent: Option<usize>,
    /// Offset from the parent, in `unit`.
    pub offset: [f64; 3],
    /// BVH channel names in order (`Xposition` ... `Zrotation`).
    pub channels: Vec<String>,
    /// End Site offsets.
    pub end_sites: Vec<[f64; 3]>,
}

/// The skeleton the primitive drives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkeletonData {
    /// Always `"y"`: training converts Z-up clips.
    pub up_axis: String,
    /// Length unit of offsets and positions (`"cm"`, `"m"`, `"in"`).
    pub unit: String,
    /// Joints in BVH order.
    pub joints: Vec<JointData>,
}

/// One rotation channel: its mean and mixture weights and delays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelData {
    /// Joint index.
    pub joint: usize,
    /// Channel name (`Xrotation`, `Yrotation` or `Zrotation`).
    pub channel: String,
    /// Mean angle `m_i`, radians.
    pub mean_rad: f64,
    /// Weights `w_ij`, one per source (all zero for channels that do not move).
    pub weights: Vec<f64>,
    /// Delays `tau_ij`, seconds, one per source.
    pub delays_secs: Vec<f64>,
}

/// One source's Gaussian-kernel SVR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceSvr {
    /// `eps` of the kernel `exp(-|z - v|^2 / eps)`.
    pub kernel_eps: f64,
    /// Bias `b`.
    pub bias: f64,
    /// Support vectors `v_k` (oscillator states).
    pub support_vectors: Vec<[f64; 2]>,
    /// Coefficients `c_k`.
    pub coefficients: Vec<f64>,
}

/// Root motion learned from the pelvis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RootMotion {
    /// The joint that carries the body's translation.
    pub pelvis_joint: usize,
    /// Mean ground speed over the span, `unit` per second.
    pub forward_speed_per_sec: f64,
    /// Mean pelvis height, `unit`.
    pub height_mean: f64,
    /// Pelvis height minus its mean over one cycle, sampled evenly in phase.
    pub bob: Vec<f64>,
    /// How much the heading turns per cycle, radians about +Y (counter-clockwise seen from
    /// above); 0 for a straight walk. The pelvis channels hold the motion without it, and the
    /// primitive travels along +Z. Missing in files written before it existed (0).
    #[serde(default)]
    pub heading_rate_rad_per_cycle: f64,
}

/// A foot and when it is on the ground.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FootData {
    /// Joint index.
    pub joint: usize,
    /// `"left"` or `"right"`.
    pub side: String,
    /// Contact intervals as `[start, end]` phases in cycles, `0 <= start < 1`, `end` may exceed
    /// 1 for an interval that wraps.
    pub contact: Vec<[f64; 2]>,
}

/// Training metrics (fractions and degrees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Metrics {
    /// VAF of the anechoic fit against every cycle of the span.
    pub vaf_sources: f64,
    /// VAF of the joint angles re-synthesised through the SVRs from a clean limit cycle.
    pub vaf_primitive: f64,
    /// RMS joint-angle error of the primitive against every cycle, degrees.
    pub rms_error_deg: f64,
    /// Total support vectors.
    pub support_vectors: usize,
}

/// A model file (format version 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Always `"primo-model"`.
    pub format: String,
    /// Always 1 for this version.
    pub format_version: u32,
    /// The program and version that wrote it.
    pub producer: String,
    /// Where it came from.
    pub clip: ClipInfo,
    /// The skeleton.
    pub skeleton: SkeletonData,
    /// Seconds per cycle.
    pub period_secs: f64,
    /// `2 pi / period_secs`.
    pub omega_rad_per_sec: f64,
    /// Every rotation channel of the skeleton.
    pub channels: Vec<ChannelData>,
    /// One SVR per source.
    pub sources: Vec<SourceSvr>,
    /// Root motion.
    pub root_motion: RootMotion,
    /// The feet.
    pub feet: Vec<FootData>,
    /// Training metrics.
    pub metrics: Metrics,
}

fn invalid(field: impl Into<String>, message: impl Into<String>) -> ModelError {
    ModelError::Invalid {
        path: None,
        field: field.into(),
        message: message.into(),
    }
}

fn finite(field: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite, got {v}")))
    }
}

impl ModelFile {
    /// Parse and validate model JSON.
    pub fn from_json(text: &str) -> Result<ModelFile, ModelError> {
        let json_err = |e: serde_json::Error| ModelError::Json {
            path: None,
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        };
        // Check the format and version first, so an unknown version is reported as such and
        // not as a field mismatch.
        let value: serde_json::Value = serde_json::from_str(text).map_err(json_err)?;
        match value.get("format") {
            Some(serde_json::Value::String(f)) if f == FORMAT_NAME => {}
            other => {
                return Err(ModelError::Format {
                    path: None,
                    found: other
                        .map(|v| v.to_string())
                        .unwrap_or_else(|| "missing".into()),
                });
            }
        }
        match value.get("format_version") {
            Some(serde_json::Value::Number(n)) if n.as_u64() == Some(FORMAT_VERSION as u64) => {}
            other => {
                return Err(ModelError::Version {
                    path: None,
                    found: other
                        .map(|v| v.to_string())
                        .unwrap_or_else(|| "missing".into()),
                    supported: FORMAT_VERSION,
                });
            }
        }
        let model: ModelFile = serde_json::from_str(text).map_err(json_err)?;
        model.validate()?;
        Ok(model)
    }

    /// Read, parse and validate a model file; errors name the file.
    pub fn read(path: impl AsRef<Path>) -> Result<ModelFile, ModelError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: name.clone(),
            source,
        })?;
        ModelFile::from_json(&text).map_err(|e| e.with_path(&name))
    }

    /// The skeleton as primo-bvh types (channel lists parsed, channel offsets numbered).
    pub fn bvh_skeleton(&self) -> primo_bvh::Skeleton {
        let mut first = 0;
        let joints = self
            .skeleton
            .joints
            .iter()
            .map(|j| {
                let channels: Vec<primo_bvh::Channel> = j
                    .channels
                    .iter()
                    .filter_map(|c| primo_bvh::Channel::from_name(c.as_bytes()))
                    .collect();
                let joint = primo_bvh::Joint {
                    name: j.name.clone(),
                    parent: j.parent,
                    offset: nalgebra::Vector3::from(j.offset),
                    channels,
                    end_sites: j
                        .end_sites
                        .iter()
                        .map(|e| nalgebra::Vector3::from(*e))
                        .collect(),
                    first_channel: first,
                };
                first += joint.channels.len();
                joint
            })
            .collect();
        primo_bvh::Skeleton { joints }
    }

    /// The JSON text (pretty, deterministic).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Validate, then write atomically (temporary file, then rename).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        self.validate()?;
        let path = path.as_ref();
        primo_bvh::write_atomic(path, self.to_json().as_bytes()).map_err(|e| match e {
            primo_bvh::BvhError::Io { path, source } => ModelError::Io {
                path: path.display().to_string(),
                source,
            },
            other => ModelError::Io {
                path: path.display().to_string(),
                source: std::io::Error::other(other.to_string()),
            },
        })
    }

    /// Check every field: sizes agree, numbers are finite and in range, indices exist.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.format != FORMAT_NAME {
            return Err(ModelError::Format {
                path: None,
                found: self.format.clone(),
            });
        }
        if self.format_version != FORMAT_VERSION {
            return Err(ModelError::Version {
                path: None,
                found: self.format_version.to_string(),
                supported: FORMAT_VERSION,
            });
        }
        let joints = &self.skeleton.joints;
        if joints.is_empty() {
            return Err(invalid("skeleton.joints", "is empty"));
        }
        if self.skeleton.up_axis != "y" {
            return Err(invalid(
                "skeleton.up_axis",
                format!("must be \"y\", got {:?}", self.skeleton.up_axis),
            ));
        }
        if !["cm", "m", "in"].contains(&self.skeleton.unit.as_str()) {
            return Err(invalid(
                "skeleton.unit",
                format!("must be cm, m or in, got {:?}", self.skeleton.unit),
            ));
        }
        for (i, j) in joints.iter().enumerate() {
            if let Some(p) = j.parent
                && p >= i
            {
                return Err(invalid(
                    format!("skeleton.joints[{i}].parent"),
                    format!("{p} does not precede joint {i}"),
                ));
            }
            for (k, v) in j.offset.iter().enumerate() {
                finite(&format!("skeleton.joints[{i}].offset[{k}]"), *v)?;
            }
            for (e, site) in j.end_sites.iter().enumerate() {
                for (k, v) in site.iter().enumerate() {
                    finite(&format!("skeleton.joints[{i}].end_sites[{e}][{k}]"), *v)?;
                }
            }
            for (k, c) in j.channels.iter().enumerate() {
                if primo_bvh::Channel::from_name(c.as_bytes()).is_none() {
                    return Err(invalid(
                        format!("skeleton.joints[{i}].channels[{k}]"),
                        format!("unknown channel {c:?}"),
                    ));
                }
            }
        }
        finite("period_secs", self.period_secs)?;
        if self.period_secs <= 0.0 {
            return Err(invalid("period_secs", "must be > 0"));
        }
        finite("omega_rad_per_sec", self.omega_rad_per_sec)?;
        let expect = std::f64::consts::TAU / self.period_secs;
        if (self.omega_rad_per_sec - expect).abs() > 1e-9 * expect {
            return Err(invalid(
                "omega_rad_per_sec",
                format!("must equal 2 pi / period_secs = {expect}"),
            ));
        }
        let n_sources = self.sources.len();
        if n_sources == 0 {
            return Err(invalid("sources", "is empty"));
        }
        for (c, ch) in self.channels.iter().enumerate() {
            let f = format!("channels[{c}]");
            if ch.joint >= joints.len() {
                return Err(invalid(
                    format!("{f}.joint"),
                    format!(
                        "{} is not a joint (the skeleton has {})",
                        ch.joint,
                        joints.len()
                    ),
                ));
            }
            if !joints[ch.joint].channels.contains(&ch.channel) || !ch.channel.ends_with("rotation")
            {
                return Err(invalid(
                    format!("{f}.channel"),
                    format!(
                        "{:?} is not a rotation channel of joint {:?}",
                        ch.channel, joints[ch.joint].name
                    ),
                ));
            }
            finite(&format!("{f}.mean_rad"), ch.mean_rad)?;
            if ch.weights.len() != n_sources {
                return Err(invalid(
                    format!("{f}.weights"),
                    format!("has {} entries for {n_sources} sources", ch.weights.len()),
                ));
            }
            if ch.delays_secs.len() != n_sources {
                return Err(invalid(
                    format!("{f}.delays_secs"),
                    format!(
                        "has {} entries for {n_sources} sources",
                        ch.delays_secs.len()
                    ),
                ));
            }
            for (k, v) in ch.weights.iter().enumerate() {
                finite(&format!("{f}.weights[{k}]"), *v)?;
            }
            for (k, v) in ch.delays_secs.iter().enumerate() {
                finite(&format!("{f}.delays_secs[{k}]"), *v)?;
            }
        }
        for (s, src) in self.sources.iter().enumerate() {
            let f = format!("sources[{s}]");
            finite(&format!("{f}.kernel_eps"), src.kernel_eps)?;
            if src.kernel_eps <= 0.0 {
                return Err(invalid(format!("{f}.kernel_eps"), "must be > 0"));
            }
            finite(&format!("{f}.bias"), src.bias)?;
            if src.support_vectors.len() != src.coefficients.len() {
                return Err(invalid(
                    format!("{f}.coefficients"),
                    format!(
                        "has {} entries for {} support vectors",
                        src.coefficients.len(),
                        src.support_vectors.len()
                    ),
                ));
            }
            for (k, v) in src.support_vectors.iter().enumerate() {
                finite(&format!("{f}.support_vectors[{k}][0]"), v[0])?;
                finite(&format!("{f}.support_vectors[{k}][1]"), v[1])?;
            }
            for (k, v) in src.coefficients.iter().enumerate() {
                finite(&format!("{f}.coefficients[{k}]"), *v)?;
            }
        }
        let rm = &self.root_motion;
        if rm.pelvis_joint >= joints.len() {
            return Err(invalid(
                "root_motion.pelvis_joint",
                format!("{} is not a joint", rm.pelvis_joint),
            ));
        }
        finite(
            "root_motion.forward_speed_per_sec",
            rm.forward_speed_per_sec,
        )?;
        finite("root_motion.height_mean", rm.height_mean)?;
        finite(
            "root_motion.heading_rate_rad_per_cycle",
            rm.heading_rate_rad_per_cycle,
        )?;
        for (k, v) in rm.bob.iter().enumerate() {
            finite(&format!("root_motion.bob[{k}]"), *v)?;
        }
        for (k, foot) in self.feet.iter().enumerate() {
            if foot.joint >= joints.len() {
                return Err(invalid(
                    format!("feet[{k}].joint"),
                    format!("{} is not a joint", foot.joint),
                ));
            }
            if foot.side != "left" && foot.side != "right" {
                return Err(invalid(
                    format!("feet[{k}].side"),
                    format!("must be left or right, got {:?}", foot.side),
                ));
            }
            for (q, iv) in foot.contact.iter().enumerate() {
                if !(iv[0].is_finite()
                    && iv[1].is_finite()
                    && iv[0] >= 0.0
                    && iv[0] < 1.0
                    && iv[1] > iv[0]
                    && iv[1] - iv[0] <= 1.0)
                {
                    return Err(invalid(
                        format!("feet[{k}].contact[{q}]"),
                        format!("{iv:?} is not an interval of phases"),
                    ));
                }
            }
        }
        for (name, v) in [
            ("metrics.vaf_sources", self.metrics.vaf_sources),
            ("metrics.vaf_primitive", self.metrics.vaf_primitive),
            ("metrics.rms_error_deg", self.metrics.rms_error_deg),
        ] {
            finite(name, v)?;
        }
        Ok(())
    }
}
