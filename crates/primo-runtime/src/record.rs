//! Record: a run of a crowd as BVH clips (portable skeletons, in the model's own length
//! unit), phases and the input glTF export needs.
//!
//! [`record`] keeps a whole run in memory ([`Take`]); long runs are streamed instead, one
//! frame at a time, with [`bvh_header`], [`push_bvh_row`], [`phases_header`] and
//! [`push_phases_line`] (what `primo simulate` does).

use crate::control::Controller;
use crate::crowd::Crowd;
use crate::error::RuntimeError;
use primo_bvh::{Bvh, BvhError, Motion, WriteOptions};

/// One frame's phases.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseRow {
    /// Seconds since the start.
    pub time_secs: f64,
    /// Every character's phase, radians.
    pub phases_rad: Vec<f64>,
    /// Kuramoto dispersion of the group members.
    pub dispersion: f64,
}

/// One character of a take.
#[derive(Debug, Clone, PartialEq)]
pub struct TakeCharacter {
    /// `character_NNN` or `leader_NNN`.
    pub name: String,
    /// Whether it leads.
    pub leader: bool,
    /// Its motion (portable skeleton, model units).
    pub clip: Bvh,
}

/// A recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct Take {
    /// Seconds between frames.
    pub frame_time_secs: f64,
    /// Per character, its clip.
    pub characters: Vec<TakeCharacter>,
    /// Per frame, the phases.
    pub phases: Vec<PhaseRow>,
}

/// The name of character `i` in files.
pub fn character_name(crowd: &Crowd, i: usize) -> String {
    if crowd.is_leader(i) {
        format!("leader_{i:03}")
    } else {
        format!("character_{i:03}")
    }
}

/// Run `crowd` for `frames` frames at `fps` (the first frame is the start), with `controller`
/// setting the inputs when given, and keep everything.
pub fn record(
    crowd: &mut Crowd,
    frames: usize,
    fps: f64,
    mut controller: Option<&mut dyn Controller>,
) -> Result<Take, RuntimeError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(crate::error::param(
            "fps",
            format!("must be > 0, got {fps}"),
        ));
    }
    let n = crowd.len();
    let mut rows: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut phases = Vec::with_capacity(frames);
    let mut row = Vec::new();
    for f in 0..frames {
        if f > 0 {
            match controller.as_deref_mut() {
                Some(c) => crowd.step_with(1.0 / fps, c)?,
                None => crowd.step(1.0 / fps)?,
            }
        }
        for (i, r) in rows.iter_mut().enumerate() {
            crowd.bvh_row(i, &mut row);
            r.extend_from_slice(&row);
        }
        phases.push(PhaseRow {
            time_secs: crowd.time_secs(),
            phases_rad: crowd.phases().to_vec(),
            dispersion: crowd.dispersion(),
        });
    }
    let characters = rows
        .into_iter()
        .enumerate()
        .map(|(i, values)| {
            let skeleton = crowd.bind_skeleton(i).clone();
            let channels = skeleton.channel_count();
            TakeCharacter {
                name: character_name(crowd, i),
                leader: crowd.is_leader(i),
                clip: Bvh {
                    skeleton,
                    motion: Motion {
                        frame_time_secs: 1.0 / fps,
                        channels,
                        values,
                    },
                    warnings: Vec::new(),
                    unit: crowd.character_model(i).unit(),
                },
            }
        })
        .collect();
    Ok(Take {
        frame_time_secs: 1.0 / fps,
        characters,
        phases,
    })
}

impl Take {
    /// `time_secs,phase_0,...,phase_{n-1},dispersion`, one line per frame; a non-finite value
    /// is refused, naming it.
    pub fn phases_csv(&self) -> Result<String, RuntimeError> {
        let mut csv = phases_header(self.characters.len());
        for p in &self.phases {
            push_phases_values(&mut csv, p.time_secs, &p.phases_rad, p.dispersion)?;
        }
        Ok(csv)
    }
}

/// The BVH header of character `i`'s clip of `frames` frames at `fps`.
pub fn bvh_header(
    crowd: &Crowd,
    i: usize,
    frames: usize,
    fps: f64,
    options: WriteOptions,
) -> Result<String, BvhError> {
    primo_bvh::header_string(crowd.bind_skeleton(i), frames, 1.0 / fps, options)
}

/// Append character `i`'s current BVH row (frame number `frame`, for messages) to `line`;
/// `row` is scratch space.
pub fn push_bvh_row(
    crowd: &Crowd,
    i: usize,
    frame: usize,
    row: &mut Vec<f64>,
    line: &mut String,
    options: WriteOptions,
) -> Result<(), BvhError> {
    crowd.bvh_row(i, row);
    primo_bvh::push_row(line, frame, row, options)
}

/// The header line of a phases CSV for `n` characters.
pub fn phases_header(n: usize) -> String {
    use std::fmt::Write as _;
    let mut csv = String::from("time_secs");
    for i in 0..n {
        let _ = write!(csv, ",phase_{i}");
    }
    csv.push_str(",dispersion\n");
    csv
}

/// Append the crowd's current phases line to `csv`.
pub fn push_phases_line(csv: &mut String, crowd: &Crowd) -> Result<(), RuntimeError> {
    push_phases_values(csv, crowd.time_secs(), crowd.phases(), crowd.dispersion())
}

fn push_phases_values(
    csv: &mut String,
    t: f64,
    phases: &[f64],
    dispersion: f64,
) -> Result<(), RuntimeError> {
    use std::fmt::Write as _;
    if !t.is_finite() || !dispersion.is_finite() {
        return Err(crate::error::param(
            "phases",
            format!("a non-finite time or dispersion at t = {t}"),
        ));
    }
    if let Some(i) = phases.iter().position(|p| !p.is_finite()) {
        return Err(crate::error::param(
            "phases",
            format!("phase_{i} is {} at t = {t}", phases[i]),
        ));
    }
    let _ = write!(csv, "{t}");
    for p in phases {
        let _ = write!(csv, ",{p}");
    }
    let _ = writeln!(csv, ",{dispersion}");
    Ok(())
}
