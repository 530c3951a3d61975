//! Coupling graphs.
//!
//! A graph over `n` oscillators defines the weighted in-neighbour sums used by diffusive
//! coupling, `sum_j w_ij (x_j - x_i)`, and the graph Laplacian `L = D_in - W`. The standard
//! kinds are implicit (no adjacency storage): all-to-all goes through the mean field, so its
//! cost is linear in `n`; chain, ring and star compute neighbours by index. Edge lists are
//! stored as compressed in-neighbour rows (CSR), so their cost is linear in `n + edges`.

use crate::error::DynamicsError;
use nalgebra::DMatrix;

/// Most oscillators an edge-list graph may have (indices below this): its rows take about
/// 56 bytes per oscillator, so the cap keeps an edge list under 1 GB before its edges.
pub const MAX_EDGE_OSCILLATORS: usize = 10_000_000;

/// Approximate bytes an edge-list graph needs per oscillator (row start, row, in-degree and
/// the integrator's buffers), for the estimate in the error message.
const BYTES_PER_OSCILLATOR: f64 = 56.0;

/// A coupling graph over `n` oscillators.
#[derive(Debug, Clone, PartialEq)]
pub enum Graph {
    /// Every oscillator coupled to every other with weight 1.
    AllToAll {
        /// Number of oscillators.
        n: usize,
    },
    /// `0 - 1 - 2 - ... - (n-1)`, bidirectional, weight 1.
    Chain {
        /// Number of oscillators.
        n: usize,
    },
    /// A chain closed into a ring (`n >= 3`).
    Ring {
        /// Number of oscillators.
        n: usize,
    },
    /// Oscillator 0 in the centre, coupled both ways with each of the others.
    Star {
        /// Number of oscillators.
        n: usize,
    },
    /// An arbitrary weighted graph.
    Edges(EdgeGraph),
}

/// A weighted graph from an edge list, stored as in-neighbour rows.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeGraph {
    n: usize,
    directed: bool,
    /// Row starts into `neighbours` (length n + 1).
    row_start: Vec<usize>,
    /// `(j, w_ij)`: oscillator `i` receives from `j` with weight `w_ij`.
    neighbours: Vec<(usize, f64)>,
    in_degree: Vec<f64>,
}

/// The standard graph kinds by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraphKind {
    /// `all`
    AllToAll,
    /// `chain`
    Chain,
    /// `ring`
    Ring,
    /// `star`
    Star,
}

impl GraphKind {
    /// Parse `all`, `all-to-all`, `chain`, `ring` or `star`.
    pub fn parse(name: &str) -> Option<GraphKind> {
        match name.to_ascii_lowercase().as_str() {
            "all" | "all-to-all" | "alltoall" => Some(GraphKind::AllToAll),
            "chain" => Some(GraphKind::Chain),
            "ring" => Some(GraphKind::Ring),
            "star" => Some(GraphKind::Star),
            _ => None,
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            GraphKind::AllToAll => "all",
            GraphKind::Chain => "chain",
            GraphKind::Ring => "ring",
            GraphKind::Star => "star",
        }
    }

    /// All four kinds.
    pub const ALL: [GraphKind; 4] = [
        GraphKind::AllToAll,
        GraphKind::Chain,
        GraphKind::Ring,
        GraphKind::Star,
    ];
}

impl Graph {
    /// A standard graph of `n` oscillators.
    ///
    /// ```
    /// use primo_dynamics::{Graph, GraphKind};
    /// let g = Graph::standard(GraphKind::Ring, 6).unwrap();
    /// assert_eq!(g.len(), 6);
    /// let e = Graph::standard(GraphKind::Ring, 2).unwrap_err();
    /// assert!(e.to_string().starts_with("invalid n: a ring graph needs at least 3"), "{e}");
    /// ```
    pub fn standard(kind: GraphKind, n: usize) -> Result<Graph, DynamicsError> {
        let min = if kind == GraphKind::Ring { 3 } else { 1 };
        if n < min {
            return Err(DynamicsError::param(
                "n",
                format!(
                    "a {} graph needs at least {min} oscillators, got {n}",
                    kind.name()
                ),
            ));
        }
        Ok(match kind {
            GraphKind::AllToAll => Graph::AllToAll { n },
            GraphKind::Chain => Graph::Chain { n },
            GraphKind::Ring => Graph::Ring { n },
            GraphKind::Star => Graph::Star { n },
        })
    }

