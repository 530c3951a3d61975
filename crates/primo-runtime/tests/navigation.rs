//! Navigation: characters reach their goals in good time, keep their distance, turn no
//! faster than the limit, keep their feet planted while they turn, and stay in step on
//! different paths; bad set-ups are refused naming the character and the field.
//!
//! Distances and arrivals are measured here from the roots every frame (all pairs), not
//! taken from the navigation's own statistics; the feet from the recorded BVH by forward
//! kinematics (primo-test-support's `feet`).
#![allow(missing_docs, clippy::unwrap_used)]

use primo_model::Primitive;
use primo_runtime::navigation::{AgentPlan, NavParams, Navigation};
use primo_runtime::scenario::{NAVIGATION, NavScenario, navigation, navigation_for};
use primo_runtime::{CharacterModel, Crowd, CrowdParams, Graph, GraphKind, record};
use primo_test_support as common;
use primo_test_support::feet::{foot_points, slides_cm};
use std::sync::Arc;

const FPS: f64 = 60.0;

/// The bundled sample and, when the shared clips are there, walks from three rigs at three
/// speeds (0.75 to 1.5 m/s): trained and built for the runtime once per test binary (training
/// and baking were most of these tests' time), shared by the tests that use them.
fn models() -> Vec<(String, Arc<CharacterModel>)> {
    // Each test reports a missing folder itself (and fails under CI).
    let _ = common::mocap_dir();
    static MODELS: std::sync::OnceLock<Vec<(String, Arc<CharacterModel>)>> =
        std::sync::OnceLock::new();
    MODELS.get_or_init(trained_models).clone()
}

fn trained_models() -> Vec<(String, Arc<CharacterModel>)> {
    let sample = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/sample_walk.bvh");
    let mut clips = vec![(sample.to_string(), "sample_walk".to_string())];
    // Without the shared clips, mocap_dir reports the skip (and fails under CI).
    if let Some(dir) = common::mocap_dir() {
        for f in [
            "bandai2_walk_normal_001.bvh",
            "cmu_02_02_walk_daz.bvh",
            "styles/bandai2_walk_elderly_001.bvh",
        ] {
            clips.push((dir.join(f).display().to_string(), f.to_string()));
        }
    }
    clips
        .into_iter()
        .map(|(path, name)| {
            let model = common::trained(std::path::Path::new(&path), common::Learn::Gait);
            (name, character(Primitive::new(model).unwrap()))
        })
        .collect()
}

fn character(model: Primitive) -> Arc<CharacterModel> {
    Arc::new(CharacterModel::new(model).unwrap())
}

fn metres_per_unit(model: &CharacterModel) -> f64 {
    model.unit().metres_per_unit()
}

/// A scenario laid out for `model`'s body, as `primo simulate --scenario` lays it out.
fn scenario(id: &str, model: &CharacterModel) -> NavScenario {
    navigation_for(id, model, None).unwrap()
}

