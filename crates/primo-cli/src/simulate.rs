//! `primo simulate MODEL... --out DIR`: a group of characters playing learned primitives.

use crate::limits::{self, num};
use crate::outdir::OutDir;
use anyhow::{Context, Result, bail};
use primo_bvh::{BvhError, WriteOptions};
use primo_runtime::build::length_unit;
use primo_runtime::navigation::{AgentPlan, NavParams, Navigation};
use primo_runtime::paths::parse_paths;
use primo_runtime::record::{bvh_header, phases_header, push_bvh_row, push_phases_line};
use primo_runtime::scenario::{NAVIGATION, PAPER, navigation_for, paper};
use primo_runtime::{CharacterModel, Crowd, CrowdParams, Greeting, Primitive, parse_events};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `primo simulate`.
#[derive(clap::Args)]
#[command(
    mut_arg("k", |a| a.help("Group coupling gain [default: 1; 0 with --paths; a scenario's own]")),
    mut_arg("leader_alpha", |a| a.help("Make the last character a leader that drives the others with this gain")),
)]
pub struct Args {
    /// Model files (characters play them in turn); a character set plays its first gait,
    /// `SET.primo.json#NAME` its behaviour NAME.
    #[arg(required = true)]
    models: Vec<PathBuf>,
    /// Number of characters, the leader included [default: 3; a navigation scenario's own].
    #[arg(long, allow_hyphen_values = true)]
    characters: Option<i64>,
    #[arg(long, help = format!("{} over the group members [default: all]", crate::graph_arg::graph_help()))]
    graph: Option<String>,
    #[command(flatten)]
    coupling: crate::graph_arg::CouplingArgs,
    /// Simulated seconds [default: 20; with navigation (a navigation scenario or --paths), until
    /// every goal is reached (a dry run finds when) and 4 s of standing, at least 20]
    #[arg(long)]
    seconds: Option<f64>,
    /// Frames per second of the output.
    #[arg(long, default_value_t = 60.0)]
    fps: f64,
    /// Seed of the random initial phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Events file: one event a line, `TIME ACTION ...` (example: data/events_example.txt;
    /// README "Events").
    ///
    /// TIME is in seconds from the start; `#` starts a comment. Actions: `coupling on|off`
    /// (all coupling); `k VALUE` (the group gain); `alpha VALUE` (every leader's gain);
    /// `perturb CHARACTER ANGLE [over SECS]` (rotates that character's phase by ANGLE,
    /// radians or degrees with a `deg` suffix, spread over 0.5 s unless `over SECS` says
    /// otherwise; `over 0` is at once); `omega CHARACTER|all RAD_PER_SEC` (eigenfrequency);
    /// `state CHARACTER X Y` (sets the oscillator's state). Characters count from 0; a
    /// leader comes after the group members. With a model of several styles also
    /// `style CHARACTER|all NAME=W,... [over SECS]`: a morph to those weights.
    #[arg(long)]
    events: Option<PathBuf>,
    /// Style weights of every character, e.g. `elderly=0.7,normal=0.3` (models of several
    /// styles, `primo train A.bvh B.bvh ...`) [default: the model's first style].
    #[arg(long)]
    style: Option<String>,
    /// Distance between characters, model units.
    #[arg(long, default_value_t = 100.0)]
    spacing: f64,
    /// A set-up: one of the paper's, movie1 .. movie9 (sets graph, characters, k, leader,
    /// events), or a navigation one: circle (characters on a circle walk to the antipodal
    /// point), crossing (two groups cross at right angles), follow-path (members follow a
    /// leader along a curved path, coupled to it), greeting (pairs meet, one waves, one bows,
    /// both walk on: a character set with a gesture and a move); these take --characters,
    /// --k, --radius;
    /// or styles-morph (a model of several styles with `normal` and `exhausted`: six
    /// characters in mixed styles, one morphing from normal to exhausted over 5 s).
    #[arg(long)]
    scenario: Option<String>,
    /// Characters walk where a paths file sends them (JSON: per character a start, a heading
    /// and waypoints, or a leader to follow; README "Navigation"). Takes --graph, --k,
    /// --leader-alpha (the last entry leads).
    #[arg(long, conflicts_with_all = ["scenario", "characters", "spacing"])]
    paths: Option<PathBuf>,
    /// The least avoidance radius in the model's length unit (navigation): each character's
    /// is this or its body's sweep over the gait cycle, whichever is wider [default: 0.3 m,
    /// or the paths file's].
    #[arg(long)]
    radius: Option<f64>,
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

/// What the navigation measured over a run.
pub struct NavSummary {
    /// The avoidance radius, model units.
    pub radius: f64,
    /// Characters with a goal.
    pub goals: usize,
    /// Characters that reached it.
    pub goals_reached: usize,
    /// The smallest distance between two roots, model units (`None`: none came near).
    pub min_distance: Option<f64>,
}

/// What [`stream`] measured.
pub struct Streamed {
    /// Dispersion at the first and last frame.
    pub dispersion: (f64, f64),
    /// File names written, in order.
    pub files: Vec<String>,
    /// With navigation, what it measured.
    pub navigation: Option<NavSummary>,
    /// The greeting scenario's pairs: how many, how many greeted, how many walked on.
    pub greeting: Option<(usize, usize, usize)>,
    /// A paths file's `at_goal`: how many characters had one, how many played it.
    pub at_goal: Option<(usize, usize)>,
}

/// Simulate `frames` frames (with `navigation` steering, when given) and write
/// `character_NNN.bvh` and `phases.csv` into `out` as the rows are produced (each BVH header
/// carries the frame count before the first row).
pub fn stream(
    out: &mut OutDir,
    start: &Crowd,
    navigation: Option<&Navigation>,
    driver: Option<&Driver>,
    frames: usize,
    fps: f64,
) -> Result<Streamed> {
    stream_batched(out, start, navigation, driver, frames, fps, OPEN_FILES)
}

/// [`stream`] with `batch` open files at most. The crowd is stepped once, whatever the count
/// (issue 33: re-running it per batch made `simulate` quadratic in the crowd). With more
/// characters than `batch`, each group of `batch` characters has its rows written, frame by
/// frame, into one spool file in the output's temporary directory; after the run each group's
/// files are written from its spool (read once, in order) and the spool is deleted. The bytes
/// are those of one pass with every file open.
fn stream_batched(
    out: &mut OutDir,
    start: &Crowd,
    navigation: Option<&Navigation>,
    driver: Option<&Driver>,
    frames: usize,
    fps: f64,
    batch: usize,
) -> Result<Streamed> {
    use std::io::{BufRead as _, Write as _};
    let n = start.len();
    let batch = batch.max(1);
    let options = WriteOptions::default();
    let mut names: Vec<String> = (0..n).map(|i| format!("character_{i:03}.bvh")).collect();
    let mut dispersion = (0.0, 0.0);
    let mut line = String::new();
    let mut row = Vec::new();
    let mut crowd = start.clone();
    let mut nav = navigation.cloned();
    if let Some(n) = &mut nav {
        n.set_parallel(true);
    }
    let mut driver = driver.cloned();
    let header = |out: &OutDir, crowd: &Crowd, i: usize, name: &str| {
        bvh_header(crowd, i, frames, fps, options)
            .map_err(|e| bvh_error(&out.shown(name), crowd.bind_skeleton(i), fps, e))
    };
    // One writer per character when they fit, else one spool per group.
    let spooled = n > batch;
    let groups = n.div_ceil(batch);
    let spool_names: Vec<String> = (0..groups).map(|g| format!("spool_{g:05}.tmp")).collect();
    let mut writers = Vec::with_capacity(if spooled { groups } else { n });
    if spooled {
        for name in &spool_names {
            writers.push(out.create(name)?);
        }
    } else {
        for (i, name) in names.iter().enumerate() {
            let h = header(out, &crowd, i, name)?;
            let mut w = out.create(name)?;
            w.write_all(h.as_bytes())
                .with_context(|| format!("writing {}", out.shown(name)))?;
            writers.push(w);
        }
    }
    let mut csv = out.create("phases.csv")?;
    csv.write_all(phases_header(n).as_bytes())
        .with_context(|| format!("writing {}", out.shown("phases.csv")))?;
    for f in 0..frames {
        if f > 0 {
            if let (Some(d), Some(n)) = (&mut driver, &mut nav) {
                d.update(&mut crowd, n)?;
            }
            match &mut nav {
                Some(n) => crowd.step_with(1.0 / fps, n)?,
                None => crowd.step(1.0 / fps)?,
            }
        }
        for i in 0..n {
            line.clear();
            push_bvh_row(&crowd, i, f, &mut row, &mut line, options)
                .map_err(|e| bvh_error(&out.shown(&names[i]), crowd.bind_skeleton(i), fps, e))?;
            let (w, shown) = if spooled {
                (&mut writers[i / batch], &spool_names[i / batch])
            } else {
                (&mut writers[i], &names[i])
            };
            w.write_all(line.as_bytes())
                .with_context(|| format!("writing {}", out.shown(shown)))?;
        }
        line.clear();
        push_phases_line(&mut line, &crowd)
            .with_context(|| format!("writing {}", out.shown("phases.csv")))?;
        csv.write_all(line.as_bytes())
            .with_context(|| format!("writing {}", out.shown("phases.csv")))?;
        let d = crowd.dispersion();
        if f == 0 {
            dispersion.0 = d;
        }
        dispersion.1 = d;
    }
    out.finish("phases.csv", csv)?;
    if spooled {
        for (g, w) in writers.into_iter().enumerate() {
            out.finish(&spool_names[g], w)?;
            let members = g * batch..((g + 1) * batch).min(n);
            let mut files = Vec::with_capacity(members.len());
            for i in members.clone() {
                let h = header(out, &crowd, i, &names[i])?;
                let mut w = out.create(&names[i])?;
                w.write_all(h.as_bytes())
                    .with_context(|| format!("writing {}", out.shown(&names[i])))?;
                files.push(w);
            }
            let shown = out.shown(&spool_names[g]);
            let mut spool = std::io::BufReader::with_capacity(
                1 << 20,
                out.open(&spool_names[g])
                    .with_context(|| format!("reading {shown}"))?,
            );
            let mut buf = Vec::new();
            for _ in 0..frames {
                for (k, i) in members.clone().enumerate() {
                    buf.clear();
                    spool
                        .read_until(b'\n', &mut buf)
                        .with_context(|| format!("reading {shown}"))?;
                    files[k]
                        .write_all(&buf)
                        .with_context(|| format!("writing {}", out.shown(&names[i])))?;
                }
            }
            drop(spool);
            for (w, i) in files.into_iter().zip(members) {
                out.finish(&names[i], w)?;
            }
            out.discard(&spool_names[g])?;
        }
    } else {
        for (w, name) in writers.into_iter().zip(&names) {
            out.finish(name, w)?;
        }
    }
    let summary = nav.as_mut().map(|n| {
        n.observe(&crowd);
        NavSummary {
            radius: n.params().radius,
            goals: n.goals(),
            goals_reached: n.goals_reached(),
            min_distance: n.min_distance(),
        }
    });
    names.push("phases.csv".into());
    Ok(Streamed {
        dispersion,
        files: names,
        navigation: summary,
        greeting: match &driver {
            Some(Driver::Greeting(g)) => Some((g.states().len(), g.greeted(), g.walked_on())),
            _ => None,
        },
        at_goal: match &driver {
            Some(Driver::AtGoal(a)) => Some(a.counts()),
            _ => None,
        },
    })
}

/// Refuse a run whose files would not fit on the output's file system: the estimate is
/// every character's header and rows (frame 0's row length, with 10 % for longer numbers
/// later), twice over when the rows go through spools ([`stream_batched`]), and the phases.
fn check_output_space(out: &std::path::Path, crowd: &Crowd, frames: usize, fps: f64) -> Result<()> {
    let n = crowd.len();
    let options = WriteOptions::default();
    let (mut row, mut line) = (Vec::new(), String::new());
    let mut per_character = 0.0;
    // Characters of one model write alike: measure each model's first character.
    let mut seen = Vec::new();
    let mut counts = std::collections::HashMap::new();
    for i in 0..n {
        *counts.entry(crowd.pose(i).model).or_insert(0usize) += 1;
    }
    for i in 0..n {
        let model = crowd.pose(i).model;
        if seen.contains(&model) {
            continue;
        }
        seen.push(model);
        line.clear();
        push_bvh_row(crowd, i, 0, &mut row, &mut line, options)?;
        let header = bvh_header(crowd, i, frames, fps, options)?.len() as f64;
        per_character += counts[&model] as f64 * (header + 1.1 * line.len() as f64 * frames as f64);
    }
    let spools = if n > OPEN_FILES { 2.0 } else { 1.0 };
    let need = spools * per_character + frames as f64 * (n as f64 * 12.0 + 24.0);
    if let Some(free) = limits::free_bytes_near(out)
        && need > free as f64
    {
        bail!(
            "--out {}: the run writes about {} and {} are free there (fewer --characters, --seconds or --fps, or another file system)",
            out.display(),
            limits::bytes(need),
            limits::bytes(free as f64)
        );
    }
    Ok(())
}

/// What an events file's lines may name: the first model's styles (`at 8.0 all run`), and
/// the gaits of a character set that are behaviours of their own (named to say why a switch
/// to one cannot be blended).
pub struct EventNames {
    /// The first model's style names.
    pub styles: Vec<String>,
    /// Gait behaviours of one style in the sets read, each with the name of the gait the
    /// crowd walks.
    pub other_gaits: Vec<(String, String)>,
}

fn read_events(
    path: &Option<PathBuf>,
    characters: usize,
    names: &EventNames,
) -> Result<Vec<primo_runtime::Event>> {
    match path {
        Some(p) => {
            let text = limits::read_text(p, limits::MAX_EVENTS_FILE_BYTES, "an events file")?;
            // Style and play lines are the crowd's (read by `apply_styles` and
            // `apply_plays`), the rest the network's.
            let (_, rest) = primo_runtime::parse_style_events(&text, characters, &names.styles)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
            let rest: String = rest
                .lines()
                .map(|l| {
                    if primo_runtime::is_play_line(l) {
                        "\n".to_string()
                    } else {
                        format!("{l}\n")
                    }
                })
                .collect();
            refuse_gait_switches(&rest, names)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
            let events = parse_events(&rest, characters).map_err(|e| e.with_path(p))?;
            for e in &events {
                if let primo_runtime::EventKind::SetK(k) = e.kind {
                    crate::graph_arg::warn_if_repulsive(
                        &format!("{}: the event at {} s sets k", p.display(), e.time_secs),
                        k,
                    );
                }
            }
            Ok(events)
        }
        None => Ok(Vec::new()),
    }
}

/// A line left for the network that switches to a gait which is a behaviour of its own
/// (`at 8.0 all run` where `run` was trained apart from the walk): refused saying how to
/// train the two so that the switch blends.
fn refuse_gait_switches(rest: &str, names: &EventNames) -> Result<(), String> {
    for (ln, line) in rest.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("");
        let words: Vec<&str> = body
            .split_whitespace()
            .filter(|w| *w != "at" && *w != "character")
            .collect();
        let Some((name, first)) = words
            .get(2)
            .and_then(|w| names.other_gaits.iter().find(|g| g.0 == *w))
        else {
            continue;
        };
        if name == first {
            return Err(format!(
                "line {}: the crowd walks `{name}` already (a gait of one style: nothing to switch to)",
                ln + 1
            ));
        }
        return Err(format!(
            "line {}: `{name}` is a gait of its own in the set, and the crowd walks `{first}`; \
             a switch that blends cadence and stride needs the two as styles of one gait, trained together: \
             `primo train --behaviour gait={first}.bvh,{name}.bvh ...` (then `at TIME all {name}`)",
            ln + 1
        ));
    }
    Ok(())
}

