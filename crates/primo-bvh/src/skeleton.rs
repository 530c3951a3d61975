//! Skeleton hierarchy and motion data.

use crate::channel::{Axis, Channel, EulerOrder};
use nalgebra::Vector3;

/// One ROOT or JOINT entry of the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The joint's name as written in the file.
    pub name: String,
    /// Index of the parent joint; `None` for a ROOT.
    pub parent: Option<usize>,
    /// Offset from the parent joint, in the file's length unit.
    pub offset: Vector3<f64>,
    /// The animated channels in file order.
    pub channels: Vec<Channel>,
    /// Offsets of the `End Site` entries below this joint.
    pub end_sites: Vec<Vector3<f64>>,
    /// Index of this joint's first channel within a motion row.
    pub first_channel: usize,
}

impl Joint {
    /// The rotation channels' axes in the order they are applied.
    pub fn rotation_axes(&self) -> impl Iterator<Item = Axis> + '_ {
        self.channels.iter().filter_map(|c| match c {
            Channel::Rotation(a) => Some(*a),
            Channel::Position(_) => None,
        })
    }

    /// The Euler order when the joint has exactly three distinct rotation channels.
    pub fn euler_order(&self) -> Option<EulerOrder> {
        let axes: Vec<Axis> = self.rotation_axes().collect();
        if axes.len() == 3 {
            EulerOrder::parse(&axes.iter().map(|a| a.letter()).collect::<String>())
        } else {
            None
        }
    }

    /// True when the joint has at least one position channel.
    pub fn has_position_channels(&self) -> bool {
        self.channels.iter().any(|c| !c.is_rotation())
    }
}

/// The joint hierarchy. Joints are stored in file order, so a parent always precedes its
/// children and one pass over `joints` visits every joint after its parent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Skeleton {
    /// All ROOT and JOINT entries in file order.
    pub joints: Vec<Joint>,
}

impl Skeleton {
    /// Whether joint `j` lies below joint `ancestor` (a child, grandchild, ...; not itself).
    /// Indices out of range are below nothing.
    pub fn descends_from(&self, j: usize, ancestor: usize) -> bool {
        let mut i = j;
        while let Some(p) = self.joints.get(i).and_then(|x| x.parent) {
            if p == ancestor {
                return true;
            }
            i = p;
        }
        false
    }

    /// Number of channels in one motion row.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Number of `End Site` entries.
    pub fn end_site_count(&self) -> usize {
        self.joints.iter().map(|j| j.end_sites.len()).sum()
    }

    /// Index of the joint with this name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Indices of the direct children of joint `index` (a scan of every joint: use
    /// [`Skeleton::child_lists`] to visit a whole hierarchy).
    pub fn children(&self, index: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == Some(index))
            .map(|(i, _)| i)
    }

    /// Every joint's direct children, in file order (one pass: linear in the joint count,
    /// where calling [`Skeleton::children`] for every joint is quadratic).
    pub fn child_lists(&self) -> Vec<Vec<usize>> {
        let mut lists = vec![Vec::new(); self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent
                && let Some(l) = lists.get_mut(p)
            {
                l.push(i);
            }
        }
        lists
    }

    /// Recompute `first_channel` of every joint from the channel lists.
    pub(crate) fn renumber_channels(&mut self) {
        let mut next = 0;
        for j in &mut self.joints {
            j.first_channel = next;
            next += j.channels.len();
        }
    }
}

/// The vertical axis of a clip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpAxis {
    /// +Y is up (CMU, Bandai Namco, most exporters).
    Y,
    /// +Z is up (some Meta FAIR and 3ds Max exports).
    Z,
}

impl UpAxis {
    /// `"y"` or `"z"`.
    pub fn as_str(self) -> &'static str {
        match self {
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        }
    }
}

/// The length unit of offsets and position channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Centimetres (the default: BVH has no unit field and most clips are close to it).
    Centimetres,
    /// Metres.
    Metres,
    /// Inches.
    Inches,
}

impl LengthUnit {
    /// How many metres one unit is.
    pub fn metres_per_unit(self) -> f64 {
        match self {
            LengthUnit::Centimetres => 0.01,
            LengthUnit::Metres => 1.0,
            LengthUnit::Inches => 0.0254,
        }
    }

    /// `"cm"`, `"m"` or `"in"`.
    pub fn as_str(self) -> &'static str {
        match self {
            LengthUnit::Centimetres => "cm",
            LengthUnit::Metres => "m",
            LengthUnit::Inches => "in",
        }
    }
}

/// Motion data: one row of channel values per frame, in the file's units (degrees and the
/// length unit), row-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// Seconds between frames.
    pub frame_time_secs: f64,
    /// Channels per row.
    pub channels: usize,
    /// `frames * channels` values.
    pub values: Vec<f64>,
}

impl Motion {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.values.len().checked_div(self.channels).unwrap_or(0)
    }

    /// One frame's values (`frame < frames()`, else an empty slice).
    pub fn row(&self, frame: usize) -> &[f64] {
        let start = frame * self.channels;
        self.values.get(start..start + self.channels).unwrap_or(&[])
    }

    /// One frame's values, mutable.
    pub fn row_mut(&mut self, frame: usize) -> &mut [f64] {
        let start = frame * self.channels;
        let end = start + self.channels;
        if end <= self.values.len() {
            &mut self.values[start..end]
        } else {
            &mut []
        }
    }
}

/// A parsed BVH clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// The hierarchy.
    pub skeleton: Skeleton,
    /// The motion rows.
    pub motion: Motion,
    /// Things the parser tolerated (frame-count mismatch, an incomplete last row, ...).
    pub warnings: Vec<String>,
    /// Length unit of offsets and positions (BVH does not say; centimetres unless set).
    pub unit: LengthUnit,
}

impl Bvh {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.motion.frames()
    }

    /// Seconds between frames.
    pub fn frame_time_secs(&self) -> f64 {
        self.motion.frame_time_secs
    }

    /// `frames * frame_time_secs`.
    pub fn duration_secs(&self) -> f64 {
        self.frames() as f64 * self.motion.frame_time_secs
    }
}