    /// Number of oscillators.
    pub fn len(&self) -> usize {
        match self {
            Graph::AllToAll { n } | Graph::Chain { n } | Graph::Ring { n } | Graph::Star { n } => {
                *n
            }
            Graph::Edges(e) => e.n,
        }
    }

    /// True for a graph of no oscillators (never produced by the constructors).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when every edge has an equal reverse edge.
    pub fn is_symmetric(&self) -> bool {
        match self {
            Graph::Edges(e) => !e.directed || e.is_symmetric(),
            _ => true,
        }
    }

    /// True when each oscillator's weighted in-degree equals its out-degree.
    pub fn is_balanced(&self) -> bool {
        match self {
            Graph::Edges(e) => e.is_balanced(),
            _ => true,
        }
    }

    /// The weighted in-degree of oscillator `i`.
    #[inline]
    pub fn in_degree(&self, i: usize) -> f64 {
        match self {
            Graph::AllToAll { n } => (*n - 1) as f64,
            Graph::Chain { n } => {
                if *n == 1 {
                    0.0
                } else if i == 0 || i == *n - 1 {
                    1.0
                } else {
                    2.0
                }
            }
            Graph::Ring { .. } => 2.0,
            Graph::Star { n } => {
                if i == 0 {
                    (*n - 1) as f64
                } else {
                    1.0
                }
            }
            Graph::Edges(e) => e.in_degree[i],
        }
    }

    /// The connected components (edges taken both ways): per oscillator, the index of its
    /// component, numbered from 0 in order of their lowest oscillator; and the number of
    /// components. `O(n + edges)`.
    pub fn components(&self) -> (Vec<usize>, usize) {
        let n = self.len();
        let e = match self {
            Graph::Edges(e) => e,
            _ => return (vec![0; n], usize::from(n > 0)),
        };
        // Union-find with path halving.
        let mut parent: Vec<usize> = (0..n).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for i in 0..n {
            for &(j, w) in &e.neighbours[e.row_start[i]..e.row_start[i + 1]] {
                if w != 0.0 {
                    let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                    if a != b {
                        parent[a.max(b)] = a.min(b);
                    }
                }
            }
        }
        let mut id = vec![usize::MAX; n];
        let mut out = vec![0; n];
        let mut count = 0;
        for i in 0..n {
            let r = root(&mut parent, i);
            if id[r] == usize::MAX {
                id[r] = count;
                count += 1;
            }
            out[i] = id[r];
        }
        (out, count)
    }

    /// `out[i] = sum_j w_ij z[j]` for every `i` (the weighted in-neighbour sum), in
    /// `O(n + edges)`.
    pub fn neighbour_sums(&self, z: &[[f64; 2]], out: &mut [[f64; 2]]) {
        let n = self.len();
        let global = self.global_sum(z);
        self.neighbour_sums_range(z, global, 0, &mut out[..n]);
    }

    /// The one sum the all-to-all and star graphs share between rows: the sum of every
    /// `z[j]` (all-to-all) or of the leaves `z[1..]` (star); zero for the other kinds. Callers
    /// that split rows between threads compute it once, on one thread, so every split sees
    /// the same bits.
    pub fn global_sum(&self, z: &[[f64; 2]]) -> [f64; 2] {
        let n = self.len();
        let leaves = match self {
            Graph::AllToAll { .. } => &z[..n],
            Graph::Star { .. } => &z[1.min(n)..n],
            _ => return [0.0, 0.0],
        };
        leaves.iter().fold([0.0, 0.0], |s, v| add(s, *v))
    }

