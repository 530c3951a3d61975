//! Shared `--graph` / `--n` / leader handling for the dynamics commands.

use anyhow::{Context, Result, bail};
use primo_dynamics::{Graph, GraphKind};
use std::path::Path;

/// Build the follower graph from `--graph` (a kind name or an edge-list file) and `--n`.
pub fn build_graph(graph: &str, n: Option<i64>) -> Result<Graph> {
    let n = match n {
        Some(v) if v < 2 => bail!("--n must be at least 2 (the group size), got {v}"),
        Some(v) => Some(v as usize),
        None => None,
    };
    if let Some(kind) = GraphKind::parse(graph) {
        let Some(n) = n else {
            bail!("--graph {graph} needs --n (the number of group members)");
        };
        return Graph::standard(kind, n).with_context(|| format!("--graph {graph} --n {n}"));
    }
    let path = Path::new(graph);
    if !path.is_file() {
        bail!("unknown graph `{graph}`: expected all, chain, ring, star or an edge-list file");
    }
    let text = crate::limits::read_text(path, crate::limits::MAX_EDGE_FILE_BYTES, "an edge list")?;
    let g = Graph::parse_edges(&text, n).map_err(|e| e.in_file(path.display().to_string()))?;
    if g.len() < 2 {
        bail!(
            "{}: the graph has {} oscillators; at least 2 are needed",
            path.display(),
            g.len()
        );
    }
    Ok(g)
}

/// The graph's display name.
pub fn graph_name(graph: &str) -> String {
    GraphKind::parse(graph)
        .map(|k| k.name().to_string())
        .unwrap_or_else(|| graph.to_string())
}

/// Parse `--leader-targets 0,2,3`.
pub fn parse_targets(s: &str) -> Result<Vec<usize>> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<usize>()
                .with_context(|| format!("--leader-targets: `{t}` is not a follower index"))
        })
        .collect()
}

/// Reject non-finite or out-of-domain numbers with the flag's name.
pub fn check_finite(flag: &str, v: f64) -> Result<f64> {
    if !v.is_finite() {
        bail!("{flag} must be a finite number, got {v}");
    }
    Ok(v)
}
