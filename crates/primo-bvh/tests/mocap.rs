//! Every clip in ../shared/mocap: counts against manifest.json, round trips, kinematics.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use primo_bvh::{EulerOrder, UpAxis, WriteOptions};

fn clips() -> Option<Vec<(common::Entry, primo_bvh::Bvh)>> {
    let dir = common::mocap_dir()?;
    let entries = common::manifest(&dir);
    assert!(
        entries.len() >= 12,
        "manifest lists {} files",
        entries.len()
    );
    Some(
        entries
            .into_iter()
            .map(|e| {
                let bvh = primo_bvh::read_file(dir.join(&e.file))
                    .unwrap_or_else(|err| panic!("{}: {err}", e.file));
                (e, bvh)
            })
            .collect(),
    )
}

#[test]
fn counts_match_manifest() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in &clips {
        let sk = &bvh.skeleton;
        assert_eq!(sk.joints.len(), e.joints, "{} joints", e.file);
        assert_eq!(sk.end_site_count(), e.end_sites, "{} end sites", e.file);
        assert_eq!(sk.channel_count(), e.channels, "{} channels", e.file);
        assert_eq!(bvh.frames(), e.frames_in_file, "{} frames", e.file);
        assert!(
            (1.0 / bvh.frame_time_secs() - e.fps).abs() < 0.01,
            "{} fps",
            e.file
        );
        assert_eq!(sk.joints[0].name, e.root, "{} root", e.file);
        let root_ch: Vec<&str> = sk.joints[0].channels.iter().map(|c| c.name()).collect();
        assert_eq!(root_ch, e.root_channels, "{} root channels", e.file);
        let mismatch = e.frames_declared != e.frames_in_file;
        let warned = bvh
            .warnings
            .iter()
            .any(|w| w.contains("complete motion rows"));
        assert_eq!(mismatch, warned, "{}: warnings {:?}", e.file, bvh.warnings);
    }
}

#[test]
fn round_trip_reproduces_every_value() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in &clips {
        let text = primo_bvh::write_string(bvh, WriteOptions::default()).unwrap();
        assert!(!text.contains('\r'), "writer emits LF only");
        let back = primo_bvh::parse(text.as_bytes()).unwrap();
        assert_eq!(back.skeleton.joints.len(), bvh.skeleton.joints.len());
        for (a, b) in bvh.skeleton.joints.iter().zip(&back.skeleton.joints) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.parent, b.parent);
            assert_eq!(a.channels, b.channels, "{} {}", e.file, a.name);
            assert!((a.offset - b.offset).amax() <= 1e-6);
            assert_eq!(a.end_sites.len(), b.end_sites.len());
        }
        assert_eq!(back.frames(), bvh.frames());
        let worst = bvh
            .motion
            .values
            .iter()
            .zip(&back.motion.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-6, "{}: worst round-trip error {worst}", e.file);
        assert!((back.frame_time_secs() - bvh.frame_time_secs()).abs() < 1e-12);
    }
}

#[test]
fn up_axis_detected() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in &clips {
        let expect = if e.file.starts_with("fair_") {
            UpAxis::Z
        } else {
            UpAxis::Y
        };
        assert_eq!(bvh.detect_up_axis(), expect, "{}", e.file);
    }
    // The style set: one Y-up Bandai Namco rig whose pelvis OFFSET holds the actor's start
    // position (e.g. `4.59 91.49 -427.24`), which must not decide the axis.
    let Some(styles) = common::styles_dir() else {
        return;
    };
    let mut seen = 0;
    for entry in std::fs::read_dir(&styles).expect("styles folder") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|x| x == "bvh") {
            let bvh = primo_bvh::read_file(&path).expect("styles clip reads");
            assert_eq!(bvh.detect_up_axis(), UpAxis::Y, "{}", path.display());
            seen += 1;
        }
    }
    assert!(seen >= 17, "only {seen} style clips");
}

#[test]
fn curves_are_unwrapped() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in &clips {
        let curves = bvh.rotation_curves();
        let n = curves.channels.len();
        assert_eq!(
            n,
            bvh.skeleton
                .joints
                .iter()
                .flat_map(|j| j.rotation_axes())
                .count()
        );
        for c in 0..n {
            for f in 1..curves.frames {
                let d = curves.get(f, c) - curves.get(f - 1, c);
                assert!(
                    d.abs() <= std::f64::consts::PI + 1e-9,
                    "{} {} frame {f}",
                    e.file,
                    curves.name(bvh, c)
                );
            }
            // Unwrapping only ever adds whole turns.
            for f in 0..curves.frames {
                let raw = bvh.motion.row(f)[curves.channels[c].column].to_radians();
                let turns = (curves.get(f, c) - raw) / std::f64::consts::TAU;
                assert!((turns - turns.round()).abs() < 1e-9);
            }
        }
    }
}