/// `--style` and the events file's `style` lines, applied to the crowd.
fn apply_styles(a: &Args, crowd: &mut Crowd) -> Result<()> {
    let n = crowd.len();
    if let Some(spec) = &a.style {
        for i in 0..n {
            let names = crowd.character_model(i).style_names().to_vec();
            let mix = primo_runtime::StyleMix::parse(spec, &names)
                .map_err(|e| anyhow::anyhow!("--style {spec}: {e}"))?;
            crowd.set_style(i, mix)?;
        }
    }
    if let Some(p) = &a.events {
        let text = limits::read_text(p, limits::MAX_EVENTS_FILE_BYTES, "an events file")?;
        let names = crowd.character_model(0).style_names().to_vec();
        let (events, _) = primo_runtime::parse_style_events(&text, n, &names)
            .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        crowd.schedule_styles(&events)?;
    }
    Ok(())
}

/// A character set's gestures and moves given to the crowd to play over its characters'
/// arms, and the events file's `play` lines scheduled.
fn apply_plays(
    a: &Args,
    sets: &[(PathBuf, primo_model::CharacterSet)],
    crowd: &mut Crowd,
) -> Result<()> {
    for (file, set) in sets {
        for b in &set.behaviours {
            if b.model.kind.is_periodic() || crowd.overlay_names().contains(&b.name) {
                continue;
            }
            crowd
                .add_overlay(&b.name, &b.model)
                .with_context(|| format!("behaviour `{}` of {}", b.name, file.display()))?;
        }
    }
    if let Some(p) = &a.events {
        let text = limits::read_text(p, limits::MAX_EVENTS_FILE_BYTES, "an events file")?;
        let names = crowd.overlay_names().to_vec();
        let (events, _) = primo_runtime::parse_play_events(&text, crowd.len(), &names)
            .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        crowd.schedule_plays(&events)?;
    }
    Ok(())
}

