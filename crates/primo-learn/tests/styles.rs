//! Styles with shared sources on the style set's seven walks: the bar against separately
//! trained primitives, the version-2 model, mismatched skeletons and names.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_learn::{SourceCount, TrainParams, check_same_skeleton, train_styles};
use primo_test_support as common;

use common::WALK_STYLES as STYLES;

fn walks() -> Option<Vec<(primo_bvh::Bvh, String)>> {
    common::style_walks()
}

/// The bar: with 3 shared sources over the seven walk styles every style's `vaf_primitive`
/// is within 3 points of its separately trained primitive (measured: within 0.5).
#[test]
fn seven_walk_styles_share_three_sources_within_three_points_of_separate_primitives() {
    let Some(w) = walks() else { return };
    let names: Vec<String> = w
        .iter()
        .map(|(_, f)| primo_learn::style_from_file_name(f))
        .collect();
    assert_eq!(names, STYLES);
    let clips: Vec<(&primo_bvh::Bvh, &str, &str)> = w
        .iter()
        .zip(&names)
        .map(|((b, f), n)| (b, f.as_str(), n.as_str()))
        .collect();
    let r = train_styles(&clips, &TrainParams::new(), SourceCount::Fixed(3), &|_| {}).unwrap();
    assert_eq!(r.n_sources, 3);
    assert_eq!(r.model.format_version, 4);
    assert_eq!(r.model.style_names(), STYLES);
    for s in &r.styles {
        let sep = s.vaf_primitive_separate.unwrap();
        eprintln!(
            "{}: shared {:.4} separate {:.4} (mean cycle {:.4} / {:.4}), period {:.3}",
            s.name,
            s.metrics.vaf_primitive,
            sep,
            s.vaf_mean_cycle_shared,
            s.vaf_mean_cycle_separate,
            s.period_secs
        );
        assert!(
            s.metrics.vaf_primitive >= sep - 0.03,
            "{}: shared {} vs separate {sep}",
            s.name,
            s.metrics.vaf_primitive
        );
        assert!(s.vaf_mean_cycle_shared >= s.vaf_mean_cycle_separate - 0.03);
        assert!((0.9..1.3).contains(&s.period_secs), "{}", s.period_secs);
    }
    // No channel of a style is a turn or more away from the first style's.
    for (k, st) in r.model.styles.iter().enumerate() {
        for (c, (a, b)) in st
            .channels
            .iter()
            .zip(&r.model.styles[0].channels)
            .enumerate()
        {
            assert!(
                (a.mean_rad - b.mean_rad).abs() < std::f64::consts::PI,
                "style {k} channel {c}: {} vs {}",
                a.mean_rad,
                b.mean_rad
            );
        }
    }
    // Bar: `explain` on the shared takes explains each with the shared sources at >= 90 %
    // VAF and names the right style as the nearest for all of them.
    for ((bvh, file), style) in w.iter().zip(STYLES) {
        let e = primo_learn::explain(bvh, file, &r.model, &TrainParams::new()).unwrap();
        eprintln!(
            "explain {file}: vaf {:.4}, nearest {:?}, best blend vaf {:.4}",
            e.vaf,
            &e.nearest_styles[..2],
            e.best_blend_vaf
        );
        assert!(e.vaf >= 0.9, "{file}: {}", e.vaf);
        assert_eq!(e.nearest_styles[0].0, style, "{file}");
        let own = e.best_blend.iter().find(|b| b.0 == style).unwrap().1;
        assert!(own > 0.5, "{file}: best blend {:?}", e.best_blend);
        assert!((e.best_blend.iter().map(|b| b.1).sum::<f64>() - 1.0).abs() < 1e-9);
    }
    // Each style's own period and parameters are in the file, and it reads back the same.
    let dir = common::TempDir::new("styles");
    let path = dir.0.join("walks.primo.json");
    r.model.write(&path).unwrap();
    let back = primo_model::ModelFile::read(&path).unwrap();
    assert_eq!(back.style_names(), STYLES);
    assert_eq!(back.channels.len(), r.model.channels.len());
    let elderly = back.style_model(1).unwrap();
    assert_eq!(elderly.clip.name, "bandai2_walk_elderly_001.bvh");
    assert!((elderly.period_secs - r.styles[1].period_secs).abs() < 1e-12);
    assert_eq!(elderly.sources, back.sources);
}

#[test]
fn mismatched_skeletons_and_names_are_refused() {
    let Some(w) = walks() else { return };
    let dir = common::mocap_dir().unwrap();
    let cmu = primo_bvh::read_file(dir.join("cmu_02_02_walk_daz.bvh")).unwrap();
    let e = check_same_skeleton(&[(&w[0].0, "a.bvh"), (&cmu, "cmu.bvh")]).unwrap_err();
    assert!(
        e.to_string().contains("cmu.bvh") && e.to_string().contains("joint 0"),
        "{e}"
    );
    let mut renamed = w[1].0.clone();
    renamed.skeleton.joints[7].name = "OtherKnee".into();
    let e = check_same_skeleton(&[(&w[0].0, "a.bvh"), (&renamed, "b.bvh")]).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("b.bvh") && msg.contains("joint 7 `OtherKnee`"),
        "{msg}"
    );
    let mut fewer = w[1].0.clone();
    fewer.skeleton.joints[7].channels.truncate(3);
    let e = check_same_skeleton(&[(&w[0].0, "a.bvh"), (&fewer, "b.bvh")]).unwrap_err();
    assert!(e.to_string().contains("other channels"), "{e}");
    // Offsets count on joints without position channels (the CMU rig).
    let mut moved = cmu.clone();
    moved.skeleton.joints[7].offset.x += 3.0;
    let e = check_same_skeleton(&[(&cmu, "a.bvh"), (&moved, "b.bvh")]).unwrap_err();
    assert!(e.to_string().contains("OFFSET"), "{e}");
    check_same_skeleton(&[(&cmu, "a.bvh"), (&cmu.clone(), "b.bvh")]).unwrap();
    // Start positions on the pelvis (position channels) do not count: the shared walks differ
    // there.
    check_same_skeleton(&[(&w[0].0, "a.bvh"), (&w[1].0, "b.bvh")]).unwrap();
    let clips = [(&w[0].0, "a.bvh", "same"), (&w[1].0, "b.bvh", "same")];
    let e = train_styles(&clips, &TrainParams::new(), SourceCount::Fixed(3), &|_| {}).unwrap_err();
    assert!(e.to_string().contains("same"), "{e}");
    let e = train_styles(
        &clips[..1],
        &TrainParams::new(),
        SourceCount::Fixed(3),
        &|_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("two clips"), "{e}");
}
