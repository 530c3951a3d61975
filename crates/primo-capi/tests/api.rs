//! The C API called as C calls it: handles, status codes and last errors for every kind of
//! bad input, buffers of the wrong length refused, and the outputs an engine reads.
#![allow(unsafe_code, missing_docs, clippy::unwrap_used)]

use primo_capi::*;
use primo_test_support::repo_root;
use std::ffi::{CString, c_char};
use std::ptr::{null, null_mut};

fn last_error() -> String {
    let n = unsafe { primo_last_error(null_mut(), 0) };
    let mut buf = vec![0 as c_char; n.max(1)];
    unsafe { primo_last_error(buf.as_mut_ptr(), buf.len()) };
    unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

fn sample() -> *mut PrimoModel {
    let path = CString::new(
        repo_root()
            .join("data/sample_walk.primo.json")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let mut m = null_mut();
    assert_eq!(
        unsafe { primo_model_load(path.as_ptr(), &mut m) },
        PrimoStatus::Ok
    );
    m
}

fn crowd_of(model: *mut PrimoModel, characters: usize) -> *mut PrimoCrowd {
    let mut p = std::mem::MaybeUninit::<PrimoCrowdParams>::uninit();
    assert_eq!(
        unsafe { primo_crowd_params_default(p.as_mut_ptr()) },
        PrimoStatus::Ok
    );
    let mut p = unsafe { p.assume_init() };
    p.characters = characters;
    let models = [model as *const PrimoModel];
    let mut c = null_mut();
    let s = unsafe { primo_crowd_new(models.as_ptr(), 1, &p, &mut c) };
    assert_eq!(s, PrimoStatus::Ok, "{}", last_error());
    c
}

#[test]
fn the_version_and_models_from_a_path_or_bytes() {
    assert_eq!(primo_api_version(), PRIMO_API_VERSION);
    let m = sample();
    let n = unsafe { primo_model_joint_count(m) };
    assert_eq!(n, 18);
    assert_eq!(unsafe { primo_model_pelvis_joint(m) }, 0);
    assert!((unsafe { primo_model_metres_per_unit(m) } - 0.01).abs() < 1e-12);
    let mut parents = vec![0i32; n];
    assert_eq!(
        unsafe { primo_model_joint_parents(m, parents.as_mut_ptr(), n) },
        PrimoStatus::Ok
    );
    assert_eq!(parents[0], -1);
    assert!(parents[1..].iter().all(|&p| p >= 0));
    let mut name = [0 as c_char; 4];
    let mut needed = 0;
    let s = unsafe { primo_model_joint_name(m, 3, name.as_mut_ptr(), 4, &mut needed) };
    assert_eq!(s, PrimoStatus::Ok);
    assert_eq!(needed, 5); // "Head" and its NUL; cut to "Hea"
    assert_eq!(
        unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }
            .to_str()
            .unwrap(),
        "Hea"
    );
    let mut bind = vec![0f32; n * PRIMO_TRANSFORM_FLOATS];
    assert_eq!(
        unsafe { primo_model_bind_transforms(m, bind.as_mut_ptr(), bind.len()) },
        PrimoStatus::Ok
    );
    assert!(
        bind[..3].iter().all(|&v| v == 0.0),
        "the root's bind offset is 0"
    );
    assert!(
        bind.chunks(7).all(|t| t[6] == 1.0),
        "bind rotations are the identity"
    );
    let text = std::fs::read(repo_root().join("data/sample_walk.primo.json")).unwrap();
    let mut b = null_mut();
    assert_eq!(
        unsafe { primo_model_load_bytes(text.as_ptr(), text.len(), &mut b) },
        PrimoStatus::Ok
    );
    assert_eq!(unsafe { primo_model_joint_count(b) }, n);
    unsafe {
        primo_model_free(b);
        primo_model_free(m);
        primo_model_free(null_mut());
    }
}

#[test]
fn bad_models_and_arguments_are_refused_with_a_message() {
    let mut m = null_mut();
    let missing = CString::new("/nonexistent/walk.primo.json").unwrap();
    assert_eq!(
        unsafe { primo_model_load(missing.as_ptr(), &mut m) },
        PrimoStatus::Io
    );
    assert!(
        last_error().contains("/nonexistent/walk.primo.json"),
        "{}",
        last_error()
    );
    assert!(m.is_null());
    let v99 = b"{\"format\": \"primo-model\", \"format_version\": 99}";
    assert_eq!(
        unsafe { primo_model_load_bytes(v99.as_ptr(), v99.len(), &mut m) },
        PrimoStatus::Model
    );
    let e = last_error();
    assert!(e.contains("99") && e.contains("format_version"), "{e}");
    assert_eq!(
        unsafe { primo_model_load(null(), &mut m) },
        PrimoStatus::InvalidArgument
    );
    assert_eq!(last_error(), "path is null");
    let bad = [0xffu8, 0xfe];
    assert_eq!(
        unsafe { primo_model_load_bytes(bad.as_ptr(), 2, &mut m) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("UTF-8"));
    assert_eq!(unsafe { primo_model_joint_count(null()) }, 0);

    let model = sample();
    let name = CString::new("Tail").unwrap();
    let mut j = 0;
    assert_eq!(
        unsafe { primo_model_find_joint(model, name.as_ptr(), &mut j) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("`Tail`"));
    let mut parents = vec![0i32; 3];
    assert_eq!(
        unsafe { primo_model_joint_parents(model, parents.as_mut_ptr(), 3) },
        PrimoStatus::InvalidArgument
    );
    assert!(
        last_error().contains("18 joints need 18"),
        "{}",
        last_error()
    );

    // Crowd parameters: each refusal names its parameter.
    let mut p = std::mem::MaybeUninit::<PrimoCrowdParams>::uninit();
    unsafe { primo_crowd_params_default(p.as_mut_ptr()) };
    let p = unsafe { p.assume_init() };
    let models = [model as *const PrimoModel];
    let mut c = null_mut();
    for (change, want) in [
        (PrimoCrowdParams { k: f64::NAN, ..p }, "params.k"),
        (
            PrimoCrowdParams {
                spacing_m: f64::INFINITY,
                ..p
            },
            "params.spacing_m",
        ),
        (PrimoCrowdParams { characters: 0, ..p }, "params.graph"),
    ] {
        let s = unsafe { primo_crowd_new(models.as_ptr(), 1, &change, &mut c) };
        assert_ne!(s, PrimoStatus::Ok);
        assert!(last_error().contains(want), "{want}: {}", last_error());
        assert!(c.is_null());
    }
    let ring = CString::new("rung").unwrap();
    let s = unsafe {
        primo_crowd_new(
            models.as_ptr(),
            1,
            &PrimoCrowdParams {
                graph: ring.as_ptr(),
                ..p
            },
            &mut c,
        )
    };
    assert_eq!(s, PrimoStatus::InvalidArgument);
    assert!(last_error().contains("rung"), "{}", last_error());
    assert_eq!(
        unsafe { primo_crowd_new(models.as_ptr(), 0, &p, &mut c) },
        PrimoStatus::InvalidArgument
    );
    assert_eq!(
        unsafe { primo_crowd_new(null(), 1, &p, &mut c) },
        PrimoStatus::InvalidArgument
    );

    let crowd = crowd_of(model, 4);
    unsafe { primo_model_free(model) }; // the crowd keeps its own
    assert_eq!(
        unsafe { primo_crowd_step(crowd, -1.0) },
        PrimoStatus::Runtime
    );
    assert!(last_error().contains("frame_time_secs"), "{}", last_error());
    assert_eq!(
        unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
        PrimoStatus::Ok
    );
    let mut out = vec![0f32; 10];
    assert_eq!(
        unsafe { primo_crowd_local_transforms(crowd, out.as_mut_ptr(), 10) },
        PrimoStatus::InvalidArgument
    );
    assert!(
        last_error().contains("72 joints need 504"),
        "{}",
        last_error()
    );
    assert_eq!(
        unsafe { primo_crowd_local_transforms(crowd, null_mut(), 504) },
        PrimoStatus::InvalidArgument
    );
    assert_eq!(
        unsafe { primo_crowd_root_motion(crowd, out.as_mut_ptr(), 10) },
        PrimoStatus::InvalidArgument
    );
    assert!(
        last_error().contains("4 characters need 16"),
        "{}",
        last_error()
    );
    assert_eq!(
        unsafe { primo_crowd_set_position(crowd, 4, 0.0, 0.0) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("character 4 is out of range"));
    assert_eq!(
        unsafe { primo_crowd_set_heading(crowd, 0, f64::NAN) },
        PrimoStatus::Runtime
    );
    assert_eq!(
        unsafe { primo_crowd_set_cadence(crowd, 0, 10.0) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("cadence"));
    let mix = CString::new("run").unwrap();
    assert_ne!(
        unsafe { primo_crowd_morph_style(crowd, 0, mix.as_ptr(), 1.0) },
        PrimoStatus::Ok
    );
    assert!(last_error().contains("run"), "{}", last_error());
    let events = CString::new("now kk 0.2").unwrap();
    assert_eq!(
        unsafe { primo_crowd_apply_events(crowd, events.as_ptr()) },
        PrimoStatus::Runtime
    );
    assert!(last_error().contains("kk"), "{}", last_error());
    assert_eq!(unsafe { primo_crowd_behaviour_count(crowd) }, 0);
    let mut name = [0 as c_char; 8];
    assert_eq!(
        unsafe { primo_crowd_behaviour_name(crowd, 0, name.as_mut_ptr(), 8, null_mut()) },
        PrimoStatus::InvalidArgument
    );
    assert!(
        last_error().contains("behaviour 0 is out of range"),
        "{}",
        last_error()
    );
    let wave = CString::new("wave").unwrap();
    assert_eq!(
        unsafe { primo_crowd_command(crowd, 0, wave.as_ptr()) },
        PrimoStatus::Runtime
    );
    assert!(last_error().contains("wave"), "{}", last_error());
    let points = [1.0f64];
    assert_eq!(
        unsafe { primo_crowd_set_path(crowd, 0, null(), 1) },
        PrimoStatus::InvalidArgument
    );
    let _ = points;
    assert_eq!(
        unsafe { primo_crowd_step(null_mut(), 1.0 / 60.0) },
        PrimoStatus::InvalidArgument
    );
    assert_eq!(last_error(), "crowd is null");
    assert!(unsafe { primo_crowd_time_secs(null()) }.is_nan());
    assert_eq!(unsafe { primo_crowd_joint_start(crowd, 5) }, usize::MAX);
    unsafe { primo_crowd_free(crowd) };
}

#[test]
fn goals_events_stability_and_reported_root_motion() {
    let model = sample();
    let crowd = crowd_of(model, 4);
    unsafe { primo_model_free(model) };
    let mut s = PrimoStability::default();
    assert_eq!(
        unsafe { primo_crowd_stability(crowd, &mut s) },
        PrimoStatus::Ok
    );
    // All-to-all of 4: lambda2 = 4, mu = 1, k_min = 0.25; k = 0.5 contracts at 4 * 0.5 - 1.
    assert_eq!(s.members, 4);
    assert!(
        (s.lambda2 - 4.0).abs() < 1e-9 && (s.k_min - 0.25).abs() < 1e-9,
        "{s:?}"
    );
    assert_eq!(s.contracting, 1);
    assert!((s.rate_bound_per_sec - 1.0).abs() < 1e-9, "{s:?}");
    let events = CString::new("now k 0.1").unwrap();
    assert_eq!(
        unsafe { primo_crowd_apply_events(crowd, events.as_ptr()) },
        PrimoStatus::Ok
    );
    assert_eq!(
        unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
        PrimoStatus::Ok
    );
    assert_eq!(
        unsafe { primo_crowd_stability(crowd, &mut s) },
        PrimoStatus::Ok
    );
    assert!((s.k - 0.1).abs() < 1e-12 && s.contracting == 0, "{s:?}");

    // Character 0 walks to a goal 3 m ahead of it and stands there.
    let mut roots = vec![0f32; 4 * 7];
    assert_eq!(
        unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) },
        PrimoStatus::Ok
    );
    let (x0, z0) = (roots[0] as f64, roots[2] as f64);
    assert_eq!(
        unsafe { primo_crowd_set_goal(crowd, 0, x0, z0 + 3.0) },
        PrimoStatus::Ok
    );
    for _ in 0..60 * 20 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
    }
    assert_eq!(unsafe { primo_crowd_goals_reached(crowd) }, 1);
    unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) };
    let d = ((roots[0] as f64 - x0).powi(2) + (roots[2] as f64 - z0 - 3.0).powi(2)).sqrt();
    assert!(d < 0.6, "{d} m from the goal");

    // Reported root motion: the engine's sum of the deltas follows primo's own integration.
    assert_eq!(
        unsafe { primo_crowd_set_root_motion(crowd, PrimoRootMotion::Reported as u32) },
        PrimoStatus::Ok
    );
    unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) };
    let start = [roots[7] as f64, roots[9] as f64];
    let mut heading = 2.0 * (roots[11] as f64).atan2(roots[13] as f64);
    let mut engine = start;
    let mut motion = vec![0f32; 4 * 4];
    for _ in 0..120 {
        unsafe { primo_crowd_step(crowd, 1.0 / 60.0) };
        unsafe { primo_crowd_root_motion(crowd, motion.as_mut_ptr(), motion.len()) };
        let m = &motion[4..8];
        let (s, c) = heading.sin_cos();
        engine[0] += c * m[0] as f64 + s * m[2] as f64;
        engine[1] += -s * m[0] as f64 + c * m[2] as f64;
        heading += m[3] as f64;
    }
    unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) };
    let primo = [roots[7] as f64, roots[9] as f64];
    let walked = (primo[0] - start[0]).hypot(primo[1] - start[1]);
    assert!(walked > 0.5, "walked {walked} m");
    assert!((engine[0] - primo[0]).hypot(engine[1] - primo[1]) < 1e-3);
    // The pose is relative to the character frame: the root is above its origin.
    let joints = unsafe { primo_crowd_joint_start(crowd, 4) };
    let mut locals = vec![0f32; joints * 7];
    assert_eq!(
        unsafe { primo_crowd_local_transforms(crowd, locals.as_mut_ptr(), locals.len()) },
        PrimoStatus::Ok
    );
    let k = unsafe { primo_crowd_joint_start(crowd, 1) } * 7;
    assert!(
        locals[k].abs() < 0.3 && locals[k + 2].abs() < 0.3,
        "{:?}",
        &locals[k..k + 7]
    );
    // A teleport is not root motion.
    assert_eq!(
        unsafe { primo_crowd_set_position(crowd, 1, 50.0, 50.0) },
        PrimoStatus::Ok
    );
    unsafe { primo_crowd_step(crowd, 1.0 / 60.0) };
    unsafe { primo_crowd_root_motion(crowd, motion.as_mut_ptr(), motion.len()) };
    assert!(motion[4].abs() < 0.1 && motion[6].abs() < 0.1, "{motion:?}");
    unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) };
    assert!((roots[7] - 50.0).abs() < 0.1 && (roots[9] - 50.0).abs() < 0.1);
    unsafe { primo_crowd_free(crowd) };
}

