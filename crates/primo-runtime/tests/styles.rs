//! Style blending on the seven shared walk styles (one model, 3 shared sources, trained once
//! for this test binary): pure styles, 50/50 blends, feet, a 5 s morph, and coupling across
//! different frequencies against the contraction bound.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_dynamics::{Graph, GraphKind};
use primo_model::{ModelFile, Primitive};
use primo_runtime::{CharacterModel, Crowd, CrowdParams, StyleEvent, StyleMix, record};
use primo_test_support as common;
use primo_test_support::feet::{foot_points, measure};
use std::f64::consts::TAU;
use std::sync::{Arc, OnceLock};

use common::WALK_STYLES as STYLES;

struct Trained {
    model: ModelFile,
    runtime: Arc<CharacterModel>,
    /// Each style trained on its own (the separately trained primitives).
    separate: Vec<Primitive>,
}

fn trained() -> Option<&'static Trained> {
    static T: OnceLock<Option<Trained>> = OnceLock::new();
    T.get_or_init(|| {
        let (bvhs, files): (Vec<primo_bvh::Bvh>, Vec<String>) =
            common::style_walks()?.into_iter().unzip();
        let clips: Vec<(&primo_bvh::Bvh, &str, &str)> = bvhs
            .iter()
            .zip(&files)
            .zip(STYLES)
            .map(|((b, f), s)| (b, f.as_str(), s))
            .collect();
        let p = primo_learn::TrainParams::new();
        let r = primo_learn::train_styles(&clips, &p, primo_learn::SourceCount::Fixed(3), &|_| {})
            .unwrap();
        let separate = bvhs
            .iter()
            .zip(&files)
            .map(|(b, f)| {
                Primitive::new(primo_learn::train(b, f, &p, &|_| {}).unwrap().model).unwrap()
            })
            .collect();
        let runtime =
            Arc::new(CharacterModel::new(Primitive::new(r.model.clone()).unwrap()).unwrap());
        Some(Trained {
            model: r.model,
            runtime,
            separate,
        })
    })
    .as_ref()
}

/// Per model channel (the file's order), its slot in a pose.
fn slots(m: &CharacterModel, file: &ModelFile) -> Vec<usize> {
    let mut start = Vec::new();
    let mut n = 0;
    for j in m.joints() {
        start.push(n);
        n += j.channels.iter().filter(|c| c.is_rotation()).count();
    }
    file.channels
        .iter()
        .map(|c| {
            let j = &m.joints()[c.joint];
            let ch = primo_bvh::Channel::from_name(c.channel.as_bytes()).unwrap();
            start[c.joint]
                + j.channels
                    .iter()
                    .filter(|x| x.is_rotation())
                    .position(|x| *x == ch)
                    .unwrap()
        })
        .collect()
}

const PHASES: usize = 256;

fn state(s: usize) -> [f64; 2] {
    // Between the tables' grid phases (512 per cycle), not on them.
    let phi = TAU * (s as f64 + 0.37) / PHASES as f64;
    [phi.cos(), phi.sin()]
}

/// The runtime's pose with `mix` at every phase: `[phase][slot]`.
fn runtime_poses(m: &CharacterModel, mix: &StyleMix) -> Vec<Vec<f64>> {
    let mut pts = vec![0.0; 3 * m.contact_points().len()];
    (0..PHASES)
        .map(|s| {
            let mut rot = vec![0.0; m.rotation_channels()];
            m.style_pose(mix, state(s), &mut rot, &mut pts);
            rot
        })
        .collect()
}

/// `slots`, with `usize::MAX` for the channels of joints `file` learned in another Euler order
/// than `m` (a clip trained alone may re-express a joint near gimbal lock in another order
/// than the style set's shared one: its angles are then other numbers for the same rotation).
fn slots_in_same_order(m: &CharacterModel, file: &ModelFile) -> Vec<usize> {
    let theirs = file.bvh_skeleton();
    slots(m, file)
        .into_iter()
        .zip(&file.channels)
        .map(|(slot, c)| {
            let same = theirs.joints[c.joint].euler_order() == m.joints()[c.joint].euler_order();
            if same { slot } else { usize::MAX }
        })
        .collect()
}