/// What sets off behaviours as the navigation goes: the greeting scenario's pairs, or a paths
/// file's `at_goal`.
#[derive(Clone)]
pub enum Driver {
    /// `--scenario greeting`.
    Greeting(Greeting),
    /// `--paths` with `at_goal` entries.
    AtGoal(primo_runtime::AtGoal),
}

impl Driver {
    fn update(&mut self, crowd: &mut Crowd, nav: &mut Navigation) -> Result<()> {
        match self {
            Driver::Greeting(g) => g.update(crowd, nav)?,
            Driver::AtGoal(a) => a.update(crowd, nav)?,
        }
        Ok(())
    }

    /// Whether everything it was to set off is done (a dry run's end).
    fn done(&self) -> bool {
        match self {
            Driver::Greeting(g) => g.walked_on() == g.states().len(),
            Driver::AtGoal(a) => {
                let (asked, played) = a.counts();
                played == asked
            }
        }
    }
}

/// The `greeting` scenario's driver: the first of each pair waves (the set's gesture named
/// `wave`, else its first gesture), the second bows (its move named `bow`, else its first
/// move), from the character set being simulated.
fn greeting_of(crowd: &Crowd) -> Result<Greeting> {
    let names = crowd.overlay_names();
    let pick = |preferred: &str, gesture: bool| -> Option<String> {
        if names.iter().any(|n| n == preferred) {
            return Some(preferred.to_string());
        }
        names
            .iter()
            .find(|n| crowd.overlay_is_gesture(n) == Some(gesture))
            .cloned()
    };
    let (Some(wave), Some(bow)) = (pick("wave", true), pick("bow", false)) else {
        bail!(
            "--scenario greeting needs a character set with a gesture (to wave) and a move played \
             once (to bow); it has {}",
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        );
    };
    Ok(Greeting::new(crowd, &wave, &bow, 1.5)?)
}