#[test]
fn characters_join_and_leave_with_handles_that_stay_valid() {
    let m = sample();
    let crowd = crowd_of(m, 3);
    let id = |i| unsafe { primo_crowd_character_id(crowd, i) };
    let index = |h: u64| {
        let mut i = usize::MAX;
        let s = unsafe { primo_crowd_character_index(crowd, h, &mut i) };
        (s == PrimoStatus::Ok).then_some(i)
    };
    let ids: Vec<u64> = (0..3).map(id).collect();
    assert_eq!(id(3), u64::MAX);
    let mut d = std::mem::MaybeUninit::<PrimoCharacterDesc>::uninit();
    assert_eq!(
        unsafe { primo_character_desc_default(d.as_mut_ptr()) },
        PrimoStatus::Ok
    );
    let mut d = unsafe { d.assume_init() };
    assert!(d.phase_rad.is_nan() && d.omega_scale == 1.0 && d.style.is_null());
    for _ in 0..30 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
    }
    d.x_m = 5.0;
    d.z_m = 2.0;
    d.heading_rad = 1.0;
    let mut new_id = 0u64;
    let s = unsafe { primo_crowd_add_character(crowd, &d, &mut new_id) };
    assert_eq!(s, PrimoStatus::Ok, "{}", last_error());
    assert!(!ids.contains(&new_id));
    assert_eq!(unsafe { primo_crowd_len(crowd) }, 4);
    assert_eq!(index(new_id), Some(3));
    // Its root stands where it was put (metres), facing its heading.
    let mut roots = vec![0f32; 4 * PRIMO_TRANSFORM_FLOATS];
    assert_eq!(
        unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) },
        PrimoStatus::Ok
    );
    let r = &roots[3 * PRIMO_TRANSFORM_FLOATS..];
    assert!(
        (r[0] - 5.0).abs() < 0.2 && (r[2] - 2.0).abs() < 0.2,
        "{r:?}"
    );
    // The first leaves: the others' handles stay valid, their indices move down.
    assert_eq!(
        unsafe { primo_crowd_remove_character(crowd, ids[0]) },
        PrimoStatus::Ok
    );
    assert_eq!(index(ids[0]), None);
    assert!(
        last_error().contains("not in the crowd"),
        "{}",
        last_error()
    );
    assert_eq!(index(ids[2]), Some(1));
    assert_eq!(index(new_id), Some(2));
    let joints = unsafe { primo_model_joint_count(m) };
    assert_eq!(unsafe { primo_crowd_joint_start(crowd, 3) }, 3 * joints);
    let mut out = vec![0f32; 3 * joints * PRIMO_TRANSFORM_FLOATS];
    for _ in 0..30 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
    }
    assert_eq!(
        unsafe { primo_crowd_local_transforms(crowd, out.as_mut_ptr(), out.len()) },
        PrimoStatus::Ok
    );
    // Refusals name the field, and change nothing.
    let mut bad = d;
    bad.model = 1;
    assert_eq!(
        unsafe { primo_crowd_add_character(crowd, &bad, &mut new_id) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("desc.model"), "{}", last_error());
    let mut bad = d;
    bad.x_m = f64::NAN;
    assert_eq!(
        unsafe { primo_crowd_add_character(crowd, &bad, &mut new_id) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("desc.x_m"), "{}", last_error());
    let style = CString::new("nonsense").unwrap();
    let mut bad = d;
    bad.style = style.as_ptr();
    assert_eq!(
        unsafe { primo_crowd_add_character(crowd, &bad, &mut new_id) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("desc.style"), "{}", last_error());
    let wave = CString::new("wave").unwrap();
    let mut bad = d;
    bad.behaviour = wave.as_ptr();
    assert_ne!(
        unsafe { primo_crowd_add_character(crowd, &bad, &mut new_id) },
        PrimoStatus::Ok
    );
    assert!(
        last_error().contains("no behaviour `wave`"),
        "{}",
        last_error()
    );
    assert_eq!(
        unsafe { primo_crowd_add_character(crowd, &d, null_mut()) },
        PrimoStatus::InvalidArgument
    );
    assert_eq!(unsafe { primo_crowd_len(crowd) }, 3);
    // Under navigation: a newcomer too close to someone is refused and not added; one
    // placed clear of everyone joins and walks to its goal.
    assert_eq!(
        unsafe { primo_crowd_set_goal(crowd, 0, 0.0, 8.0) },
        PrimoStatus::Ok,
        "{}",
        last_error()
    );
    let mut close = d;
    close.x_m = 5.0;
    close.z_m = 2.05;
    let before = unsafe { primo_crowd_len(crowd) };
    assert_ne!(
        unsafe { primo_crowd_add_character(crowd, &close, &mut new_id) },
        PrimoStatus::Ok
    );
    assert!(
        last_error().contains("closer than two radii"),
        "{}",
        last_error()
    );
    assert_eq!(unsafe { primo_crowd_len(crowd) }, before);
    let mut clear = d;
    clear.x_m = -6.0;
    clear.z_m = 0.0;
    let mut joined = 0u64;
    assert_eq!(
        unsafe { primo_crowd_add_character(crowd, &clear, &mut joined) },
        PrimoStatus::Ok,
        "{}",
        last_error()
    );
    let j = index(joined).unwrap();
    assert_eq!(
        unsafe { primo_crowd_set_goal(crowd, j, -6.0, 6.0) },
        PrimoStatus::Ok
    );
    let mut t = 0;
    while unsafe { primo_crowd_goals_reached(crowd) } < 2 && t < 60 * 40 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
        t += 1;
    }
    assert_eq!(unsafe { primo_crowd_goals_reached(crowd) }, 2);
    // Several at once, all or none: one bad description refuses the lot by its index.
    let mut wave_of = [d; 3];
    for (k, w) in wave_of.iter_mut().enumerate() {
        w.x_m = -12.0 - 2.0 * k as f64;
        w.z_m = -4.0;
    }
    let before = unsafe { primo_crowd_len(crowd) };
    let mut bad_wave = wave_of;
    bad_wave[2].heading_rad = f64::NAN;
    let mut got = [0u64; 3];
    assert_eq!(
        unsafe { primo_crowd_add_characters(crowd, bad_wave.as_ptr(), 3, got.as_mut_ptr()) },
        PrimoStatus::InvalidArgument
    );
    assert!(
        last_error().contains("descs[2].heading_rad"),
        "{}",
        last_error()
    );
    // One too close to another of the same wave: refused by the navigation, none added.
    let mut clash = wave_of;
    clash[1].x_m = clash[0].x_m + 0.1;
    assert_ne!(
        unsafe { primo_crowd_add_characters(crowd, clash.as_ptr(), 3, got.as_mut_ptr()) },
        PrimoStatus::Ok
    );
    assert!(
        last_error().contains("closer than two radii"),
        "{}",
        last_error()
    );
    assert_eq!(unsafe { primo_crowd_len(crowd) }, before);
    assert_eq!(
        unsafe { primo_crowd_add_characters(crowd, wave_of.as_ptr(), 3, got.as_mut_ptr()) },
        PrimoStatus::Ok,
        "{}",
        last_error()
    );
    assert_eq!(unsafe { primo_crowd_len(crowd) }, before + 3);
    for (k, h) in got.iter().enumerate() {
        assert_eq!(index(*h), Some(before + k));
    }
    assert_eq!(
        unsafe { primo_crowd_add_characters(crowd, wave_of.as_ptr(), 3, null_mut()) },
        PrimoStatus::InvalidArgument,
        "no buffer for the handles"
    );
    assert_eq!(unsafe { primo_crowd_len(crowd) }, before + 3);
    for _ in 0..10 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
    }
    // The group's last member cannot leave.
    let n = unsafe { primo_crowd_len(crowd) };
    for i in (1..n).rev() {
        assert_eq!(
            unsafe { primo_crowd_remove_character(crowd, id(i)) },
            PrimoStatus::Ok
        );
    }
    assert_eq!(
        unsafe { primo_crowd_remove_character(crowd, id(0)) },
        PrimoStatus::Runtime
    );
    assert!(last_error().contains("last member"), "{}", last_error());
    unsafe { primo_crowd_free(crowd) };
    unsafe { primo_model_free(m) };
}

