//! Local collision avoidance: optimal reciprocal collision avoidance (ORCA; van den Berg, Guy,
//! Lin, Manocha, "Reciprocal n-body collision avoidance", 2011) and a spatial hash for the
//! neighbour queries.
//!
//! Each agent (a disc of radius `r` on the ground plane with velocity `v`) picks the velocity
//! closest to its preferred one that lies in every half-plane its neighbours induce: for a
//! neighbour at relative position `p` with relative velocity `v_a - v_b`, the velocity obstacle
//! truncated at the time horizon `tau` is the set of relative velocities that collide within
//! `tau`; the smallest change `u` that leaves it is split between the two agents (each takes
//! half), and the half-plane is `{v : (v - (v_a + u / 2)) . n >= 0}`, `n` the obstacle's outward
//! normal. The 2-D linear program over those half-planes inside the speed disc is solved
//! incrementally (a 1-D program per constraint); when it is infeasible, a 3-D program finds
//! the velocity that violates the constraints least. All in `f64`, with fixed-size buffers: no
//! allocation per query.
//!
//! The neighbour query hashes every agent into a cell of the ground grid (cell size the query
//! distance) and looks at the nine cells around an agent, so building the index and querying
//! every agent costs `O(N)`.

/// Most neighbours one agent considers.
pub const MAX_NEIGHBOURS: usize = 12;

type V2 = [f64; 2];