/// Refuse the options a scenario sets itself.
fn refuse(scenario: &str, given: &[(&str, bool)]) -> Result<()> {
    if let Some((flag, _)) = given.iter().find(|g| g.1) {
        bail!("--scenario {scenario} sets {flag} itself; leave {flag} out");
    }
    Ok(())
}

/// What to run: the crowd, a description, and the navigation if characters are sent
/// somewhere.
struct SetUp {
    label: String,
    params: CrowdParams,
    navigation: Option<(NavParams, Vec<AgentPlan>)>,
    /// The styles scenario's starting weights and morphs.
    styles: Option<(Vec<primo_runtime::StyleMix>, Vec<primo_runtime::StyleEvent>)>,
    /// A paths file's `at_goal` per character.
    at_goal: Vec<Option<String>>,
}

fn set_up(
    a: &Args,
    models: &[Primitive],
    first: &CharacterModel,
    metres_per_unit: f64,
    names: &EventNames,
) -> Result<SetUp> {
    if let Some(k) = a.coupling.k
        && !k.is_finite()
    {
        bail!("--k must be finite, got {}", num(k));
    }
    if let Some(k) = a.coupling.k {
        crate::graph_arg::warn_if_repulsive("--k", k);
    }
    if let Some(r) = a.radius
        && !(r.is_finite() && r > 0.0)
    {
        bail!("--radius must be > 0, got {}", num(r));
    }
    let check_count = |total: usize| {
        limits::check_memory(
            Crowd::estimate_bytes(models, total),
            &format!("--characters {total}"),
        )
    };
    if let Some(name) = &a.scenario {
        if name == primo_runtime::scenario::STYLE_SCENARIO {
            refuse(
                name,
                &[
                    ("--characters", a.characters.is_some()),
                    ("--graph", a.graph.is_some()),
                    ("--k", a.coupling.k.is_some()),
                    ("--leader-alpha", a.coupling.leader_alpha.is_some()),
                    ("--radius", a.radius.is_some()),
                    ("--style", a.style.is_some()),
                ],
            )?;
            let s = primo_runtime::scenario::styles_morph(&models[0].file.style_names())
                .with_context(|| format!("--scenario {name}"))?;
            let mut params = s.params;
            params.events = read_events(&a.events, s.mixes.len(), names)?;
            return Ok(SetUp {
                label: s.label,
                params,
                navigation: None,
                styles: Some((s.mixes, s.events)),
                at_goal: Vec::new(),
            });
        }
        if PAPER.contains(&name.as_str()) {
            refuse(
                name,
                &[
                    ("--characters", a.characters.is_some()),
                    ("--graph", a.graph.is_some()),
                    ("--k", a.coupling.k.is_some()),
                    ("--leader-alpha", a.coupling.leader_alpha.is_some()),
                    ("--events", a.events.is_some()),
                    ("--radius", a.radius.is_some()),
                ],
            )?;
            let s = paper(name)?;
            let mut params = s.params();
            params.spacing = a.spacing;
            return Ok(SetUp {
                label: s.label,
                params,
                navigation: None,
                styles: None,
                at_goal: Vec::new(),
            });
        }
        if !NAVIGATION.contains(&name.as_str()) {
            bail!(
                "unknown scenario `{name}`: expected movie1 .. movie9, {}, {}",
                NAVIGATION.join(", "),
                primo_runtime::scenario::STYLE_SCENARIO
            );
        }
        refuse(
            name,
            &[
                ("--graph", a.graph.is_some()),
                ("--leader-alpha", a.coupling.leader_alpha.is_some()),
            ],
        )?;
        let count = match a.characters {
            Some(c) if c < 1 => bail!("--characters must be at least 1, got {c}"),
            Some(c) => Some(usize::try_from(c).unwrap_or(usize::MAX)),
            None => None,
        };
        if let Some(c) = count {
            check_count(c)?;
        }
        let s = navigation_for(name, first, count).with_context(|| format!("--scenario {name}"))?;
        let mut params = s.crowd;
        if let Some(k) = a.coupling.k {
            params.k = k;
        }
        params.events = read_events(&a.events, s.plans.len(), names)?;
        let mut nav = s.nav;
        if let Some(r) = a.radius {
            // Closest two starts of the scenario (a sample of the first 4096 for huge ones:
            // the set-up checks them all again).
            let pos = &params.positions;
            let m = pos.len().min(4096);
            let mut closest = f64::INFINITY;
            for i in 0..m {
                for j in i + 1..m {
                    closest = closest.min((pos[i][0] - pos[j][0]).hypot(pos[i][1] - pos[j][1]));
                }
            }
            if 2.0 * r > closest {
                bail!(
                    "--radius {}: scenario {name} starts characters {closest:.1} units apart, and two radii must fit between them; give --radius below {:.1}",
                    num(r),
                    closest / 2.0
                );
            }
            nav.radius = r;
        }
        return Ok(SetUp {
            label: s.label,
            params,
            navigation: Some((nav, s.plans)),
            styles: None,
            at_goal: Vec::new(),
        });
    }
    if let Some(path) = &a.paths {
        let text = limits::read_text(path, limits::MAX_EVENTS_FILE_BYTES, "a paths file")?;
        let p = parse_paths(&text).with_context(|| format!("paths file {}", path.display()))?;
        let total = p.plans.len();
        check_count(total)?;
        let members = total - usize::from(a.coupling.leader_alpha.is_some());
        if members < 1 {
            bail!(
                "{}: {total} characters leave no group member besides the leader (--leader-alpha)",
                path.display()
            );
        }
        let graph =
            crate::graph_arg::build_group_graph(a.graph.as_deref().unwrap_or("all"), members)?;
        let mut params = CrowdParams::new(graph, a.coupling.k.unwrap_or(0.0));
        params.leader_alpha = a.coupling.leader_alpha;
        params.positions = p.starts;
        params.headings_rad = p.headings_rad;
        params.events = read_events(&a.events, total, names)?;
        let mut nav = NavParams::for_unit(metres_per_unit);
        if let Some(r) = a.radius.or(p.radius) {
            nav.radius = r;
        }
        return Ok(SetUp {
            label: format!("paths from {}", path.display()),
            params,
            navigation: Some((nav, p.plans)),
            styles: None,
            at_goal: p.at_goal,
        });
    }
    if a.radius.is_some() {
        bail!(
            "--radius needs navigation: a --scenario circle, crossing or follow-path, or --paths"
        );
    }
    let characters = a.characters.unwrap_or(3);
    if characters < 1 {
        bail!("--characters must be at least 1, got {characters}");
    }
    let total = usize::try_from(characters).unwrap_or(usize::MAX);
    check_count(total)?;
    let members = total - usize::from(a.coupling.leader_alpha.is_some());
    if members < 1 {
        bail!("--characters {total} leaves no group member besides the leader");
    }
    let graph = crate::graph_arg::build_group_graph(a.graph.as_deref().unwrap_or("all"), members)?;
    let k = a.coupling.k.unwrap_or(1.0);
    let mut params = CrowdParams::new(graph, k);
    params.leader_alpha = a.coupling.leader_alpha;
    params.events = read_events(&a.events, total, names)?;
    params.spacing = a.spacing;
    Ok(SetUp {
        label: format!("{}, k = {}", plural(members, "member"), num(k)),
        params,
        navigation: None,
        styles: None,
        at_goal: Vec::new(),
    })
}

