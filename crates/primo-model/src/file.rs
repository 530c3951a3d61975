//! The saved form: `format: "primo-model"`, `format_version: 1` (one style), `2` (styles
//! with shared sources) or `3` (one style or several, with the pelvis's ground track over
//! the cycle as root motion: `root_motion.ground_sway` and `root_motion.stride_per_cycle`).
//! Version `4` is version 3 where a joint may name the Euler order its BVH output is written
//! in (`skeleton.joints[j].output_rotation_order`) when training learned it in another one,
//! away from gimbal lock. Training writes version 4; versions 1, 2 and 3 are still read
//! (the root motion of 1 and 2 is then rebuilt by the runtime from the feet, as before
//! version 3). Version `5` is version 4 for a move played once from rest to rest
//! (`kind: "once"`, `duration_secs`): its state runs an arc of the limit cycle once and
//! stops (see [`MotionKind`]).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` field of every primo model file.
pub const FORMAT_NAME: &str = "primo-model";
/// The format version of a model of one style (what single-clip training writes).
pub const FORMAT_VERSION: u32 = 1;
/// The format version of a model of several styles with shared sources (`styles`); this
/// crate reads both.
pub const FORMAT_VERSION_STYLES: u32 = 2;
/// The format version with learned root motion tracks (one style or several). This crate
/// reads 1, 2, 3 and 4.
pub const FORMAT_VERSION_ROOT: u32 = 3;
/// Version 3 with joints learned in another Euler order than their output's
/// (`output_rotation_order`): what training writes.
pub const FORMAT_VERSION_ORDERS: u32 = 4;
/// Version 4 for a move played once (`kind: "once"`, `duration_secs`): what `primo train
/// --once` writes. Gaits are still written as version 4.
pub const FORMAT_VERSION_ONCE: u32 = 5;
/// Version 4 for a gesture that enters, loops and leaves (`kind: "enter_loop_leave"`): the
/// top level is the loop (a periodic primitive), `enter` and `leave` are moves played once
/// (version-5 models of the same skeleton).
pub const FORMAT_VERSION_GESTURE: u32 = 6;
/// Format version 7: a character set (several behaviours of one skeleton; `crate::set`).
pub const FORMAT_VERSION_SET: u32 = 7;

/// Whether `version` carries the learned root motion tracks (3, 4 and 5).
pub fn has_root_tracks(version: u32) -> bool {
    version == FORMAT_VERSION_ROOT
        || version == FORMAT_VERSION_ORDERS
        || version == FORMAT_VERSION_ONCE
        || version == FORMAT_VERSION_GESTURE
}

/// What a model's state does.
///
/// * `Periodic`: a gait or a loop. The state runs round the limit cycle at
///   `omega_rad_per_sec` for as long as it plays.
/// * `Once`: a move played once from rest to rest (format version 5). The sources were
///   separated in the anechoic fit's non-periodic (linear) mode, where every shift is linear
///   within the move and the sources live on a circle longer than it (the move plus twice the
///   largest delay, padded): the circle of `period_secs`. The move is the arc
///   `phi = omega t`, `0 <= t <= duration_secs`, of that limit cycle; the state runs it once
///   and stops, so the pose before the start is the move's first and after the end its
///   last. As dynamics: the Hopf oscillator's radial attraction to `r = 1` with the phase
///   rate `omega` while `phi < omega duration_secs` and 0 after (a point attractor at the
///   end of the arc). A delayed source reads `phi - omega tau`, within the circle since
///   every delay is at most the padding. Root tracks (`bob`, `ground_sway`) and contact
///   phases are over the move: 0 at its start, 1 at its end.
/// * `EnterLoopLeave`: a gesture (a wave; format version 6). The model's own fields are its
///   loop, a periodic primitive that plays for as long as asked; `enter` (the arm rises) and
///   `leave` (it comes down) are moves played once. The entry ends where the loop's phase 0
///   was cut from the clip, and the loop's whole cycles end where the exit starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionKind {
    /// A gait or loop (the default; absent from the file).
    #[default]
    Periodic,
    /// A move played once.
    Once,
    /// A gesture that enters, loops and leaves.
    EnterLoopLeave,
}

impl MotionKind {
    /// Whether it is [`MotionKind::Periodic`].
    pub fn is_periodic(&self) -> bool {
        *self == MotionKind::Periodic
    }

    /// `"periodic"` or `"once"`, as in the file and in `--json`.
    pub fn as_str(&self) -> &'static str {
        match self {
            MotionKind::Periodic => "periodic",
            MotionKind::Once => "once",
            MotionKind::EnterLoopLeave => "enter_loop_leave",
        }
    }
}
/// Most styles a model may have.
pub const MAX_STYLES: usize = 64;

/// Largest model file [`ModelFile::read`] reads (64 MiB; primo's own are below 1 MiB).
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Most joints a model's skeleton may have.
pub const MAX_JOINTS: usize = 1024;
/// Most sources a model may have.
pub const MAX_SOURCES: usize = 16;
/// Most support vectors one source may have.
pub const MAX_SUPPORT_VECTORS: usize = 2000;
/// Most kernel terms one evaluation of every channel may cost: the sum over rotation channels
/// of the support vectors of each source with a non-zero weight. Baking a model costs at most
/// 10752 such evaluations (every table cell exactly, as it does when the kernels are too
/// narrow for `Primitive::joint_angles_on_circle`), so this bounds the time a runtime spends
/// loading a model (about 7 s at the cap on the 2-core machine; trained models cost
/// 17,000-26,000 terms, and bake from sources sampled on circles, several times faster).
pub const MAX_KERNEL_TERMS: usize = 100_000;
/// Shortest and longest `period_secs`.
pub const PERIOD_RANGE_SECS: (f64, f64) = (0.01, 1000.0);
/// Largest magnitude of a length (offsets, End Sites, root motion), in the model's unit.
pub const MAX_LENGTH: f64 = 1e6;
/// Largest magnitude of a channel's mean angle, radians.
pub const MAX_MEAN_RAD: f64 = 1e4;
/// Largest magnitude of a mixture weight.
pub const MAX_WEIGHT: f64 = 1e3;
/// Largest delay, in periods (either sign).
pub const MAX_DELAY_PERIODS: f64 = 4.0;
/// Largest magnitude of an SVR coefficient or bias.
pub const MAX_COEFFICIENT: f64 = 1e6;
/// Largest magnitude of a support vector's coordinates (oscillator states lie near the unit
/// circle).
pub const MAX_SUPPORT_VECTOR: f64 = 10.0;
/// Range of an SVR's `kernel_eps`.
pub const KERNEL_EPS_RANGE: (f64, f64) = (1e-6, 1e6);
/// Most samples in `root_motion.bob` and most contact intervals per foot.
pub const MAX_SAMPLES: usize = 4096;