fn build(model: &Arc<CharacterModel>, s: &NavScenario) -> (Crowd, Navigation) {
    let crowd = Crowd::with_models(vec![model.clone()], s.crowd.clone()).unwrap();
    let nav = Navigation::new(&crowd, s.nav.clone(), s.plans.clone()).unwrap();
    (crowd, nav)
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The smallest distance between two roots now (all pairs).
fn closest_pair(crowd: &Crowd) -> f64 {
    let n = crowd.len();
    let mut best = f64::INFINITY;
    for i in 0..n {
        let a = crowd.locomotion(i).root_xz;
        for j in i + 1..n {
            let b = crowd.locomotion(j).root_xz;
            best = best.min((a[0] - b[0]).hypot(a[1] - b[1]));
        }
    }
    best
}

#[test]
fn in_the_circle_everyone_arrives_in_time_keeps_apart_and_turns_within_the_limit() {
    println!(
        "| model | speed m/s | worst arrival / straight-line time | closest roots m (bar {:.2}) | fastest turn deg/s (limit) |",
        0.95 * 2.0 * 0.3
    );
    println!("|---|---|---|---|---|");
    for (name, model) in models() {
        let mpu = metres_per_unit(&model);
        let s = scenario("circle", &model);
        assert_eq!(s.characters(), 24);
        let (mut crowd, mut nav) = build(&model, &s);
        let n = crowd.len();
        let starts: Vec<[f64; 2]> = (0..n).map(|i| crowd.locomotion(i).root_xz).collect();
        let straight: Vec<f64> = (0..n)
            .map(|i| {
                let g = *s.plans[i].waypoints.last().unwrap();
                (g[0] - starts[i][0]).hypot(g[1] - starts[i][1]) / nav.preferred_speed(i)
            })
            .collect();
        let limit = crowd.max_turn_rate_rad_per_sec();
        let deadline = 1.5 * straight.iter().copied().fold(0.0, f64::max);
        let mut arrived = vec![f64::NAN; n];
        let mut closest = closest_pair(&crowd);
        let mut fastest_turn: f64 = 0.0;
        let mut heading: Vec<f64> = (0..n).map(|i| crowd.heading_rad(i)).collect();
        let tolerance = s.nav.goal_tolerance;
        // On until everyone is at the goal and (the navigation's count) stands there.
        while crowd.time_secs() < deadline + 3.0
            && (arrived.iter().any(|a| a.is_nan()) || nav.goals_reached() < n)
        {
            crowd.step_with(1.0 / FPS, &mut nav).unwrap();
            closest = closest.min(closest_pair(&crowd));
            for i in 0..n {
                let h = crowd.heading_rad(i);
                fastest_turn = fastest_turn.max(wrap(h - heading[i]).abs() * FPS);
                heading[i] = h;
                let g = *s.plans[i].waypoints.last().unwrap();
                let r = crowd.locomotion(i).root_xz;
                if arrived[i].is_nan() && (g[0] - r[0]).hypot(g[1] - r[1]) <= tolerance {
                    arrived[i] = crowd.time_secs();
                }
            }
        }
        let worst = (0..n)
            .map(|i| arrived[i] / straight[i])
            .fold(
                0.0,
                |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) },
            );
        println!(
            "| {name} | {:.2} | {worst:.3} | {:.3} | {:.1} ({:.1}) |",
            nav.preferred_speed(0) * mpu,
            closest * mpu,
            fastest_turn.to_degrees(),
            limit.to_degrees()
        );
        assert!(
            worst <= 1.5,
            "{name}: the slowest arrival took {worst:.3} x the straight-line time"
        );
        assert!(
            closest >= 0.95 * 2.0 * s.nav.radius,
            "{name}: two roots came {:.3} m apart",
            closest * mpu
        );
        assert!(
            fastest_turn <= limit * (1.0 + 1e-9),
            "{name}: turned at {:.1} deg/s",
            fastest_turn.to_degrees()
        );
        // The navigation's own bookkeeping agrees.
        nav.observe(&crowd);
        assert_eq!(nav.goals_reached(), n, "{name}");
        let own = nav.min_distance().unwrap();
        assert!((own - closest).abs() < 1e-9, "{name}: {own} vs {closest}");
    }
}