/// Simulated seconds without `--seconds` and without navigation.
const DEFAULT_SECS: f64 = 20.0;

/// Seconds of standing shown after the last goal is reached (the stop's settling step and a
/// few seconds of the standing sway).
const STAND_SECS: f64 = 4.0;

/// Simulated seconds without `--seconds` under navigation: until every goal is reached, plus
/// [`STAND_SECS`], in whole seconds and at least [`DEFAULT_SECS`]. Found by a dry run of the
/// same deterministic simulation at the output's frame rate (the crowd and navigation only,
/// nothing written), up to 10 times the longest walk to a goal at its walker's speed plus
/// 60 s; a goal not reached by then is reported as not reached, as with `--seconds`.
fn navigation_secs(
    crowd: &Crowd,
    nav: &Navigation,
    driver: Option<&Driver>,
    fps: f64,
) -> Result<f64> {
    if nav.goals() == 0 {
        return Ok(DEFAULT_SECS);
    }
    let longest = (0..crowd.len())
        .filter(|&i| nav.plan(i).follow.is_none())
        .map(|i| {
            let plan = nav.plan(i);
            let p = crowd.pose(i).root_position;
            let mut at = [p.x, p.z];
            let mut length = 0.0;
            for w in &plan.waypoints {
                length += (w[0] - at[0]).hypot(w[1] - at[1]);
                at = *w;
            }
            let unit = crowd.character_model(i).ground_speed_per_sec();
            let speed = plan
                .speed_per_sec
                .unwrap_or(unit * plan.speed_scale.unwrap_or(1.0));
            if speed > 0.0 { length / speed } else { 0.0 }
        })
        .fold(0.0, f64::max);
    // A greeting walks twice (there and on) and greets between.
    let cap_secs = if driver.is_some() { 3.0 } else { 1.0 } * (10.0 * longest + 60.0);
    let (mut crowd, mut nav, mut driver) = (crowd.clone(), nav.clone(), driver.cloned());
    nav.set_parallel(true);
    let mut frames = 0usize;
    let done = |nav: &Navigation, d: &Option<Driver>, crowd: &Crowd| {
        nav.goals_reached() >= nav.goals()
            && d.as_ref().is_none_or(Driver::done)
            && (0..crowd.len()).all(|i| crowd.playing(i).is_none())
    };
    while !done(&nav, &driver, &crowd) && (frames as f64) / fps < cap_secs {
        if let Some(d) = &mut driver {
            d.update(&mut crowd, &mut nav)?;
        }
        crowd.step_with(1.0 / fps, &mut nav)?;
        frames += 1;
    }
    Ok(((frames as f64) / fps + STAND_SECS)
        .ceil()
        .max(DEFAULT_SECS))
}