/// A primitive's angles at every phase in pose slots (the channels it drives; a slot of
/// `usize::MAX` is left out).
fn exact_poses(p: &Primitive, slot: &[usize], n_slots: usize) -> Vec<Vec<f64>> {
    let mut a = vec![0.0; p.n_channels()];
    (0..PHASES)
        .map(|s| {
            p.joint_angles(state(s), &mut a);
            let mut rot = vec![f64::NAN; n_slots];
            for (c, &sl) in slot.iter().enumerate() {
                if sl != usize::MAX {
                    rot[sl] = a[c];
                }
            }
            rot
        })
        .collect()
}

fn rms_deg(a: &[Vec<f64>], b: &[Vec<f64>], shift: usize) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for s in 0..PHASES {
        for (x, y) in a[s].iter().zip(&b[(s + shift) % PHASES]) {
            if x.is_finite() && y.is_finite() {
                // Angles a whole turn apart are the same rotation.
                let d = (x - y + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
                sum += d * d;
                n += 1;
            }
        }
    }
    (sum / n.max(1) as f64).sqrt().to_degrees()
}

/// Bar: a pure style (weight 1) reproduces that style's primitive through the shared model
/// within 0.5 degrees RMS (the runtime's tables against the style's exact primitive). Also
/// printed: the distance to the separately trained primitive (at its best phase shift, as
/// its phase 0 is its own clip's), which is what sharing the sources costs.
#[test]
fn a_pure_style_reproduces_its_primitive() {
    let Some(t) = trained() else { return };
    let m = &t.runtime;
    assert_eq!(m.style_count(), 7);
    assert_eq!(m.style_names(), STYLES);
    let slot = slots(m, &t.model);
    for k in 0..7 {
        let exact = Primitive::new(t.model.style_model(k).unwrap()).unwrap();
        let ours = runtime_poses(m, &StyleMix::pure(k));
        let e = exact_poses(&exact, &slot, m.rotation_channels());
        let rms = rms_deg(&ours, &e, 0);
        let sep = exact_poses(
            &t.separate[k],
            &slots_in_same_order(m, &t.separate[k].file),
            m.rotation_channels(),
        );
        let best = (0..PHASES)
            .map(|sh| rms_deg(&e, &sep, sh))
            .fold(f64::INFINITY, f64::min);
        println!(
            "{}: pure style vs its primitive {rms:.4} deg RMS; vs the separately trained primitive {best:.3} deg RMS",
            STYLES[k]
        );
        assert!(rms <= 0.5, "{}: {rms} deg RMS", STYLES[k]);
        // The separately trained primitive is close too (the shared sources cost little).
        assert!(
            best <= 3.0,
            "{}: {best} deg from the separate primitive",
            STYLES[k]
        );
    }
    // Style 0 of the model is its top level: bit-for-bit the model read as one style.
    let one =
        CharacterModel::new(Primitive::new(t.model.style_model(0).unwrap()).unwrap()).unwrap();
    let a = runtime_poses(m, &StyleMix::pure(0));
    let b = runtime_poses(&one, &StyleMix::pure(0));
    assert_eq!(a, b);
}

