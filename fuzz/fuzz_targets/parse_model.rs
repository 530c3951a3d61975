//! Any bytes as a model file: `ModelFile::from_json` returns Ok or Err, never panics; what it
//! accepts builds a `Primitive`, evaluates to finite angles, has a skeleton the BVH writer
//! writes and the reader reads back, and survives its own JSON.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = primo_model::ModelFile::from_json(text) else {
        return;
    };
    let again = primo_model::ModelFile::from_json(&model.to_json()).expect("own JSON reads back");
    assert_eq!(again.skeleton, model.skeleton);
    let p = primo_model::Primitive::new(model).expect("a valid model builds");
    let mut angles = vec![0.0; p.n_channels()];
    for (r, phi) in [(1.0f64, 0.0f64), (0.5, 2.0), (1.5, -2.5), (10.0, 1.0)] {
        p.joint_angles([r * phi.cos(), r * phi.sin()], &mut angles);
        assert!(angles.iter().all(|a| a.is_finite()), "angles finite");
    }
    let sk = p.file.bvh_skeleton();
    let channels = sk.channel_count();
    let bvh = primo_bvh::Bvh {
        skeleton: sk,
        motion: primo_bvh::Motion {
            frame_time_secs: 1.0 / 60.0,
            channels,
            values: vec![0.0; channels],
        },
        warnings: Vec::new(),
        unit: primo_bvh::LengthUnit::Centimetres,
    };
    let text = primo_bvh::write_string(&bvh, Default::default()).expect("a valid model's skeleton writes");
    let back = primo_bvh::parse(text.as_bytes()).expect("and reads back");
    assert_eq!(back.skeleton.joints.len(), bvh.skeleton.joints.len());
    for (a, b) in back.skeleton.joints.iter().zip(&bvh.skeleton.joints) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.channels, b.channels);
    }
});