#[test]
fn navigation_parameters_and_threads_from_c() {
    let m = sample();
    let crowd = crowd_of(m, 2);
    let mut p = std::mem::MaybeUninit::<PrimoNavParams>::uninit();
    assert_eq!(
        unsafe { primo_nav_params_default(p.as_mut_ptr()) },
        PrimoStatus::Ok
    );
    let p = unsafe { p.assume_init() };
    assert_eq!((p.radius_m, p.goal_tolerance_m), (0.3, 0.5));
    let mut bad = p;
    bad.radius_m = -1.0;
    assert_eq!(
        unsafe { primo_crowd_set_nav_params(crowd, &bad) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("radius"), "{}", last_error());
    // A wide goal tolerance: arrived once within 2 m.
    let mut wide = p;
    wide.goal_tolerance_m = 2.0;
    assert_eq!(
        unsafe { primo_crowd_set_nav_params(crowd, &wide) },
        PrimoStatus::Ok
    );
    assert_eq!(
        unsafe { primo_crowd_set_goal(crowd, 0, 0.0, 3.0) },
        PrimoStatus::Ok
    );
    assert_eq!(
        unsafe { primo_crowd_set_nav_params(crowd, &p) },
        PrimoStatus::InvalidArgument
    );
    assert!(last_error().contains("before"), "{}", last_error());
    let mut frames = 0;
    while unsafe { primo_crowd_goals_reached(crowd) } == 0 && frames < 600 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
        frames += 1;
    }
    let mut roots = [0f32; 2 * PRIMO_TRANSFORM_FLOATS];
    unsafe { primo_crowd_root_transforms(crowd, roots.as_mut_ptr(), roots.len()) };
    assert!(
        (3.0 - roots[2]).abs() > 0.5 && (3.0 - roots[2]).abs() < 2.0,
        "arrived at z {} m, not within 2 m but further than the default 0.5 m",
        roots[2]
    );
    unsafe { primo_crowd_free(crowd) };
    // Threads: a crowd of its own pool of 2 gives what one thread gives, bit for bit.
    let (a, b) = (crowd_of(m, 5000), crowd_of(m, 5000));
    assert_eq!(unsafe { primo_crowd_set_threads(a, 1) }, PrimoStatus::Ok);
    assert_eq!(unsafe { primo_crowd_set_threads(b, 2) }, PrimoStatus::Ok);
    let floats = unsafe { primo_crowd_joint_start(a, 5000) } * PRIMO_TRANSFORM_FLOATS;
    let (mut out_a, mut out_b) = (vec![0f32; floats], vec![1f32; floats]);
    for _ in 0..3 {
        for c in [a, b] {
            assert_eq!(unsafe { primo_crowd_step(c, 1.0 / 60.0) }, PrimoStatus::Ok);
        }
    }
    unsafe { primo_crowd_local_transforms(a, out_a.as_mut_ptr(), floats) };
    unsafe { primo_crowd_local_transforms(b, out_b.as_mut_ptr(), floats) };
    assert_eq!(out_a, out_b);
    unsafe { primo_crowd_free(a) };
    unsafe { primo_crowd_free(b) };
    unsafe { primo_model_free(m) };
}