/// Run `primo simulate`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs(
        a.models
            .iter()
            .chain(&a.events)
            .chain(&a.paths)
            .map(|p| p.as_path())
            .chain(a.graph.as_deref().map(std::path::Path::new)),
    );
    if let Some(s) = a.seconds
        && !(s.is_finite() && s > 0.0)
    {
        bail!("--seconds must be > 0, got {}", num(s));
    }
    if !(a.fps.is_finite() && a.fps >= 1.0 && a.fps <= 1000.0) {
        bail!("--fps must be between 1 and 1000, got {}", num(a.fps));
    }
    if let Some(s) = a.seconds {
        limits::frame_count(s, a.fps)?;
    }
    // Refuse a bad --out before any work.
    OutDir::check(&a.out)?;
    let (mut models, mut sets) = (Vec::new(), Vec::new());
    let mut other_gaits = Vec::new();
    for m in &a.models {
        let (model, set) = crate::output::read_primitive_and_set(m)?;
        if let Some(set) = set {
            let (file, picked) = crate::output::split_behaviour(m);
            // The gait the crowd walks: the behaviour named, else the set's first gait.
            let walked = picked
                .or_else(|| {
                    set.behaviours
                        .iter()
                        .find(|b| b.model.kind.is_periodic())
                        .map(|b| b.name.clone())
                })
                .unwrap_or_default();
            for b in &set.behaviours {
                if b.model.kind.is_periodic() && b.model.style_count() < 2 {
                    other_gaits.push((b.name.clone(), walked.clone()));
                }
            }
            sets.push((file, set));
        }
        models.push(model);
    }
    let names = EventNames {
        styles: models[0].file.style_names(),
        other_gaits,
    };
    let metres_per_unit = length_unit(&models[0]).metres_per_unit();
    // Built once: the scenarios lay themselves out for the first model's body.
    let built = models
        .iter()
        .zip(&a.models)
        .map(|(m, path)| {
            CharacterModel::new(m.clone())
                .map(std::sync::Arc::new)
                .with_context(|| format!("building model {}", path.display()))
        })
        .collect::<Result<Vec<_>>>()?;
    let setup = set_up(&a, &models, &built[0], metres_per_unit, &names)?;
    let mut params = setup.params;
    params.seed = a.seed;
    let mut crowd = Crowd::with_models(built, params)?;
    if let Some((mixes, events)) = &setup.styles {
        for (i, mix) in mixes.iter().enumerate() {
            crowd.set_style(i, *mix)?;
        }
        crowd.schedule_styles(events)?;
    }
    apply_styles(&a, &mut crowd)?;
    apply_plays(&a, &sets, &mut crowd)?;
    let driver = match a.scenario.as_deref() {
        Some("greeting") => Some(Driver::Greeting(greeting_of(&crowd)?)),
        _ if setup.at_goal.iter().any(Option::is_some) => Some(Driver::AtGoal(
            primo_runtime::AtGoal::new(&crowd, setup.at_goal.clone()).with_context(|| {
                format!(
                    "paths file {}",
                    a.paths
                        .as_deref()
                        .unwrap_or(std::path::Path::new(""))
                        .display()
                )
            })?,
        )),
        _ => None,
    };
    let navigation = match setup.navigation {
        Some((nav, plans)) => {
            Some(
                Navigation::new(&crowd, nav, plans).with_context(|| match &a.paths {
                    Some(p) => format!("paths file {}", p.display()),
                    None => match a.radius {
                        Some(r) => format!("the navigation set-up with --radius {}", num(r)),
                        None => "the navigation set-up".to_string(),
                    },
                })?,
            )
        }
        None => None,
    };
    let seconds = match (a.seconds, &navigation) {
        (Some(s), _) => s,
        (None, Some(nav)) => navigation_secs(&crowd, nav, driver.as_ref(), a.fps)?,
        (None, None) => DEFAULT_SECS,
    };
    let frames = limits::frame_count(seconds, a.fps)?;
    let n = crowd.len();
    check_output_space(&a.out, &crowd, frames, a.fps)?;
    let bar = crate::output::spinner("simulating");
    let mut out = OutDir::begin(&a.out)?;
    let streamed = stream(
        &mut out,
        &crowd,
        navigation.as_ref(),
        driver.as_ref(),
        frames,
        a.fps,
    )?;
    out.commit()?;
    bar.finish_and_clear();
    let (initial, final_dispersion) = streamed.dispersion;
    let names: Vec<String> = streamed
        .files
        .iter()
        .map(|f| a.out.join(f).display().to_string())
        .collect();
    let kind = crate::graph_arg::kind_name(crowd.network().graph());
    if a.json {
        let mut j = json!({
            "scenario": a.scenario,
            "description": setup.label,
            "characters": n,
            "graph": kind,
            "k": crowd.network().k(),
            "seconds": seconds,
            "fps": a.fps,
            "initial_dispersion": initial,
            "final_dispersion": final_dispersion,
            "files": names,
        });
        if let Some(nav) = &streamed.navigation {
            j["radius"] = json!(nav.radius);
            j["goals"] = json!(nav.goals);
            j["goals_reached"] = json!(nav.goals_reached);
            j["min_distance"] = json!(nav.min_distance);
        }
        if let Some((pairs, greeted, walked_on)) = streamed.greeting {
            j["greeting"] = json!({"pairs": pairs, "greeted": greeted, "walked_on": walked_on});
        }
        if let Some((asked, played)) = streamed.at_goal {
            j["at_goal"] = json!({"characters": asked, "played": played});
        }
        return crate::output::print_json(&j);
    }
    println!(
        "{}: {}, {} graph, k = {}, {} s at {} fps",
        setup.label,
        plural(n, "character"),
        kind,
        num(crowd.network().k()),
        num(seconds),
        num(a.fps)
    );
    println!("dispersion {initial:.4} -> {final_dispersion:.3e}");
    if let Some(nav) = &streamed.navigation {
        let closest = match nav.min_distance {
            Some(d) => format!("the closest two roots came {d:.2} units apart"),
            None => "no two came within reach of each other".to_string(),
        };
        println!(
            "{} of {} goals reached; {closest} (radius {} units)",
            nav.goals_reached,
            nav.goals,
            num(nav.radius)
        );
    }
    println!(
        "wrote {} and phases.csv into {}",
        plural(n, "BVH file"),
        a.out.display()
    );
    Ok(())
}

