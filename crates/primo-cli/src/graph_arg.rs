//! Shared `--graph` / `--n` / `--k` / `--leader-alpha` arguments and graph handling for the
//! dynamics commands (`stability`, `sync-rate`, `simulate`, `bench`).

use anyhow::{Context, Result, bail};
use primo_dynamics::{Graph, GraphKind, GraphSource};
use std::path::Path;

/// The standard graph kinds' names, from [`GraphKind::ALL`]: `all, chain, ring, star`.
pub fn kind_names() -> String {
    GraphKind::ALL.map(GraphKind::name).join(", ")
}

/// Help of a `--graph` that takes a kind or an edge-list file.
pub fn graph_help() -> String {
    format!(
        "The coupling graph: {}, or an edge-list file (`from to [weight]` lines, optional `directed`)",
        kind_names()
    )
}

/// `--graph` and `--n`: the group's coupling graph (`stability`, `sync-rate`).
#[derive(clap::Args)]
pub struct GraphArgs {
    #[arg(long, help = graph_help())]
    pub graph: String,
    /// Number of group members (followers; a leader is not counted); optional for edge-list
    /// files.
    #[arg(long, allow_hyphen_values = true)]
    pub n: Option<i64>,
}

impl GraphArgs {
    /// The follower graph.
    pub fn build(&self) -> Result<Graph> {
        build_graph(&self.graph, self.n)
    }

    /// The graph's display name (a kind's name or the file as given).
    pub fn name(&self) -> String {
        graph_name(&self.graph)
    }
}

/// `--k` and `--leader-alpha`: the coupling gains (`stability`, `sync-rate`, `simulate`; each
/// command words their help with `mut_arg`).
#[derive(clap::Args)]
pub struct CouplingArgs {
    /// The group coupling gain k.
    #[arg(long, allow_hyphen_values = true)]
    pub k: Option<f64>,
    /// Add a leader that drives the group with this gain (alpha).
    #[arg(long)]
    pub leader_alpha: Option<f64>,
}

/// Build the follower graph from `--graph` (a kind name or an edge-list file) and `--n`
/// ([`Graph::from_spec`], at least 2 members).
pub fn build_graph(graph: &str, n: Option<i64>) -> Result<Graph> {
    let n = match n {
        // The library's count is unsigned; its words for any count below 2.
        Some(v) if v < 0 => bail!("invalid --n: must be at least 2 (the group size), got {v}"),
        Some(v) => Some(v as usize),
        None => None,
    };
    match edge_file(graph)? {
        None => Graph::from_spec(graph, n, 2, None),
        Some((path, text)) => Graph::from_spec(&text, n, 2, Some(path)),
    }
    .map_err(in_flags)
}

/// The group graph over exactly `members` oscillators from `--graph` (a kind or an
/// edge-list file), for commands that count the group otherwise (`simulate --characters`).
pub fn build_group_graph(graph: &str, members: usize) -> Result<Graph> {
    match edge_file(graph)? {
        None => Graph::from_spec(graph, Some(members), 1, None)
            .with_context(|| format!("--graph {graph} with {members} members")),
        Some((path, text)) => {
            Graph::from_spec(&text, Some(members), 1, Some(path)).map_err(in_flags)
        }
    }
}

/// The edge-list file `--graph` names, read (size-capped, UTF-8), or `None` for a kind name
/// ([`GraphSource::locate`]).
fn edge_file(graph: &str) -> Result<Option<(&Path, String)>> {
    match GraphSource::locate(graph).map_err(in_flags)? {
        GraphSource::Kind(_) => Ok(None),
        GraphSource::File(path) => {
            let text =
                crate::limits::read_text(path, crate::limits::MAX_EDGE_FILE_BYTES, "an edge list")?;
            Ok(Some((path, text)))
        }
    }
}

/// The kind of a graph (`all`, `chain`, `ring`, `star`), or `edge-list`.
pub fn kind_name(graph: &Graph) -> &'static str {
    match graph {
        Graph::AllToAll { .. } => GraphKind::AllToAll.name(),
        Graph::Chain { .. } => GraphKind::Chain.name(),
        Graph::Ring { .. } => GraphKind::Ring.name(),
        Graph::Star { .. } => GraphKind::Star.name(),
        Graph::Edges(_) => "edge-list",
    }
}

/// The graph's display name.
pub fn graph_name(graph: &str) -> String {
    GraphKind::parse(graph)
        .map(|k| k.name().to_string())
        .unwrap_or_else(|| graph.to_string())
}

/// primo-dynamics parameter names and the flags of the dynamics commands that set them.
const FLAGS: [(&str, &str); 12] = [
    ("graph", "--graph"),
    ("k", "--k"),
    ("mu", "--mu"),
    ("omega", "--omega"),
    ("alpha", "--leader-alpha"),
    ("leader_alpha", "--leader-alpha"),
    ("targets", "--leader-targets"),
    ("trials", "--trials"),
    ("seconds", "--seconds"),
    ("sample_interval_secs", "--sample-secs"),
    ("max_step_secs", "--step-secs"),
    ("n", "--n"),
];

/// A primo-dynamics error in the command line's words: a parameter is named by its flag.
pub fn in_flags(e: primo_dynamics::DynamicsError) -> anyhow::Error {
    match e {
        primo_dynamics::DynamicsError::InvalidParameter { name, message } => {
            let flag = FLAGS.iter().find(|f| f.0 == name).map_or(name, |f| f.1);
            anyhow::anyhow!("invalid {flag}: {message}")
        }
        other => other.into(),
    }
}

/// Parse `--leader-targets 0,2,3` (each follower once).
pub fn parse_targets(s: &str) -> Result<Vec<usize>> {
    let targets = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<usize>()
                .with_context(|| format!("--leader-targets: `{t}` is not a follower index"))
        })
        .collect::<Result<Vec<usize>>>()?;
    for (i, t) in targets.iter().enumerate() {
        if targets[..i].contains(t) {
            bail!("--leader-targets: follower {t} is listed twice; list each follower once");
        }
    }
    Ok(targets)
}

/// A negative coupling gain pushes the oscillators apart (repulsive coupling): accepted,
/// with a warning that says so (`what` names where it came from).
pub fn warn_if_repulsive(what: &str, k: f64) {
    if k < 0.0 {
        eprintln!(
            "warning: {what} {k} is negative: a repulsive coupling, which drives the phases apart (no synchrony, no contraction bound)"
        );
    }
}

/// Reject non-finite or out-of-domain numbers with the flag's name.
pub fn check_finite(flag: &str, v: f64) -> Result<f64> {
    if !v.is_finite() {
        bail!("{flag} must be a finite number, got {v}");
    }
    Ok(v)
}
