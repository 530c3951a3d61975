//! Characters joining and leaving a running crowd: handles, the graph, what the others do,
//! outputs and navigation.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_dynamics::{Graph, GraphKind};
use primo_model::Primitive;
use primo_runtime::{
    AgentPlan, BindScratch, CharacterId, Crowd, CrowdParams, NavParams, Navigation, NewCharacter,
    StyleMix, TRANSFORM_FLOATS,
};

const FPS: f64 = 60.0;

fn sample() -> Primitive {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/sample_walk.bvh");
    let model =
        primo_test_support::trained(std::path::Path::new(path), primo_test_support::Learn::Gait);
    Primitive::new(model).unwrap()
}

fn crowd(model: &Primitive, graph: Graph, k: f64, places: &[([f64; 2], f64)]) -> Crowd {
    let mut p = CrowdParams::new(graph, k);
    p.positions = places.iter().map(|c| c.0).collect();
    p.initial_phases_rad = places.iter().map(|c| c.1).collect();
    Crowd::new(vec![model.clone()], p).unwrap()
}

fn row(c: &Crowd, i: usize) -> Vec<f64> {
    let mut out = Vec::new();
    c.bvh_row(i, &mut out);
    out
}

fn steps(c: &mut Crowd, secs: f64) {
    for _ in 0..(secs * FPS).round() as usize {
        c.step(1.0 / FPS).unwrap();
    }
}

fn field(e: primo_runtime::RuntimeError) -> String {
    match e {
        primo_runtime::RuntimeError::InvalidParameter { name, .. } => name.to_string(),
        other => panic!("not a parameter error: {other}"),
    }
}

#[test]
fn uncoupled_characters_run_on_unchanged_while_others_join_and_leave() {
    let m = sample();
    let places = [
        ([0.0, 0.0], 0.3),
        ([300.0, 0.0], 1.9),
        ([600.0, 0.0], -2.2),
        ([900.0, 0.0], 0.8),
    ];
    let all = |n| Graph::standard(GraphKind::AllToAll, n).unwrap();
    let mut a = crowd(&m, all(4), 0.0, &places);
    let kept = [places[0], places[1], places[3]];
    let mut b = crowd(&m, all(3), 0.0, &kept);
    steps(&mut a, 1.0);
    steps(&mut b, 1.0);
    let gone = a.character_id(2);
    let last = a.character_id(3);
    a.remove_character(gone).unwrap();
    assert_eq!(a.len(), 3);
    assert_eq!(a.index_of(gone), None);
    assert_eq!(a.index_of(last), Some(2));
    // A newcomer at 1 s plays as a crowd of its own started then would.
    let mut newcomer = NewCharacter::new(0, [1200.0, 0.0], 0.4);
    newcomer.phase_rad = Some(-1.0);
    let id = a.add_character(&newcomer).unwrap();
    assert_eq!(a.index_of(id), Some(3));
    assert_eq!(a.ids(), &[CharacterId(0), CharacterId(1), last, id]);
    let mut solo = Crowd::new(vec![m.clone()], {
        let mut p = CrowdParams::new(all(1), 0.0);
        p.positions = vec![[1200.0, 0.0]];
        p.headings_rad = vec![0.4];
        p.initial_phases_rad = vec![-1.0];
        p
    })
    .unwrap();
    assert_eq!(row(&a, 3), row(&solo, 0));
    steps(&mut a, 2.0);
    steps(&mut b, 2.0);
    steps(&mut solo, 2.0);
    for i in 0..3 {
        assert_eq!(row(&a, i), row(&b, i), "character {i}");
    }
    // The same, but for the rounding of frame times summed from 1 s instead of from 0 (a
    // few 1e-6 cm and degrees).
    let worst = row(&a, 3)
        .iter()
        .zip(row(&solo, 0))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "{worst}");
    assert_eq!(a.network().graph(), &all(4));
}

#[test]
fn a_member_joining_a_coupled_group_falls_in_step() {
    let m = sample();
    let places = [([0.0, 0.0], 0.0), ([300.0, 0.0], 0.1), ([600.0, 0.0], -0.1)];
    let mut c = crowd(
        &m,
        Graph::standard(GraphKind::Ring, 3).unwrap(),
        2.0,
        &places,
    );
    steps(&mut c, 5.0);
    let before = c.dispersion();
    let mut n = NewCharacter::new(0, [900.0, 0.0], 0.0);
    n.phase_rad = Some(c.phases()[0] + std::f64::consts::PI * 0.9);
    c.add_character(&n).unwrap();
    assert_eq!(
        c.network().graph(),
        &Graph::standard(GraphKind::Ring, 4).unwrap()
    );
    let joined = c.dispersion();
    steps(&mut c, 20.0);
    println!(
        "dispersion {before:.4} before, {joined:.4} as it joins, {:.6} 20 s later",
        c.dispersion()
    );
    assert!(joined > before + 0.1, "{joined} against {before}");
    assert!(c.dispersion() < 1e-3, "{}", c.dispersion());
}

