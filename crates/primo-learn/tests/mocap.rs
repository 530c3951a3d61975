//! Training on the shared clips: quality, determinism, T-pose detection, bad input.
#![allow(missing_docs, clippy::unwrap_used)]

#[path = "../../../tests/common/mod.rs"]
mod common;

use primo_learn::{TrainParams, has_tpose_first_frame, train};

fn periodic_clips(dir: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["files"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["periodic"].as_str().unwrap().starts_with("yes"))
        .map(|f| f["file"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn training_quality_table() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    println!(
        "| clip | cycles | period s | mean-cycle ceiling % | vaf_sources % | vaf_primitive % | RMS deg | SVs | seconds |"
    );
    for name in periodic_clips(&dir) {
        let bvh = primo_bvh::read_file(dir.join(&name)).unwrap();
        let t = std::time::Instant::now();
        let r = train(&bvh, &name, &TrainParams::new(), &|_| {}).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let m = &r.model.metrics;
        println!(
            "| {name} | {} | {:.3} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {secs:.2} |",
            r.model.clip.cycles,
            r.model.period_secs,
            100.0 * r.vaf_mean_cycle,
            100.0 * m.vaf_sources,
            100.0 * m.vaf_primitive,
            m.rms_error_deg,
            m.support_vectors
        );
        // The SVR map loses almost nothing, and the primitive reaches the one-cycle ceiling.
        assert!(
            (m.vaf_primitive - m.vaf_sources).abs() <= 0.01,
            "{name}: {m:?}"
        );
        assert!(
            m.vaf_primitive >= r.vaf_mean_cycle - 0.01,
            "{name}: {m:?} vs ceiling {}",
            r.vaf_mean_cycle
        );
        // The bars hold on the walks (see the note on issue 5 for the run and jacks).
        if name.contains("walk") {
            assert!(
                m.vaf_primitive >= 0.94,
                "{name}: vaf_primitive {}",
                m.vaf_primitive
            );
            assert!(m.rms_error_deg <= 3.0, "{name}: rms {}", m.rms_error_deg);
        }
        assert_eq!(r.model.feet.len(), 2);
        assert!(
            r.model.feet.iter().all(|f| !f.contact.is_empty()),
            "{name}: feet never touch the ground"
        );
        assert!(r.model.skeleton.up_axis == "y");
    }
}

#[test]
fn same_seed_same_bytes() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let bvh = primo_bvh::read_file(dir.join("bandai2_run_normal_001.bvh")).unwrap();
    let a = train(&bvh, "run", &TrainParams::new(), &|_| {})
        .unwrap()
        .model
        .to_json();
    let b = train(&bvh, "run", &TrainParams::new(), &|_| {})
        .unwrap()
        .model
        .to_json();
    assert_eq!(a, b);
    // And the file loads back as a primitive.
    primo_model::Primitive::new(primo_model::ModelFile::from_json(&a).unwrap()).unwrap();
}

#[test]
fn tpose_first_frame_is_detected_only_where_present() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    for e in common::manifest(&dir) {
        let bvh = primo_bvh::read_file(dir.join(&e.file)).unwrap();
        let expect = e.file == "cmu_01_01_forward_jumps_mb2008.bvh";
        assert_eq!(has_tpose_first_frame(&bvh), expect, "{}", e.file);
    }
}

#[test]
fn bad_requests_are_clear_errors() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let kick = primo_bvh::read_file(dir.join("cmu_10_01_kick_crlf.bvh")).unwrap();
    let e = train(&kick, "kick", &TrainParams::new(), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no clear period") && e.contains("--start/--end"),
        "{e}"
    );
    let walk = primo_bvh::read_file(dir.join("cmu_02_02_walk_daz.bvh")).unwrap();
    let mut p = TrainParams::new();
    p.feet = Some(("lFoot".into(), "hoof".into()));
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("--feet") && e.contains("hoof"), "{e}");
    let mut p = TrainParams::new();
    p.start_secs = Some(0.5);
    p.end_secs = Some(1.0);
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(
        e.contains("shorter than one cycle") || e.contains("too short"),
        "{e}"
    );
    let mut p = TrainParams::new();
    p.n_sources = 0;
    assert!(train(&walk, "walk", &p, &|_| {}).is_err());
}