#[test]
fn feet_stay_planted_in_every_navigation_scenario_also_while_turning() {
    println!("| model | scenario | slide cm/frame | while turning | turning frames |");
    println!("|---|---|---|---|---|");
    for (name, model) in models() {
        for id in NAVIGATION {
            let s = scenario(id, &model);
            let (crowd, nav) = build(&model, &s);
            let frames = (20.0 * FPS) as usize + 1;
            // The headings, from a second (deterministic, so identical) run.
            let (mut again, mut nav2) = (crowd.clone(), nav.clone());
            let mut headings = vec![
                (0..again.len())
                    .map(|i| again.heading_rad(i))
                    .collect::<Vec<_>>(),
            ];
            for _ in 1..frames {
                again.step_with(1.0 / FPS, &mut nav2).unwrap();
                headings.push((0..again.len()).map(|i| again.heading_rad(i)).collect());
            }
            let (mut crowd, mut nav) = (crowd, nav);
            let take = record(&mut crowd, frames, FPS, Some(&mut nav)).unwrap();
            let (mut all, mut turning) = (Vec::new(), Vec::new());
            for (i, c) in take.characters.iter().enumerate() {
                let points = foot_points(&c.clip);
                for (f, slide) in slides_cm(&c.clip, &points).into_iter().enumerate() {
                    // Skip the first second (the phases settle).
                    if let Some(d) = slide
                        && f + 1 >= FPS as usize
                    {
                        all.push(d);
                        if wrap(headings[f + 1][i] - headings[f][i]).abs() * FPS
                            > 10f64.to_radians()
                        {
                            turning.push(d);
                        }
                    }
                }
            }
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            println!(
                "| {name} | {id} | {:.4} | {:.4} | {} |",
                mean(&all),
                mean(&turning),
                turning.len()
            );
            assert!(mean(&all) <= 0.1, "{name} {id}: {:.4} cm/frame", mean(&all));
            assert!(!turning.is_empty(), "{name} {id}: nobody turned");
            assert!(
                mean(&turning) <= 0.1,
                "{name} {id}: {:.4} cm/frame while turning",
                mean(&turning)
            );
        }
    }
}

#[test]
fn following_a_leader_on_a_curved_path_the_members_fall_in_step() {
    for (name, model) in models() {
        let mpu = metres_per_unit(&model);
        let s = scenario("follow-path", &model);
        // Coupled above the bound: all-to-all over the members, k lambda_2 = k n > 1.
        let members = s.crowd.graph.len();
        assert!(s.crowd.k * members as f64 > 1.0);
        let (mut crowd, mut nav) = build(&model, &s);
        let start = crowd.dispersion();
        let leader_start = crowd.locomotion(members).root_xz;
        let mut worst_after: f64 = 0.0;
        let mut trail: Vec<[f64; 2]> = Vec::new();
        let mut arc: Vec<f64> = Vec::new();
        let mut off_trail: f64 = 0.0;
        let mut behind = (0.0, 0.0);
        while crowd.time_secs() < 15.0 {
            crowd.step_with(1.0 / FPS, &mut nav).unwrap();
            if crowd.time_secs() >= 10.0 {
                worst_after = worst_after.max(crowd.dispersion());
            }
            // How far each member is from the way the leader walked, and how far behind the
            // leader along it.
            let l = crowd.locomotion(members).root_xz;
            match (trail.last(), arc.last()) {
                (Some(q), Some(&a)) => {
                    let d = (l[0] - q[0]).hypot(l[1] - q[1]);
                    if d > 0.0 {
                        trail.push(l);
                        arc.push(a + d);
                    }
                }
                _ => {
                    trail.push(l);
                    arc.push(0.0);
                }
            }
            let total = *arc.last().unwrap();
            let mut furthest_back: f64 = 0.0;
            for i in 0..members {
                let p = crowd.locomotion(i).root_xz;
                let (k, d) = trail
                    .iter()
                    .enumerate()
                    .map(|(k, q)| (k, (p[0] - q[0]).hypot(p[1] - q[1])))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                // From 8 s on (the phases settle first, and the members with them).
                if crowd.time_secs() >= 8.0 {
                    off_trail = off_trail.max(d * mpu);
                }
                furthest_back = furthest_back.max((total - arc[k]) * mpu);
            }
            if (crowd.time_secs() - 8.0).abs() < 0.5 / FPS {
                behind.0 = furthest_back;
            }
            behind.1 = furthest_back;
        }
        println!(
            "{name}: off the leader's trail at most {off_trail:.2} m; the last member {:.2} m behind along it at 8 s, {:.2} m at 15 s",
            behind.0, behind.1
        );
        // Still walking: the leader covered most of its path's length in 15 s.
        let l = crowd.locomotion(members).root_xz;
        let walked = (l[0] - leader_start[0]).hypot(l[1] - leader_start[1]) * mpu;
        println!(
            "{name}: dispersion {start:.3} at 0 s, at most {worst_after:.2e} from 10 s to 15 s; the leader walked {walked:.1} m"
        );
        assert!(start > 0.05, "{name}: the phases start apart ({start})");
        assert!(worst_after < 0.01, "{name}: dispersion {worst_after}");
        assert!(walked > 8.0, "{name}: the leader walked only {walked:.1} m");
        // The members walk the leader's path (their slots are at most 0.75 m to its side) and
        // keep their places: the last slot is 4.5 m behind the leader along it. (In step a
        // member walks at the leader's speed, so ground lost while the phases settle, or
        // steering back to its slot, stays lost: the group stretches, slowly.)
        let furthest = s
            .plans
            .iter()
            .filter_map(|p| p.follow)
            .map(|f| -f.offset[1] * mpu)
            .fold(0.0, f64::max);
        assert!(
            off_trail < 1.5,
            "{name}: a member strayed {off_trail:.2} m from the path"
        );
        assert!(
            (behind.0 - furthest).abs() < 1.5
                && (behind.1 - furthest).abs() < 1.5
                && behind.1 < behind.0 + 1.0,
            "{name}: the last member is out of place: {:.2} m behind at 8 s, {:.2} m at 15 s (slot {furthest:.2} m)",
            behind.0,
            behind.1
        );
    }
}

