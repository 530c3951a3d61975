//! Crowds of a primitive learned from a shared walk: tables, synchrony, feet, allocation.
#![allow(missing_docs, clippy::unwrap_used)]
// The counting allocator below (to assert that stepping allocates nothing) needs unsafe.
#![allow(unsafe_code)]

use primo_test_support as common;

use primo_dynamics::{Event, EventKind, Graph, GraphKind};
use primo_model::Primitive;
use primo_runtime::{BakedPrimitive, Crowd, CrowdParams};
use std::alloc::{GlobalAlloc, Layout, System};

struct Counting;
thread_local! {
    // Per thread: other tests run concurrently in this binary and allocate on their threads.
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn trained(file: &str) -> Option<Primitive> {
    let dir = common::mocap_dir()?;
    let bvh = primo_bvh::read_file(dir.join(file)).unwrap();
    let r = primo_learn::train(&bvh, file, &primo_learn::TrainParams::new(), &|_| {}).unwrap();
    Some(Primitive::new(r.model).unwrap())
}

fn walk_model() -> Option<Primitive> {
    trained("bandai2_walk_normal_001.bvh")
}

const WALKS: [&str; 3] = [
    "bandai2_walk_normal_001.bvh",
    "cmu_02_02_walk_daz.bvh",
    "cmu_02_02_walk_reexport_tabs.bvh",
];

fn golden() -> Primitive {
    Primitive::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/golden/model_v1.primo.json"
    ))
    .unwrap()
}

#[test]
fn baked_tables_match_exact_evaluation_on_the_cycle() {
    let mut models = vec![golden()];
    models.extend(walk_model());
    for p in models {
        let baked = BakedPrimitive::new(p.clone());
        let n = p.n_channels();
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; baked.width()]);
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let phi = 0.00731 + std::f64::consts::TAU * k as f64 / 1000.0;
            let z = [phi.cos(), phi.sin()];
            p.joint_angles(z, &mut a);
            baked.lookup(z, &mut b);
            for c in 0..n {
                worst = worst.max((a[c] - b[c]).abs());
            }
        }
        eprintln!("baked vs exact: worst {worst:.2e} rad");
        assert!(worst < 1e-3, "{worst}");
    }
}

#[test]
fn walkers_synchronise_and_keep_their_feet_planted() {
    for walk in WALKS {
        let Some(model) = trained(walk) else { return };
        walkers(walk, model);
    }
}

fn walkers(walk: &str, model: Primitive) {
    let rm = &model.file.root_motion;
    let speed = rm.forward_speed_per_sec;
    // How much faster the clip's pelvis travels than its planted feet carry it: a take whose
    // feet skate cannot move at its own speed with its feet held without stretching its legs
    // further than they reach, so its held feet give a little at the end of each stance.
    let skate = 1.0 - rm.planted_speed_per_sec / rm.forward_speed_per_sec;
    let mut crowd = Crowd::new(
        vec![model],
        CrowdParams::new(Graph::standard(GraphKind::AllToAll, 3).unwrap(), 1.0),
    )
    .unwrap();
    let d0 = crowd.dispersion();
    let dt = 1.0 / 60.0;
    let start: Vec<_> = (0..3).map(|i| crowd.pose(i).root_position).collect();
    let mut prev: Vec<_> = (0..3).map(|i| crowd.foot_holds(i)).collect();
    let mut last_point: Vec<[Option<nalgebra::Vector3<f64>>; 2]> = vec![[None; 2]; 3];
    let mut points = Vec::new();
    let mut worst_drift: f64 = 0.0;
    let (mut slide_sum, mut slide_frames) = (0.0, 0usize);
    let mut landings = 0;
    let mut worst_drop: f64 = 0.0;
    for _ in 0..600 {
        crowd.step(dt).unwrap();
        for i in 0..3 {
            let holds = crowd.foot_holds(i);
            crowd.contact_points_world(i, &mut points);
            for foot in 0..2 {
                match (holds[foot], prev[i][foot]) {
                    (Some((s, target)), Some((p, _))) if s == p => {
                        // Once the hold has blended in, the held point is where the pose
                        // (after the leg's IK) puts it.
                        if crowd.locomotion(i).feet[foot].weight >= 1.0 {
                            let d = points[s] - target;
                            worst_drift = worst_drift.max((d.x * d.x + d.z * d.z).sqrt());
                        }
                        if let Some(last) = last_point[i][foot] {
                            let m = points[s] - last;
                            slide_sum += (m.x * m.x + m.z * m.z).sqrt();
                            slide_frames += 1;
                        }
                    }
                    (Some(_), None) => landings += 1,
                    _ => {}
                }
                last_point[i][foot] = holds[foot].map(|(s, _)| points[s]);
            }
            assert!(crowd.pose(i).rotations_rad.iter().all(|v| v.is_finite()));
            worst_drop = worst_drop.max(crowd.locomotion(i).pelvis_drop);
            prev[i] = holds;
        }
    }
    let slide = slide_sum / slide_frames.max(1) as f64;
    eprintln!(
        "{walk}: held point off its target by at most {worst_drift} cm, slides {slide} cm per 60 Hz frame, {landings} landings, pelvis lowered by at most {worst_drop} cm, clip skates {:.1} %, dispersion {d0} -> {}",
        100.0 * skate,
        crowd.dispersion()
    );
    // Held by the leg's inverse kinematics (blending in over the first 0.12 s of a stance);
    // read back by forward kinematics of the pose.
    assert!(slide <= 0.1, "held points slide {slide} cm per frame");
    if skate < 0.05 {
        assert!(worst_drift < 0.05, "the held point moves {worst_drift} cm");
    }
    assert!(
        landings >= 3 * 10,
        "feet alternate: {landings} landings in 10 s"
    );
    assert!(crowd.dispersion() < 1e-3 && crowd.dispersion() < d0);
    for i in 0..3 {
        let moved = crowd.pose(i).root_position - start[i];
        let ground = (moved.x * moved.x + moved.z * moved.z).sqrt() / 10.0;
        assert!(
            ground > 0.8 * speed && ground < 1.2 * speed,
            "character {i}: {ground} vs learned {speed} per second"
        );
    }
}

