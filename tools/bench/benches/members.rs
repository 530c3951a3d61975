//! What a character joining and leaving a running crowd costs, as an engine calls it
//! (`primo_crowd_add_character`, then `primo_crowd_remove_character`; under navigation each
//! also brings the navigation up to date), at crowd sizes an engine runs: one join and one
//! leave per iteration, so the crowd keeps its size. The bundled sample model.
#![allow(missing_docs, clippy::unwrap_used, unsafe_code)]

use criterion::{Criterion, criterion_group, criterion_main};
use primo_capi::*;
use std::ffi::CString;
use std::ptr::null_mut;

fn crowd(model: *mut PrimoModel, graph: &str, n: usize, navigation: bool) -> *mut PrimoCrowd {
    let mut p = std::mem::MaybeUninit::<PrimoCrowdParams>::uninit();
    unsafe { primo_crowd_params_default(p.as_mut_ptr()) };
    let mut p = unsafe { p.assume_init() };
    let graph = CString::new(graph).unwrap();
    p.characters = n;
    p.graph = graph.as_ptr();
    p.formation = PrimoFormation::Grid as u32;
    p.spacing_m = 1.5;
    let models = [model as *const PrimoModel];
    let mut c = null_mut();
    assert_eq!(
        unsafe { primo_crowd_new(models.as_ptr(), 1, &p, &mut c) },
        PrimoStatus::Ok
    );
    if navigation {
        assert_eq!(
            unsafe { primo_crowd_set_goal(c, 0, 0.0, 5.0) },
            PrimoStatus::Ok
        );
    }
    assert_eq!(unsafe { primo_crowd_step(c, 1.0 / 60.0) }, PrimoStatus::Ok);
    c
}

fn join_and_leave(c: &mut Criterion) {
    let path = CString::new(
        primo_test_support::repo_root()
            .join("data/sample_walk.primo.json")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let mut model = null_mut();
    assert_eq!(
        unsafe { primo_model_load(path.as_ptr(), &mut model) },
        PrimoStatus::Ok
    );
    let mut d = std::mem::MaybeUninit::<PrimoCharacterDesc>::uninit();
    unsafe { primo_character_desc_default(d.as_mut_ptr()) };
    let mut d = unsafe { d.assume_init() };
    d.z_m = -5.0;
    let mut g = c.benchmark_group("join-and-leave");
    for n in [1_000, 10_000] {
        for (graph, navigation) in [("all", false), ("ring", false), ("all", true)] {
            let crowd = crowd(model, graph, n, navigation);
            let label = if navigation { "all+navigation" } else { graph };
            let mut k = 0.0;
            g.bench_function(format!("{label}/{n}"), |b| {
                b.iter(|| {
                    k += 1.0;
                    d.x_m = -k;
                    let mut id = 0u64;
                    assert_eq!(
                        unsafe { primo_crowd_add_character(crowd, &d, &mut id) },
                        PrimoStatus::Ok
                    );
                    assert_eq!(
                        unsafe { primo_crowd_remove_character(crowd, id) },
                        PrimoStatus::Ok
                    );
                })
            });
            unsafe { primo_crowd_free(crowd) };
        }
    }
    g.finish();
    unsafe { primo_model_free(model) };
}

criterion_group!(benches, join_and_leave);
criterion_main!(benches);
