//! `primo simulate MODEL... --out DIR`: a group of characters playing learned primitives.

use anyhow::{Context, Result, bail};
use primo_bvh::{Bvh, LengthUnit, Motion, WriteOptions};
use primo_dynamics::{Event, EventKind, Graph, GraphKind, parse_events};
use primo_model::Primitive;
use primo_runtime::{Crowd, CrowdParams};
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
    /// Output directory (written to a temporary directory, then renamed).
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// A resolved simulation setup.
pub struct Setup {
    /// Group graph (members only).
    pub graph: Graph,
    /// Gain.
    pub k: f64,
    /// Leader gain.
    pub leader_alpha: Option<f64>,
    /// Events.
    pub events: Vec<Event>,
    /// Description.
    pub label: String,
}

/// The paper's nine scenarios (section 5): three characters all-to-all or in a chain, and five
/// characters (four members coupled all-to-all plus a leader).
pub fn scenario(name: &str) -> Result<Setup> {
    let all = |n| Graph::standard(GraphKind::AllToAll, n);
    let chain = |n| Graph::standard(GraphKind::Chain, n);
    let perturb = |who: usize| {
        vec![
            Event {
                time_secs: 0.0,
                kind: EventKind::Coupling(false),
            },
            Event {
                time_secs: 5.0,
                kind: EventKind::Coupling(true),
            },
            Event {
                time_secs: 12.0,
                kind: EventKind::PerturbPhase {
                    oscillator: who,
                    angle_rad: std::f64::consts::FRAC_PI_2,
                },
            },
        ]
    };
    let (graph, k, leader_alpha, events, label) = match name {
        "movie1" => (
            all(3)?,
            0.334,
            None,
            vec![],
            "all-to-all, 3 characters, k = 0.334 (meets k > 1/3)",
        ),
        "movie2" => (
            all(3)?,
            0.111,
            None,
            vec![],
            "all-to-all, 3 characters, k = 0.111 (violates the bound)",
        ),
        "movie3" => (
            all(3)?,
            -2.0,
            None,
            vec![],
            "all-to-all, 3 characters, k = -2.0 (repulsive)",
        ),
        "movie4" => (
            chain(3)?,
            1.0,
            None,
            vec![],
            "chain, 3 characters, k = 1.0 (exactly at the bound k > 1)",
        ),
        "movie5" => (
            chain(3)?,
            0.333,
            None,
            vec![],
            "chain, 3 characters, k = 0.333 (violates the bound)",
        ),
        "movie6" => (
            all(4)?,
            0.01,
            Some(0.0),
            vec![],
            "4 members + leader, k = 0.01, alpha = 0",
        ),
        "movie7" => (
            all(4)?,
            0.01,
            Some(1.0),
            vec![],
            "4 members + leader, k = 0.01, alpha = 1",
        ),
        "movie8" => (
            all(4)?,
            0.2,
            Some(0.25),
            perturb(4),
            "4 members + leader, k = 0.2, alpha = 0.25; coupling on at 5 s, leader perturbed at 12 s",
        ),
        "movie9" => (
            all(4)?,
            0.2,
            Some(0.25),
            perturb(0),
            "4 members + leader, k = 0.2, alpha = 0.25; coupling on at 5 s, member 0 perturbed at 12 s",
        ),
        other => bail!("unknown scenario `{other}`: expected movie1 .. movie9"),
    };
    Ok(Setup {
        graph,
        k,
        leader_alpha,
        events,
        label: label.to_string(),
    })
}

/// Run a crowd and collect per-character BVH rows and per-frame phases.
pub struct Recording {
    /// Rows per character per frame.
    pub rows: Vec<Vec<f64>>,
    /// (time, phases, dispersion) per frame.
    pub phases: Vec<(f64, Vec<f64>, f64)>,
    /// Characters.
    pub n: usize,
}

impl Recording {
    /// Each character's motion as a clip (character `i` plays `models[i % models.len()]`).
    pub fn clips(&self, models: &[Primitive], fps: f64) -> Vec<Bvh> {
        self.rows
            .iter()
            .enumerate()
            .map(|(i, rows)| {
                let skeleton = models[i % models.len()].file.bvh_skeleton();
                let channels = skeleton.channel_count();
                Bvh {
                    skeleton,
                    motion: Motion {
                        frame_time_secs: 1.0 / fps,
                        channels,
                        values: rows.clone(),
                    },
                    warnings: Vec::new(),
                    unit: LengthUnit::Centimetres,
                }
            })
            .collect()
    }

    /// `time_secs,phase_0,...,phase_{n-1},dispersion`, one line per frame.
    pub fn phases_csv(&self) -> String {
        use std::fmt::Write as _;
        let mut csv = String::from("time_secs");
        for i in 0..self.n {
            let _ = write!(csv, ",phase_{i}");
        }
        csv.push_str(",dispersion\n");
        for (t, ph, d) in &self.phases {
            let _ = write!(csv, "{t}");
            for p in ph {
                let _ = write!(csv, ",{p}");
            }
            let _ = writeln!(csv, ",{d}");
        }
        csv
    }
}