/// Bar: a 50/50 blend of two styles lies within the two styles' range widened by 2 degrees,
/// every joint angle at every phase. Printed: how far the runtime blend is from the exact
/// interpolation of the parameters (delays as phases).
#[test]
fn a_half_and_half_blend_stays_between_its_styles() {
    let Some(t) = trained() else { return };
    let m = &t.runtime;
    let slot = slots(m, &t.model);
    let normal = 5;
    let pure: Vec<Vec<Vec<f64>>> = (0..7)
        .map(|k| runtime_poses(m, &StyleMix::pure(k)))
        .collect();
    for k in 0..7 {
        if k == normal {
            continue;
        }
        let mix = StyleMix::new(&[(normal, 0.5), (k, 0.5)]).unwrap();
        let half = runtime_poses(m, &mix);
        let mut worst = f64::NEG_INFINITY;
        for s in 0..PHASES {
            for c in 0..m.rotation_channels() {
                let (a, b) = (pure[normal][s][c], pure[k][s][c]);
                let out = (a.min(b) - half[s][c]).max(half[s][c] - a.max(b));
                worst = worst.max(out);
            }
        }
        let exact =
            Primitive::new(t.model.blend_styles(&[(normal, 0.5), (k, 0.5)]).unwrap()).unwrap();
        let e = exact_poses(&exact, &slot, m.rotation_channels());
        let mut exact_out = f64::NEG_INFINITY;
        for s in 0..PHASES {
            for c in 0..m.rotation_channels() {
                if !e[s][c].is_finite() {
                    continue;
                }
                let (a, b) = (pure[normal][s][c], pure[k][s][c]);
                exact_out = exact_out.max((a.min(b) - e[s][c]).max(e[s][c] - a.max(b)));
            }
        }
        println!(
            "normal/{}: runtime blend at most {:.3} deg outside the styles' range; exact parameter interpolation {:.2} deg outside, {:.2} deg RMS from the runtime blend",
            STYLES[k],
            worst.max(0.0).to_degrees(),
            exact_out.max(0.0).to_degrees(),
            rms_deg(&half, &e, 0)
        );
        assert!(
            worst <= 2f64.to_radians(),
            "normal/{}: {worst} rad",
            STYLES[k]
        );
    }
}

fn cm(m: &ModelFile) -> f64 {
    match m.skeleton.unit.as_str() {
        "m" => 100.0,
        "in" => 2.54,
        _ => 1.0,
    }
}

/// A blend's contact points (the weighted sum of its styles' points plus the pairs'
/// second-order corrections) against the forward kinematics of its blended angles, for every
/// pair of styles at weights 0.1 to 0.9 and for three-style mixes: within 1.5 mm at every
/// phase. The plain weighted sum misses by centimetres (printed).
#[test]
fn blended_contact_points_follow_the_blended_angles() {
    let Some(t) = trained() else { return };
    let m = &t.runtime;
    let unit = cm(&t.model);
    let np = m.contact_points().len();
    let (mut rot, mut pts, mut fk) = (
        vec![0.0; m.rotation_channels()],
        vec![0.0; 3 * np],
        vec![0.0; 3 * np],
    );
    let (mut worst, mut worst_plain) = (0.0f64, 0.0f64);
    let mut check = |mix: &StyleMix, worst: &mut f64| {
        for s in (0..PHASES).step_by(4) {
            m.style_pose(mix, state(s), &mut rot, &mut pts);
            m.contact_points_of(&rot, &mut fk);
            for (a, b) in pts.iter().zip(&fk) {
                *worst = worst.max((a - b).abs() * unit);
            }
        }
    };
    for k in 0..7 {
        for l in k + 1..7 {
            for w in [0.1, 0.3, 0.5, 0.7, 0.9] {
                check(&StyleMix::new(&[(k, w), (l, 1.0 - w)]).unwrap(), &mut worst);
            }
        }
        let mix = StyleMix::new(&[(k, 0.3), ((k + 2) % 7, 0.3), ((k + 4) % 7, 0.4)]).unwrap();
        check(&mix, &mut worst);
    }
    // The plain weighted sum, for scale: the styles' own points at each phase.
    let mut own = vec![vec![0.0; 3 * np]; 7];
    for s in (0..PHASES).step_by(4) {
        for (k, o) in own.iter_mut().enumerate() {
            m.style_pose(&StyleMix::pure(k), state(s), &mut rot, o);
        }
        for k in 0..7 {
            for l in k + 1..7 {
                m.style_pose(
                    &StyleMix::new(&[(k, 0.5), (l, 0.5)]).unwrap(),
                    state(s),
                    &mut rot,
                    &mut pts,
                );
                m.contact_points_of(&rot, &mut fk);
                for i in 0..3 * np {
                    let plain = 0.5 * (own[k][i] + own[l][i]);
                    worst_plain = worst_plain.max((plain - fk[i]).abs() * unit);
                }
            }
        }
    }
    println!(
        "blend contact points against the blended angles' forward kinematics: worst {worst:.3} cm (weighted sums alone: {worst_plain:.2} cm)"
    );
    assert!(worst <= 0.15, "worst {worst} cm");
}