#[test]
fn a_phase_perturbation_returns_to_the_cycle_without_jumps() {
    let Some(model) = walk_model() else { return };
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, 2).unwrap(), 1.0);
    p.initial_phases_rad = vec![0.0, 0.0];
    // Knock character 1 off the cycle (radius 0.6) and half a radian back.
    p.events = vec![Event {
        time_secs: 1.0,
        kind: EventKind::SetState {
            oscillator: 1,
            state: [0.6 * 0.5f64.cos(), -0.6 * 0.5f64.sin()],
        },
    }];
    let mut crowd = Crowd::new(vec![model], p).unwrap();
    let dt = 1.0 / 60.0;
    let mut prev = crowd.pose(1).rotations_rad.clone();
    let mut worst_after: f64 = 0.0;
    for f in 0..600 {
        crowd.step(dt).unwrap();
        let row = &crowd.pose(1).rotations_rad;
        // Largest change of any joint angle in a frame, degrees.
        let jump = row
            .iter()
            .zip(&prev)
            .map(|(a, b)| (a - b).abs().to_degrees())
            .fold(0.0, f64::max);
        if f > 61 {
            worst_after = worst_after.max(jump);
        }
        prev.clone_from(row);
    }
    let ph = crowd.phases();
    eprintln!(
        "largest per-frame change after the perturbation {worst_after}; phase gap {}",
        (ph[0] - ph[1]).abs()
    );
    assert!(
        primo_dynamics::wrap_angle(ph[0] - ph[1]).abs() < 1e-3,
        "back in step"
    );
    assert!(
        worst_after < 20.0,
        "pose changes smoothly after the perturbation: {worst_after}"
    );
}

#[test]
fn repulsive_coupling_keeps_poses_in_range() {
    let mut crowd = Crowd::new(
        vec![golden()],
        CrowdParams::new(Graph::standard(GraphKind::AllToAll, 3).unwrap(), -2.0),
    )
    .unwrap();
    for _ in 0..1200 {
        crowd.step(1.0 / 60.0).unwrap();
        for i in 0..3 {
            assert!(crowd.pose(i).rotations_rad.iter().all(|v| v.is_finite()));
            // Knee X angle: mean 0.5 rad; stays within the training range plus margin.
            let knee = crowd.rotation_range(i, 1);
            assert_eq!(crowd.skeleton(i)[1].name, "Knee");
            let knee_x = crowd.pose(i).rotations_rad[knee.start + 1];
            assert!((-1.5..2.5).contains(&knee_x), "{knee_x}");
        }
    }
}

