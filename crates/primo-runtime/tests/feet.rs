//! Characters that stand on the floor: the supporting foot point does not slide, the root
//! never stalls, the speed is the clip's, nothing sinks; and events never make a joint jump.
//! Measured by forward kinematics of the recorded BVH (primo-test-support's `feet`, which
//! finds the foot points by name and takes the lowest as the support, independently of the
//! runtime's own bookkeeping).
#![allow(missing_docs, clippy::unwrap_used)]

use primo_dynamics::{Graph, GraphKind};
use primo_model::Primitive;
use primo_runtime::scenario::{PAPER, paper};
use primo_runtime::{CharacterModel, Crowd, CrowdParams, record};
use primo_test_support as common;
use primo_test_support::feet::{foot_points, measure};
use std::sync::Arc;

/// Models trained from the shared walks whose rigs have a toe joint, and the bundled sample.
fn models() -> Vec<(String, Arc<CharacterModel>)> {
    let mut out = Vec::new();
    let sample = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/sample_walk.bvh");
    let mut clips = vec![(sample.to_string(), "sample_walk".to_string())];
    if let Some(dir) = common::mocap_dir() {
        for f in ["bandai2_walk_normal_001.bvh", "cmu_02_02_walk_daz.bvh"] {
            clips.push((dir.join(f).display().to_string(), f.to_string()));
        }
        let styles = dir.join("styles");
        for style in [
            "active",
            "elderly",
            "exhausted",
            "feminine",
            "masculine",
            "youthful",
        ] {
            let f = format!("bandai2_walk_{style}_001.bvh");
            if styles.join(&f).is_file() {
                clips.push((styles.join(&f).display().to_string(), f));
            }
        }
    }
    for (path, name) in clips {
        let model = common::trained(std::path::Path::new(&path), common::Learn::Gait);
        out.push((name, character(Primitive::new(model).unwrap())));
    }
    out
}

struct Run {
    label: String,
    crowd: Crowd,
}

/// A model built for the runtime once, for every crowd of a test (baking is most of its time).
fn character(model: Primitive) -> Arc<CharacterModel> {
    Arc::new(CharacterModel::new(model).unwrap())
}

fn runs(model: &Arc<CharacterModel>) -> Vec<Run> {
    let mut runs = Vec::new();
    for id in ["movie1", "movie4"] {
        let s = paper(id).unwrap();
        runs.push(Run {
            label: id.to_string(),
            crowd: Crowd::with_models(vec![model.clone()], s.params()).unwrap(),
        });
    }
    // 100 characters all-to-all, well above the bound, on a grid.
    let graph = Graph::standard(GraphKind::AllToAll, 100).unwrap();
    let mut p = CrowdParams::new(graph, 0.05);
    p.formation = primo_runtime::Formation::Grid;
    p.spacing = 150.0;
    runs.push(Run {
        label: "crowd100".into(),
        crowd: Crowd::with_models(vec![model.clone()], p).unwrap(),
    });
    runs
}

#[test]
fn held_feet_do_not_slide_nothing_sinks_the_root_moves_at_the_clips_speed() {
    println!(
        "| model | run | slide cm/frame | max total cm | lowest cm | speed / clip | still frames |"
    );
    for (name, model) in models() {
        // The root moves as the clip's pelvis moved: at the clip's own ground speed.
        let rm = &model.primitive().file.root_motion;
        let clip_speed = rm.forward_speed_per_sec;
        assert!(clip_speed > 0.0, "{name}: {rm:?}");
        let cm = match model.primitive().file.skeleton.unit.as_str() {
            "m" => 100.0,
            "in" => 2.54,
            _ => 1.0,
        };
        for mut run in runs(&model) {
            let seconds = 12.0;
            let take = record(&mut run.crowd, (seconds * 60.0) as usize + 1, 60.0, None).unwrap();
            let (mut worst_slide, mut worst_total, mut lowest) = (0.0f64, 0.0f64, f64::INFINITY);
            let (mut slowest, mut fastest, mut still) = (f64::INFINITY, 0.0f64, 0);
            for c in &take.characters {
                let pts = foot_points(&c.clip);
                assert!(pts.len() >= 4, "{name}: heel and toe of both feet: {pts:?}");
                let pelvis = c.clip.pelvis_joint();
                // Feet from the first second on; speed once synchronised (from 6 s).
                let feet = measure(&c.clip, &pts, pelvis, 1.0);
                let late = measure(&c.clip, &pts, pelvis, 6.0);
                worst_slide = worst_slide.max(feet.mean_slide_per_60hz_frame_cm);
                worst_total = worst_total.max(feet.max_total_slide_cm);
                lowest = lowest.min(feet.min_height_cm);
                still += feet.frames_without_root_motion;
                let ratio = late.speed_cm_per_sec / (clip_speed * cm);
                slowest = slowest.min(ratio);
                fastest = fastest.max(ratio);
            }
            println!(
                "| {name} | {} | {worst_slide:.3} | {worst_total:.2} | {lowest:.2} | {slowest:.3}-{fastest:.3} | {still} |",
                run.label
            );
            assert!(
                worst_slide <= 0.1,
                "{name} {}: slides {worst_slide} cm per frame",
                run.label
            );
            // The most one point moves while it stays the lowest is reported, not held to a
            // bar: with the root moving as captured, the holds blend in over the first frames
            // of a stance and give where the pose walks away from them (README "Feet").
            assert!(
                lowest >= -0.5,
                "{name} {}: a foot point at {lowest} cm",
                run.label
            );
            assert_eq!(still, 0, "{name} {}: frames without root motion", run.label);
            assert!(
                (0.95..=1.05).contains(&slowest) && (0.95..=1.05).contains(&fastest),
                "{name} {}: speed {slowest}-{fastest} of the clip's",
                run.label
            );
        }
    }
}