/// Bar: the feet of blends keep the foot-contact bars: the supporting point slides at most
/// 0.1 cm per frame on average, nothing goes below -0.5 cm, and the root moves every frame
/// (the most one point moves while it supports is reported). Every other style with normal, 50/50 and
/// 30/70. (The weighted sums of the styles' baked points alone missed the last two bars for
/// normal/exhausted and normal/masculine.)
#[test]
fn blended_characters_keep_every_foot_contact_bar() {
    let Some(t) = trained() else { return };
    let normal = 5;
    let others = [0, 1, 2, 3, 4, 6, 0, 1, 2, 3, 4, 6];
    let n = others.len();
    let weight = |i: usize| if i < 6 { 0.5 } else { 0.3 };
    let graph = Graph::standard(GraphKind::AllToAll, n).unwrap();
    let mut p = CrowdParams::new(graph, 0.05);
    p.spacing = 150.0;
    let mut crowd = Crowd::with_models(vec![t.runtime.clone()], p).unwrap();
    for (i, &other) in others.iter().enumerate() {
        let w = weight(i);
        crowd
            .set_style(i, StyleMix::new(&[(normal, w), (other, 1.0 - w)]).unwrap())
            .unwrap();
    }
    let take = record(&mut crowd, 12 * 60 + 1, 60.0, None).unwrap();
    let unit = cm(&t.model);
    for (i, c) in take.characters.iter().enumerate() {
        let pts = foot_points(&c.clip);
        let feet = measure(&c.clip, &pts, c.clip.pelvis_joint(), 1.0);
        println!(
            "normal {:.0}%/{}: slide {:.3} cm/frame, max {:.2} cm, lowest {:.2} cm, still {}",
            100.0 * weight(i),
            STYLES[others[i]],
            feet.mean_slide_per_60hz_frame_cm * unit,
            feet.max_total_slide_cm * unit,
            feet.min_height_cm * unit,
            feet.frames_without_root_motion
        );
        assert!(feet.mean_slide_per_60hz_frame_cm * unit <= 0.1);
        assert_eq!(feet.frames_without_root_motion, 0);
        // The most one point moves while it stays the lowest is reported, not held to a bar
        // (as in tests/feet.rs): with the root moving as captured, the holds blend in over
        // the first frames of a stance (README "Feet").
        assert!(feet.min_height_cm * unit >= -0.5);
    }
}