#[test]
fn stepping_allocates_nothing() {
    let edges = Graph::parse_edges("0 1\n1 2 0.5\n2 0\n3 1\n", Some(4)).unwrap();
    for graph in [Graph::standard(GraphKind::Ring, 50).unwrap(), edges] {
        let mut p = CrowdParams::new(graph, 0.5);
        p.leader_alpha = Some(0.5);
        p.heading_rad = 0.3;
        let mut crowd = Crowd::new(vec![golden()], p).unwrap();
        crowd.step(1.0 / 60.0).unwrap();
        let (mut rot, mut world, mut row) = (Vec::new(), Vec::new(), Vec::new());
        crowd.local_rotations(0, &mut rot);
        crowd.world_from_joint(0, &mut world);
        crowd.bvh_row(0, &mut row);
        let before = ALLOCATIONS.with(|c| c.get());
        for _ in 0..100 {
            crowd.step(1.0 / 60.0).unwrap();
            crowd.local_rotations(1, &mut rot);
            crowd.world_from_joint(1, &mut world);
            crowd.bvh_row(1, &mut row);
        }
        let after = ALLOCATIONS.with(|c| c.get());
        assert_eq!(after - before, 0, "allocations during 100 steps");
    }
}

/// The baked contact points used for root motion agree with exact forward kinematics of the
/// pose that is output, with a heading applied.
#[test]
fn baked_contact_points_agree_with_forward_kinematics() {
    let Some(walk) = walk_model() else { return };
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, 2).unwrap(), 0.5);
    p.heading_rad = 0.7;
    let mut crowd = Crowd::new(vec![walk], p).unwrap();
    let points: Vec<_> = crowd.character_model(0).contact_points().to_vec();
    assert!(points.len() >= 4, "heel and toe of each foot: {points:?}");
    let (mut world, mut baked) = (Vec::new(), Vec::new());
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        crowd.step(1.0 / 60.0).unwrap();
        for i in 0..2 {
            crowd.world_from_joint(i, &mut world);
            crowd.contact_points_world(i, &mut baked);
            for (k, pt) in points.iter().enumerate() {
                let exact = (world[pt.joint] * nalgebra::Point3::from(pt.offset)).coords;
                worst = worst.max((exact - baked[k]).norm());
            }
        }
    }
    eprintln!("baked contact points vs FK: worst {worst} cm");
    assert!(worst < 0.5, "{worst} cm");
}

#[test]
fn two_models_in_one_crowd() {
    let Some(walk) = walk_model() else { return };
    let mut crowd = Crowd::new(
        vec![walk, golden()],
        CrowdParams::new(Graph::standard(GraphKind::Ring, 4).unwrap(), 1.0),
    )
    .unwrap();
    for _ in 0..300 {
        crowd.step(1.0 / 60.0).unwrap();
    }
    assert_eq!(crowd.pose(0).model, 0);
    assert_eq!(crowd.pose(1).model, 1);
    assert_eq!(crowd.model_of(1).file.skeleton.joints.len(), 2);
    let mut rot = Vec::new();
    crowd.local_rotations(1, &mut rot);
    assert_eq!(rot.len(), 2);
    let mut world = Vec::new();
    crowd.world_from_joint(0, &mut world);
    assert!(
        (world[crowd.model_of(0).file.root_motion.pelvis_joint]
            .translation
            .vector
            - crowd.pose(0).root_position)
            .norm()
            < 1e-9
    );
}

#[test]
fn bad_parameters_are_errors() {
    let g = || Graph::standard(GraphKind::Chain, 3).unwrap();
    // Every refusal names the parameter (the dynamics' errors read the same way).
    let refused = |models: Vec<Primitive>, p: CrowdParams, name: &str, why: &str| {
        let e = Crowd::new(models, p).err().unwrap().to_string();
        assert!(
            e.starts_with(&format!("invalid {name}: ")) && e.contains(why),
            "{e}"
        );
    };
    refused(
        vec![],
        CrowdParams::new(g(), 1.0),
        "models",
        "at least one model",
    );
    let mut p = CrowdParams::new(g(), 1.0);
    p.omega_scale = vec![1.0, 2.0];
    refused(
        vec![golden()],
        p,
        "omega_scale",
        "2 values for 3 characters",
    );
    let mut p = CrowdParams::new(g(), 1.0);
    p.initial_phases_rad = vec![0.0, f64::NAN, 1.0];
    refused(vec![golden()], p, "initial_phases_rad", "must be finite");
    let mut p = CrowdParams::new(g(), f64::NAN);
    p.spacing = 1.0;
    refused(vec![golden()], p, "k", "must be finite, got NaN");
    let mut p = CrowdParams::new(g(), 1.0);
    p.events = vec![Event {
        time_secs: 1.0,
        kind: EventKind::PerturbPhase {
            oscillator: 9,
            angle_rad: 1.0,
            duration_secs: 0.0,
        },
    }];
    refused(vec![golden()], p, "oscillator", "9 is out of range");
}

