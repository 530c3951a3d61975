//! Parse throughput on the largest clip in ../shared/mocap (MB/s), plus writing.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::PathBuf;

fn largest_clip() -> Option<(PathBuf, Vec<u8>)> {
    let dir = match std::env::var_os("PRIMO_MOCAP_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/mocap"),
    };
    let mut best: Option<(PathBuf, u64)> = None;
    for e in std::fs::read_dir(&dir).ok()?.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "bvh") {
            let len = e.metadata().ok()?.len();
            if best.as_ref().is_none_or(|(_, l)| len > *l) {
                best = Some((p, len));
            }
        }
    }
    let (p, _) = best?;
    let bytes = std::fs::read(&p).ok()?;
    Some((p, bytes))
}

fn bench(c: &mut Criterion) {
    let Some((path, bytes)) = largest_clip() else {
        eprintln!("SKIPPED: no shared mocap (set PRIMO_MOCAP_DIR)");
        return;
    };
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let mut g = c.benchmark_group("bvh");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function(format!("parse/{name}"), |b| {
        b.iter(|| primo_bvh::parse(std::hint::black_box(&bytes)).unwrap())
    });
    let bvh = primo_bvh::parse(&bytes).unwrap();
    g.bench_function(format!("write/{name}"), |b| {
        b.iter(|| primo_bvh::write_string(std::hint::black_box(&bvh), Default::default()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
