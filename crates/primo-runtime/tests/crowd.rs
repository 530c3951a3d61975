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
    let model = common::trained(&dir.join(file), common::Learn::Gait);
    Some(Primitive::new(model).unwrap())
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
            assert_eq!(crowd.bind_skeleton(i).joints[1].name, "Knee");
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
        let (mut world, mut row) = (Vec::new(), Vec::new());
        let mut scratch = primo_runtime::BindScratch::default();
        let joints = crowd.joint_start(crowd.len());
        let mut locals = vec![0f32; joints * primo_runtime::TRANSFORM_FLOATS];
        let mut matrices = vec![0f32; joints * primo_runtime::MATRIX_FLOATS];
        let mut roots = vec![0f32; crowd.len() * primo_runtime::ROOT_MOTION_FLOATS];
        crowd
            .write_local_transforms(1.0, &mut scratch, &mut locals)
            .unwrap();
        crowd
            .write_model_matrices(1.0, &mut scratch, &mut matrices)
            .unwrap();
        crowd.world_from_joint(0, &mut world);
        crowd.bvh_row(0, &mut row);
        let before = ALLOCATIONS.with(|c| c.get());
        for _ in 0..100 {
            crowd.step(1.0 / 60.0).unwrap();
            crowd
                .write_local_transforms(1.0, &mut scratch, &mut locals)
                .unwrap();
            crowd
                .write_model_matrices(0.01, &mut scratch, &mut matrices)
                .unwrap();
            crowd.write_root_motion(1.0, &mut roots).unwrap();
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
    assert_eq!(crowd.bind_skeleton(1).joints.len(), 2);
    let walk_joints = crowd.bind_skeleton(0).joints.len();
    assert_eq!(crowd.joint_start(1), walk_joints);
    assert_eq!(crowd.joint_start(2), walk_joints + 2);
    assert_eq!(crowd.joint_start(4), 2 * walk_joints + 4);
    // Outputs of characters with different skeletons, on all cores and on one: the same.
    let mut scratch = primo_runtime::BindScratch::default();
    let floats = crowd.joint_start(4) * primo_runtime::TRANSFORM_FLOATS;
    let (mut one, mut all) = (vec![0f32; floats], vec![1f32; floats]);
    crowd
        .write_local_transforms(1.0, &mut scratch, &mut one)
        .unwrap();
    crowd.set_parallel(true);
    crowd
        .write_local_transforms(1.0, &mut scratch, &mut all)
        .unwrap();
    assert_eq!(one, all);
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
/// on the bind skeleton, gives the crowd's world transforms from the pelvis down; the engine
/// outputs (local transforms, model matrices, in the world or relative to the character
/// frame) are that same forward kinematics for every joint, root included.
#[test]
fn bvh_rows_and_engine_outputs_agree_with_world_transforms() {
    use primo_runtime::{MATRIX_FLOATS, RootMotion, TRANSFORM_FLOATS};
    let Some(walk) = walk_model() else { return };
    let pelvis = walk.file.root_motion.pelvis_joint;
    let mut p = CrowdParams::new(Graph::standard(GraphKind::Ring, 3).unwrap(), 0.5);
    p.heading_rad = -1.1;
    let mut crowd = Crowd::new(vec![walk], p).unwrap();
    assert_eq!(crowd.pelvis_joint(0), pelvis);
    let (mut row, mut world) = (Vec::new(), Vec::new());
    let mut scratch = primo_runtime::BindScratch::default();
    let joints = crowd.joint_start(3);
    let mut locals = vec![0f32; joints * TRANSFORM_FLOATS];
    let mut matrices = vec![0f32; joints * MATRIX_FLOATS];
    let mut relative = vec![0f32; joints * MATRIX_FLOATS];
    for _ in 0..90 {
        crowd.step(1.0 / 60.0).unwrap();
    }
    let m = 0.01; // metres per centimetre
    crowd
        .write_local_transforms(m, &mut scratch, &mut locals)
        .unwrap();
    crowd
        .write_model_matrices(m, &mut scratch, &mut matrices)
        .unwrap();
    crowd.set_root_motion(RootMotion::Reported);
    crowd
        .write_model_matrices(m, &mut scratch, &mut relative)
        .unwrap();
    for i in 0..3 {
        crowd.bvh_row(i, &mut row);
        crowd.world_from_joint(i, &mut world);
        let out = crowd.bind_skeleton(i).clone();
        assert!(primo_bvh::is_portable(&out));
        assert_eq!(row.len(), out.channel_count());
        let clip = primo_bvh::Bvh {
            skeleton: out.clone(),
            motion: primo_bvh::Motion {
                frame_time_secs: 1.0 / 60.0,
                channels: row.len(),
                values: row.clone(),
            },
            warnings: Vec::new(),
            unit: primo_bvh::LengthUnit::Centimetres,
        };
        let fk = clip.world_from_joint(0).unwrap();
        assert!(pelvis > 0, "the Bandai rig: a static root above the pelvis");
        for (ji, (a, b)) in fk.iter().zip(&world).enumerate() {
            // Every joint, the root above the pelvis too: one bind skeleton.
            assert!(
                (a.translation.vector - b.translation.vector).norm() < 1e-6,
                "joint {ji}"
            );
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        }
        assert!((world[pelvis].translation.vector - crowd.pose(i).root_position).norm() < 1e-9);
        // The engine outputs, joint by joint (f32: a few micrometres).
        let frame = crowd.character_frame(i);
        let mut composed: Vec<nalgebra::Isometry3<f64>> = Vec::new();
        for (ji, j) in out.joints.iter().enumerate() {
            let k = crowd.joint_start(i) + ji;
            let l = &locals[k * TRANSFORM_FLOATS..(k + 1) * TRANSFORM_FLOATS];
            let q = nalgebra::Quaternion::new(l[6] as f64, l[3] as f64, l[4] as f64, l[5] as f64);
            assert!((q.norm() - 1.0).abs() < 1e-6, "joint {ji}: {l:?}");
            let local = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(l[0] as f64, l[1] as f64, l[2] as f64),
                nalgebra::UnitQuaternion::from_quaternion(q),
            );
            if j.parent.is_some() {
                // Every joint but the root: its bind OFFSET (metres).
                assert!(
                    (local.translation.vector - j.offset * m).norm() < 1e-6,
                    "joint {ji}"
                );
            }
            let c = match j.parent {
                Some(p) => composed[p] * local,
                None => local,
            };
            composed.push(c);
            let mm = &matrices[k * MATRIX_FLOATS..(k + 1) * MATRIX_FLOATS];
            let want = fk[ji].translation.vector * m;
            for a in 0..3 {
                assert!(
                    (c.translation.vector[a] - want[a]).abs() < 2e-5,
                    "joint {ji}"
                );
                assert!(
                    (mm[12 + a] as f64 - want[a]).abs() < 2e-5,
                    "joint {ji}: {mm:?}"
                );
            }
            assert!(c.rotation.angle_to(&fk[ji].rotation) < 1e-5);
            // Relative to the character frame: the frame times it is the world.
            let r = &relative[k * MATRIX_FLOATS..(k + 1) * MATRIX_FLOATS];
            let p = nalgebra::Point3::new(r[12] as f64, r[13] as f64, r[14] as f64) / m;
            let back = frame * p;
            assert!(
                (back.coords - fk[ji].translation.vector).norm() < 2e-3,
                "joint {ji}"
            );
        }
    }
}