/// The BVH row assembled on request says the same as the pose: forward kinematics of the row,
/// on the portable output skeleton, gives the crowd's world transforms from the pelvis down.
#[test]
fn bvh_rows_agree_with_world_transforms() {
    let Some(walk) = walk_model() else { return };
    let pelvis = walk.file.root_motion.pelvis_joint;
    let mut p = CrowdParams::new(Graph::standard(GraphKind::Ring, 3).unwrap(), 0.5);
    p.heading_rad = -1.1;
    let mut crowd = Crowd::new(vec![walk], p).unwrap();
    let (mut row, mut world, mut rot) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..90 {
        crowd.step(1.0 / 60.0).unwrap();
    }
    for i in 0..3 {
        crowd.bvh_row(i, &mut row);
        crowd.world_from_joint(i, &mut world);
        crowd.local_rotations(i, &mut rot);
        let out = crowd.output_skeleton(i).clone();
        assert!(primo_bvh::is_portable(&out));
        assert_eq!(row.len(), out.channel_count());
        let clip = primo_bvh::Bvh {
            skeleton: out,
            motion: primo_bvh::Motion {
                frame_time_secs: 1.0 / 60.0,
                channels: row.len(),
                values: row.clone(),
            },
            warnings: Vec::new(),
            unit: primo_bvh::LengthUnit::Centimetres,
        };
        let fk = clip.world_from_joint(0).unwrap();
        for (ji, (a, b)) in fk.iter().zip(&world).enumerate() {
            if ji < pelvis {
                continue; // the static root above the pelvis carries the translation
            }
            assert!(
                (a.translation.vector - b.translation.vector).norm() < 1e-6,
                "joint {ji}"
            );
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        }
        for (ji, j) in crowd.skeleton(i).iter().enumerate() {
            let local = world[ji];
            let parent = j
                .parent
                .map(|p| world[p])
                .unwrap_or_else(nalgebra::Isometry3::identity);
            if ji > pelvis {
                assert!((parent.inverse() * local).rotation.angle_to(&rot[ji]) < 1e-9);
            }
        }
        assert!((world[pelvis].translation.vector - crowd.pose(i).root_position).norm() < 1e-12);
    }
}

/// Stepping on all cores gives the same bits as stepping on one.
#[cfg(feature = "parallel")]
#[test]
fn parallel_stepping_is_bit_identical() {
    let run = |parallel: bool| {
        let mut p = CrowdParams::new(Graph::standard(GraphKind::Ring, 6000).unwrap(), 0.2);
        p.leader_alpha = Some(0.3);
        p.heading_rad = 0.4;
        let mut crowd = Crowd::new(vec![golden()], p).unwrap();
        crowd.set_parallel(parallel);
        for _ in 0..20 {
            crowd.step(1.0 / 60.0).unwrap();
        }
        (0..crowd.len())
            .map(|i| {
                (
                    crowd.pose(i).clone(),
                    crowd.phases()[i],
                    *crowd.locomotion(i),
                )
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(false), run(true));
}

/// `Crowd::hold_standing`: a held character stops and stands whatever its input asks, and
/// walks on when let go, its input as before the hold; the others walk on throughout.
#[test]
fn a_held_character_stands_until_let_go() {
    let mut crowd = Crowd::new(
        vec![golden()],
        CrowdParams::new(Graph::standard(GraphKind::AllToAll, 2).unwrap(), 1.0),
    )
    .unwrap();
    let dt = 1.0 / 60.0;
    for _ in 0..60 {
        crowd.step(dt).unwrap();
    }
    crowd.hold_standing(0, true).unwrap();
    assert!(crowd.is_held_standing(0) && !crowd.is_held_standing(1));
    for _ in 0..240 {
        crowd.step(dt).unwrap();
    }
    assert!(crowd.locomotion(0).is_standing(), "held, it stands");
    assert!(!crowd.locomotion(1).is_standing(), "the other walks on");
    let still = crowd.pose(0).root_position;
    for _ in 0..60 {
        crowd.step(dt).unwrap();
    }
    let moved = crowd.pose(0).root_position - still;
    assert!(
        moved.x.hypot(moved.z) < 2.0,
        "a standing character sways in place: {moved}"
    );
    crowd.hold_standing(0, false).unwrap();
    assert!(
        !crowd.inputs()[0].stand,
        "the input is as it was before the hold"
    );
    for _ in 0..240 {
        crowd.step(dt).unwrap();
    }
    assert_eq!(crowd.locomotion(0).gait(), 1.0, "let go, it walks again");
    assert!(crowd.hold_standing(2, true).is_err());
    // An input that asked to stand before the hold still asks after it.
    crowd.inputs_mut()[1].stand = true;
    crowd.hold_standing(1, true).unwrap();
    crowd.step(dt).unwrap();
    crowd.hold_standing(1, false).unwrap();
    assert!(crowd.inputs()[1].stand);
}
