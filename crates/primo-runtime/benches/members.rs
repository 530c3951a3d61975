//! What a character joining and leaving a running crowd costs (`Crowd::add_character`,
//! `Crowd::remove_character`, and `Navigation::sync` after them), at crowd sizes an engine
//! runs: one join and one leave per iteration, so the crowd keeps its size.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use primo_dynamics::{Graph, GraphKind};
use primo_runtime::{
    AgentPlan, Crowd, CrowdParams, Formation, NavParams, Navigation, NewCharacter, Primitive,
};

fn sample() -> Primitive {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/sample_walk.bvh");
    let bvh = primo_bvh::read_file(path).unwrap();
    let r = primo_learn::train(&bvh, "sample", &primo_learn::TrainParams::new(), &|_| {}).unwrap();
    Primitive::new(r.model).unwrap()
}

fn crowd(model: &Primitive, kind: GraphKind, n: usize) -> Crowd {
    let mut p = CrowdParams::new(Graph::standard(kind, n).unwrap(), 0.5);
    p.formation = Formation::Grid;
    p.spacing = 150.0;
    let mut c = Crowd::new(vec![model.clone()], p).unwrap();
    c.step(1.0 / 60.0).unwrap();
    c
}

fn join_and_leave(c: &mut Criterion) {
    let model = sample();
    let mut g = c.benchmark_group("join-and-leave");
    for n in [1_000, 10_000] {
        for kind in [GraphKind::AllToAll, GraphKind::Ring] {
            let mut crowd = crowd(&model, kind, n);
            let mut x = 0.0;
            g.bench_function(format!("{}/{n}", kind.name()), |b| {
                b.iter(|| {
                    x += 1.0;
                    let id = crowd
                        .add_character(&NewCharacter::new(0, [-500.0 - x, -500.0], 0.0))
                        .unwrap();
                    crowd.remove_character(id).unwrap();
                })
            });
        }
        let mut crowd = crowd(&model, GraphKind::AllToAll, n);
        let mut nav = Navigation::new(
            &crowd,
            NavParams::for_unit(0.01),
            vec![AgentPlan::default(); n],
        )
        .unwrap();
        let mut x = 0.0;
        g.bench_function(format!("all+navigation/{n}"), |b| {
            b.iter(|| {
                x += 1.0;
                let id = crowd
                    .add_character(&NewCharacter::new(0, [-500.0 - 100.0 * x, -500.0], 0.0))
                    .unwrap();
                nav.sync(&crowd).unwrap();
                crowd.remove_character(id).unwrap();
                nav.sync(&crowd).unwrap();
            })
        });
    }
    g.finish();
}

criterion_group!(benches, join_and_leave);
criterion_main!(benches);
