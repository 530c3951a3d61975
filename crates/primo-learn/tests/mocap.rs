//! Training on the shared clips and the style set: period, span, quality, the gate, bad input.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use primo_learn::{
    Clip, ClipParams, LearnError, TrainParams, TrainReport, has_tpose_first_frame, train,
};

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

/// The style set's manifest: (file, gait cycle in seconds when periodic).
fn style_clips(dir: &std::path::Path) -> Option<Vec<(String, Option<f64>)>> {
    let styles = dir.join("styles");
    let Ok(text) = std::fs::read_to_string(styles.join("manifest.json")) else {
        common::skip(&format!(
            "what reads the style clips does not run: no manifest.json in {}",
            styles.display()
        ));
        return None;
    };
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    Some(
        v["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                (
                    f["file"].as_str().unwrap().to_string(),
                    f["gait_cycle_secs"].as_f64(),
                )
            })
            .collect(),
    )
}

/// The plain fixed-length ceiling, computed independently of primo-learn's cycle code: the
/// training span cut into equal cycles (no time normalisation), each resampled to 64
/// samples, and the VAF of their mean against them, on the same prepared curves.
fn fixed_length_ceiling(bvh: &primo_bvh::Bvh, r: &TrainReport) -> f64 {
    let params = ClipParams {
        heading_window_secs: r.figures.detected_period_secs,
        ..ClipParams::default()
    };
    let clip = Clip::prepare(bvh, "clip", &params).unwrap();
    let x = clip.moving_curves();
    let dt = clip.frame_time_secs();
    let k = r.model.clip.cycles;
    let start = r.model.clip.start_secs / dt;
    let len = (r.model.clip.end_secs / dt - start) / k as f64;
    let n = 64;
    let c = x.ncols();
    let sample = |f: f64, ch: usize| {
        let i = (f.floor() as usize).min(x.nrows() - 2);
        let a = f - i as f64;
        x[[i, ch]] * (1.0 - a) + x[[i + 1, ch]] * a
    };
    let cycles: Vec<Vec<f64>> = (0..k)
        .map(|q| {
            (0..n * c)
                .map(|i| sample(start + (q as f64 + (i / c) as f64 / n as f64) * len, i % c))
                .collect()
        })
        .collect();
    let mean: Vec<f64> = (0..n * c)
        .map(|i| cycles.iter().map(|cy| cy[i]).sum::<f64>() / k as f64)
        .collect();
    let grand: Vec<f64> = (0..c)
        .map(|ch| {
            cycles
                .iter()
                .flat_map(|cy| (0..n).map(move |s| cy[s * c + ch]))
                .sum::<f64>()
                / (k * n) as f64
        })
        .collect();
    let (mut res, mut var) = (0.0, 0.0);
    for cy in &cycles {
        for i in 0..n * c {
            res += (cy[i] - mean[i]).powi(2);
            var += (cy[i] - grand[i % c]).powi(2);
        }
    }
    1.0 - res / var
}

fn print_row(name: &str, r: &TrainReport, fixed: f64, secs: f64) {
    let m = &r.model;
    println!(
        "| {name} | {:.3} | {} | {:.2}-{:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {secs:.1} |",
        m.period_secs,
        m.clip.cycles,
        m.clip.start_secs,
        m.clip.end_secs,
        100.0 * r.figures.span_score,
        100.0 * fixed,
        100.0 * r.figures.vaf_mean_cycle,
        100.0 * m.metrics.vaf_primitive,
        m.metrics.rms_error_deg,
    );
}