/// Errors loading, validating or saving a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The text is not valid JSON, or a field has the wrong type.
    #[error("{}line {line}, column {column}: {message}", prefix(.path))]
    Json {
        /// The file, when known.
        path: Option<PathBuf>,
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
        path: Option<PathBuf>,
        /// What the file says.
        found: String,
    },
    /// A format version this build does not read.
    #[error("{}unsupported format_version {found}: this primo reads format_version {FORMAT_VERSION} (one style), {FORMAT_VERSION_STYLES} (styles), {FORMAT_VERSION_ROOT} (root motion tracks, one style or several), {FORMAT_VERSION_ORDERS} (3 with joints learned in a gimbal-free Euler order), {FORMAT_VERSION_ONCE} (4 for a move played once), {FORMAT_VERSION_GESTURE} (4 for a gesture that enters, loops and leaves) and {supported} (a character set of several behaviours, read as a `Document`)", prefix(.path))]
    Version {
        /// The file, when known.
        path: Option<PathBuf>,
        /// The file's version.
        found: String,
        /// The newest version this build reads (it reads every version from 1 up).
        supported: u32,
    },
    /// A field has an impossible value.
    #[error("{}invalid {field}: {message}", prefix(.path))]
    Invalid {
        /// The file, when known.
        path: Option<PathBuf>,
        /// The field path, e.g. `channels[3].weights[1]`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}

fn prefix(path: &Option<PathBuf>) -> String {
    path.as_ref()
        .map(|p| format!("{}: ", p.display()))
        .unwrap_or_default()
}

impl ModelError {
    /// Attach the file to an error about its contents (an I/O error names its file already).
    pub fn with_path(self, file: impl Into<PathBuf>) -> Self {
        let path = Some(file.into());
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
    /// Parent index (`null` for the root); parents precede children. The key is required.
    #[serde(deserialize_with = "required_option")]
    pub parent: Option<usize>,
    /// Offset from the parent, in `unit`.
    pub offset: [f64; 3],
    /// BVH channel names in order (`Xposition` ... `Zrotation`).
    pub channels: Vec<String>,
    /// End Site offsets.
    pub end_sites: Vec<[f64; 3]>,
    /// Format version 4: the Euler order (`"ZXY"` and the like) the joint's rotation is written
    /// in on BVH output, when `channels` lists another one (training re-expresses a joint whose
    /// own order comes near gimbal lock over the clip, and learns it in the order that stays
    /// farthest from it). Absent: output in `channels`' order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_rotation_order: Option<String>,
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
    /// The ground speed the clip's own feet give (the pelvis moved against the lowest point of
    /// the feet on the ground, frame by frame): what playback with planted feet reproduces.
    /// Missing in older files (read as 0: unknown).
    #[serde(default)]
    pub planted_speed_per_sec: f64,
    /// Mean pelvis height, `unit`.
    pub height_mean: f64,
    /// Pelvis height minus its mean over one cycle, sampled evenly in phase.
    pub bob: Vec<f64>,
    /// How much the heading turns per cycle, radians about +Y (counter-clockwise seen from
    /// above); 0 for a straight walk. The pelvis channels hold the motion without it, and the
    /// primitive travels along +Z. Missing in files written before it existed (0).
    #[serde(default)]
    pub heading_rate_rad_per_cycle: f64,
    /// Height of the clip's floor in the clip (the lowest a foot point stood), `unit`; the
    /// pelvis heights above are in the clip's frame. Missing in older files (0).
    #[serde(default)]
    pub floor_height: f64,
    /// The pelvis's ground track over the time-normalised cycle in the heading frame, minus
    /// the uniform travel: `track(s) - s * stride_per_cycle` as `[x, z]` (lateral, forward)
    /// at the phases of `bob`, `unit`. Periodic (0 at phase 0): the sway and the speed
    /// changes within a cycle. Format version 3; empty in older files.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ground_sway: Vec<[f64; 2]>,
    /// The pelvis's mean ground displacement per cycle in the heading frame, `[x, z]`,
    /// `unit` (a straight primitive has `x = 0`). Format version 3; missing in older files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stride_per_cycle: Option<[f64; 2]>,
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
    /// 1 for an interval that wraps: when any point of the foot is on the ground.
    pub contact: Vec<[f64; 2]>,
    /// The points the foot stands on (heel, toe, toe end), each with its own contact phases.
    /// Missing in files written before it existed: the runtime then stands on `joint` during
    /// `contact`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<ContactPoint>,
}

/// A point of a foot that can carry the body: the heel (the ankle joint), the toe (the toe
/// joint) or the toe's end (an End Site).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPoint {
    /// `"heel"`, `"toe"` or `"toe_end"`.
    pub name: String,
    /// The joint it is fixed to.
    pub joint: usize,
    /// Its position in that joint's frame, in `unit` (`[0, 0, 0]` for the joint itself).
    pub offset: [f64; 3],
    /// When it is on the ground: `[start, end]` phases in cycles, as [`FootData::contact`].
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

/// One style's mixture parameters for one channel (same order as [`ModelFile::channels`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StyleChannel {
    /// Mean angle, radians.
    pub mean_rad: f64,
    /// Weights, one per shared source.
    pub weights: Vec<f64>,
    /// Delays, seconds of this style's period, one per shared source.
    pub delays_secs: Vec<f64>,
}

/// One style of a format-version-2 model: everything that differs between styles of one
/// movement (the skeleton and the source SVRs are shared).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StyleData {
    /// The style's name (unique in the model), e.g. `elderly`.
    pub name: String,
    /// The clip it was learned from.
    pub clip: ClipInfo,
    /// Seconds per cycle.
    pub period_secs: f64,
    /// `2 pi / period_secs`.
    pub omega_rad_per_sec: f64,
    /// Means, weights and delays of every channel, in the order of [`ModelFile::channels`].
    pub channels: Vec<StyleChannel>,
    /// Root motion.
    pub root_motion: RootMotion,
    /// The feet (the same joints, sides and points as [`ModelFile::feet`]; their own contact
    /// phases).
    pub feet: Vec<FootData>,
    /// Training metrics of this style.
    pub metrics: Metrics,
}