#[test]
fn bad_set_ups_name_the_character_and_the_field() {
    let model = character(
        Primitive::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/sample_walk.primo.json"
        ))
        .unwrap(),
    );
    let mpu = metres_per_unit(&model);
    let graph = Graph::standard(GraphKind::AllToAll, 3).unwrap();
    let mut p = CrowdParams::new(graph, 0.0);
    p.positions = vec![[0.0, 0.0], [1.0 / mpu, 0.0], [1.2 / mpu, 0.0]];
    let crowd = Crowd::with_models(vec![model.clone()], p.clone()).unwrap();
    let nav = NavParams::for_unit(mpu);
    let plans = vec![AgentPlan::default(); 3];
    let e = Navigation::new(&crowd, nav.clone(), plans.clone())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("character 1") && e.contains("start") && e.contains("character 2"),
        "{e}"
    );
    p.positions[2] = [3.0 / mpu, 0.0];
    let crowd = Crowd::with_models(vec![model], p).unwrap();
    let mut bad = plans.clone();
    bad[2].waypoints = vec![[0.0, f64::NAN]];
    let e = Navigation::new(&crowd, nav.clone(), bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("character 2: waypoints"), "{e}");
    let mut bad = plans.clone();
    bad[0].speed_per_sec = Some(100.0 / mpu);
    let e = Navigation::new(&crowd, nav.clone(), bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("character 0: speed"), "{e}");
    let mut bad = plans.clone();
    bad[0].follow = Some(primo_runtime::Follow {
        leader: 1,
        offset: [0.0, 0.0],
    });
    bad[1].follow = Some(primo_runtime::Follow {
        leader: 0,
        offset: [0.0, 0.0],
    });
    let e = Navigation::new(&crowd, nav.clone(), bad)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("character 0: follow") && e.contains("circle"),
        "{e}"
    );
    let mut n2 = nav.clone();
    n2.radius = f64::NAN;
    let e = Navigation::new(&crowd, n2, plans.clone())
        .unwrap_err()
        .to_string();
    assert!(e.contains("radius"), "{e}");
    let e = Navigation::new(&crowd, nav, plans[..2].to_vec())
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 plans for 3 characters"), "{e}");
}