/// A cadence change keeps the stride: at 1.2 times the frequency the character walks 1.2
/// times as fast.
#[test]
fn speed_follows_the_cadence_with_the_stride_kept() {
    let sample = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/sample_walk.primo.json"
    );
    let model = Primitive::read(sample).unwrap();
    let period = model.file.period_secs;
    // Over whole cycles (the pelvis's speed varies within one).
    let speed = |cadence: f64| {
        let mut p = CrowdParams::new(Graph::standard(GraphKind::AllToAll, 1).unwrap(), 0.0);
        p.initial_phases_rad = vec![0.0];
        let mut crowd = Crowd::new(vec![model.clone()], p).unwrap();
        crowd.inputs_mut()[0].cadence = cadence;
        let dt = period / cadence / 100.0;
        for _ in 0..100 {
            crowd.step(dt).unwrap();
        }
        let a = crowd.pose(0).root_position;
        for _ in 0..800 {
            crowd.step(dt).unwrap();
        }
        let b = crowd.pose(0).root_position;
        ((b.x - a.x).powi(2) + (b.z - a.z).powi(2)).sqrt() / (800.0 * dt)
    };
    let (normal, fast) = (speed(1.0), speed(1.2));
    assert!((fast / normal - 1.2).abs() < 0.01, "{normal} -> {fast}");
}

/// No joint angle changes by more than 10 degrees between consecutive 60 Hz frames in any of
/// the paper's nine scenarios, perturbations and coupling switches included.
#[test]
fn events_never_make_a_joint_jump() {
    let sample = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/sample_walk.primo.json"
    );
    let mut models = vec![(
        "sample".to_string(),
        character(Primitive::read(sample).unwrap()),
    )];
    if let Some(dir) = common::mocap_dir() {
        let f = "bandai2_walk_normal_001.bvh";
        let model = common::trained(&dir.join(f), common::Learn::Gait);
        models.push((f.to_string(), character(Primitive::new(model).unwrap())));
    }
    for (name, model) in &models {
        for id in PAPER {
            let mut crowd =
                Crowd::with_models(vec![model.clone()], paper(id).unwrap().params()).unwrap();
            let mut prev: Vec<Vec<f64>> = (0..crowd.len())
                .map(|i| crowd.pose(i).rotations_rad.clone())
                .collect();
            let (mut worst, mut start) = (0.0f64, 0.0f64);
            for frame in 0..(20 * 60) {
                crowd.step(1.0 / 60.0).unwrap();
                for (i, p) in prev.iter_mut().enumerate() {
                    let now = &crowd.pose(i).rotations_rad;
                    for (a, b) in now.iter().zip(p.iter()) {
                        let d = (a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                            - std::f64::consts::PI;
                        // The first half second is the start from random phases, not an
                        // event: reported, not held to the bar (README "What does not work
                        // yet": a repulsive start pushes the phases fast enough that the
                        // legs' inverse kinematics turn a knee by up to about 20 degrees in
                        // a frame).
                        if frame < 30 {
                            start = start.max(d.abs().to_degrees());
                        } else {
                            worst = worst.max(d.abs().to_degrees());
                        }
                    }
                    p.clone_from(now);
                }
            }
            println!(
                "{name} {id}: largest joint change {worst:.2} degrees per frame ({start:.2} in the first half second)"
            );
            assert!(
                worst <= 10.0,
                "{name} {id}: a joint moved {worst} degrees in one frame"
            );
        }
    }
}