/// Bar: a character of a coupled group morphing from normal to exhausted over 5 s changes no
/// joint by more than 10 degrees between 60 Hz frames, and stays in step with the group.
#[test]
fn a_five_second_morph_is_smooth_and_stays_in_step() {
    let Some(t) = trained() else { return };
    let (normal, exhausted) = (5, 2);
    let n = 4;
    let graph = Graph::standard(GraphKind::AllToAll, n).unwrap();
    let mut p = CrowdParams::new(graph, 0.5);
    p.initial_phases_rad = vec![0.0, 0.1, -0.1, 0.05];
    let mut crowd = Crowd::with_models(vec![t.runtime.clone()], p).unwrap();
    for i in 0..n {
        crowd.set_style(i, StyleMix::pure(normal)).unwrap();
    }
    crowd
        .schedule_styles(&[StyleEvent {
            time_secs: 2.0,
            character: Some(0),
            mix: StyleMix::pure(exhausted),
            duration_secs: 5.0,
        }])
        .unwrap();
    let mut prev = crowd.pose(0).rotations_rad.clone();
    let (mut worst, mut worst_pure) = (0.0f64, 0.0f64);
    let mut worst_phase_gap = 0.0f64;
    for f in 0..(10 * 60) {
        crowd.step(1.0 / 60.0).unwrap();
        let now = crowd.pose(0).rotations_rad.clone();
        let d = now
            .iter()
            .zip(&prev)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let t_s = crowd.time_secs();
        if (2.0..=7.0).contains(&t_s) {
            worst = worst.max(d);
        } else if f > 0 {
            worst_pure = worst_pure.max(d);
        }
        prev = now;
        if f > 60 {
            let ph = crowd.phases();
            for j in 1..n {
                let gap = ((ph[0] - ph[j] + std::f64::consts::PI).rem_euclid(TAU)
                    - std::f64::consts::PI)
                    .abs();
                worst_phase_gap = worst_phase_gap.max(gap);
            }
        }
    }
    let w = crowd.style_weights(0);
    assert!((w.weight_of(exhausted) - 1.0).abs() < 1e-12);
    println!(
        "morph: largest joint change {:.2} deg per 60 Hz frame (pure styles: {:.2}); largest phase gap to the group {:.3} rad",
        worst.to_degrees(),
        worst_pure.to_degrees(),
        worst_phase_gap
    );
    assert!(worst <= 10f64.to_radians(), "{} deg", worst.to_degrees());
    assert!(worst_phase_gap < 0.3, "{worst_phase_gap} rad");
}

/// Oscillators with different frequencies cannot lock exactly; contraction bounds their
/// distance to the synchronised state by `|V delta omega| / (k lambda_2 - mu)` (here
/// all-to-all, lambda_2 = n, mu = 1). Measured against that bound for several gains.
#[test]
fn coupled_styles_of_different_frequencies_stay_within_the_contraction_bound() {
    let Some(t) = trained() else { return };
    let n = 6;
    let omegas: Vec<f64> = (0..7)
        .map(|k| TAU / t.model.style_model(k).unwrap().period_secs)
        .collect();
    // Alternate the slowest and fastest styles.
    let slow = (0..7)
        .min_by(|&a, &b| omegas[a].total_cmp(&omegas[b]))
        .unwrap();
    let fast = (0..7)
        .max_by(|&a, &b| omegas[a].total_cmp(&omegas[b]))
        .unwrap();
    for k in [0.25, 0.5, 1.0] {
        let graph = Graph::standard(GraphKind::AllToAll, n).unwrap();
        let mut p = CrowdParams::new(graph, k);
        p.initial_phases_rad = (0..n).map(|i| 0.3 * i as f64).collect();
        let mut crowd = Crowd::with_models(vec![t.runtime.clone()], p).unwrap();
        let style: Vec<usize> = (0..n)
            .map(|i| if i % 2 == 0 { slow } else { fast })
            .collect();
        for (i, &s) in style.iter().enumerate() {
            crowd.set_style(i, StyleMix::pure(s)).unwrap();
        }
        let w: Vec<f64> = style.iter().map(|&s| omegas[s]).collect();
        let mean_w = w.iter().sum::<f64>() / n as f64;
        let v_dw = w.iter().map(|x| (x - mean_w).powi(2)).sum::<f64>().sqrt();
        let rate = k * n as f64 - 1.0;
        let bound = v_dw / rate;
        let mut worst = 0.0f64;
        for f in 0..(30 * 60) {
            crowd.step(1.0 / 60.0).unwrap();
            if f >= 20 * 60 {
                let ph = crowd.phases();
                let (cx, cy) = ph
                    .iter()
                    .fold((0.0, 0.0), |a, p| (a.0 + p.cos(), a.1 + p.sin()));
                let (cx, cy) = (cx / n as f64, cy / n as f64);
                let d = ph
                    .iter()
                    .map(|p| (p.cos() - cx).powi(2) + (p.sin() - cy).powi(2))
                    .sum::<f64>()
                    .sqrt();
                worst = worst.max(d);
            }
        }
        println!(
            "k {k}: distance to synchrony {worst:.4} (bound |V dw| / (k lambda2 - mu) = {bound:.4}, ratio {:.2}); |dw| {:.3} rad/s",
            worst / bound,
            omegas[fast] - omegas[slow]
        );
        assert!(worst <= bound, "k {k}: {worst} > {bound}");
        assert!(worst > 0.0);
    }
}