/// A model file: format version 1 (one style) or 2 (`styles`: several styles sharing the
/// skeleton and the source SVRs; the top-level fields are the first style's, so a reader of
/// one style plays a version-2 model as its first style).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Always `"primo-model"`.
    pub format: String,
    /// 1 ([`FORMAT_VERSION`]), 2 ([`FORMAT_VERSION_STYLES`]) or 3
    /// ([`FORMAT_VERSION_ROOT`]).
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
    /// Format version 2: every style, the first equal to the top-level fields. Empty (and
    /// absent from the file) in version 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub styles: Vec<StyleData>,
    /// A gait or loop (absent from the file) or, format version 5, a move played once.
    #[serde(default, skip_serializing_if = "MotionKind::is_periodic")]
    pub kind: MotionKind,
    /// Format version 5: how long the move played once takes, seconds (its arc of the limit
    /// cycle is `omega_rad_per_sec * duration_secs`, less than one turn). Absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_secs: Option<f64>,
    /// Format version 6: the gesture's entry, a move played once (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enter: Option<Box<ModelFile>>,
    /// Format version 6: the gesture's exit, a move played once (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leave: Option<Box<ModelFile>>,
}

/// An `Option` whose key must be present (`null` for `None`): serde would otherwise read a
/// missing key as `None`.
fn required_option<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    Option::<usize>::deserialize(d)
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

/// Finite with `|v| <= max`.
fn bounded(field: &str, v: f64, max: f64) -> Result<(), ModelError> {
    finite(field, v)?;
    if v.abs() > max {
        return Err(invalid(
            field,
            format!("{v:e} is out of range (|value| <= {max:e})"),
        ));
    }
    Ok(())
}

/// Contact intervals: at most [`MAX_SAMPLES`], each `[start, end]` with `0 <= start < 1` and
/// `start < end <= start + 1`.
fn intervals_ok(field: &str, intervals: &[[f64; 2]]) -> Result<(), ModelError> {
    at_most(field, intervals.len(), MAX_SAMPLES, "intervals")?;
    for (q, iv) in intervals.iter().enumerate() {
        if !(iv[0].is_finite()
            && iv[1].is_finite()
            && iv[0] >= 0.0
            && iv[0] < 1.0
            && iv[1] > iv[0]
            && iv[1] - iv[0] <= 1.0)
        {
            return Err(invalid(
                format!("{field}[{q}]"),
                format!("{iv:?} is not an interval of phases"),
            ));
        }
    }
    Ok(())
}

fn at_most(field: &str, n: usize, max: usize, what: &str) -> Result<(), ModelError> {
    if n > max {
        return Err(invalid(
            field,
            format!("has {n} {what}; a model may have at most {max}"),
        ));
    }
    Ok(())
}

/// A model file's text (at most [`MAX_FILE_BYTES`], UTF-8); errors name the file.
pub(crate) fn read_text(path: &Path) -> Result<String, ModelError> {
    let io = |source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bytes =
        primo_bvh::read_capped(path, MAX_FILE_BYTES, "a model file").map_err(|e| match e {
            primo_bvh::BvhError::Io { source, .. } => io(source),
            other => io(std::io::Error::other(other.to_string())),
        })?;
    String::from_utf8(bytes).map_err(|e| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        ))
    })
}