#[test]
fn the_graph_and_the_leader_follow_and_bad_characters_are_refused() {
    let m = sample();
    let mut p = CrowdParams::new(Graph::standard(GraphKind::Chain, 3).unwrap(), 1.0);
    p.leader_alpha = Some(0.5);
    let mut c = Crowd::new(vec![m.clone()], p).unwrap();
    let leader = c.character_id(3);
    assert!(c.is_leader(3));
    let id = c
        .add_character(&NewCharacter::new(0, [0.0, 500.0], 0.0))
        .unwrap();
    // Inserted before the leader, which stays last.
    assert_eq!(c.index_of(id), Some(3));
    assert_eq!(c.index_of(leader), Some(4));
    assert!(c.is_leader(4));
    assert_eq!(
        c.network().graph(),
        &Graph::standard(GraphKind::Chain, 4).unwrap()
    );
    // The new end of the chain is pulled as the other end is (one neighbour and the leader).
    assert_eq!(c.network().pull_on(3), c.network().pull_on(0));
    steps(&mut c, 0.5);
    c.remove_character(c.character_id(1)).unwrap();
    assert_eq!(
        c.network().graph(),
        &Graph::standard(GraphKind::Chain, 3).unwrap()
    );
    c.remove_character(leader).unwrap();
    assert_eq!(c.network().leaders().len(), 0);
    assert_eq!(c.len(), 3);
    // Outputs follow: one more character's joints after a join.
    let joints = c.bind_skeleton(0).joints.len();
    assert_eq!(c.joint_start(3), 3 * joints);
    let mut out = vec![0f32; 3 * joints * TRANSFORM_FLOATS];
    let mut scratch = BindScratch::default();
    c.write_local_transforms(1.0, &mut scratch, &mut out)
        .unwrap();
    steps(&mut c, 0.5);
    // Refusals name the field.
    let bad = |f: &dyn Fn(&mut NewCharacter)| {
        let mut n = NewCharacter::new(0, [0.0, 900.0], 0.0);
        f(&mut n);
        n
    };
    let e = |c: &mut Crowd, n: NewCharacter| field(c.add_character(&n).unwrap_err());
    assert_eq!(e(&mut c, bad(&|n| n.model = 1)), "model");
    assert_eq!(e(&mut c, bad(&|n| n.position_xz[0] = f64::NAN)), "position");
    assert_eq!(
        e(&mut c, bad(&|n| n.heading_rad = f64::INFINITY)),
        "position"
    );
    assert_eq!(
        e(&mut c, bad(&|n| n.phase_rad = Some(f64::NAN))),
        "phase_rad"
    );
    assert_eq!(e(&mut c, bad(&|n| n.omega_scale = 0.0)), "omega_scale");
    assert_eq!(
        e(&mut c, bad(&|n| n.style = Some(StyleMix::pure(1)))),
        "style"
    );
    assert_eq!(
        e(&mut c, bad(&|n| n.behaviour = Some("wave".into()))),
        "command"
    );
    assert_eq!(c.len(), 3, "a refused character is not half added");
    let stale = field(c.remove_character(leader).unwrap_err());
    assert_eq!(stale, "character");
    let ids = c.ids().to_vec();
    c.remove_character(ids[0]).unwrap();
    c.remove_character(ids[1]).unwrap();
    let e = c.remove_character(ids[2]).unwrap_err().to_string();
    assert!(e.contains("last member"), "{e}");
    // Handles are never given again.
    let again = c
        .add_character(&NewCharacter::new(0, [0.0, 0.0], 0.0))
        .unwrap();
    assert!(!ids.contains(&again) && again != leader && again != id);
    steps(&mut c, 0.5);
}

