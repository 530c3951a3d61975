//! Any bytes: the parser returns Ok or Err, never panics; what parses writes and re-parses.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(bvh) = primo_bvh::parse(data) {
        assert_eq!(bvh.motion.values.len(), bvh.frames() * bvh.motion.channels);
        let text = primo_bvh::write_string(&bvh, primo_bvh::WriteOptions::default()).expect("what parses writes");
        let again = primo_bvh::parse(text.as_bytes()).expect("written BVH re-parses");
        assert_eq!(again.frames(), bvh.frames());
        assert_eq!(again.skeleton.joints.len(), bvh.skeleton.joints.len());
    }
});