/// Write a model file's text atomically (temporary file, then rename).
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), ModelError> {
    primo_bvh::write_atomic(path, text.as_bytes()).map_err(|e| match e {
        primo_bvh::BvhError::Io { path, source } => ModelError::Io { path, source },
        other => ModelError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(other.to_string()),
        },
    })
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
        if value
            .get("format_version")
            .and_then(serde_json::Value::as_u64)
            == Some(u64::from(FORMAT_VERSION_SET))
        {
            let names: Vec<&str> = value
                .get("behaviours")
                .and_then(serde_json::Value::as_array)
                .map(|b| b.iter().filter_map(|b| b.get("name")?.as_str()).collect())
                .unwrap_or_default();
            return Err(invalid(
                "format_version",
                format!(
                    "{} is a character set of several behaviours ({}): pick one (`--behaviour NAME`; `primo inspect-model` lists them; in Rust, `Document::read(..)?.pick(Some(NAME))`)",
                    FORMAT_VERSION_SET,
                    names.join(", ")
                ),
            ));
        }
        match value.get("format_version") {
            Some(serde_json::Value::Number(n))
                if [
                    FORMAT_VERSION,
                    FORMAT_VERSION_STYLES,
                    FORMAT_VERSION_ROOT,
                    FORMAT_VERSION_ORDERS,
                    FORMAT_VERSION_ONCE,
                    FORMAT_VERSION_GESTURE,
                ]
                .iter()
                .any(|v| n.as_u64() == Some(*v as u64)) => {}
            other => {
                return Err(ModelError::Version {
                    path: None,
                    found: other
                        .map(|v| v.to_string())
                        .unwrap_or_else(|| "missing".into()),
                    supported: FORMAT_VERSION_SET,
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
        let text = read_text(path)?;
        ModelFile::from_json(&text).map_err(|e| e.with_path(path))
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
        write_text(path.as_ref(), &self.to_json())
    }

    /// Check every field: sizes agree, numbers are finite and in range, indices exist, and
    /// the skeleton is one the BVH writer can write and the reader reads back (names, channels,
    /// depth). The bounds are the `MAX_*` and `*_RANGE*` constants of this crate.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.format != FORMAT_NAME {
            return Err(ModelError::Format {
                path: None,
                found: self.format.clone(),
            });
        }
        match self.format_version {
            FORMAT_VERSION_GESTURE => {
                self.validate_gesture()?;
            }
            _ if self.enter.is_some() || self.leave.is_some() => {
                return Err(invalid(
                    if self.enter.is_some() {
                        "enter"
                    } else {
                        "leave"
                    },
                    format!(
                        "a gesture's parts need format_version {FORMAT_VERSION_GESTURE}, the file says {}",
                        self.format_version
                    ),
                ));
            }
            _ if self.format_version != FORMAT_VERSION_ONCE
                && (!self.kind.is_periodic() || self.duration_secs.is_some()) =>
            {
                return Err(invalid(
                    if self.kind.is_periodic() {
                        "duration_secs"
                    } else {
                        "kind"
                    },
                    format!(
                        "{} needs format_version {}, the file says {}",
                        match self.kind {
                            MotionKind::EnterLoopLeave => "a gesture that enters, loops and leaves",
                            _ => "a move played once",
                        },
                        match self.kind {
                            MotionKind::EnterLoopLeave => FORMAT_VERSION_GESTURE,
                            _ => FORMAT_VERSION_ONCE,
                        },
                        self.format_version
                    ),
                ));
            }
            FORMAT_VERSION if self.styles.is_empty() => {}
            FORMAT_VERSION => {
                return Err(invalid(
                    "styles",
                    format!(
                        "format_version {FORMAT_VERSION} has one style; styles need format_version {FORMAT_VERSION_STYLES}"
                    ),
                ));
            }
            FORMAT_VERSION_STYLES => return self.validate_styles(),
            FORMAT_VERSION_ONCE => {
                self.validate_once()?;
            }
            v if has_root_tracks(v) && !self.styles.is_empty() => return self.validate_styles(),
            v if has_root_tracks(v) => {}
            other => {
                return Err(ModelError::Version {
                    path: None,
                    found: other.to_string(),
                    supported: FORMAT_VERSION_SET,
                });
            }
        }
        self.validate_one()
    }

    /// Version 5: a move played once, one style, its arc shorter than one turn.
    fn validate_once(&self) -> Result<(), ModelError> {
        if self.kind != MotionKind::Once {
            return Err(invalid(
                "kind",
                format!(
                    "format_version {FORMAT_VERSION_ONCE} is a move played once: kind must be \"once\""
                ),
            ));
        }
        if !self.styles.is_empty() {
            return Err(invalid("styles", "a move played once has one style"));
        }
        let Some(d) = self.duration_secs else {
            return Err(invalid("duration_secs", "is missing (a move played once)"));
        };
        finite("duration_secs", d)?;
        if !(d > 0.0 && d < self.period_secs) {
            return Err(invalid(
                "duration_secs",
                format!(
                    "{d} s must be positive and shorter than period_secs {} (the arc is part of one turn)",
                    self.period_secs
                ),
            ));
        }
        Ok(())
    }

    /// Version 6: a gesture, its loop periodic and one style, its parts moves played once of
    /// the same skeleton (errors name `enter` or `leave`).
    fn validate_gesture(&self) -> Result<(), ModelError> {
        if self.kind != MotionKind::EnterLoopLeave {
            return Err(invalid(
                "kind",
                format!(
                    "format_version {FORMAT_VERSION_GESTURE} is a gesture: kind must be \"enter_loop_leave\""
                ),
            ));
        }
        if !self.styles.is_empty() {
            return Err(invalid("styles", "a gesture has one style"));
        }
        if self.duration_secs.is_some() {
            return Err(invalid("duration_secs", "a gesture's loop has no duration"));
        }
        for (field, part) in [("enter", &self.enter), ("leave", &self.leave)] {
            let Some(part) = part else {
                return Err(invalid(field, "is missing (a gesture)"));
            };
            let in_part = |e: ModelError| match e {
                ModelError::Invalid {
                    field: f, message, ..
                } => invalid(format!("{field}.{f}"), message),
                other => invalid(field, other.to_string()),
            };
            if part.format_version != FORMAT_VERSION_ONCE {
                return Err(invalid(
                    format!("{field}.format_version"),
                    format!(
                        "must be {FORMAT_VERSION_ONCE} (a move played once), got {}",
                        part.format_version
                    ),
                ));
            }
            part.validate().map_err(in_part)?;
            if part.skeleton != self.skeleton {
                return Err(invalid(
                    format!("{field}.skeleton"),
                    "differs from the loop's: a gesture's parts share one skeleton",
                ));
            }
        }
        Ok(())
    }

    /// Whether the state runs once ([`MotionKind::Once`]).
    pub fn is_once(&self) -> bool {
        self.kind == MotionKind::Once
    }

    /// The checks of one style's model (version 1, or each style of version 2).
    fn validate_one(&self) -> Result<(), ModelError> {
        let c = &self.clip;
        if c.cycles == 0 {
            return Err(invalid("clip.cycles", "must be at least 1"));
        }
        finite("clip.start_secs", c.start_secs)?;
        finite("clip.end_secs", c.end_secs)?;
        if c.start_secs < 0.0 {
            return Err(invalid(
                "clip.start_secs",
                format!("must be >= 0, got {}", c.start_secs),
            ));
        }
        if c.end_secs <= c.start_secs {
            return Err(invalid(
                "clip.end_secs",
                format!(
                    "{} must be after clip.start_secs {}",
                    c.end_secs, c.start_secs
                ),
            ));
        }
        self.validate_skeleton()?;
        let joints = &self.skeleton.joints;
        finite("period_secs", self.period_secs)?;
        let (lo, hi) = PERIOD_RANGE_SECS;
        if !(lo..=hi).contains(&self.period_secs) {
            return Err(invalid(
                "period_secs",
                format!("{:e} is outside {lo} .. {hi} s", self.period_secs),
            ));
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
        at_most("sources", n_sources, MAX_SOURCES, "sources")?;
        if self.channels.is_empty() {
            return Err(invalid(
                "channels",
                "is empty: a model drives at least one channel",
            ));
        }
        let max_delay = MAX_DELAY_PERIODS * self.period_secs;
        let mut seen = std::collections::HashMap::new();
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
            let parsed = primo_bvh::Channel::from_name(ch.channel.as_bytes());
            let on_joint = joints[ch.joint]
                .channels
                .iter()
                .any(|jc| primo_bvh::Channel::from_name(jc.as_bytes()) == parsed);
            if !on_joint || !parsed.is_some_and(|p| p.is_rotation()) {
                return Err(invalid(
                    format!("{f}.channel"),
                    format!(
                        "{:?} is not a rotation channel of joint {:?}",
                        ch.channel, joints[ch.joint].name
                    ),
                ));
            }
            if let Some(first) = seen.insert((ch.joint, parsed), c) {
                return Err(invalid(
                    format!("{f}.channel"),
                    format!(
                        "{:?} of joint {:?} is listed twice (also channels[{first}])",
                        ch.channel, joints[ch.joint].name
                    ),
                ));
            }
            bounded(&format!("{f}.mean_rad"), ch.mean_rad, MAX_MEAN_RAD)?;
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
                bounded(&format!("{f}.weights[{k}]"), *v, MAX_WEIGHT)?;
            }
            for (k, v) in ch.delays_secs.iter().enumerate() {
                finite(&format!("{f}.delays_secs[{k}]"), *v)?;
                if v.abs() > max_delay {
                    return Err(invalid(
                        format!("{f}.delays_secs[{k}]"),
                        format!(
                            "{v:e} s is out of range (at most {MAX_DELAY_PERIODS} periods, {max_delay} s)"
                        ),
                    ));
                }
            }
        }
        for (s, src) in self.sources.iter().enumerate() {
            let f = format!("sources[{s}]");
            finite(&format!("{f}.kernel_eps"), src.kernel_eps)?;
            let (lo, hi) = KERNEL_EPS_RANGE;
            if !(lo..=hi).contains(&src.kernel_eps) {
                return Err(invalid(
                    format!("{f}.kernel_eps"),
                    format!("{:e} is outside {lo:e} .. {hi:e}", src.kernel_eps),
                ));
            }
            bounded(&format!("{f}.bias"), src.bias, MAX_COEFFICIENT)?;
            at_most(
                &format!("{f}.support_vectors"),
                src.support_vectors.len(),
                MAX_SUPPORT_VECTORS,
                "support vectors",
            )?;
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
                bounded(
                    &format!("{f}.support_vectors[{k}][0]"),
                    v[0],
                    MAX_SUPPORT_VECTOR,
                )?;
                bounded(
                    &format!("{f}.support_vectors[{k}][1]"),
                    v[1],
                    MAX_SUPPORT_VECTOR,
                )?;
            }
            for (k, v) in src.coefficients.iter().enumerate() {
                bounded(&format!("{f}.coefficients[{k}]"), *v, MAX_COEFFICIENT)?;
            }
        }
        let terms: usize = self
            .channels
            .iter()
            .map(|ch| {
                ch.weights
                    .iter()
                    .zip(&self.sources)
                    .filter(|(w, _)| **w != 0.0)
                    .map(|(_, s)| s.support_vectors.len())
                    .sum::<usize>()
            })
            .sum();
        if terms > MAX_KERNEL_TERMS {
            return Err(invalid(
                "sources",
                format!(
                    "evaluating every channel costs {terms} kernel terms (channels x support vectors of their sources); a model may cost at most {MAX_KERNEL_TERMS}"
                ),
            ));
        }
        let rm = &self.root_motion;
        if rm.pelvis_joint >= joints.len() {
            return Err(invalid(
                "root_motion.pelvis_joint",
                format!("{} is not a joint", rm.pelvis_joint),
            ));
        }
        bounded(
            "root_motion.forward_speed_per_sec",
            rm.forward_speed_per_sec,
            MAX_LENGTH,
        )?;
        bounded("root_motion.height_mean", rm.height_mean, MAX_LENGTH)?;
        bounded(
            "root_motion.planted_speed_per_sec",
            rm.planted_speed_per_sec,
            MAX_LENGTH,
        )?;
        at_most("root_motion.bob", rm.bob.len(), MAX_SAMPLES, "samples")?;
        bounded(
            "root_motion.heading_rate_rad_per_cycle",
            rm.heading_rate_rad_per_cycle,
            std::f64::consts::PI,
        )?;
        for (k, v) in rm.bob.iter().enumerate() {
            bounded(&format!("root_motion.bob[{k}]"), *v, MAX_LENGTH)?;
        }
        if !rm.ground_sway.is_empty() && rm.ground_sway.len() != rm.bob.len() {
            return Err(invalid(
                "root_motion.ground_sway",
                format!(
                    "{} samples; it is sampled at the phases of root_motion.bob ({})",
                    rm.ground_sway.len(),
                    rm.bob.len()
                ),
            ));
        }
        for (k, v) in rm.ground_sway.iter().enumerate() {
            bounded(
                &format!("root_motion.ground_sway[{k}][0]"),
                v[0],
                MAX_LENGTH,
            )?;
            bounded(
                &format!("root_motion.ground_sway[{k}][1]"),
                v[1],
                MAX_LENGTH,
            )?;
        }
        if let Some(s) = rm.stride_per_cycle {
            bounded("root_motion.stride_per_cycle[0]", s[0], MAX_LENGTH)?;
            bounded("root_motion.stride_per_cycle[1]", s[1], MAX_LENGTH)?;
        }
        if has_root_tracks(self.format_version)
            && (rm.stride_per_cycle.is_none() || rm.ground_sway.is_empty())
        {
            return Err(invalid(
                "root_motion",
                format!(
                    "format_version {} needs root_motion.ground_sway and root_motion.stride_per_cycle",
                    self.format_version
                ),
            ));
        }
        at_most("feet", self.feet.len(), 2, "feet")?;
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
            if let Some(prev) = self.feet[..k].iter().position(|f| f.joint == foot.joint) {
                return Err(invalid(
                    format!("feet[{k}].joint"),
                    format!(
                        "joint {:?} is already feet[{prev}]: the two feet must differ",
                        joints[foot.joint].name
                    ),
                ));
            }
            if let Some(prev) = self.feet[..k].iter().position(|f| f.side == foot.side) {
                return Err(invalid(
                    format!("feet[{k}].side"),
                    format!("{:?} is already feet[{prev}]'s side", foot.side),
                ));
            }
            intervals_ok(&format!("feet[{k}].contact"), &foot.contact)?;
            at_most(&format!("feet[{k}].points"), foot.points.len(), 3, "points")?;
            for (q, pt) in foot.points.iter().enumerate() {
                let f = format!("feet[{k}].points[{q}]");
                if !["heel", "toe", "toe_end"].contains(&pt.name.as_str()) {
                    return Err(invalid(
                        format!("{f}.name"),
                        format!("must be heel, toe or toe_end, got {:?}", pt.name),
                    ));
                }
                if pt.joint >= joints.len() {
                    return Err(invalid(
                        format!("{f}.joint"),
                        format!("{} is not a joint", pt.joint),
                    ));
                }
                for (i, v) in pt.offset.iter().enumerate() {
                    bounded(&format!("{f}.offset[{i}]"), *v, MAX_LENGTH)?;
                }
                intervals_ok(&format!("{f}.contact"), &pt.contact)?;
            }
        }
        bounded("root_motion.floor_height", rm.floor_height, MAX_LENGTH)?;
        for (name, v) in [
            ("metrics.vaf_sources", self.metrics.vaf_sources),
            ("metrics.vaf_primitive", self.metrics.vaf_primitive),
        ] {
            finite(name, v)?;
            if !(0.0..=1.0).contains(&v) {
                return Err(invalid(
                    name,
                    format!("must be a fraction in 0 .. 1, got {v}"),
                ));
            }
        }
        finite("metrics.rms_error_deg", self.metrics.rms_error_deg)?;
        if self.metrics.rms_error_deg < 0.0 {
            return Err(invalid(
                "metrics.rms_error_deg",
                format!("must be >= 0, got {}", self.metrics.rms_error_deg),
            ));
        }
        Ok(())
    }

    /// Number of styles: 1 for version 1, `styles.len()` for version 2.
    pub fn style_count(&self) -> usize {
        self.styles.len().max(1)
    }

    /// The styles' names (version 1: the clip's file name without its extension).
    pub fn style_names(&self) -> Vec<String> {
        if self.styles.is_empty() {
            let name = self.clip.name.as_str();
            vec![name.split('.').next().unwrap_or(name).to_string()]
        } else {
            self.styles.iter().map(|s| s.name.clone()).collect()
        }
    }

    /// The index of the style called `name`.
    pub fn style_index(&self, name: &str) -> Option<usize> {
        self.style_names().iter().position(|n| n == name)
    }

    /// Style `k` as a model of one style (format version 1): the shared skeleton and sources
    /// with that style's parameters. `None` when there is no style `k`. For version 1,
    /// style 0 is the model itself.
    pub fn style_model(&self, k: usize) -> Option<ModelFile> {
        if self.styles.is_empty() {
            return (k == 0).then(|| self.clone());
        }
        let st = self.styles.get(k)?;
        let mut m = self.clone();
        m.format_version = self.one_style_version();
        m.styles = Vec::new();
        m.clip = st.clip.clone();
        m.period_secs = st.period_secs;
        m.omega_rad_per_sec = st.omega_rad_per_sec;
        for (c, sc) in m.channels.iter_mut().zip(&st.channels) {
            c.mean_rad = sc.mean_rad;
            c.weights = sc.weights.clone();
            c.delays_secs = sc.delays_secs.clone();
        }
        m.root_motion = st.root_motion.clone();
        m.feet = st.feet.clone();
        m.metrics = st.metrics.clone();
        Some(m)
    }

    /// The styles' parameters interpolated with `weights` (`(style, weight)`, >= 0, not all
    /// zero; normalised), as a model of one style: omega, means and mixture weights are the
    /// weighted means, and each delay is interpolated as a phase (`2 pi tau / period`, the
    /// circular mean weighted by each style's weight times its mixture weight's magnitude, so
    /// wrap-around is right), then turned back into seconds of the blended period. Root
    /// motion, feet and metrics are the heaviest style's. This is the exact style
    /// interpolation the runtime's per-frame blend approximates.
    pub fn blend_styles(&self, weights: &[(usize, f64)]) -> Result<ModelFile, ModelError> {
        let count = self.style_count();
        let mut total = 0.0;
        for &(k, w) in weights {
            if k >= count {
                return Err(invalid(
                    "styles",
                    format!("no style {k} (the model has {count})"),
                ));
            }
            if !(w.is_finite() && w >= 0.0) {
                return Err(invalid(
                    "styles",
                    format!("weight {w} must be finite and >= 0"),
                ));
            }
            total += w;
        }
        if total <= 0.0 {
            return Err(invalid("styles", "the weights must not all be zero"));
        }
        let styles: Vec<(ModelFile, f64)> = weights
            .iter()
            .filter(|(_, w)| *w > 0.0)
            .filter_map(|&(k, w)| self.style_model(k).map(|m| (m, w / total)))
            .collect();
        let Some(heaviest) = styles
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|s| s.0.clone())
        else {
            return Err(invalid("styles", "no style to blend"));
        };
        let mut out = heaviest;
        let omega: f64 = styles.iter().map(|(m, w)| w * m.omega_rad_per_sec).sum();
        out.omega_rad_per_sec = omega;
        out.period_secs = std::f64::consts::TAU / omega;
        for (c, ch) in out.channels.iter_mut().enumerate() {
            ch.mean_rad = styles.iter().map(|(m, w)| w * m.channels[c].mean_rad).sum();
            for j in 0..ch.weights.len() {
                ch.weights[j] = styles
                    .iter()
                    .map(|(m, w)| w * m.channels[c].weights[j])
                    .sum();
                let (mut sx, mut sy) = (0.0, 0.0);
                for (m, w) in &styles {
                    let a = m.omega_rad_per_sec * m.channels[c].delays_secs[j];
                    let v = w * m.channels[c].weights[j].abs();
                    sx += v * a.cos();
                    sy += v * a.sin();
                }
                ch.delays_secs[j] = if sx == 0.0 && sy == 0.0 {
                    0.0
                } else {
                    sy.atan2(sx) / omega
                };
            }
        }
        Ok(out)
    }

    /// A version-2 model from models of one style each that share the skeleton, the channels
    /// and the sources (`models[0]`'s are kept; the others must equal them), named `names`.
    pub fn from_styles(models: &[ModelFile], names: &[String]) -> Result<ModelFile, ModelError> {
        let Some(first) = models.first() else {
            return Err(invalid("styles", "is empty"));
        };
        if names.len() != models.len() {
            return Err(invalid(
                "styles",
                format!("{} names for {} styles", names.len(), models.len()),
            ));
        }
        let mut out = first.clone();
        out.format_version = if has_root_tracks(first.format_version) {
            first.format_version
        } else {
            FORMAT_VERSION_STYLES
        };
        out.styles = models
            .iter()
            .zip(names)
            .map(|(m, name)| StyleData {
                name: name.clone(),
                clip: m.clip.clone(),
                period_secs: m.period_secs,
                omega_rad_per_sec: m.omega_rad_per_sec,
                channels: m
                    .channels
                    .iter()
                    .map(|c| StyleChannel {
                        mean_rad: c.mean_rad,
                        weights: c.weights.clone(),
                        delays_secs: c.delays_secs.clone(),
                    })
                    .collect(),
                root_motion: m.root_motion.clone(),
                feet: m.feet.clone(),
                metrics: m.metrics.clone(),
            })
            .collect();
        for (k, m) in models.iter().enumerate().skip(1) {
            if m.skeleton != first.skeleton || m.sources != first.sources {
                return Err(invalid(
                    format!("styles[{k}]"),
                    "does not share the first style's skeleton and sources",
                ));
            }
        }
        out.validate()?;
        Ok(out)
    }

    /// The format version of one style of this model: its own for a version-3 or 4 file (its
    /// styles carry root motion tracks), else 1.
    fn one_style_version(&self) -> u32 {
        if has_root_tracks(self.format_version) {
            self.format_version
        } else {
            FORMAT_VERSION
        }
    }

    /// Versions 2 and 3 with styles: every style is a valid model of one style (errors name `styles[k]`), the
    /// first equals the top level, names are unique, and the feet agree.
    fn validate_styles(&self) -> Result<(), ModelError> {
        if self.styles.is_empty() {
            return Err(invalid(
                "styles",
                format!("format_version {FORMAT_VERSION_STYLES} needs at least one style"),
            ));
        }
        at_most("styles", self.styles.len(), MAX_STYLES, "styles")?;
        let mut top = self.clone();
        top.format_version = self.one_style_version();
        top.styles = Vec::new();
        top.validate_one()?;
        for (k, st) in self.styles.iter().enumerate() {
            let f = format!("styles[{k}]");
            if st.name.trim().is_empty() || st.name.len() > 64 || st.name.contains([',', '=']) {
                return Err(invalid(
                    format!("{f}.name"),
                    format!("{:?} must be 1-64 characters without ',' or '='", st.name),
                ));
            }
            if let Some(first) = self.styles[..k].iter().position(|o| o.name == st.name) {
                return Err(invalid(
                    format!("{f}.name"),
                    format!("{:?} is also styles[{first}]'s name", st.name),
                ));
            }
            if st.channels.len() != self.channels.len() {
                return Err(invalid(
                    format!("{f}.channels"),
                    format!(
                        "has {} entries for {} channels",
                        st.channels.len(),
                        self.channels.len()
                    ),
                ));
            }
            if st.feet.len() != self.feet.len() {
                return Err(invalid(
                    format!("{f}.feet"),
                    format!(
                        "has {} feet; the model has {}",
                        st.feet.len(),
                        self.feet.len()
                    ),
                ));
            }
            for (q, (a, b)) in st.feet.iter().zip(&self.feet).enumerate() {
                let same_points = a.points.len() == b.points.len()
                    && a.points.iter().zip(&b.points).all(|(p, r)| {
                        p.name == r.name && p.joint == r.joint && p.offset == r.offset
                    });
                if a.joint != b.joint || a.side != b.side || !same_points {
                    return Err(invalid(
                        format!("{f}.feet[{q}]"),
                        "must have the joint, side and points of the model's feet (only contact phases differ)",
                    ));
                }
            }
            if st.root_motion.pelvis_joint != self.root_motion.pelvis_joint {
                return Err(invalid(
                    format!("{f}.root_motion.pelvis_joint"),
                    "must be the model's pelvis joint",
                ));
            }
            let Some(one) = self.style_model(k) else {
                continue;
            };
            one.validate_one().map_err(|e| match e {
                ModelError::Invalid { field, message, .. } => ModelError::Invalid {
                    path: None,
                    field: format!("{f}.{field}"),
                    message,
                },
                other => other,
            })?;
            if k == 0 && one != top {
                return Err(invalid(
                    "styles[0]",
                    "must equal the top-level fields (the first style)",
                ));
            }
        }
        Ok(())
    }

    /// The skeleton's part of [`ModelFile::validate`].
    fn validate_skeleton(&self) -> Result<(), ModelError> {
        let joints = &self.skeleton.joints;
        if joints.is_empty() {
            return Err(invalid("skeleton.joints", "is empty"));
        }
        at_most("skeleton.joints", joints.len(), MAX_JOINTS, "joints")?;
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
        let mut names: std::collections::HashMap<&str, usize> =
            std::collections::HashMap::with_capacity(joints.len());
        let mut depth = vec![0usize; joints.len()];
        for (i, j) in joints.iter().enumerate() {
            let f = format!("skeleton.joints[{i}]");
            if let Some(problem) = primo_bvh::joint_name_problem(&j.name) {
                return Err(invalid(
                    format!("{f}.name"),
                    format!("{:?} {problem}: BVH could not hold it", j.name),
                ));
            }
            if let Some(first) = names.insert(j.name.as_str(), i) {
                return Err(invalid(
                    format!("{f}.name"),
                    format!("{:?} is also joint {first}'s name", j.name),
                ));
            }
            if let Some(p) = j.parent {
                if p >= i {
                    return Err(invalid(
                        format!("{f}.parent"),
                        format!("{p} does not precede joint {i}"),
                    ));
                }
                depth[i] = depth[p] + 1;
                if depth[i] >= primo_bvh::MAX_DEPTH {
                    return Err(invalid(
                        format!("{f}.parent"),
                        format!(
                            "the joint is nested {} levels deep; BVH readers take at most {}",
                            depth[i] + 1,
                            primo_bvh::MAX_DEPTH
                        ),
                    ));
                }
            }
            for (k, v) in j.offset.iter().enumerate() {
                bounded(&format!("{f}.offset[{k}]"), *v, MAX_LENGTH)?;
            }
            at_most(
                &format!("{f}.end_sites"),
                j.end_sites.len(),
                64,
                "End Sites",
            )?;
            for (e, site) in j.end_sites.iter().enumerate() {
                for (k, v) in site.iter().enumerate() {
                    bounded(&format!("{f}.end_sites[{e}][{k}]"), *v, MAX_LENGTH)?;
                }
            }
            if j.channels.len() > 6 {
                return Err(invalid(
                    format!("{f}.channels"),
                    format!(
                        "has {} channels; a BVH joint has at most 6",
                        j.channels.len()
                    ),
                ));
            }
            let mut parsed = Vec::with_capacity(j.channels.len());
            for (k, c) in j.channels.iter().enumerate() {
                let Some(ch) = primo_bvh::Channel::from_name(c.as_bytes()) else {
                    return Err(invalid(
                        format!("{f}.channels[{k}]"),
                        format!("unknown channel {c:?}"),
                    ));
                };
                if parsed.contains(&ch) {
                    return Err(invalid(
                        format!("{f}.channels[{k}]"),
                        format!("channel {c:?} is listed twice"),
                    ));
                }
                parsed.push(ch);
            }
            if let Some(o) = &j.output_rotation_order {
                let f = format!("{f}.output_rotation_order");
                if !matches!(
                    self.format_version,
                    FORMAT_VERSION_ORDERS | FORMAT_VERSION_ONCE | FORMAT_VERSION_GESTURE
                ) {
                    return Err(invalid(
                        f,
                        format!(
                            "needs format_version {FORMAT_VERSION_ORDERS}, the file says {}",
                            self.format_version
                        ),
                    ));
                }
                if primo_bvh::EulerOrder::parse(o).is_none() {
                    return Err(invalid(
                        f,
                        format!("{o:?} is not a rotation order (three different axes, e.g. ZXY)"),
                    ));
                }
                if parsed.iter().filter(|c| c.is_rotation()).count() != 3 {
                    return Err(invalid(
                        f,
                        "is given for a joint without three rotation channels",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Per joint: the Euler order its BVH output is written in when it is not the one its
    /// channels list (format version 4, `output_rotation_order`), else `None`.
    pub fn output_rotation_orders(&self) -> Vec<Option<primo_bvh::EulerOrder>> {
        self.skeleton
            .joints
            .iter()
            .map(|j| {
                j.output_rotation_order
                    .as_deref()
                    .and_then(primo_bvh::EulerOrder::parse)
            })
            .collect()
    }
}