/// Checks every trained clip meets, whatever its set.
fn check_trained(name: &str, bvh: &primo_bvh::Bvh, r: &TrainReport) -> f64 {
    let m = &r.model;
    let fixed = fixed_length_ceiling(bvh, r);
    // Time normalisation never loses against the plain cut (tiny slack: the test resamples
    // on its own).
    assert!(
        r.figures.vaf_mean_cycle >= fixed - 1e-6,
        "{name}: time-normalised ceiling {} below the plain cut {fixed}",
        r.figures.vaf_mean_cycle
    );
    assert!(
        (r.figures.vaf_mean_cycle_fixed - fixed).abs() < 1e-3,
        "{name}: {} vs {fixed}",
        r.figures.vaf_mean_cycle_fixed
    );
    // The primitive reaches the plain ceiling within 1.5 points.
    assert!(
        m.metrics.vaf_primitive >= fixed - 0.015,
        "{name}: vaf_primitive {} vs plain ceiling {fixed}",
        m.metrics.vaf_primitive
    );
    // The SVR map loses almost nothing.
    assert!(
        (m.metrics.vaf_primitive - m.metrics.vaf_sources).abs() <= 0.01,
        "{name}: {:?}",
        m.metrics
    );
    // At least two contiguous cycles, the final period within 10 % of the detected one.
    assert!(m.clip.cycles >= 2, "{name}");
    assert!(
        (m.period_secs - r.figures.detected_period_secs).abs()
            <= 0.1 * r.figures.detected_period_secs,
        "{name}: {} vs detected {}",
        m.period_secs,
        r.figures.detected_period_secs
    );
    assert!(
        ((m.clip.end_secs - m.clip.start_secs) / m.clip.cycles as f64 - m.period_secs).abs() < 1e-9,
        "{name}: the cycles do not tile the span"
    );
    assert_eq!(m.feet.len(), 2);
    assert!(
        m.feet.iter().all(|f| !f.contact.is_empty()),
        "{name}: feet never touch the ground"
    );
    assert!(m.skeleton.up_axis == "y");
    fixed
}

const HEADER: &str = "| clip | period s | cycles | span s | span score % | plain ceiling % | time-normalised ceiling % | vaf_primitive % | RMS deg | seconds |\n|---|---|---|---|---|---|---|---|---|---|";

#[test]
fn every_periodic_style_clip_trains_at_its_gait_cycle() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let Some(clips) = style_clips(&dir) else {
        return;
    };
    println!("{HEADER}");
    let mut trained = 0;
    for (file, cycle) in clips {
        let bvh = primo_bvh::read_file(dir.join("styles").join(&file)).unwrap();
        let t = std::time::Instant::now();
        let result = train(&bvh, &file, &TrainParams::new(), &|_| {});
        let secs = t.elapsed().as_secs_f64();
        match cycle {
            Some(reference) => {
                let r = result.unwrap_or_else(|e| panic!("{file}: {e}"));
                let p = r.model.period_secs;
                assert!(
                    (p - reference).abs() <= 0.05 * reference,
                    "{file}: period {p:.3} s, reference gait cycle {reference} s"
                );
                assert!(
                    (r.figures.detected_period_secs - reference).abs() <= 0.05 * reference,
                    "{file}: detected {:.3} s vs {reference}",
                    r.figures.detected_period_secs
                );
                let fixed = check_trained(&file, &bvh, &r);
                print_row(&file, &r, fixed, secs);
                trained += 1;
            }
            None => {
                // Turns and the one-shot gesture: the clear no-period error.
                let e = result.expect_err(&file).to_string();
                assert!(e.contains("no clear period"), "{file}: {e}");
                println!("| {file} | no clear period | | | | | | | | {secs:.1} |");
            }
        }
    }
    assert_eq!(trained, 14, "the style set has 14 periodic clips");
}

#[test]
fn training_quality_table() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    println!("{HEADER}");
    // vaf_primitive the README recorded before the training pipeline was rebuilt: the
    // walks keep theirs (within 0.5 point).
    let before = [
        ("bandai2_walk_normal_001.bvh", 0.967),
        ("cmu_02_02_walk_daz.bvh", 0.952),
    ];
    for name in periodic_clips(&dir) {
        let bvh = primo_bvh::read_file(dir.join(&name)).unwrap();
        let t = std::time::Instant::now();
        let r = train(&bvh, &name, &TrainParams::new(), &|_| {}).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let fixed = check_trained(&name, &bvh, &r);
        print_row(&name, &r, fixed, secs);
        let m = &r.model.metrics;
        if let Some((_, old)) = before.iter().find(|b| b.0 == name) {
            assert!(
                m.vaf_primitive >= old - 0.005,
                "{name}: {} vs {old} before",
                m.vaf_primitive
            );
        }
        if name.contains("walk") {
            assert!(
                m.vaf_primitive >= 0.94,
                "{name}: vaf_primitive {}",
                m.vaf_primitive
            );
            assert!(m.rms_error_deg <= 3.0, "{name}: rms {}", m.rms_error_deg);
        }
    }
}