#[test]
fn bad_style_weights_name_the_problem() {
    let Some(t) = trained() else { return };
    let graph = Graph::standard(GraphKind::AllToAll, 2).unwrap();
    let mut crowd =
        Crowd::with_models(vec![t.runtime.clone()], CrowdParams::new(graph, 0.5)).unwrap();
    let e = crowd.set_style(0, StyleMix::pure(9)).unwrap_err();
    assert!(e.to_string().contains("style 9"), "{e}");
    let e = crowd.set_style(5, StyleMix::pure(0)).unwrap_err();
    assert!(e.to_string().contains("character"), "{e}");
    let e = crowd
        .morph_style(0, StyleMix::pure(1), f64::NAN)
        .unwrap_err();
    assert!(e.to_string().contains("duration"), "{e}");
}

/// The demo scenario: a group in mixed styles; character 0 morphs from normal to exhausted
/// over 5 s and stays in step (no joint moves more than 10 degrees per 60 Hz frame).
#[test]
fn the_styles_scenario_morphs_one_character_in_step() {
    let Some(t) = trained() else { return };
    let s = primo_runtime::scenario::styles_morph(t.runtime.style_names()).unwrap();
    let mut crowd = Crowd::with_models(vec![t.runtime.clone()], s.params.clone()).unwrap();
    for (i, m) in s.mixes.iter().enumerate() {
        crowd.set_style(i, *m).unwrap();
    }
    crowd.schedule_styles(&s.events).unwrap();
    let n = crowd.len();
    let mut prev = crowd.pose(0).rotations_rad.clone();
    let (mut worst, mut gap) = (0.0f64, 0.0f64);
    for f in 0..(10 * 60) {
        crowd.step(1.0 / 60.0).unwrap();
        let now = crowd.pose(0).rotations_rad.clone();
        if f > 0 {
            worst = now
                .iter()
                .zip(&prev)
                .map(|(a, b)| (a - b).abs())
                .fold(worst, f64::max);
        }
        prev = now;
        if crowd.time_secs() >= 3.0 {
            let ph = crowd.phases();
            let (cx, cy) = ph
                .iter()
                .fold((0.0, 0.0), |a, p| (a.0 + p.cos(), a.1 + p.sin()));
            let mean = cy.atan2(cx);
            let g = ((ph[0] - mean + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI)
                .abs();
            gap = gap.max(g);
        }
    }
    let exhausted = STYLES.iter().position(|s| *s == "exhausted").unwrap();
    assert!((crowd.style_weights(0).weight_of(exhausted) - 1.0).abs() < 1e-12);
    assert!(crowd.dispersion() < 0.1, "{}", crowd.dispersion());
    println!(
        "styles scenario: {n} characters, character 0's largest joint change {:.2} deg per frame, phase gap to the group at most {gap:.3} rad after the morph starts",
        worst.to_degrees()
    );
    assert!(worst <= 10f64.to_radians());
    assert!(gap < 0.3, "{gap}");
}