/// Simulate `seconds` at `fps` frames per second, recording every frame.
pub fn record(crowd: &mut Crowd, seconds: f64, fps: f64) -> Result<Recording> {
    let frames = (seconds * fps).round() as usize + 1;
    let n = crowd.len();
    let mut rows: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut phases = Vec::with_capacity(frames);
    let mut row = Vec::new();
    for f in 0..frames {
        if f > 0 {
            crowd.step(1.0 / fps)?;
        }
        for (i, r) in rows.iter_mut().enumerate() {
            crowd.bvh_row(i, &mut row);
            r.extend_from_slice(&row);
        }
        phases.push((
            crowd.time_secs(),
            crowd.phases().to_vec(),
            crowd.dispersion(),
        ));
    }
    Ok(Recording { rows, phases, n })
}

const MARKER: &str = ".primo-simulate";

/// Write files into `dir` through a temporary sibling directory and a rename. An existing
/// `dir` is replaced only if an earlier run of primo made it (it holds the marker file).
pub fn write_dir_atomically(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<()> {
    if dir.exists() && !dir.join(MARKER).is_file() {
        let empty = std::fs::read_dir(dir)
            .map(|mut d| d.next().is_none())
            .unwrap_or(false);
        if !empty {
            bail!(
                "{} exists and was not written by primo simulate: choose another --out",
                dir.display()
            );
        }
    }
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = parent.join(format!(".{name}.tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let result = (|| -> Result<()> {
        std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        std::fs::write(tmp.join(MARKER), b"written by primo simulate\n")?;
        for (f, bytes) in files {
            std::fs::write(tmp.join(f), bytes).with_context(|| format!("writing {f}"))?;
        }
        if dir.exists() {
            std::fs::remove_dir_all(dir).with_context(|| format!("replacing {}", dir.display()))?;
        }
        std::fs::rename(&tmp, dir).with_context(|| format!("renaming into {}", dir.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// Run `primo simulate`.
pub fn run(a: Args) -> Result<()> {
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        bail!("--seconds must be > 0, got {}", a.seconds);
    }
    if !(a.fps.is_finite() && a.fps >= 1.0 && a.fps <= 1000.0) {
        bail!("--fps must be between 1 and 1000, got {}", a.fps);
    }
    let models: Vec<Primitive> = a
        .models
        .iter()
        .map(|m| Primitive::read(m).with_context(|| format!("loading model {}", m.display())))
        .collect::<Result<_>>()?;
    let setup = match &a.scenario {
        Some(s) => scenario(s)?,
        None => {
            if a.characters < 1 {
                bail!("--characters must be at least 1, got {}", a.characters);
            }
            let total = a.characters as usize;
            let members = total - usize::from(a.leader_alpha.is_some());
            if members < 1 {
                bail!("--characters {total} leaves no group member besides the leader");
            }
            let graph = match GraphKind::parse(&a.graph) {
                Some(kind) => Graph::standard(kind, members)
                    .with_context(|| format!("--graph {} with {members} members", a.graph))?,
                None => {
                    let text = std::fs::read_to_string(&a.graph).with_context(|| {
                        format!(
                            "--graph `{}`: not all, chain, ring, star or a readable edge-list file",
                            a.graph
                        )
                    })?;
                    let g = Graph::parse_edges(&text, Some(members))
                        .map_err(|e| e.in_file(a.graph.clone()))?;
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
                    let text = std::fs::read_to_string(p)
                        .with_context(|| format!("reading {}", p.display()))?;
                    parse_events(&text, total).map_err(|e| e.in_file(p.display().to_string()))?
                }
                None => Vec::new(),
            };
            Setup {
                graph,
                k: a.k,
                leader_alpha: a.leader_alpha,
                events,
                label: format!("{} members, k = {}", members, a.k),
            }
        }
    };
    let mut params = CrowdParams::new(setup.graph, setup.k);
    params.leader_alpha = setup.leader_alpha;
    params.events = setup.events;
    params.seed = a.seed;
    params.spacing = a.spacing;
    let mut crowd = Crowd::new(models.clone(), params)?;
    let bar = crate::output::spinner("simulating");
    let rec = record(&mut crowd, a.seconds, a.fps)?;
    bar.finish_and_clear();
    let mut files: Vec<(String, Vec<u8>)> = rec
        .clips(&models, a.fps)
        .iter()
        .enumerate()
        .map(|(i, bvh)| {
            (
                format!("character_{i:03}.bvh"),
                primo_bvh::write_string(bvh, WriteOptions::default()).into_bytes(),
            )
        })
        .collect();
    files.push(("phases.csv".into(), rec.phases_csv().into_bytes()));
    write_dir_atomically(&a.out, &files)?;
    let final_dispersion = rec.phases.last().map(|p| p.2).unwrap_or(0.0);
    let initial = rec.phases.first().map(|p| p.2).unwrap_or(0.0);
    let names: Vec<String> = files
        .iter()
        .map(|f| a.out.join(&f.0).display().to_string())
        .collect();
    if a.json {
        return crate::output::print_json(&json!({
            "scenario": a.scenario,
            "description": setup.label,
            "characters": rec.n,
            "seconds": a.seconds,
            "fps": a.fps,
            "initial_dispersion": initial,
            "final_dispersion": final_dispersion,
            "files": names,
        }));
    }
    println!(
        "{}: {} characters, {} s at {} fps",
        setup.label, rec.n, a.seconds, a.fps
    );
    println!("dispersion {initial:.4} -> {final_dispersion:.3e}");
    println!(
        "wrote {} BVH files and phases.csv into {}",
        rec.n,
        a.out.display()
    );
    Ok(())
}