#[test]
fn navigation_catches_up_with_characters_that_join_and_leave() {
    let m = sample();
    let mpu = primo_runtime::CharacterModel::new(m.clone())
        .unwrap()
        .unit()
        .metres_per_unit();
    let metres = |x: f64, z: f64| [x / mpu, z / mpu];
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, 2).unwrap(), 0.0);
    p.positions = vec![metres(0.0, 0.0), metres(3.0, 0.0)];
    let mut c = Crowd::new(vec![m.clone()], p).unwrap();
    let plan = |x, z| AgentPlan {
        waypoints: vec![metres(x, z)],
        ..AgentPlan::default()
    };
    let mut nav = Navigation::new(
        &c,
        NavParams::for_unit(mpu),
        vec![plan(0.0, 6.0), plan(3.0, 6.0)],
    )
    .unwrap();
    for _ in 0..60 {
        c.step_with(1.0 / FPS, &mut nav).unwrap();
    }
    let first = c.character_id(0);
    c.remove_character(first).unwrap();
    let id = c
        .add_character(&NewCharacter::new(0, metres(-3.0, 0.0), 0.0))
        .unwrap();
    // Until synced, the navigation steers no one (and does not panic).
    c.step_with(1.0 / FPS, &mut nav).unwrap();
    nav.sync(&c).unwrap();
    assert_eq!(nav.ids(), c.ids());
    let i = c.index_of(id).unwrap();
    nav.set_waypoints(i, vec![metres(-3.0, 6.0)]).unwrap();
    for _ in 0..(30.0 * FPS) as usize {
        c.step_with(1.0 / FPS, &mut nav).unwrap();
        if nav.goals_reached() == 2 {
            break;
        }
    }
    nav.observe(&c);
    assert_eq!(nav.goals(), 2);
    assert_eq!(nav.goals_reached(), 2, "both arrive");
    for (i, goal) in [(0, metres(3.0, 6.0)), (1, metres(-3.0, 6.0))] {
        let r = c.locomotion(i).root_xz;
        assert!(
            (r[0] - goal[0]).hypot(r[1] - goal[1]) * mpu < 0.5,
            "character {i} at {r:?}"
        );
    }
    // One joining on top of another is refused by name.
    c.add_character(&NewCharacter::new(0, metres(3.0, 6.0), 0.0))
        .unwrap();
    let e = nav.sync(&c).unwrap_err().to_string();
    assert!(
        e.contains("start") && e.contains("closer than two radii"),
        "{e}"
    );
}

/// A seeded sequence of joins and leaves between steps, on every graph kind with and without
/// a leader and under navigation: handles and indices stay consistent, the network matches
/// the crowd, outputs fit, nothing panics, and a refused call changes nothing.
#[test]
fn random_joins_and_leaves_keep_every_index_consistent() {
    let m = sample();
    let mut rng = 0x2545_F491_4F6C_DD1Du64;
    let mut next = |k: u64| {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng % k
    };
    let graphs = [
        Graph::standard(GraphKind::AllToAll, 4).unwrap(),
        Graph::standard(GraphKind::Chain, 4).unwrap(),
        Graph::standard(GraphKind::Ring, 4).unwrap(),
        Graph::standard(GraphKind::Star, 4).unwrap(),
        Graph::parse_edges("0 1\n1 2 0.5\n2 3\n", None).unwrap(),
    ];
    for graph in graphs {
        for leader in [None, Some(0.5)] {
            let mut p = CrowdParams::new(graph.clone(), 0.5);
            p.leader_alpha = leader;
            p.spacing = 200.0;
            let mut c = Crowd::new(vec![m.clone()], p).unwrap();
            let mut nav = Navigation::new(
                &c,
                NavParams::for_unit(0.01),
                vec![AgentPlan::default(); c.len()],
            )
            .unwrap();
            let mut alive: Vec<CharacterId> = c.ids().to_vec();
            for round in 0..40 {
                if next(2) == 0 || c.network().followers() == 1 {
                    let x = 200.0 * (10 + round) as f64;
                    let id = c
                        .add_character(&NewCharacter::new(0, [x, 600.0 * next(3) as f64], 0.0))
                        .unwrap();
                    alive.push(id);
                } else {
                    let k = next(alive.len() as u64) as usize;
                    let id = alive[k];
                    match c.remove_character(id) {
                        Ok(()) => {
                            alive.remove(k);
                        }
                        Err(e) => {
                            assert!(e.to_string().contains("last member"), "{e}");
                            assert!(c.index_of(id).is_some());
                        }
                    }
                }
                nav.sync(&c).unwrap();
                // Handles and indices agree, the group's in order and the leader last.
                assert_eq!(c.len(), alive.len());
                for (i, id) in c.ids().iter().enumerate() {
                    assert_eq!(c.index_of(*id), Some(i));
                    assert!(alive.contains(id));
                }
                let followers = c.network().followers();
                assert!(c.ids()[..followers].windows(2).all(|w| w[0] < w[1]));
                assert_eq!(c.network().len(), c.len());
                assert_eq!(c.network().graph().len(), followers);
                assert_eq!(c.network().leaders().len(), c.len() - followers);
                assert_eq!(nav.ids(), c.ids());
                let joints = c.bind_skeleton(0).joints.len();
                assert_eq!(c.joint_start(c.len()), c.len() * joints);
                for _ in 0..3 {
                    c.step_with(1.0 / FPS, &mut nav).unwrap();
                }
                let mut out = vec![0f32; c.len() * joints * TRANSFORM_FLOATS];
                let mut scratch = BindScratch::default();
                c.write_local_transforms(1.0, &mut scratch, &mut out)
                    .unwrap();
                assert!(out.iter().all(|v| v.is_finite()));
                if followers >= 2 {
                    c.stability().unwrap();
                }
            }
        }
    }
}