    /// `out[i - start] = sum_j w_ij z[j]` for `i` in `start..start + out.len()`, given
    /// `global` from [`Graph::global_sum`] of the same `z` (rows are independent, so callers
    /// may split the rows between threads).
    pub fn neighbour_sums_range(
        &self,
        z: &[[f64; 2]],
        global: [f64; 2],
        start: usize,
        out: &mut [[f64; 2]],
    ) {
        let n = self.len();
        debug_assert!(z.len() >= n && start + out.len() <= n);
        let rows = start..start + out.len();
        match self {
            Graph::AllToAll { .. } => {
                for (o, v) in out.iter_mut().zip(&z[rows]) {
                    *o = [global[0] - v[0], global[1] - v[1]];
                }
            }
            Graph::Chain { .. } => {
                for (o, i) in out.iter_mut().zip(rows) {
                    let mut s = [0.0, 0.0];
                    if i > 0 {
                        s = add(s, z[i - 1]);
                    }
                    if i + 1 < n {
                        s = add(s, z[i + 1]);
                    }
                    *o = s;
                }
            }
            Graph::Ring { .. } => {
                for (o, i) in out.iter_mut().zip(rows) {
                    let prev = if i == 0 { n - 1 } else { i - 1 };
                    let next = if i + 1 == n { 0 } else { i + 1 };
                    *o = add(z[prev], z[next]);
                }
            }
            Graph::Star { .. } => {
                for (o, i) in out.iter_mut().zip(rows) {
                    *o = if i == 0 { global } else { z[0] };
                }
            }
            Graph::Edges(e) => {
                for (o, i) in out.iter_mut().zip(rows) {
                    let mut s = [0.0, 0.0];
                    for &(j, w) in &e.neighbours[e.row_start[i]..e.row_start[i + 1]] {
                        s[0] += w * z[j][0];
                        s[1] += w * z[j][1];
                    }
                    *o = s;
                }
            }
        }
    }

    /// Gershgorin bound on the largest eigenvalue magnitude of the Laplacian: `2 max_i d_i`
    /// (`n` for all-to-all, which is exact).
    pub fn lambda_max_bound(&self) -> f64 {
        match self {
            Graph::AllToAll { n } => *n as f64,
            _ => {
                let n = self.len();
                let mut m: f64 = 0.0;
                for i in 0..n {
                    m = m.max(self.in_degree(i));
                }
                if let Graph::Edges(e) = self {
                    // Row sums of |L| for a directed graph: in-degree plus column weights.
                    let mut out_deg = vec![0.0; n];
                    for &(j, w) in &e.neighbours {
                        out_deg[j] += w;
                    }
                    let mut b: f64 = 0.0;
                    for i in 0..n {
                        b = b.max(e.in_degree[i] + e.in_degree[i].max(out_deg[i]));
                    }
                    return b;
                }
                2.0 * m
            }
        }
    }

    /// The dense Laplacian `L = D_in - W` (`n x n`; for analysis of moderate `n`).
    pub fn laplacian(&self) -> DMatrix<f64> {
        let n = self.len();
        let mut l = DMatrix::zeros(n, n);
        let mut e = vec![[0.0, 0.0]; n];
        let mut out = vec![[0.0, 0.0]; n];
        // Column j of W is W * e_j; build W one column at a time only for edge lists,
        // fill the implicit kinds directly.
        match self {
            Graph::Edges(g) => {
                for i in 0..n {
                    for &(j, w) in &g.neighbours[g.row_start[i]..g.row_start[i + 1]] {
                        l[(i, j)] -= w;
                    }
                    l[(i, i)] += g.in_degree[i];
                }
            }
            _ => {
                for j in 0..n {
                    e[j] = [1.0, 0.0];
                    self.neighbour_sums(&e, &mut out);
                    for i in 0..n {
                        l[(i, j)] = -out[i][0];
                    }
                    e[j] = [0.0, 0.0];
                }
                for i in 0..n {
                    l[(i, i)] += self.in_degree(i);
                }
            }
        }
        l
    }