/// The sample model only (fast): the first of [`models`].
fn sample() -> Arc<CharacterModel> {
    models().swap_remove(0).1
}

/// Step until `done` or `secs` have passed; returns whether `done` held.
fn step_until(
    crowd: &mut Crowd,
    nav: &mut Navigation,
    secs: f64,
    mut done: impl FnMut(&Crowd, &Navigation) -> bool,
) -> bool {
    let end = crowd.time_secs() + secs;
    while crowd.time_secs() < end {
        crowd.step_with(1.0 / FPS, nav).unwrap();
        if done(crowd, nav) {
            return true;
        }
    }
    false
}

/// The pelvis's largest mean ground speed over windows of half a second during `secs`, in
/// model units per second (the sway of a standing pelvis is in it).
fn standing_speed(crowd: &mut Crowd, nav: &mut Navigation, i: usize, secs: f64) -> f64 {
    let frames = (secs * FPS) as usize;
    let window = (0.5 * FPS) as usize;
    let mut roots = Vec::with_capacity(frames);
    for _ in 0..frames {
        crowd.step_with(1.0 / FPS, nav).unwrap();
        let p = crowd.pose(i).root_position;
        roots.push([p.x, p.z]);
    }
    roots
        .windows(window + 1)
        .map(|w| {
            let (a, b) = (w[0], w[window]);
            (b[0] - a[0]).hypot(b[1] - a[1]) / (window as f64 / FPS)
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_character_stops_at_its_goal_stands_and_walks_on_to_a_new_one() {
    let model = sample();
    let mpu = metres_per_unit(&model);
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, 1).unwrap(), 0.0);
    p.positions = vec![[0.0, 0.0]];
    p.headings_rad = vec![0.0];
    let mut crowd = Crowd::with_models(vec![model.clone()], p).unwrap();
    let goal = [0.0, 5.0 / mpu];
    let plans = vec![AgentPlan {
        waypoints: vec![goal],
        ..AgentPlan::default()
    }];
    let params = NavParams::for_unit(mpu);
    let tolerance = params.goal_tolerance;
    let mut nav = Navigation::new(&crowd, params, plans).unwrap();
    assert!(
        step_until(&mut crowd, &mut nav, 20.0, |_, n| n
            .arrival_secs(0)
            .is_some()),
        "never arrived"
    );
    assert_eq!(nav.goals_reached(), 1);
    assert!(crowd.locomotion(0).is_standing());
    let speed = standing_speed(&mut crowd, &mut nav, 0, 2.0) * mpu;
    let r = crowd.locomotion(0).root_xz;
    let off = (r[0] - goal[0]).hypot(r[1] - goal[1]);
    println!(
        "stood {:.2} m from the goal, pelvis at most {:.3} m/s",
        off * mpu,
        speed
    );
    assert!(off <= tolerance, "{} m from the goal", off * mpu);
    assert!(speed <= 0.05, "standing pelvis at {speed} m/s");
    // Both feet held while it stands.
    assert!(
        crowd.foot_holds(0).iter().all(|h| h.is_some()),
        "{:?}",
        crowd.foot_holds(0)
    );
    // A new goal, off to the side: it starts from standing, walks at its full gait, and
    // stands there.
    let second = [4.0 / mpu, 7.0 / mpu];
    nav.set_waypoints(0, vec![second]).unwrap();
    assert_eq!(nav.goals_reached(), 0);
    let mut full = false;
    assert!(
        step_until(&mut crowd, &mut nav, 30.0, |c, n| {
            full |= c.locomotion(0).gait() == 1.0;
            n.arrival_secs(0).is_some()
        }),
        "never arrived at the second goal"
    );
    assert!(full, "never walked at its full gait on the way");
    let r = crowd.locomotion(0).root_xz;
    let off = (r[0] - second[0]).hypot(r[1] - second[1]);
    assert!(off <= tolerance, "{} m from the second goal", off * mpu);
    assert!(crowd.locomotion(0).is_standing());
}

#[test]
fn a_group_coupled_to_its_leader_stops_with_it_and_starts_again_in_step() {
    let model = sample();
    let mpu = metres_per_unit(&model);
    let s = scenario("follow-path", &model);
    let (mut crowd, mut nav) = build(&model, &s);
    let n = crowd.len();
    let leader = n - 1;
    assert!(
        step_until(&mut crowd, &mut nav, 120.0, |_, nav| nav
            .arrival_secs(leader)
            .is_some()),
        "the leader never arrived"
    );
    // Everyone comes to rest within two seconds of the leader, and stays in step.
    assert!(
        step_until(&mut crowd, &mut nav, 2.0, |c, _| (0..n)
            .all(|i| c.locomotion(i).is_standing())),
        "not everyone stood: {:?}",
        (0..n)
            .map(|i| crowd.locomotion(i).gait())
            .collect::<Vec<_>>()
    );
    let standing_dispersion = crowd.dispersion();
    step_until(&mut crowd, &mut nav, 2.0, |_, _| false);
    assert!((0..n).all(|i| crowd.locomotion(i).is_standing()));
    // A new goal ahead of the leader: all start together and walk in step.
    let r = crowd.locomotion(leader).root_xz;
    let h = crowd.heading_rad(leader);
    let ahead = [r[0] + 10.0 / mpu * h.sin(), r[1] + 10.0 / mpu * h.cos()];
    nav.set_waypoints(leader, vec![ahead]).unwrap();
    let mut started = vec![f64::NAN; n];
    step_until(&mut crowd, &mut nav, 3.0, |c, _| {
        for (i, s) in started.iter_mut().enumerate() {
            if s.is_nan() && c.locomotion(i).gait() == 1.0 {
                *s = c.time_secs();
            }
        }
        false
    });
    let first = started.iter().copied().fold(f64::INFINITY, f64::min);
    let last = started.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "stood with dispersion {standing_dispersion:.4}; walking again at full gait within {:.3} s of each other, dispersion {:.4}",
        last - first,
        crowd.dispersion()
    );
    assert!(started.iter().all(|s| s.is_finite()), "{started:?}");
    assert!(
        last - first <= 2.0 / FPS,
        "started {:.3} s apart",
        last - first
    );
    assert!(standing_dispersion < 0.05, "{standing_dispersion}");
    assert!(crowd.dispersion() < 0.05, "{}", crowd.dispersion());
}