#[inline]
fn sub(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
fn add(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
fn mul(a: V2, s: f64) -> V2 {
    [a[0] * s, a[1] * s]
}
#[inline]
fn dot(a: V2, b: V2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
fn det(a: V2, b: V2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
#[inline]
fn norm_sq(a: V2) -> f64 {
    dot(a, a)
}
#[inline]
fn normalize(a: V2) -> V2 {
    let n = norm_sq(a).sqrt();
    if n > 0.0 { mul(a, 1.0 / n) } else { [0.0, 0.0] }
}

/// A half-plane of allowed velocities: points left of (or on) the directed line through
/// `point` along `direction` (unit).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Line {
    point: V2,
    direction: V2,
}

/// One agent as the avoidance sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Position on the ground plane `(x, z)`.
    pub position: V2,
    /// Current velocity.
    pub velocity: V2,
    /// Radius.
    pub radius: f64,
    /// Whether this agent does its half of avoiding the other (ORCA's reciprocity); one that
    /// does not (standing, or driven by the app) leaves all of it to the other.
    pub avoids: bool,
}

/// What a walker can do within a short reaction time: keep walking forward at least
/// `min_speed` and turn at most `max_turn_rad` away from `forward`. These become hard
/// constraints of the program (a velocity outside them is never returned).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// The unit forward direction.
    pub forward: V2,
    /// The slowest speed along `forward`.
    pub min_speed: f64,
    /// The widest turn away from `forward`, radians (clamped to `[0, 1.5]`, below pi / 2).
    max_turn_rad: f64,
    /// Its sine and cosine, computed once.
    turn_sin_cos: (f64, f64),
}

impl Reach {
    /// A reach turning at most `max_turn_rad` (clamped to `[0, 1.5]`) away from `forward`.
    pub fn new(forward: V2, min_speed: f64, max_turn_rad: f64) -> Reach {
        let max_turn_rad = max_turn_rad.clamp(0.0, 1.5);
        Reach {
            forward,
            min_speed,
            max_turn_rad,
            turn_sin_cos: max_turn_rad.sin_cos(),
        }
    }

    /// The same turn from another direction and slowest speed (its sine and cosine reused).
    pub fn at(&self, forward: V2, min_speed: f64) -> Reach {
        Reach {
            forward,
            min_speed,
            ..*self
        }
    }

    /// The widest turn away from `forward`, radians.
    pub fn max_turn_rad(&self) -> f64 {
        self.max_turn_rad
    }
}

/// Hard lines: up to three (the slowest forward speed and the two sides of the turning cone).
const HARD: usize = 3;

impl Reach {
    fn lines(&self, out: &mut [Line; MAX_NEIGHBOURS + HARD]) -> usize {
        let f = normalize(self.forward);
        if norm_sq(f) == 0.0 {
            return 0;
        }
        // Left of each directed line is allowed.
        out[0] = Line {
            point: mul(f, self.min_speed),
            direction: [f[1], -f[0]],
        };
        let (s, c) = self.turn_sin_cos;
        let rot = |v: V2, s: f64, c: f64| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        out[1] = Line {
            point: [0.0, 0.0],
            direction: rot(f, -s, c),
        };
        out[2] = Line {
            point: [0.0, 0.0],
            direction: mul(rot(f, s, c), -1.0),
        };
        HARD
    }
}

/// The ORCA velocity for `me` among `neighbours`: the velocity nearest `preferred` within
/// `max_speed` (and within `reach`, when given) that avoids collisions for `horizon_secs`
/// (`step_secs`: the frame, for resolving overlaps that exist already).
pub fn avoiding_velocity(
    me: &Disc,
    neighbours: &[Disc],
    preferred: V2,
    max_speed: f64,
    reach: Option<&Reach>,
    horizon_secs: f64,
    step_secs: f64,
) -> V2 {
    let mut lines = [Line {
        point: [0.0, 0.0],
        direction: [0.0, 0.0],
    }; MAX_NEIGHBOURS + HARD];
    let hard = reach.map_or(0, |r| r.lines(&mut lines));
    let n = neighbours.len().min(MAX_NEIGHBOURS);
    let inv_tau = 1.0 / horizon_secs;
    for (line, other) in lines[hard..].iter_mut().zip(&neighbours[..n]) {
        let rel_pos = sub(other.position, me.position);
        let rel_vel = sub(me.velocity, other.velocity);
        let dist_sq = norm_sq(rel_pos);
        let r = me.radius + other.radius;
        let r_sq = r * r;
        let (direction, u);
        if dist_sq > r_sq {
            // No collision yet: the obstacle is a cone truncated by a disc at the horizon.
            let w = sub(rel_vel, mul(rel_pos, inv_tau));
            let w_len_sq = norm_sq(w);
            let dot1 = dot(w, rel_pos);
            if dot1 < 0.0 && dot1 * dot1 > r_sq * w_len_sq {
                // Project on the cut-off disc.
                let w_len = w_len_sq.sqrt();
                let unit_w = mul(w, 1.0 / w_len);
                direction = [unit_w[1], -unit_w[0]];
                u = mul(unit_w, r * inv_tau - w_len);
            } else {
                // Project on a leg of the cone.
                let leg = (dist_sq - r_sq).sqrt();
                direction = if det(rel_pos, w) > 0.0 {
                    mul(
                        [
                            rel_pos[0] * leg - rel_pos[1] * r,
                            rel_pos[0] * r + rel_pos[1] * leg,
                        ],
                        1.0 / dist_sq,
                    )
                } else {
                    mul(
                        [
                            rel_pos[0] * leg + rel_pos[1] * r,
                            -rel_pos[0] * r + rel_pos[1] * leg,
                        ],
                        -1.0 / dist_sq,
                    )
                };
                u = sub(mul(direction, dot(rel_vel, direction)), rel_vel);
            }
        } else {
            // Already overlapping: leave within one step.
            let inv_step = 1.0 / step_secs;
            let w = sub(rel_vel, mul(rel_pos, inv_step));
            let w_len = norm_sq(w).sqrt();
            let unit_w = if w_len > 0.0 {
                mul(w, 1.0 / w_len)
            } else {
                [1.0, 0.0]
            };
            direction = [unit_w[1], -unit_w[0]];
            u = mul(unit_w, r * inv_step - w_len);
        }
        // Each takes half of the change, or all of it against one that does not avoid.
        let share = if other.avoids { 0.5 } else { 1.0 };
        *line = Line {
            point: add(me.velocity, mul(u, share)),
            direction,
        };
    }
    let lines = &lines[..hard + n];
    let mut result = [0.0, 0.0];
    let failed = program2(lines, max_speed, preferred, false, &mut result);
    if failed < lines.len() {
        program3(lines, hard, failed.max(hard), max_speed, &mut result);
    }
    result
}

/// The 1-D program on line `no`: the point of it nearest `opt` (or furthest along `opt` with
/// `direction_opt`) within the speed disc and left of every earlier line. `false` when none.
fn program1(
    lines: &[Line],
    no: usize,
    radius: f64,
    opt: V2,
    direction_opt: bool,
    result: &mut V2,
) -> bool {
    let l = lines[no];
    let dot_product = dot(l.point, l.direction);
    let discriminant = dot_product * dot_product + radius * radius - norm_sq(l.point);
    if discriminant < 0.0 {
        return false; // the line misses the speed disc
    }
    let sqrt_d = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_d;
    let mut t_right = -dot_product + sqrt_d;
    for other in &lines[..no] {
        let denominator = det(l.direction, other.direction);
        let numerator = det(other.direction, sub(l.point, other.point));
        if denominator.abs() <= 1e-12 {
            if numerator < 0.0 {
                return false; // parallel and on the wrong side
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            t_right = t_right.min(t);
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return false;
        }
    }
    let t = if direction_opt {
        if dot(opt, l.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        dot(l.direction, sub(opt, l.point)).clamp(t_left, t_right)
    };
    *result = add(l.point, mul(l.direction, t));
    true
}

/// The 2-D program: the velocity nearest `opt` within the speed disc and every line. Returns
/// the number of lines satisfied before the first infeasible one (`lines.len()` on success).
fn program2(lines: &[Line], radius: f64, opt: V2, direction_opt: bool, result: &mut V2) -> usize {
    *result = if direction_opt {
        mul(opt, radius)
    } else if norm_sq(opt) > radius * radius {
        mul(normalize(opt), radius)
    } else {
        opt
    };
    for i in 0..lines.len() {
        if det(lines[i].direction, sub(lines[i].point, *result)) > 0.0 {
            let keep = *result;
            if !program1(lines, i, radius, opt, direction_opt, result) {
                *result = keep;
                return i;
            }
        }
    }
    lines.len()
}

/// The 3-D program: when the lines cannot all hold, the velocity that violates the lines
/// from `hard` on least while keeping the first `hard` lines.
fn program3(lines: &[Line], hard: usize, begin: usize, radius: f64, result: &mut V2) {
    let mut distance = 0.0;
    let mut projected = [Line {
        point: [0.0, 0.0],
        direction: [0.0, 0.0],
    }; MAX_NEIGHBOURS + HARD];
    for i in begin..lines.len() {
        if det(lines[i].direction, sub(lines[i].point, *result)) <= distance {
            continue;
        }
        projected[..hard].copy_from_slice(&lines[..hard]);
        let mut count = hard;
        for j in hard..i {
            let d = det(lines[i].direction, lines[j].direction);
            let point = if d.abs() <= 1e-12 {
                if dot(lines[i].direction, lines[j].direction) > 0.0 {
                    continue; // same direction
                }
                mul(add(lines[i].point, lines[j].point), 0.5)
            } else {
                add(
                    lines[i].point,
                    mul(
                        lines[i].direction,
                        det(lines[j].direction, sub(lines[i].point, lines[j].point)) / d,
                    ),
                )
            };
            projected[count] = Line {
                point,
                direction: normalize(sub(lines[j].direction, lines[i].direction)),
            };
            count += 1;
        }
        let keep = *result;
        let opt = [-lines[i].direction[1], lines[i].direction[0]];
        if program2(&projected[..count], radius, opt, true, result) < count {
            *result = keep;
        }
        distance = det(lines[i].direction, sub(lines[i].point, *result));
    }
}

/// A spatial hash of points on the ground plane for neighbour queries within `cell` of a
/// point. Buffers are sized once for `capacity` points. The points are kept in bucket order
/// as well as their indices, so a query reads each bucket's points from one contiguous run of
/// memory instead of looking each one up by index.
#[derive(Debug, Clone)]
pub struct Grid {
    cell: f64,
    buckets: usize,
    start: Vec<u32>,
    order: Vec<u32>,
    key: Vec<u32>,
    points: Vec<V2>,
}

impl Grid {
    /// An index for up to `capacity` points with cells of side `cell`.
    pub fn new(capacity: usize, cell: f64) -> Grid {
        let buckets = (2 * capacity).next_power_of_two().max(16);
        Grid {
            cell,
            buckets,
            start: vec![0; buckets + 1],
            order: vec![0; capacity],
            key: vec![0; capacity],
            points: vec![[0.0; 2]; capacity],
        }
    }

    /// How many points it indexes at most.
    pub fn capacity(&self) -> usize {
        self.order.len()
    }

    #[inline]
    fn bucket(&self, ix: i64, iz: i64) -> usize {
        let h = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (iz as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        (h >> 17) as usize & (self.buckets - 1)
    }

    #[inline]
    fn cell_of(&self, p: V2) -> (i64, i64) {
        (
            (p[0] / self.cell).floor() as i64,
            (p[1] / self.cell).floor() as i64,
        )
    }

    /// Index `points` (a counting sort by bucket).
    pub fn build(&mut self, points: &[V2]) {
        let n = points.len().min(self.order.len());
        self.start.iter_mut().for_each(|s| *s = 0);
        for (i, p) in points[..n].iter().enumerate() {
            let (ix, iz) = self.cell_of(*p);
            let b = self.bucket(ix, iz) as u32;
            self.key[i] = b;
            self.start[b as usize + 1] += 1;
        }
        for b in 0..self.buckets {
            self.start[b + 1] += self.start[b];
        }
        // Place each point, advancing its bucket's start as the bucket fills.
        for i in 0..n {
            let b = self.key[i] as usize;
            let at = self.start[b] as usize;
            self.order[at] = i as u32;
            self.points[at] = points[i];
            self.start[b] += 1;
        }
        // Shift back: after filling, start[b] is the end of bucket b (= the old start[b + 1]).
        for b in (1..=self.buckets).rev() {
            self.start[b] = self.start[b - 1];
        }
        self.start[0] = 0;
    }

    /// Call `f(j)` for every indexed point `j` in the nine cells around `p` (a superset of the
    /// points within `cell` of it; buckets shared by far cells add a few more).
    #[inline]
    pub fn near(&self, p: V2, mut f: impl FnMut(usize)) {
        self.near_points(p, |j, _| f(j));
    }

    /// [`Grid::near`] with each point as it was indexed: `f(j, points[j])`.
    #[inline]
    pub fn near_points(&self, p: V2, mut f: impl FnMut(usize, V2)) {
        let (ix, iz) = self.cell_of(p);
        let mut seen = [usize::MAX; 9];
        let mut k = 0;
        for dx in -1..=1 {
            for dz in -1..=1 {
                let b = self.bucket(ix + dx, iz + dz);
                if seen[..k].contains(&b) {
                    continue;
                }
                seen[k] = b;
                k += 1;
                let run = self.start[b] as usize..self.start[b + 1] as usize;
                for (&j, &q) in self.order[run.clone()].iter().zip(&self.points[run]) {
                    f(j as usize, q);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(x: f64, z: f64, vx: f64, vz: f64) -> Disc {
        Disc {
            position: [x, z],
            velocity: [vx, vz],
            radius: 0.3,
            avoids: true,
        }
    }

    #[test]
    fn against_one_that_does_not_avoid_all_of_the_change_is_ours() {
        // Head on towards a standing neighbour 2 m ahead, horizon 3 s: sharing the change
        // leaves half the collision; taking all of it clears the neighbour.
        let me = disc(0.0, 0.0, 0.0, 1.0);
        let mut still = disc(0.05, 2.0, 0.0, 0.0);
        let clears = |v: V2, o: &Disc| {
            // Closest approach over the horizon, moving at v against a still disc.
            let (mut best, mut t) = (f64::INFINITY, 0.0);
            while t <= 3.0 {
                let d = ((v[0] * t - o.position[0]).powi(2) + (v[1] * t - o.position[1]).powi(2))
                    .sqrt();
                best = best.min(d);
                t += 0.01;
            }
            best
        };
        let shared = avoiding_velocity(&me, &[still], [0.0, 1.0], 1.5, None, 3.0, 0.1);
        still.avoids = false;
        let alone = avoiding_velocity(&me, &[still], [0.0, 1.0], 1.5, None, 3.0, 0.1);
        assert!(clears(shared, &still) < 0.6 - 1e-3, "{shared:?}");
        assert!(clears(alone, &still) >= 0.6 - 1e-6, "{alone:?}");
    }

    #[test]
    fn alone_an_agent_takes_its_preferred_velocity() {
        let v = avoiding_velocity(
            &disc(0.0, 0.0, 1.0, 0.0),
            &[],
            [1.0, 0.5],
            2.0,
            None,
            2.0,
            0.1,
        );
        assert_eq!(v, [1.0, 0.5]);
        let v = avoiding_velocity(
            &disc(0.0, 0.0, 1.0, 0.0),
            &[],
            [3.0, 4.0],
            1.0,
            None,
            2.0,
            0.1,
        );
        assert!((norm_sq(v).sqrt() - 1.0).abs() < 1e-12);
    }

    /// Two agents walking head-on: each turns aside, and simulating them with the chosen
    /// velocities they pass at least two radii apart.
    #[test]
    fn head_on_agents_pass_each_other() {
        let (mut a, mut b) = (disc(-3.0, 0.0, 1.0, 0.0), disc(3.0, 0.01, -1.0, 0.0));
        let dt = 0.05;
        let mut closest = f64::INFINITY;
        for _ in 0..200 {
            let va = avoiding_velocity(&a, &[b], [1.0, 0.0], 1.3, None, 2.0, dt);
            let vb = avoiding_velocity(&b, &[a], [-1.0, 0.0], 1.3, None, 2.0, dt);
            a.velocity = va;
            b.velocity = vb;
            a.position = add(a.position, mul(va, dt));
            b.position = add(b.position, mul(vb, dt));
            closest = closest.min(norm_sq(sub(a.position, b.position)).sqrt());
        }
        assert!(closest >= 0.6 - 1e-6, "{closest}");
        assert!(a.position[0] > 2.5 && b.position[0] < -2.5, "{a:?} {b:?}");
    }

    #[test]
    fn the_grid_finds_every_near_point() {
        let pts: Vec<V2> = (0..500)
            .map(|i| {
                let t = i as f64 * 0.7919;
                [30.0 * t.sin() * (i as f64 / 500.0), 30.0 * t.cos()]
            })
            .collect();
        let mut g = Grid::new(pts.len(), 2.0);
        g.build(&pts);
        for (i, p) in pts.iter().enumerate() {
            let mut found = vec![false; pts.len()];
            g.near(*p, |j| found[j] = true);
            g.near_points(*p, |j, q| assert_eq!(q, pts[j], "the point as indexed"));
            for (j, q) in pts.iter().enumerate() {
                if norm_sq(sub(*p, *q)) <= 4.0 {
                    assert!(found[j], "{i} misses {j}");
                }
            }
        }
    }
}