#[test]
fn non_periodic_shared_clips_get_the_clear_error() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    for name in [
        "cmu_10_01_kick_crlf.bvh",
        "fair_dab.bvh",
        "assimp_boxing_toes.bvh",
        "fair_jumping.bvh",
    ] {
        let bvh = primo_bvh::read_file(dir.join(name)).unwrap();
        let e = train(&bvh, name, &TrainParams::new(), &|_| {}).unwrap_err();
        assert!(
            matches!(e, LearnError::Anechoic { .. } | LearnError::Clip { .. }),
            "{name}: {e:?}"
        );
        let text = e.to_string();
        assert!(
            text.contains("no clear period") && text.contains("needs at least"),
            "{name}: {text}"
        );
        // The message states the criterion and its values, and never contradicts itself.
        assert!(!text.contains("below 0.40"), "{text}");
    }
}

/// Standing still, a few steps, standing still: training finds the stretch of steps (or
/// names the best span it found); nothing below the gate is ever returned.
#[test]
fn a_short_periodic_stretch_between_standing_trains_on_the_stretch() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let walk = primo_bvh::read_file(dir.join("bandai2_walk_normal_001.bvh")).unwrap();
    let dt = walk.frame_time_secs();
    // Three and a half cycles of steady walking from 2.0 s, 2 s of standing on each side.
    let (from, to) = ((2.0 / dt) as usize, (5.9 / dt) as usize);
    let stand = (2.0 / dt) as usize;
    let c = walk.motion.channels;
    let mut values = Vec::new();
    for _ in 0..stand {
        values.extend_from_slice(walk.motion.row(from));
    }
    for f in from..to {
        values.extend_from_slice(walk.motion.row(f));
    }
    for _ in 0..stand {
        values.extend_from_slice(walk.motion.row(to - 1));
    }
    let mut clip = walk.clone();
    clip.motion.values = values;
    assert_eq!(clip.motion.values.len() % c, 0);
    match train(&clip, "stand-walk-stand", &TrainParams::new(), &|_| {}) {
        Ok(r) => {
            let m = &r.model;
            let walking = (
                stand as f64 * dt - 0.05,
                (stand + to - from) as f64 * dt + 0.05,
            );
            assert!(
                m.clip.start_secs >= walking.0 && m.clip.end_secs <= walking.1,
                "span {:.2}-{:.2} s outside the walking stretch {walking:?}",
                m.clip.start_secs,
                m.clip.end_secs
            );
            assert!((m.period_secs - 1.1).abs() < 0.055, "{}", m.period_secs);
            assert!(m.metrics.vaf_primitive >= 0.8);
        }
        Err(e) => {
            let text = e.to_string();
            assert!(text.contains(" s") && text.contains("span"), "{text}");
        }
    }
}

#[test]
fn the_quality_gate_refuses_and_says_why() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let walk = primo_bvh::read_file(dir.join("cmu_02_02_walk_daz.bvh")).unwrap();
    let mut p = TrainParams::new();
    p.min_vaf = 0.99;
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err();
    let LearnError::BelowQualityGate {
        vaf_primitive,
        ceiling,
        cycles,
        ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert!(*vaf_primitive < 0.99 && *ceiling < 0.99 && *cycles >= 2);
    let text = e.to_string();
    for needle in [
        "quality gate",
        "99.0 %",
        "span tried",
        "mean cycle explains",
        "min_vaf",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
    // The same clip passes the default gate.
    train(&walk, "walk", &TrainParams::new(), &|_| {}).unwrap();
}

#[test]
fn same_input_same_bytes() {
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
    let walk = primo_bvh::read_file(dir.join("cmu_02_02_walk_daz.bvh")).unwrap();
    let mut p = TrainParams::new();
    p.feet = Some(("lFoot".into(), "hoof".into()));
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("feet") && e.contains("hoof"), "{e}");
    let mut p = TrainParams::new();
    p.start_secs = Some(0.5);
    p.end_secs = Some(1.0);
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("too short") || e.contains("shorter than"), "{e}");
    let mut p = TrainParams::new();
    p.end_secs = Some(9.0);
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(
        e.contains("end_secs") && e.contains("outside the clip"),
        "{e}"
    );
    let mut p = TrainParams::new();
    p.n_sources = 0;
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("n_sources"), "{e}");
    // A given period with too little room for two cycles.
    let mut p = TrainParams::new();
    p.period_secs = Some(2.0);
    let e = train(&walk, "walk", &p, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("period_secs"), "{e}");
}
