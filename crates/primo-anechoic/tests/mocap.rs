//! Real clips: period, whole-cycle span, VAF of the anechoic model against PCA.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use ndarray::Array2;
use primo_anechoic::{AnechoicParams, PeriodParams, detect_period, pca_vaf};

/// All rotation channels in radians, unwrapped, those with std >= 1e-3 rad.
fn curves(bvh: &primo_bvh::Bvh) -> Array2<f64> {
    let (c, _) = bvh.rotation_curves().without_static(1e-3);
    Array2::from_shape_vec((c.frames, c.channels.len()), c.values).unwrap()
}

#[test]
fn periodic_clips_table() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut walks = Vec::new();
    println!(
        "| clip | channels | period s | cycles | frames | anechoic 1 | 2 | 3 | 4 | PCA 1 | 2 | 3 | 4 | 5 | 6 |"
    );
    for f in v["files"].as_array().unwrap() {
        if !f["periodic"].as_str().unwrap().starts_with("yes") {
            continue;
        }
        let name = f["file"].as_str().unwrap();
        let bvh = primo_bvh::read_file(dir.join(name)).unwrap();
        let x = curves(&bvh);
        let dt = bvh.frame_time_secs();
        let period = detect_period(x.view(), dt, &PeriodParams::default()).unwrap();
        let span = period.span;
        let range = span.frame_range();
        let frames = range.len();
        let xs = x.slice(ndarray::s![range, ..]).to_owned();
        let pca = pca_vaf(xs.view(), 6).unwrap();
        let mut an = Vec::new();
        for j in 1..=4 {
            let t = std::time::Instant::now();
            let m = AnechoicParams::new(j).fit(xs.view(), dt).unwrap();
            eprintln!("{name}: {j} sources vaf {:.4} in {:?}", m.vaf, t.elapsed());
            an.push(m.vaf);
        }
        println!(
            "| {name} | {} | {:.3} | {} | {} | {} | {} |",
            x.ncols(),
            period.period_secs,
            span.cycles,
            frames,
            an.iter()
                .map(|v| format!("{:.1}", 100.0 * v))
                .collect::<Vec<_>>()
                .join(" | "),
            pca.iter()
                .map(|v| format!("{:.1}", 100.0 * v))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        assert!(an[2] >= 0.955, "{name}: 3 sources explain {:.4}", an[2]);
        assert!(
            an[2] > pca[3],
            "{name}: 3 anechoic sources {:.4} vs PCA 4 {:.4}",
            an[2],
            pca[3]
        );
        if name.contains("walk") {
            walks.push(an[2]);
        }
    }
    let mean = walks.iter().sum::<f64>() / walks.len() as f64;
    println!("mean over walks, 3 sources: {:.2} %", 100.0 * mean);
    assert!(mean >= 0.96, "walk average {mean}");
}