fn max_fk_difference(a: &primo_bvh::Bvh, b: &primo_bvh::Bvh, frames: &[usize]) -> f64 {
    let mut worst: f64 = 0.0;
    for &f in frames {
        let wa = a.world_from_joint(f).unwrap();
        let wb = b.world_from_joint(f).unwrap();
        for (x, y) in wa.iter().zip(&wb) {
            worst = worst.max((x.translation.vector - y.translation.vector).amax());
            worst = worst.max(x.rotation.angle_to(&y.rotation));
        }
    }
    worst
}

#[test]
fn reordering_keeps_forward_kinematics() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in &clips {
        let frames: Vec<usize> = (0..bvh.frames())
            .step_by((bvh.frames() / 40).max(1))
            .collect();
        for order in ["XYZ", "ZXY", "YZX"] {
            let mut re = bvh.clone();
            re.set_rotation_order(order.parse::<EulerOrder>().unwrap());
            // ... and through the text format at 9 decimals.
            let text = primo_bvh::write_string(&re, WriteOptions { decimals: 9 }).unwrap();
            let re = primo_bvh::parse(text.as_bytes()).unwrap();
            let worst = max_fk_difference(bvh, &re, &frames);
            assert!(worst < 1e-6, "{} in {order}: {worst}", e.file);
        }
    }
}

#[test]
fn z_up_to_y_up_rotates_the_world() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in clips.iter().filter(|(e, _)| e.file.starts_with("fair_")) {
        let mut y = bvh.clone();
        y.convert_up_axis(UpAxis::Z, UpAxis::Y);
        assert_eq!(y.detect_up_axis(), UpAxis::Y, "{}", e.file);
        for f in [0, bvh.frames() / 2, bvh.frames() - 1] {
            let a = bvh.world_from_joint(f).unwrap();
            let b = y.world_from_joint(f).unwrap();
            for (p, q) in a.iter().zip(&b) {
                let p = p.translation.vector;
                let expect = nalgebra::Vector3::new(p.x, p.z, -p.y);
                assert!((q.translation.vector - expect).amax() < 1e-6, "{}", e.file);
            }
        }
    }
}

#[test]
fn scaling_scales_positions() {
    let Some(clips) = clips() else { return };
    let (_, bvh) = &clips[0];
    let mut s = bvh.clone();
    s.scale(0.01).unwrap();
    let a = bvh.world_from_joint(5).unwrap();
    let b = s.world_from_joint(5).unwrap();
    for (p, q) in a.iter().zip(&b) {
        assert!((p.translation.vector * 0.01 - q.translation.vector).amax() < 1e-9);
    }
    for bad in [f64::NAN, 0.0] {
        let e = s.scale(bad).unwrap_err();
        assert!(
            matches!(
                e,
                primo_bvh::BvhError::InvalidParameter { name: "scale", .. }
            ),
            "{e}"
        );
    }
}

#[test]
fn portable_form_keeps_forward_kinematics_below_the_pelvis() {
    let Some(clips) = clips() else { return };
    for (e, bvh) in &clips {
        let p = bvh.to_portable().unwrap();
        assert!(primo_bvh::is_portable(&p.skeleton), "{}", e.file);
        let pelvis = bvh.pelvis_joint();
        // Joints at and below the pelvis (a static root above it carries the translation).
        let mut below = vec![false; bvh.skeleton.joints.len()];
        below[pelvis] = true;
        for (i, j) in bvh.skeleton.joints.iter().enumerate() {
            if let Some(par) = j.parent
                && below[par]
            {
                below[i] = true;
            }
        }
        let frames = bvh.frames();
        for f in [0, frames / 3, frames / 2, frames - 1] {
            let (a, b) = (
                bvh.world_from_joint(f).unwrap(),
                p.world_from_joint(f).unwrap(),
            );
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                if below[i] {
                    let d = (x.translation.vector - y.translation.vector).norm();
                    assert!(d < 1e-6, "{} frame {f} joint {i}: {d}", e.file);
                    assert!(
                        x.rotation.angle_to(&y.rotation) < 1e-9,
                        "{} frame {f}",
                        e.file
                    );
                }
            }
        }
    }
}
