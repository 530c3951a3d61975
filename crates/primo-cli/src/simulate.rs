//! `primo simulate MODEL... --out DIR`: a group of characters playing learned primitives.

use crate::limits::{self, num};
use crate::outdir::OutDir;
use anyhow::{Context, Result, bail};
use primo_bvh::{BvhError, WriteOptions};
use primo_runtime::record::{bvh_header, phases_header, push_bvh_row, push_phases_line};
use primo_runtime::scenario::{Scenario, paper};
use primo_runtime::{Crowd, CrowdParams, Graph, GraphKind, Primitive, parse_events};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Arguments of `primo simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Model files (characters play them in turn).
    #[arg(required = true)]
    models: Vec<PathBuf>,
    /// Number of characters, the leader included.
    #[arg(long, default_value_t = 3, allow_hyphen_values = true)]
    characters: i64,
    /// all, chain, ring, star, or an edge-list file over the group members.
    #[arg(long, default_value = "all")]
    graph: String,
    /// Group coupling gain.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    k: f64,
    /// Make the last character a leader that drives the others with this gain.
    #[arg(long)]
    leader_alpha: Option<f64>,
    /// Simulated seconds.
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// Frames per second of the output.
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// Seed of the random initial phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Events file (see primo_dynamics::events for the format).
    #[arg(long)]
    events: Option<PathBuf>,
    /// Distance between characters, model units.
    #[arg(long, default_value_t = 100.0)]
    spacing: f64,
    /// One of the paper's scenarios, movie1 .. movie9 (sets graph, characters, k, leader, events).
    #[arg(long, conflicts_with_all = ["graph", "k", "leader_alpha", "characters", "events"])]
    scenario: Option<String>,
    /// Output directory: written to a temporary sibling, then swapped in. An existing directory
    /// is replaced only if it holds nothing but files primo wrote there; a symbolic link is
    /// refused (README "Output directories").
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// A BVH writing error with the file, and for a non-finite value its frame and channel.
pub fn bvh_error(
    file: &str,
    skeleton: &primo_bvh::Skeleton,
    fps: f64,
    e: BvhError,
) -> anyhow::Error {
    match e {
        BvhError::NonFinite {
            frame,
            channel,
            value,
        } => {
            let label = skeleton
                .joints
                .iter()
                .find_map(|j| {
                    let k = channel.checked_sub(j.first_channel)?;
                    j.channels.get(k).map(|c| format!("{} {c}", j.name))
                })
                .unwrap_or_else(|| format!("channel {channel}"));
            anyhow::anyhow!(
                "{file}: frame {frame} (t = {:.4} s): {label} is {value}; BVH holds finite numbers only (are the model's values or --spacing too large?)",
                frame as f64 / fps
            )
        }
        other => anyhow::Error::new(other).context(format!("writing {file}")),
    }
}

/// Most output files `simulate` keeps open at once; larger crowds are written in batches of
/// characters, each batch re-running the (deterministic) simulation from a copy of the start.
pub const OPEN_FILES: usize = 256;

/// What [`stream`] measured.
pub struct Streamed {
    /// Dispersion at the first and last frame.
    pub dispersion: (f64, f64),
    /// File names written, in order.
    pub files: Vec<String>,
}

/// Simulate `frames` frames and write `character_NNN.bvh` and `phases.csv` into `out` as the
/// rows are produced (each BVH header carries the frame count before the first row).
pub fn stream(out: &mut OutDir, start: &Crowd, frames: usize, fps: f64) -> Result<Streamed> {
    stream_batched(out, start, frames, fps, OPEN_FILES)
}

/// [`stream`] with `batch` open files at most.
fn stream_batched(
    out: &mut OutDir,
    start: &Crowd,
    frames: usize,
    fps: f64,
    batch: usize,
) -> Result<Streamed> {
    use std::io::Write as _;
    let n = start.len();
    let options = WriteOptions::default();
    let mut names: Vec<String> = (0..n).map(|i| format!("character_{i:03}.bvh")).collect();
    let mut dispersion = (0.0, 0.0);
    let mut line = String::new();
    let mut row = Vec::new();
    for first in (0..n).step_by(batch) {
        let last = (first + batch).min(n);
        let mut crowd = start.clone();
        let mut writers = Vec::with_capacity(last - first);
        for i in first..last {
            let sk = crowd.output_skeleton(i);
            let header = bvh_header(&crowd, i, frames, fps, options)
                .map_err(|e| bvh_error(&out.shown(&names[i]), sk, fps, e))?;
            let mut w = out.create(&names[i])?;
            w.write_all(header.as_bytes())
                .with_context(|| format!("writing {}", out.shown(&names[i])))?;
            writers.push(w);
        }
        let mut csv = if first == 0 {
            let mut w = out.create("phases.csv")?;
            w.write_all(phases_header(n).as_bytes())
                .with_context(|| format!("writing {}", out.shown("phases.csv")))?;
            Some(w)
        } else {
            None
        };
        for f in 0..frames {
            if f > 0 {
                crowd.step(1.0 / fps)?;
            }
            for (w, i) in writers.iter_mut().zip(first..last) {
                line.clear();
                push_bvh_row(&crowd, i, f, &mut row, &mut line, options).map_err(|e| {
                    bvh_error(&out.shown(&names[i]), crowd.output_skeleton(i), fps, e)
                })?;
                w.write_all(line.as_bytes())
                    .with_context(|| format!("writing {}", out.shown(&names[i])))?;
            }
            if let Some(w) = &mut csv {
                line.clear();
                push_phases_line(&mut line, &crowd)
                    .with_context(|| format!("writing {}", out.shown("phases.csv")))?;
                w.write_all(line.as_bytes())
                    .with_context(|| format!("writing {}", out.shown("phases.csv")))?;
                let d = crowd.dispersion();
                if f == 0 {
                    dispersion.0 = d;
                }
                dispersion.1 = d;
            }
        }
        for (w, i) in writers.into_iter().zip(first..last) {
            out.finish(&names[i], w)?;
        }
        if let Some(w) = csv {
            out.finish("phases.csv", w)?;
        }
    }
    names.push("phases.csv".into());
    Ok(Streamed {
        dispersion,
        files: names,
    })
}

/// Run `primo simulate`.
pub fn run(a: Args) -> Result<()> {
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        bail!("--seconds must be > 0, got {}", num(a.seconds));
    }
    if !(a.fps.is_finite() && a.fps >= 1.0 && a.fps <= 1000.0) {
        bail!("--fps must be between 1 and 1000, got {}", num(a.fps));
    }
    let frames = limits::frame_count(a.seconds, a.fps)?;
    // Refuse a bad --out before any work.
    OutDir::check(&a.out)?;
    let models: Vec<Primitive> = a
        .models
        .iter()
        .map(|m| Primitive::read(m).with_context(|| format!("loading model {}", m.display())))
        .collect::<Result<_>>()?;
    let setup = match &a.scenario {
        Some(s) => paper(s)?,
        None => {
            if a.characters < 1 {
                bail!("--characters must be at least 1, got {}", a.characters);
            }
            let total = usize::try_from(a.characters).unwrap_or(usize::MAX);
            limits::check_memory(
                Crowd::estimate_bytes(&models, total),
                &format!("--characters {total}"),
            )?;
            let members = total - usize::from(a.leader_alpha.is_some());
            if members < 1 {
                bail!("--characters {total} leaves no group member besides the leader");
            }
            let graph = match GraphKind::parse(&a.graph) {
                Some(kind) => Graph::standard(kind, members)
                    .with_context(|| format!("--graph {} with {members} members", a.graph))?,
                None => {
                    let path = Path::new(&a.graph);
                    if !path.is_file() {
                        bail!(
                            "--graph `{}`: not all, chain, ring, star or an edge-list file",
                            a.graph
                        );
                    }
                    let text =
                        limits::read_text(path, limits::MAX_EDGE_FILE_BYTES, "an edge list")?;
                    let g = Graph::parse_edges(&text, Some(members))
                        .map_err(|e| e.in_file(a.graph.clone()))
                        .with_context(|| format!("--graph {}", a.graph))?;
                    if g.len() != members {
                        bail!(
                            "{}: the graph has {} members but --characters gives {members}",
                            a.graph,
                            g.len()
                        );
                    }
                    g
                }
            };
            if !a.k.is_finite() {
                bail!("--k must be finite");
            }
            let events = match &a.events {
                Some(p) => {
                    let text =
                        limits::read_text(p, limits::MAX_EVENTS_FILE_BYTES, "an events file")?;
                    parse_events(&text, total).map_err(|e| e.in_file(p.display().to_string()))?
                }
                None => Vec::new(),
            };
            Scenario {
                name: "custom".into(),
                label: format!("{} members, k = {}", members, num(a.k)),
                graph,
                k: a.k,
                leader_alpha: a.leader_alpha,
                events,
            }
        }
    };
    let mut params: CrowdParams = setup.params();
    params.seed = a.seed;
    params.spacing = a.spacing;
    let crowd = Crowd::new(models.clone(), params)?;
    let n = crowd.len();
    let bar = crate::output::spinner("simulating");
    let mut out = OutDir::begin(&a.out)?;
    let streamed = stream(&mut out, &crowd, frames, a.fps)?;
    out.commit()?;
    bar.finish_and_clear();
    let (initial, final_dispersion) = streamed.dispersion;
    let names: Vec<String> = streamed
        .files
        .iter()
        .map(|f| a.out.join(f).display().to_string())
        .collect();
    if a.json {
        return crate::output::print_json(&json!({
            "scenario": a.scenario,
            "description": setup.label,
            "characters": n,
            "seconds": a.seconds,
            "fps": a.fps,
            "initial_dispersion": initial,
            "final_dispersion": final_dispersion,
            "files": names,
        }));
    }
    println!(
        "{}: {} characters, {} s at {} fps",
        setup.label,
        n,
        num(a.seconds),
        num(a.fps)
    );
    println!("dispersion {initial:.4} -> {final_dispersion:.3e}");
    println!(
        "wrote {} BVH files and phases.csv into {}",
        n,
        a.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writing in batches (re-running the simulation per batch) gives the same bytes as one
    /// pass.
    #[test]
    fn batches_write_the_same_files_as_one_pass() {
        let golden = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/golden/model_v1.primo.json"
        );
        let models = vec![Primitive::read(golden).unwrap()];
        let mut params = CrowdParams::new(Graph::standard(GraphKind::Ring, 5).unwrap(), 0.7);
        params.seed = 3;
        let crowd = Crowd::new(models.clone(), params).unwrap();
        let dir = std::env::temp_dir().join(format!("primo-batches-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut read = Vec::new();
        for batch in [OPEN_FILES, 2, 1] {
            let target = dir.join(format!("b{batch}"));
            let mut out = OutDir::begin(&target).unwrap();
            let s = stream_batched(&mut out, &crowd, 31, 30.0, batch).unwrap();
            out.commit().unwrap();
            assert_eq!(s.files.len(), 6);
            read.push(
                s.files
                    .iter()
                    .map(|f| std::fs::read(target.join(f)).unwrap())
                    .collect::<Vec<_>>(),
            );
        }
        assert!(read[0] == read[1] && read[1] == read[2]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
