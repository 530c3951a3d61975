//! Gestures that enter, loop and leave, on the shared waves: the loop's period against the
//! manifest's `gesture_cycle_secs`.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_learn::{Clip, ClipParams, TrainParams, gesture::find_loop};

#[test]
fn the_loop_of_every_wave_has_the_manifest_cycle() {
    let Some(dir) = primo_test_support::behaviours_dir() else {
        return;
    };
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut checked = 0;
    for f in manifest["files"].as_array().unwrap() {
        let Some(cycle) = f["gesture_cycle_secs"].as_f64() else {
            continue;
        };
        let name = f["file"].as_str().unwrap();
        let bvh = primo_bvh::read_file(dir.join(name)).unwrap();
        let params = ClipParams {
            first_frame_heading: true,
            ..ClipParams::default()
        };
        let clip = Clip::prepare(&bvh, name, &params).unwrap();
        let x = clip.moving_curves();
        let dt = clip.frame_time_secs();
        let found = find_loop(&x, dt, &TrainParams::new(), name).unwrap();
        let s = &found.span;
        eprintln!(
            "{name}: period {:.4} s against {cycle} ({:+.1} %), loop {:.2}-{:.2} s, {} cycles, score {:.2}, strength {:.2}, {} channels, up {:.2}-{:.2} s",
            found.period_secs,
            100.0 * (found.period_secs / cycle - 1.0),
            s.start_frame * dt,
            s.end_frame() * dt,
            s.cycles,
            s.score,
            found.strength,
            found.channels.len(),
            found.raised.0 as f64 * dt,
            found.raised.1 as f64 * dt
        );
        assert!(
            (found.period_secs / cycle - 1.0).abs() <= 0.05,
            "{name}: loop period {} s, manifest {cycle} s",
            found.period_secs
        );
        checked += 1;
    }
    assert_eq!(checked, 5);
}