    /// `y = L_s x` with `L_s` the symmetric part of the Laplacian (matrix-free).
    pub fn symmetric_laplacian_apply(&self, x: &[f64], y: &mut [f64]) {
        let n = self.len();
        match self {
            Graph::Edges(g) if g.directed => {
                // (L + L^T)/2 x = (D_in x - W x + D_out x - W^T x) / 2
                for v in y.iter_mut() {
                    *v = 0.0;
                }
                for i in 0..n {
                    for &(j, w) in &g.neighbours[g.row_start[i]..g.row_start[i + 1]] {
                        // edge j -> i with weight w: contributes to L_ii, L_ij, L^T_jj, L^T_ji
                        y[i] += 0.5 * w * (x[i] - x[j]);
                        y[j] += 0.5 * w * (x[j] - x[i]);
                    }
                }
            }
            _ => {
                let z: Vec<[f64; 2]> = x.iter().map(|&v| [v, 0.0]).collect();
                let mut out = vec![[0.0, 0.0]; n];
                self.neighbour_sums(&z, &mut out);
                for i in 0..n {
                    y[i] = self.in_degree(i) * x[i] - out[i][0];
                }
            }
        }
    }

    /// Parse an edge list: one edge a line, `from to [weight]` (0-based indices, weight 1 by
    /// default), `#` comments, and an optional line `directed` (before the edges) to make
    /// edges one-way; otherwise every edge couples both ways. `n` is the number of
    /// oscillators, or `None` to take `max index + 1`.
    pub fn parse_edges(text: &str, n: Option<usize>) -> Result<Graph, DynamicsError> {
        let mut directed = false;
        let mut edges: Vec<(usize, usize, f64, usize)> = Vec::new();
        let syntax = |line: usize, message: String| DynamicsError::Syntax {
            path: None,
            line,
            message,
        };
        for (ln, raw) in text.lines().enumerate() {
            let line = ln + 1;
            let body = raw.split('#').next().unwrap_or("").trim();
            if body.is_empty() {
                continue;
            }
            if body.eq_ignore_ascii_case("directed") {
                if !edges.is_empty() {
                    return Err(syntax(
                        line,
                        "`directed` must come before the first edge".into(),
                    ));
                }
                directed = true;
                continue;
            }
            if body.eq_ignore_ascii_case("undirected") {
                continue;
            }
            let parts: Vec<&str> = body.split_whitespace().collect();
            if parts.len() < 2 || parts.len() > 3 {
                return Err(syntax(
                    line,
                    format!("expected `from to [weight]`, found `{body}`"),
                ));
            }
            let idx = |s: &str, what: &str| {
                s.parse::<usize>().map_err(|_| {
                    syntax(
                        line,
                        format!("{what} index `{s}` is not a non-negative whole number"),
                    )
                })
            };
            let a = idx(parts[0], "from")?;
            let b = idx(parts[1], "to")?;
            if let Some(&big) = [a, b].iter().find(|&&i| i >= MAX_EDGE_OSCILLATORS) {
                return Err(syntax(
                    line,
                    format!(
                        "index {big} is too large: an edge list may have at most {MAX_EDGE_OSCILLATORS} oscillators (this one would need about {:.1} GB)",
                        (big as f64 + 1.0) * BYTES_PER_OSCILLATOR / 1e9
                    ),
                ));
            }
            let w = match parts.get(2) {
                Some(s) => s
                    .parse::<f64>()
                    .map_err(|_| syntax(line, format!("weight `{s}` is not a number")))?,
                None => 1.0,
            };
            if !w.is_finite() {
                return Err(syntax(line, format!("weight must be finite, found `{w}`")));
            }
            if w <= 0.0 {
                return Err(syntax(line, format!("weight must be > 0, found {w}")));
            }
            if a == b {
                return Err(syntax(
                    line,
                    format!("self-loop {a} -> {a} has no effect on diffusive coupling"),
                ));
            }
            edges.push((a, b, w, line));
        }
        if edges.is_empty() {
            return Err(syntax(1, "the edge list has no edges".into()));
        }
        let max_index = edges.iter().map(|e| e.0.max(e.1)).max().unwrap_or(0);
        let n = match n {
            Some(n) if n > MAX_EDGE_OSCILLATORS => {
                return Err(DynamicsError::param(
                    "n",
                    format!(
                        "{n} oscillators: an edge list may have at most {MAX_EDGE_OSCILLATORS}"
                    ),
                ));
            }
            Some(n) => {
                if let Some(bad) = edges.iter().find(|e| e.0 >= n || e.1 >= n) {
                    return Err(syntax(
                        bad.3,
                        format!(
                            "edge {} -> {} is out of range: the network has {n} oscillators (indices 0..{})",
                            bad.0,
                            bad.1,
                            n.saturating_sub(1)
                        ),
                    ));
                }
                n
            }
            None => max_index + 1,
        };
        // In-neighbour rows: edge a -> b means b receives from a.
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for &(a, b, w, _) in &edges {
            rows[b].push((a, w));
            if !directed {
                rows[a].push((b, w));
            }
        }
        let mut row_start = Vec::with_capacity(n + 1);
        let mut neighbours = Vec::new();
        let mut in_degree = Vec::with_capacity(n);
        for r in &mut rows {
            r.sort_by_key(|e| e.0);
            // Merge duplicate edges by adding their weights.
            let start = neighbours.len();
            row_start.push(start);
            let mut deg = 0.0;
            for &(j, w) in r.iter() {
                deg += w;
                let in_row = neighbours.len() > start;
                match neighbours.last_mut() {
                    Some((pj, pw)) if in_row && *pj == j => *pw += w,
                    _ => neighbours.push((j, w)),
                }
            }
            in_degree.push(deg);
        }
        row_start.push(neighbours.len());
        Ok(Graph::Edges(EdgeGraph {
            n,
            directed,
            row_start,
            neighbours,
            in_degree,
        }))
    }
}