/// Issue 33 item 9: `crossing` lays out every count it accepts: no two starts and no two
/// goals closer than two avoidance radii (the counts that failed, and the default's layout
/// unchanged).
#[test]
fn crossing_lays_out_any_count() {
    let mpu = 0.01;
    let two_r = 2.0 * primo_runtime::navigation::DEFAULT_RADIUS_METRES / mpu;
    let default = navigation("crossing", mpu, None).unwrap();
    // 24 characters start 8 m from the crossing, as before.
    let far = default
        .crowd
        .positions
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(0.0, f64::max);
    assert!((far - 8.0 / mpu - 1.5 / mpu).abs() < 1e-6, "{far}");
    for n in [
        2, 3, 16, 72, 73, 85, 99, 100, 113, 129, 130, 256, 300, 999, 1000,
    ] {
        let s = navigation("crossing", mpu, Some(n)).unwrap();
        assert_eq!(s.crowd.positions.len(), n);
        let goals: Vec<[f64; 2]> = s.plans.iter().map(|p| p.waypoints[0]).collect();
        for (what, pts) in [("start", &s.crowd.positions), ("goal", &goals)] {
            for i in 0..n {
                for j in i + 1..n {
                    let d = (pts[i][0] - pts[j][0]).hypot(pts[i][1] - pts[j][1]);
                    assert!(
                        d >= two_r,
                        "{n} characters: {what}s {i} and {j} are {d} apart"
                    );
                }
            }
        }
    }
}