/// `1 character`, `3 characters`.
fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use primo_runtime::{Graph, GraphKind};

    #[test]
    fn a_switch_to_a_gait_trained_apart_is_refused_saying_how_to_train_it() {
        let names = EventNames {
            styles: vec!["walk".into(), "jog".into()],
            other_gaits: vec![
                ("run".into(), "walk".into()),
                ("walk".into(), "walk".into()),
            ],
        };
        assert!(refuse_gait_switches("1.0 coupling off\n2 all jog\n", &names).is_ok());
        let e = refuse_gait_switches("\nat 8.0 all run # go\n", &names).unwrap_err();
        assert!(e.starts_with("line 2:"), "{e}");
        assert!(e.contains("--behaviour gait=walk.bvh,run.bvh"), "{e}");
        let e = refuse_gait_switches("at 3 character 1 walk\n", &names).unwrap_err();
        assert!(e.contains("walks `walk` already"), "{e}");
    }

    /// Writing in spooled groups gives the same bytes as one pass with every file open, and
    /// leaves no spool behind.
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
            let s = stream_batched(&mut out, &crowd, None, None, 31, 30.0, batch).unwrap();
            out.commit().unwrap();
            assert_eq!(s.files.len(), 6);
            let left: Vec<String> = std::fs::read_dir(&target)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("spool_"))
                .collect();
            assert!(left.is_empty(), "{left:?}");
            let marker = std::fs::read_to_string(target.join(crate::outdir::MARKER)).unwrap();
            assert!(!marker.contains("spool_"), "{marker}");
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