/// How membership changes reshape each graph kind ([`Graph::add_member`],
/// [`Graph::remove_member`]): characters joining and leaving a running crowd.
///
/// | kind | a member joins (index `n`) | member `i` leaves (later indices move down one) |
/// |---|---|---|
/// | all-to-all | coupled to everyone | the rest stay all-to-all |
/// | chain | appended after the last, coupled to it | its two neighbours are joined |
/// | ring | spliced between the last and the first | its two neighbours are joined; a ring of 3 becomes a chain of 2 |
/// | star | a leaf of the centre (oscillator 0) | a leaf leaves; when the centre leaves, oscillator 1 (now 0) becomes the centre |
/// | edge list | an isolated oscillator (no edges: it runs at its own frequency, or under a leader) | its edges go with it |
impl Graph {
    /// Add one oscillator at index `n` (see the table above for where it is coupled).
    /// Refuses an edge list at [`MAX_EDGE_OSCILLATORS`].
    pub fn add_member(&mut self) -> Result<usize, DynamicsError> {
        let at = self.len();
        match self {
            Graph::AllToAll { n } | Graph::Chain { n } | Graph::Ring { n } | Graph::Star { n } => {
                *n += 1
            }
            Graph::Edges(e) => {
                if e.n + 1 > MAX_EDGE_OSCILLATORS {
                    return Err(DynamicsError::param(
                        "n",
                        format!("an edge list holds at most {MAX_EDGE_OSCILLATORS} oscillators"),
                    ));
                }
                e.n += 1;
                e.row_start.push(e.neighbours.len());
                e.in_degree.push(0.0);
            }
        }
        Ok(at)
    }

    /// Remove oscillator `i`; the oscillators after it move down one index. Refuses the
    /// last one (a graph keeps at least one oscillator) and an index out of range.
    pub fn remove_member(&mut self, i: usize) -> Result<(), DynamicsError> {
        let len = self.len();
        if i >= len {
            return Err(DynamicsError::param(
                "oscillator",
                format!("{i} is not one of the {len} oscillators"),
            ));
        }
        if len == 1 {
            return Err(DynamicsError::param(
                "oscillator",
                "the graph's last oscillator cannot be removed",
            ));
        }
        match self {
            Graph::Ring { n } if *n == 3 => *self = Graph::Chain { n: 2 },
            Graph::AllToAll { n } | Graph::Chain { n } | Graph::Ring { n } | Graph::Star { n } => {
                *n -= 1
            }
            Graph::Edges(e) => e.remove(i),
        }
        Ok(())
    }
}

