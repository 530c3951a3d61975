//! A coupling graph as front ends name it: a standard kind and a group size, or an edge list
//! (`from to [weight]` lines). The command line, the Python binding and the browser engine
//! all build their graphs here, so they accept and refuse the same things with the same
//! words. Reading files stays with the callers that have files ([`GraphSource::locate`] only
//! looks at what a name points to): they read the edge list and hand its text to
//! [`Graph::from_spec`] with the path, for messages.

use crate::error::DynamicsError;
use crate::graph::{Graph, GraphKind};
use std::path::Path;

/// The standard kinds' names as messages list them: `all, chain, ring, star`.
fn kind_names() -> String {
    GraphKind::ALL.map(GraphKind::name).join(", ")
}

/// A name echoed in a message, cut to its first 40 characters.
fn echo(spec: &str) -> String {
    let mut s: String = spec.chars().take(40).collect();
    if s.len() < spec.len() {
        s.push_str("...");
    }
    s
}

/// What a front end's `graph` argument names: a standard kind, or an edge-list file for the
/// caller to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraphSource<'a> {
    /// `all`, `chain`, `ring` or `star` ([`GraphKind::parse`]).
    Kind(GraphKind),
    /// An existing regular file: an edge list.
    File(&'a Path),
}

impl<'a> GraphSource<'a> {
    /// Where `spec` points: a kind name first, else a file. Errors name the parameter `graph`:
    /// a name that is neither a kind nor a file (`unknown graph`), a path to nothing (`no such
    /// file`), or to something other than a regular file (a directory, a device).
    ///
    /// ```
    /// use primo_dynamics::{GraphKind, GraphSource};
    /// assert_eq!(GraphSource::locate("ring").unwrap(), GraphSource::Kind(GraphKind::Ring));
    /// let e = GraphSource::locate("hexagon").unwrap_err().to_string();
    /// assert!(e.contains("is not all, chain, ring, star or an edge-list file"), "{e}");
    /// let e = GraphSource::locate("no/such/edges.txt").unwrap_err().to_string();
    /// assert!(e.contains("no such file"), "{e}");
    /// ```
    pub fn locate(spec: &'a str) -> Result<GraphSource<'a>, DynamicsError> {
        if let Some(kind) = GraphKind::parse(spec) {
            return Ok(GraphSource::Kind(kind));
        }
        let path = Path::new(spec);
        match std::fs::metadata(path) {
            Ok(m) if m.is_file() => Ok(GraphSource::File(path)),
            Ok(_) => Err(DynamicsError::param(
                "graph",
                format!(
                    "{spec} is not a file (an edge list is a file of `from to [weight]` lines)"
                ),
            )),
            Err(_) if spec.contains(['/', '\\', '.']) => Err(DynamicsError::param(
                "graph",
                format!(
                    "{spec}: no such file (an edge-list file, or one of {})",
                    kind_names()
                ),
            )),
            Err(_) => Err(DynamicsError::param(
                "graph",
                format!(
                    "unknown graph `{}`, which is not {} or an edge-list file (no file of that name exists)",
                    echo(spec),
                    kind_names()
                ),
            )),
        }
    }
}

impl Graph {
    /// The follower graph a front end asks for. `spec` is a kind name (`all`, `chain`,
    /// `ring`, `star`; [`GraphKind::parse`]) or the text of an edge list
    /// ([`Graph::parse_edges`]); `file` is the file that text was read from (then `spec` is
    /// always an edge list, named by the file in messages), `None` for a name or text given
    /// directly. `n` is the number of group members: needed with a kind, optional with an
    /// edge list (whose indices must then be below it; by default the largest index plus
    /// one). `min_members` is the fewest members the caller accepts.
    ///
    /// Errors: [`DynamicsError::InvalidParameter`] naming `n` (below `min_members`, missing
    /// for a kind, too few for the kind) or `graph` (a single word that is neither a kind nor
    /// an edge list, an edge list of fewer than `min_members` oscillators), and
    /// [`DynamicsError::Syntax`] for an edge list's line (with `file` as its path).
    ///
    /// ```
    /// use primo_dynamics::Graph;
    /// assert_eq!(Graph::from_spec("ring", Some(5), 2, None).unwrap().len(), 5);
    /// assert_eq!(Graph::from_spec("0 1\n1 2\n", None, 2, None).unwrap().len(), 3);
    /// let e = Graph::from_spec("ring", None, 2, None).unwrap_err().to_string();
    /// assert_eq!(e, "invalid n: a ring graph needs n (the number of group members)");
    /// let e = Graph::from_spec("all", Some(1), 2, None).unwrap_err().to_string();
    /// assert_eq!(e, "invalid n: must be at least 2 (the group size), got 1");
    /// let e = Graph::from_spec("0 1\n1 x\n", None, 2, Some("e.txt".as_ref())).unwrap_err();
    /// assert!(e.to_string().starts_with("e.txt: line 2:"), "{e}");
    /// ```
    pub fn from_spec(
        spec: &str,
        n: Option<usize>,
        min_members: usize,
        file: Option<&Path>,
    ) -> Result<Graph, DynamicsError> {
        if let Some(n) = n
            && n < min_members
        {
            return Err(DynamicsError::param(
                "n",
                format!("must be at least {min_members} (the group size), got {n}"),
            ));
        }
        if file.is_none() {
            if let Some(kind) = GraphKind::parse(spec) {
                let Some(n) = n else {
                    return Err(DynamicsError::param(
                        "n",
                        format!(
                            "a {} graph needs n (the number of group members)",
                            kind.name()
                        ),
                    ));
                };
                return Graph::standard(kind, n);
            }
            // One word is never an edge list (an edge has two ends): a misspelt kind.
            let word = spec.trim();
            if !word.is_empty() && !word.contains(char::is_whitespace) {
                return Err(DynamicsError::param(
                    "graph",
                    format!(
                        "unknown graph `{}`, which is not {} or an edge list (`from to [weight]` lines)",
                        echo(word),
                        kind_names()
                    ),
                ));
            }
        }
        let g = Graph::parse_edges(spec, n).map_err(|e| match file {
            Some(f) => e.with_path(f),
            None => e,
        })?;
        if g.len() < min_members {
            let what =
                file.map_or_else(|| "the edge list".to_string(), |f| f.display().to_string());
            return Err(DynamicsError::param(
                "graph",
                format!(
                    "{what}: the graph has {} oscillators; at least {min_members} are needed",
                    g.len()
                ),
            ));
        }
        Ok(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name_of(e: &DynamicsError) -> &'static str {
        match e {
            DynamicsError::InvalidParameter { name, .. } => name,
            DynamicsError::Syntax { .. } => "syntax",
            DynamicsError::NonFinite { .. } => "non-finite",
        }
    }

    #[test]
    fn kinds_and_edge_lists() {
        let g = Graph::from_spec("All-to-All", Some(4), 2, None).unwrap();
        assert_eq!(g, Graph::AllToAll { n: 4 });
        let g = Graph::from_spec("directed\n0 1\n1 2\n", Some(5), 2, None).unwrap();
        assert_eq!(g.len(), 5);
        assert!(!g.is_symmetric());
        // A file's text is always an edge list, even one that reads like a kind.
        let e = Graph::from_spec("ring", Some(4), 2, Some(Path::new("k.txt"))).unwrap_err();
        assert!(e.to_string().starts_with("k.txt: line 1: "), "{e}");
    }

    #[test]
    fn errors_name_the_parameter() {
        for (spec, n, min, bad) in [
            ("ring", Some(2), 2, "n"),
            ("ring", None, 1, "n"),
            ("chain", Some(0), 1, "n"),
            ("star", Some(1), 2, "n"),
            ("tree", Some(4), 2, "graph"),
            ("0 1\n", Some(1), 2, "n"),
            ("0 1\n", None, 3, "graph"),
            ("0 1\n1 7\n", Some(4), 2, "syntax"),
            ("", Some(4), 2, "syntax"),
        ] {
            let e = Graph::from_spec(spec, n, min, None).unwrap_err();
            assert_eq!(name_of(&e), bad, "{spec:?} {n:?}: {e}");
        }
        let e = Graph::from_spec("tree", Some(4), 2, None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid graph: unknown graph `tree`, which is not all, chain, ring, star or an edge list (`from to [weight]` lines)"
        );
        let long = "x".repeat(100);
        let e = Graph::from_spec(&long, Some(4), 2, None).unwrap_err();
        assert!(e.to_string().len() < 200, "{e}");
    }

    #[test]
    fn sources_are_kinds_or_files() {
        let dir = std::env::temp_dir();
        let d = dir.to_str().unwrap();
        let e = GraphSource::locate(d).unwrap_err();
        assert!(e.to_string().contains("is not a file"), "{e}");
        assert_eq!(name_of(&e), "graph");
        let e = GraphSource::locate("hexagon").unwrap_err().to_string();
        assert!(
            e.starts_with("invalid graph: unknown graph `hexagon`"),
            "{e}"
        );
        let f = dir.join(format!("primo-spec-{}.txt", std::process::id()));
        std::fs::write(&f, "0 1\n").unwrap();
        let s = f.to_str().unwrap();
        assert_eq!(GraphSource::locate(s).unwrap(), GraphSource::File(&f));
        std::fs::remove_file(&f).unwrap();
    }
}