/// Engine outputs refuse buffers of the wrong length, naming `out` and the floats needed.
#[test]
fn engine_outputs_refuse_wrong_buffers() {
    let crowd = Crowd::new(
        vec![golden()],
        CrowdParams::new(Graph::standard(GraphKind::Ring, 3).unwrap(), 0.5),
    )
    .unwrap();
    let mut scratch = primo_runtime::BindScratch::default();
    let need = crowd.joint_start(3) * primo_runtime::TRANSFORM_FLOATS;
    let mut short = vec![0f32; need - 1];
    let e = crowd
        .write_local_transforms(1.0, &mut scratch, &mut short)
        .unwrap_err()
        .to_string();
    assert!(e.contains("out") && e.contains(&need.to_string()), "{e}");
    let e = crowd
        .write_model_matrices(1.0, &mut scratch, &mut short)
        .unwrap_err()
        .to_string();
    assert!(e.contains("out") && e.contains("16 each"), "{e}");
    let e = crowd
        .write_root_motion(1.0, &mut [0f32; 11])
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 characters need 12"), "{e}");
    let e = crowd
        .write_root_transforms(1.0, &mut [0f32; 22])
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 characters need 21"), "{e}");
}

/// Root motion reported to an engine integrates to the path primo walks, and a teleport
/// moves the character, its held feet with it, without a jump in the root motion.
#[test]
fn reported_root_motion_integrates_to_the_walk_and_teleports_keep_feet_held() {
    use primo_runtime::{ROOT_MOTION_FLOATS, RootMotion};
    let Some(walk) = walk_model() else { return };
    let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, 2).unwrap(), 0.5);
    p.heading_rad = 0.4;
    let mut crowd = Crowd::new(vec![walk], p).unwrap();
    crowd.set_root_motion(RootMotion::Reported);
    crowd.inputs_mut()[0].heading_rad = Some(1.2); // character 0 turns while walking
    let mut engine = crowd.character_frame(0); // the engine's own transform of character 0
    let mut motion = [0f32; 2 * ROOT_MOTION_FLOATS];
    let mut turned = 0.0;
    for _ in 0..300 {
        crowd.step(1.0 / 60.0).unwrap();
        crowd.write_root_motion(1.0, &mut motion).unwrap();
        let d = &motion[..ROOT_MOTION_FLOATS];
        turned += d[3] as f64;
        engine *= nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(d[0] as f64, d[1] as f64, d[2] as f64),
            nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), d[3] as f64),
        );
    }
    let primo = crowd.character_frame(0);
    let walked = (primo.translation.vector - nalgebra::Vector3::zeros()).norm();
    eprintln!(
        "engine vs primo after 5 s: {:.4} cm apart, turned {turned:.3} rad",
        (engine.translation.vector - primo.translation.vector).norm()
    );
    assert!(walked > 100.0, "it walked {walked} cm");
    assert!((engine.translation.vector - primo.translation.vector).norm() < 0.05);
    assert!((turned - 0.8).abs() < 0.05, "turned {turned}");
    // Teleport character 1 mid-stride: 10 m aside, turned half a turn.
    let before = crowd.foot_holds(1);
    let held = before.iter().flatten().count();
    assert!(held >= 1, "a walker has a foot down: {before:?}");
    let frame = crowd.character_frame(1);
    let h = crowd.heading_rad(1);
    crowd
        .set_position(1, frame.translation.x + 1000.0, frame.translation.z)
        .unwrap();
    crowd.set_heading(1, h + std::f64::consts::PI).unwrap();
    let after = crowd.foot_holds(1);
    let moved = crowd.character_frame(1);
    for (a, b) in before.iter().zip(&after) {
        let (Some((pa, ta)), Some((pb, tb))) = (a, b) else {
            assert_eq!(a.is_some(), b.is_some());
            continue;
        };
        assert_eq!(pa, pb);
        // Where the hold was relative to the character, it still is.
        let ra = frame.inverse() * nalgebra::Point3::from(*ta);
        let rb = moved.inverse() * nalgebra::Point3::from(*tb);
        assert!((ra - rb).norm() < 1e-9, "{ra} {rb}");
    }
    crowd.write_root_motion(1.0, &mut motion).unwrap();
    let d = &motion[ROOT_MOTION_FLOATS..];
    assert!(
        d[0].abs() < 10.0 && d[2].abs() < 10.0 && d[3].abs() < 0.1,
        "{d:?}"
    );
    crowd.step(1.0 / 60.0).unwrap();
    crowd.write_root_motion(1.0, &mut motion).unwrap();
    let d = &motion[ROOT_MOTION_FLOATS..];
    assert!(
        d[0].abs() < 10.0 && d[2].abs() < 10.0 && d[3].abs() < 0.1,
        "{d:?}"
    );
    // The feet held before are held on, next to the character (no leg stretched back).
    let next = crowd.foot_holds(1);
    for (a, b) in after.iter().zip(&next) {
        if let (Some((pa, ta)), Some((pb, tb))) = (a, b)
            && pa == pb
        {
            assert!(
                (ta - tb).norm() < 0.5,
                "held foot moved {} cm",
                (ta - tb).norm()
            );
        }
    }
    let mut contacts = Vec::new();
    crowd.contact_points_world(1, &mut contacts);
    let root = crowd.pose(1).root_position;
    assert!(
        contacts.iter().all(|c| (c - root).norm() < 150.0),
        "{contacts:?}"
    );
    let e = crowd.set_position(2, 0.0, 0.0).unwrap_err().to_string();
    assert!(
        e.contains("character") && e.contains("2 is not one of the 2"),
        "{e}"
    );
    let e = crowd.set_heading(0, f64::NAN).unwrap_err().to_string();
    assert!(e.contains("position") && e.contains("finite"), "{e}");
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