impl EdgeGraph {
    /// Drop oscillator `i`'s row and every edge to it; renumber the ones after it.
    fn remove(&mut self, i: usize) {
        let mut row_start = Vec::with_capacity(self.n);
        let mut neighbours = Vec::with_capacity(self.neighbours.len());
        let mut in_degree = Vec::with_capacity(self.n - 1);
        for r in (0..self.n).filter(|&r| r != i) {
            row_start.push(neighbours.len());
            let mut deg = 0.0;
            for &(j, w) in &self.neighbours[self.row_start[r]..self.row_start[r + 1]] {
                if j != i {
                    deg += w;
                    neighbours.push((if j > i { j - 1 } else { j }, w));
                }
            }
            in_degree.push(deg);
        }
        row_start.push(neighbours.len());
        self.n -= 1;
        self.row_start = row_start;
        self.neighbours = neighbours;
        self.in_degree = in_degree;
    }

    fn weight(&self, i: usize, j: usize) -> f64 {
        let row = &self.neighbours[self.row_start[i]..self.row_start[i + 1]];
        match row.binary_search_by_key(&j, |e| e.0) {
            Ok(k) => row[k].1,
            Err(_) => 0.0,
        }
    }

    fn is_symmetric(&self) -> bool {
        (0..self.n).all(|i| {
            self.neighbours[self.row_start[i]..self.row_start[i + 1]]
                .iter()
                .all(|&(j, w)| (self.weight(j, i) - w).abs() <= 1e-12 * w.abs().max(1.0))
        })
    }

    fn is_balanced(&self) -> bool {
        let mut out_deg = vec![0.0; self.n];
        for &(j, w) in &self.neighbours {
            out_deg[j] += w;
        }
        (0..self.n)
            .all(|i| (out_deg[i] - self.in_degree[i]).abs() <= 1e-9 * self.in_degree[i].max(1.0))
    }
}

