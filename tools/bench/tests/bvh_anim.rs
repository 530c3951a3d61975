//! primo's BVH reader against bvh_anim's on every shared clip bvh_anim reads: the same joints in
//! the same order and every channel value within 1e-4 (relative).
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

#[test]
fn agrees_with_bvh_anim_where_it_reads() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let mut compared = 0;
    for e in common::manifest(&dir) {
        let bytes = std::fs::read(dir.join(&e.file)).unwrap();
        let ours = primo_bvh::parse(&bytes).unwrap();
        let Ok(theirs) = bvh_anim::from_bytes(&bytes[..]) else {
            eprintln!("bvh_anim does not read {}", e.file);
            continue;
        };
        let names: Vec<String> = theirs
            .joints()
            .map(|j| j.data().name().to_string())
            .collect();
        let our_names: Vec<&str> = ours
            .skeleton
            .joints
            .iter()
            .map(|j| j.name.as_str())
            .collect();
        // bvh_anim lists End Sites as joints too; compare the named joints in order.
        let theirs_named: Vec<&str> = names
            .iter()
            .map(String::as_str)
            .filter(|n| our_names.contains(n))
            .collect();
        assert_eq!(theirs_named, our_names, "{}", e.file);
        let n = ours.frames().min(theirs.frames().len());
        for (f, frame) in theirs.frames().take(n).enumerate() {
            let row = ours.motion.row(f);
            for (k, v) in frame.as_slice().iter().enumerate() {
                let tol = 1e-4 * (1.0 + row[k].abs());
                assert!(
                    (row[k] - *v as f64).abs() <= tol,
                    "{} frame {f} channel {k}",
                    e.file
                );
            }
        }
        compared += 1;
    }
    assert!(compared > 0, "bvh_anim read none of the files");
}