#[inline]
fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Laplacian of a graph after membership changes, against one built directly.
    fn same_laplacian(a: &Graph, b: &Graph) {
        assert_eq!(a.len(), b.len());
        let (la, lb) = (a.laplacian(), b.laplacian());
        assert!((la - lb).abs().max() < 1e-12, "{a:?} against {b:?}");
    }

    #[test]
    fn members_join_and_leave_each_kind_as_documented() {
        for kind in GraphKind::ALL {
            let mut g = Graph::standard(kind, 4).unwrap();
            assert_eq!(g.add_member().unwrap(), 4);
            same_laplacian(&g, &Graph::standard(kind, 5).unwrap());
            g.remove_member(2).unwrap();
            same_laplacian(&g, &Graph::standard(kind, 4).unwrap());
            // Removing the centre of a star makes the next one the centre.
            g.remove_member(0).unwrap();
            same_laplacian(&g, &Graph::standard(kind, 3).unwrap());
        }
        let mut ring = Graph::standard(GraphKind::Ring, 3).unwrap();
        ring.remove_member(1).unwrap();
        assert_eq!(ring, Graph::Chain { n: 2 });
        ring.remove_member(0).unwrap();
        let e = ring.remove_member(0).unwrap_err().to_string();
        assert_eq!(
            e,
            "invalid oscillator: the graph's last oscillator cannot be removed"
        );
        let e = ring.remove_member(3).unwrap_err().to_string();
        assert_eq!(e, "invalid oscillator: 3 is not one of the 1 oscillators");
    }

    #[test]
    fn an_edge_list_gains_isolated_members_and_loses_a_members_edges() {
        let mut g = Graph::parse_edges("0 1 2\n1 2\n2 3 0.5\n", None).unwrap();
        assert_eq!(g.add_member().unwrap(), 4);
        same_laplacian(
            &g,
            &Graph::parse_edges("0 1 2\n1 2\n2 3 0.5\n", Some(5)).unwrap(),
        );
        g.remove_member(1).unwrap();
        same_laplacian(&g, &Graph::parse_edges("1 2 0.5\n", Some(4)).unwrap());
        assert_eq!(g.components().1, 3);
        let mut d = Graph::parse_edges("directed\n0 2\n2 1 3\n", None).unwrap();
        d.remove_member(0).unwrap();
        same_laplacian(&d, &Graph::parse_edges("directed\n1 0 3\n", None).unwrap());
    }

    #[test]
    fn components_split_an_edge_list_and_not_the_standard_kinds() {
        let g = Graph::parse_edges("0 1\n1 2\n3 4\n", Some(6)).unwrap();
        assert_eq!(g.components(), (vec![0, 0, 0, 1, 1, 2], 3));
        let g = Graph::parse_edges("directed\n2 0\n", Some(3)).unwrap();
        assert_eq!(g.components(), (vec![0, 1, 0], 2));
        assert_eq!(
            Graph::standard(GraphKind::Ring, 5).unwrap().components(),
            (vec![0; 5], 1)
        );
    }

    #[test]
    fn implicit_kinds_match_their_dense_laplacian() {
        for kind in GraphKind::ALL {
            for n in [3, 4, 7] {
                let g = Graph::standard(kind, n).unwrap();
                let l = g.laplacian();
                for i in 0..n {
                    let row_sum: f64 = (0..n).map(|j| l[(i, j)]).sum();
                    assert!(row_sum.abs() < 1e-12);
                    assert!((l[(i, i)] - g.in_degree(i)).abs() < 1e-12);
                }
                assert!((l.clone() - l.transpose()).amax() < 1e-12);
            }
        }
        let star = Graph::standard(GraphKind::Star, 4).unwrap().laplacian();
        assert_eq!(star[(0, 0)], 3.0);
        assert_eq!(star[(1, 2)], 0.0);
        assert_eq!(star[(1, 0)], -1.0);
    }

    #[test]
    fn edge_list_parsing() {
        let g = Graph::parse_edges("# a triangle\n0 1\n1 2 2.5\n2 0\n", None).unwrap();
        assert_eq!(g.len(), 3);
        assert!(g.is_symmetric());
        assert_eq!(g.in_degree(1), 3.5);
        let d = Graph::parse_edges("directed\n0 1\n1 2\n2 0\n", None).unwrap();
        assert!(!d.is_symmetric());
        assert!(d.is_balanced());
        let d = Graph::parse_edges("directed\n0 1\n0 2\n", None).unwrap();
        assert!(!d.is_balanced());
        for (text, line, needle) in [
            ("0 1\n1 x\n", 2, "to index `x`"),
            ("0 1\n1 2 nan\n", 2, "finite"),
            ("0 1\n1 2 -1\n", 2, "> 0"),
            ("0 1\n3 3\n", 2, "self-loop"),
            ("0 1\n1 9\n", 2, "out of range"),
            ("0 1 2 3\n", 1, "from to"),
            ("\n# nothing\n", 1, "no edges"),
            ("0 1\ndirected\n", 2, "before the first edge"),
        ] {
            let e = Graph::parse_edges(text, Some(4)).unwrap_err();
            match &e {
                DynamicsError::Syntax {
                    line: l, message, ..
                } => {
                    assert_eq!(*l, line, "{text:?}: {e}");
                    assert!(message.contains(needle), "{text:?}: {e}");
                }
                _ => panic!("{e}"),
            }
        }
        // Issue 20: an index of u64::MAX wrapped `max + 1` to 0 and indexed out of bounds;
        // 1e11 aborted on allocation. Both are refused with the size they would need.
        for (text, line) in [
            ("0 18446744073709551615\n", 1),
            ("0 1\n0 100000000000\n", 2),
        ] {
            let e = Graph::parse_edges(text, None).unwrap_err();
            match &e {
                DynamicsError::Syntax {
                    line: l, message, ..
                } => {
                    assert_eq!(*l, line, "{text:?}: {e}");
                    assert!(message.contains("too large"), "{text:?}: {e}");
                }
                _ => panic!("{e}"),
            }
            assert!(
                e.to_string().contains("too large") && e.to_string().contains("GB"),
                "{e}"
            );
        }
        let e = Graph::parse_edges("0 1\n", Some(MAX_EDGE_OSCILLATORS + 1)).unwrap_err();
        assert!(
            matches!(e, DynamicsError::InvalidParameter { name: "n", .. }),
            "{e}"
        );
        let g = Graph::parse_edges("0 1\n", Some(MAX_EDGE_OSCILLATORS.min(1000))).unwrap();
        assert_eq!(g.len(), 1000);
    }
}
