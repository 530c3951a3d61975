//! Crowds: made from models and a few parameters, stepped by the caller, steered (headings,
//! goals, paths, styles, events, commands), and read out into the caller's flat buffers.

use crate::error::{
    PrimoStatus, Result, guard, guard_value, handle, handle_mut, invalid, slice_arg, slice_out,
    str_arg, write_out,
};
use crate::model::{PrimoModel, check_len};
use primo_runtime::{
    AgentPlan, BindScratch, Crowd, CrowdParams, Formation, Graph, MATRIX_FLOATS, NavParams,
    Navigation, ROOT_MOTION_FLOATS, RootMotion, StyleMix, TRANSFORM_FLOATS,
};
use std::ffi::c_char;

/// A crowd of characters. Opaque; free with `primo_crowd_free`.
pub struct PrimoCrowd {
    pub(crate) crowd: Crowd,
    /// Goals and paths steer through the runtime's navigation, made on the first one.
    pub(crate) nav: Option<Navigation>,
    /// Whether stepping (and the navigation, once made) runs on all cores.
    parallel: bool,
    scratch: BindScratch,
    /// Metres per model unit (every model of a crowd has the same unit).
    pub(crate) metres_per_unit: f64,
    /// The navigation's parameters, model units (`primo_crowd_set_nav_params`).
    pub(crate) nav_params: NavParams,
    /// The crowd's own worker threads (`primo_crowd_set_threads`), or rayon's global pool.
    pub(crate) pool: Option<rayon::ThreadPool>,
}

/// How characters stand at the start.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrimoFormation {
    /// Side by side along x.
    Line = 0,
    /// A square-ish grid.
    Grid = 1,
}

/// Who moves the characters in the world.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrimoRootMotion {
    /// primo moves them (the default): outputs are in the world.
    Integrated = 0,
    /// The engine moves them by `primo_crowd_root_motion`: outputs are relative to each
    /// character's frame on the ground.
    Reported = 1,
}

/// How to build a crowd (`primo_crowd_params_default` fills the defaults).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PrimoCrowdParams {
    /// Group members (a leader, when there is one, comes on top as the last character).
    pub characters: usize,
    /// The coupling graph: `all`, `chain`, `ring`, `star`, or the text of an edge list
    /// (`from to [weight]` lines); null for `all`.
    pub graph: *const c_char,
    /// Group coupling gain (the synchrony bound is `primo_crowd_stability`'s `k_min`).
    pub k: f64,
    /// A leader driving every member with this gain; NaN for none.
    pub leader_alpha: f64,
    /// Seed of the random initial phases.
    pub seed: u64,
    /// Distance between neighbours at the start, metres.
    pub spacing_m: f64,
    /// Heading every character starts with, radians about +Y (0 faces +Z).
    pub heading_rad: f64,
    /// How they stand at the start: a `PrimoFormation` value.
    pub formation: u32,
    /// Feet held on the ground by leg IK: 1 (the default) or 0.
    pub foot_ik: u8,
}

/// The contraction analysis of a crowd's network (`primo stability`'s numbers).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct PrimoStability {
    /// Group members.
    pub members: usize,
    /// The largest oscillator `mu`.
    pub mu: f64,
    /// The graph's second Laplacian eigenvalue.
    pub lambda2: f64,
    /// The graph's largest Laplacian eigenvalue.
    pub lambda_max: f64,
    /// The smallest gain that contracts the group onto synchrony, `mu / lambda2` (infinite
    /// when no gain does).
    pub k_min: f64,
    /// The gain the crowd runs with now.
    pub k: f64,
    /// Whether the group contracts onto synchrony with that gain (1) or not (0).
    pub contracting: i32,
    /// The guaranteed rate of convergence, 1/s (`k lambda2 - mu`; negative when it does not
    /// contract).
    pub rate_bound_per_sec: f64,
}

/// Fill `*out` with the defaults: 8 characters, all-to-all, k 0.5, no leader, seed 1,
/// 1 m apart in a line, facing +Z, feet by IK.
///
/// # Safety
/// `out` must be writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_params_default(out: *mut PrimoCrowdParams) -> PrimoStatus {
    guard(|| {
        let p = PrimoCrowdParams {
            characters: 8,
            graph: std::ptr::null(),
            k: 0.5,
            leader_alpha: f64::NAN,
            seed: 1,
            spacing_m: 1.0,
            heading_rad: 0.0,
            formation: PrimoFormation::Line as u32,
            foot_ik: 1,
        };
        // SAFETY: per the function's contract.
        unsafe { write_out(out, "out", p) }
    })
}

pub(crate) fn finite(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(format!("{name} must be finite, got {v}")))
    }
}

/// Build a crowd into `*out`: character `i` plays `models[i % n_models]`; a character
/// set's gestures and moves can be played (`primo_crowd_command`, `play` event lines).
/// Errors name the parameter (`params.graph`, `params.k`, ...).
///
/// # Safety
/// `models` must point to `n_models` live model handles; `params` to a readable
/// `PrimoCrowdParams` whose `graph` is null or NUL-terminated; `out` must be writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_new(
    models: *const *const PrimoModel,
    n_models: usize,
    params: *const PrimoCrowdParams,
    out: *mut *mut PrimoCrowd,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let handles = unsafe { slice_arg(models, n_models, "models") }?;
        if handles.is_empty() {
            return Err(invalid("models: a crowd needs at least one model"));
        }
        let mut loaded = Vec::with_capacity(handles.len());
        for (k, &m) in handles.iter().enumerate() {
            // SAFETY: per the function's contract.
            loaded.push(unsafe { handle(m, &format!("models[{k}]")) }?);
        }
        // SAFETY: per the function's contract.
        let p = unsafe { handle(params, "params") }?;
        let spec = if p.graph.is_null() {
            "all"
        } else {
            // SAFETY: per the function's contract.
            unsafe { str_arg(p.graph, "params.graph") }?
        };
        let metres = loaded[0].metres_per_unit();
        if let Some(k) = loaded.iter().position(|m| m.metres_per_unit() != metres) {
            return Err(invalid(format!(
                "models[{k}] is in {} m units, models[0] in {metres} m: one crowd's models share a unit",
                loaded[k].metres_per_unit()
            )));
        }
        let graph = Graph::from_spec(spec, Some(p.characters), 1, None)
            .map_err(|e| invalid(format!("params.graph: {e}")))?;
        let mut cp = CrowdParams::new(graph, finite("params.k", p.k)?);
        cp.leader_alpha = if p.leader_alpha.is_nan() {
            None
        } else {
            Some(p.leader_alpha)
        };
        cp.seed = p.seed;
        cp.spacing = finite("params.spacing_m", p.spacing_m)? / metres;
        cp.heading_rad = finite("params.heading_rad", p.heading_rad)?;
        cp.formation = match p.formation {
            f if f == PrimoFormation::Line as u32 => Formation::Line,
            f if f == PrimoFormation::Grid as u32 => Formation::Grid,
            f => {
                return Err(invalid(format!(
                    "params.formation is {f}: PRIMO_FORMATION_LINE (0) or PRIMO_FORMATION_GRID (1)"
                )));
            }
        };
        cp.foot_ik = match p.foot_ik {
            0 => false,
            1 => true,
            v => return Err(invalid(format!("params.foot_ik is {v}: 0 or 1"))),
        };
        if let Some(a) = cp.leader_alpha
            && !(a.is_finite() && a >= 0.0)
        {
            return Err(invalid(format!(
                "params.leader_alpha must be NaN (no leader) or finite and >= 0, got {a}"
            )));
        }
        let models = loaded.iter().map(|m| m.model.clone()).collect();
        let mut crowd = Crowd::with_models(models, cp)?;
        for m in &loaded {
            for (name, file) in &m.overlays {
                if !crowd.overlay_names().contains(name) {
                    crowd.add_overlay(name, file)?;
                }
            }
        }
        crowd.set_parallel(true);
        let c = Box::into_raw(Box::new(PrimoCrowd {
            crowd,
            nav: None,
            parallel: true,
            scratch: BindScratch::default(),
            metres_per_unit: metres,
            nav_params: NavParams::for_unit(metres),
            pool: None,
        }));
        // SAFETY: per the function's contract; on failure the box is reclaimed.
        if let Err(e) = unsafe { write_out(out, "out", c) } {
            // SAFETY: `c` came from `Box::into_raw` just above and was not handed out.
            drop(unsafe { Box::from_raw(c) });
            return Err(e);
        }
        Ok(())
    })
}

/// Free a crowd (null is ignored).
///
/// # Safety
/// `crowd` must be null or a handle from `primo_crowd_new` not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_free(crowd: *mut PrimoCrowd) {
    if !crowd.is_null() {
        // SAFETY: a handle from `primo_crowd_new`, freed once.
        drop(unsafe { Box::from_raw(crowd) });
    }
}

/// Characters in the crowd (the leader included), 0 for a null crowd.
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_len(crowd: *const PrimoCrowd) -> usize {
    // SAFETY: per the function's contract.
    guard_value(0, || unsafe { crowd.as_ref() }.map(|c| c.crowd.len()))
}

/// Character `i`'s first joint in the per-joint outputs of all characters
/// (`primo_crowd_local_transforms`, `primo_crowd_model_matrices`); `i` equal to the
/// character count gives all their joints together. `SIZE_MAX` for a null crowd or `i`
/// beyond the count.
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_joint_start(crowd: *const PrimoCrowd, i: usize) -> usize {
    guard_value(usize::MAX, || {
        // SAFETY: per the function's contract.
        let c = unsafe { crowd.as_ref() }?;
        (i <= c.crowd.len()).then(|| c.crowd.joint_start(i))
    })
}

/// Advance the crowd by `frame_time_secs` (finite, >= 0; 0 updates the poses without
/// advancing time), steering the characters that have goals or paths.
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_step(
    crowd: *mut PrimoCrowd,
    frame_time_secs: f64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle_mut(crowd, "crowd") }?;
        let (crowd, nav) = (&mut c.crowd, c.nav.as_mut());
        let step = move || match nav {
            Some(nav) => crowd.step_with(frame_time_secs, nav),
            None => crowd.step(frame_time_secs),
        };
        match c.pool.as_ref() {
            Some(pool) => pool.install(step)?,
            None => step()?,
        }
        Ok(())
    })
}

/// Seconds since the start (NaN for a null crowd).
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_time_secs(crowd: *const PrimoCrowd) -> f64 {
    // SAFETY: per the function's contract.
    guard_value(f64::NAN, || {
        unsafe { crowd.as_ref() }.map(|c| c.crowd.time_secs())
    })
}

/// Step on all cores (the default) or on the calling thread only.
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_parallel(crowd: *mut PrimoCrowd, on: bool) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle_mut(crowd, "crowd") }?;
        c.crowd.set_parallel(on);
        c.parallel = on;
        if let Some(nav) = c.nav.as_mut() {
            nav.set_parallel(on);
        }
        Ok(())
    })
}

/// How many threads step the crowd and write its outputs: 0 (the default) uses every core
/// through one pool shared by all crowds, 1 the calling thread only, `n` a pool of `n`
/// threads of this crowd's own (an engine that keeps cores for itself gives a few). The
/// results are bit-identical either way.
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_threads(
    crowd: *mut PrimoCrowd,
    threads: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle_mut(crowd, "crowd") }?;
        let parallel = threads != 1;
        c.pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|k| format!("primo-{k}"))
                    .build()
                    .map_err(|e| {
                        invalid(format!("threads: {threads} threads could not start: {e}"))
                    })?,
            )
        } else {
            None
        };
        c.crowd.set_parallel(parallel);
        c.parallel = parallel;
        if let Some(nav) = c.nav.as_mut() {
            nav.set_parallel(parallel);
        }
        Ok(())
    })
}

/// The navigation's parameters, metres (`primo_nav_params_default` fills the defaults).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PrimoNavParams {
    /// The least avoidance radius of a character (its body's sweep when wider), metres.
    pub radius_m: f64,
    /// How far ahead velocities are chosen to stay clear, seconds.
    pub horizon_secs: f64,
    /// How close to its goal a character counts as arrived, metres.
    pub goal_tolerance_m: f64,
    /// How far a character aims to its right when its way is blocked, radians (-1 to 1;
    /// negative: to its left).
    pub keep_right_rad: f64,
    /// Neighbours further away are not considered, metres (0: as far as two characters at
    /// their fastest close within the horizon).
    pub neighbour_distance_m: f64,
}

/// Fill `*out` with the navigation's defaults: radius 0.3 m, horizon 3 s, goal tolerance
/// 0.5 m, keep right 0.5 rad, neighbour distance automatic.
///
/// # Safety
/// `out` must be writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_nav_params_default(out: *mut PrimoNavParams) -> PrimoStatus {
    guard(|| {
        let p = NavParams::for_unit(1.0);
        let d = PrimoNavParams {
            radius_m: p.radius,
            horizon_secs: p.horizon_secs,
            goal_tolerance_m: p.goal_tolerance,
            keep_right_rad: p.keep_right_rad,
            neighbour_distance_m: p.neighbour_distance,
        };
        // SAFETY: per the function's contract.
        unsafe { write_out(out, "out", d) }
    })
}

/// Set the navigation's parameters, before the first goal or path (the navigation is made
/// with them then; afterwards they are refused). Errors name the field.
///
/// # Safety
/// `crowd` a live crowd handle; `params` a readable `PrimoNavParams`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_nav_params(
    crowd: *mut PrimoCrowd,
    params: *const PrimoNavParams,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, p) = unsafe { (handle_mut(crowd, "crowd")?, handle(params, "params")?) };
        if c.nav.is_some() {
            return Err(invalid(
                "params: the navigation is made on the first goal or path; set its parameters before",
            ));
        }
        let u = c.metres_per_unit;
        let nav = NavParams {
            radius: p.radius_m / u,
            horizon_secs: p.horizon_secs,
            goal_tolerance: p.goal_tolerance_m / u,
            keep_right_rad: p.keep_right_rad,
            neighbour_distance: p.neighbour_distance_m / u,
        };
        nav.validate()
            .map_err(|e| invalid(format!("params: {e} (metres and seconds)")))?;
        c.nav_params = nav;
        Ok(())
    })
}

/// Who moves the characters (crate docs): a `PrimoRootMotion` value,
/// `PRIMO_ROOT_MOTION_INTEGRATED` (primo, the default) or `PRIMO_ROOT_MOTION_REPORTED` (the
/// engine).
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_root_motion(
    crowd: *mut PrimoCrowd,
    mode: u32,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle_mut(crowd, "crowd") }?;
        c.crowd.set_root_motion(match mode {
            m if m == PrimoRootMotion::Integrated as u32 => RootMotion::Integrated,
            m if m == PrimoRootMotion::Reported as u32 => RootMotion::Reported,
            m => {
                return Err(invalid(format!(
                    "mode is {m}: PRIMO_ROOT_MOTION_INTEGRATED (0) or PRIMO_ROOT_MOTION_REPORTED (1)"
                )));
            }
        });
        Ok(())
    })
}

/// The writable output buffer `out` of `len` floats for a live crowd.
///
/// # Safety
/// As the output functions' contracts.
unsafe fn output<'a>(
    crowd: *mut PrimoCrowd,
    out: *mut f32,
    len: usize,
    units: impl Fn(&Crowd) -> usize,
    what: &str,
    per: usize,
) -> Result<(&'a mut PrimoCrowd, &'a mut [f32])> {
    // SAFETY: per the caller's contract.
    let c = unsafe { handle_mut(crowd, "crowd") }?;
    check_len(len, units(&c.crowd), what, per)?;
    // SAFETY: per the caller's contract.
    let out = unsafe { slice_out(out, len, "out") }?;
    Ok((c, out))
}

/// Every character's local transforms on its bind skeleton into `out`: 7 floats per joint
/// (translation in metres, quaternion `x y z w`), character `i`'s joints from
/// `primo_crowd_joint_start(crowd, i)`; `len` must be 7 times
/// `primo_crowd_joint_start(crowd, primo_crowd_len(crowd))`. The root's transform is in the
/// world, or relative to the character frame with reported root motion.
///
/// # Safety
/// `crowd` a live crowd handle; `out` `len` writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_local_transforms(
    crowd: *mut PrimoCrowd,
    out: *mut f32,
    len: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, out) = unsafe {
            output(
                crowd,
                out,
                len,
                |c| c.joint_start(c.len()),
                "joints",
                TRANSFORM_FLOATS,
            )
        }?;
        let (crowd, scratch, u) = (&c.crowd, &mut c.scratch, c.metres_per_unit);
        let mut write = move || crowd.write_local_transforms(u, scratch, out);
        Ok(match c.pool.as_ref() {
            Some(pool) => pool.install(write),
            None => write(),
        }?)
    })
}

/// Every character's model-space matrices into `out`: 16 floats per joint (column-major
/// 4x4, translation in metres), laid out as `primo_crowd_local_transforms`'s. The model
/// space is the world, or the character frame with reported root motion.
///
/// # Safety
/// `crowd` a live crowd handle; `out` `len` writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_model_matrices(
    crowd: *mut PrimoCrowd,
    out: *mut f32,
    len: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, out) = unsafe {
            output(
                crowd,
                out,
                len,
                |c| c.joint_start(c.len()),
                "joints",
                MATRIX_FLOATS,
            )
        }?;
        let (crowd, scratch, u) = (&c.crowd, &mut c.scratch, c.metres_per_unit);
        let mut write = move || crowd.write_model_matrices(u, scratch, out);
        Ok(match c.pool.as_ref() {
            Some(pool) => pool.install(write),
            None => write(),
        }?)
    })
}

/// Every character's root transform in the world (its frame on the ground under the pelvis,
/// turned by its heading) into `out`: 7 floats per character.
///
/// # Safety
/// `crowd` a live crowd handle; `out` `len` writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_root_transforms(
    crowd: *mut PrimoCrowd,
    out: *mut f32,
    len: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, out) =
            unsafe { output(crowd, out, len, Crowd::len, "characters", TRANSFORM_FLOATS) }?;
        Ok(c.crowd.write_root_transforms(c.metres_per_unit, out)?)
    })
}

/// Every character's root motion over the last step into `out`: 4 floats per character,
/// the displacement `x y z` in metres in its frame before the step, then its turn about +Y
/// in radians. Teleports are not part of it.
///
/// # Safety
/// `crowd` a live crowd handle; `out` `len` writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_root_motion(
    crowd: *mut PrimoCrowd,
    out: *mut f32,
    len: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, out) = unsafe {
            output(
                crowd,
                out,
                len,
                Crowd::len,
                "characters",
                ROOT_MOTION_FLOATS,
            )
        }?;
        Ok(c.crowd.write_root_motion(c.metres_per_unit, out)?)
    })
}

/// The live crowd and a character index checked against it.
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
unsafe fn character<'a>(crowd: *mut PrimoCrowd, i: usize) -> Result<&'a mut PrimoCrowd> {
    // SAFETY: per the caller's contract.
    let c = unsafe { handle_mut(crowd, "crowd") }?;
    if i >= c.crowd.len() {
        return Err(invalid(format!(
            "character {i} is out of range: the crowd has {}",
            c.crowd.len()
        )));
    }
    Ok(c)
}

/// Refuse a direct input while the navigation sets every character's inputs.
fn refuse_under_navigation(c: &PrimoCrowd, what: &str) -> Result<()> {
    if c.nav.is_some() {
        return Err(invalid(format!(
            "{what}: the crowd's navigation steers every character since its first goal or path (give goals or paths instead)"
        )));
    }
    Ok(())
}

/// Teleport character `i` to the ground point `(x_m, z_m)`, keeping its heading; its held
/// feet move with it.
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_position(
    crowd: *mut PrimoCrowd,
    i: usize,
    x_m: f64,
    z_m: f64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { character(crowd, i) }?;
        let u = c.metres_per_unit;
        Ok(c.crowd.set_position(i, x_m / u, z_m / u)?)
    })
}

/// Turn character `i` to face `heading_rad` on the spot (a teleport: its held feet turn
/// with it, and so does the heading it was asked to walk).
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_heading(
    crowd: *mut PrimoCrowd,
    i: usize,
    heading_rad: f64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { character(crowd, i) }?;
        Ok(c.crowd.set_heading(i, heading_rad)?)
    })
}

/// Steer character `i` towards `heading_rad` (it turns there at a bounded rate); NaN lets
/// it walk on as it faces. Refused once a goal or path was set: the navigation then steers
/// every character (those without a goal walk on, avoiding the others).
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_steer(
    crowd: *mut PrimoCrowd,
    i: usize,
    heading_rad: f64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { character(crowd, i) }?;
        refuse_under_navigation(c, "primo_crowd_steer")?;
        if heading_rad.is_infinite() {
            return Err(invalid(format!(
                "heading_rad must be finite or NaN, got {heading_rad}"
            )));
        }
        c.crowd.inputs_mut()[i].heading_rad = (!heading_rad.is_nan()).then_some(heading_rad);
        Ok(())
    })
}

/// Character `i`'s cadence: 1 walks as trained, 1.2 a fifth faster (within the runtime's
/// `CADENCE_RANGE`; outside it is refused). Refused once a goal or path was set (the
/// navigation sets every cadence).
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_cadence(
    crowd: *mut PrimoCrowd,
    i: usize,
    cadence: f64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { character(crowd, i) }?;
        refuse_under_navigation(c, "primo_crowd_set_cadence")?;
        let (lo, hi) = primo_runtime::CADENCE_RANGE;
        if !(lo..=hi).contains(&cadence) {
            return Err(invalid(format!(
                "cadence must be within {lo} to {hi}, got {cadence}"
            )));
        }
        c.crowd.inputs_mut()[i].cadence = cadence;
        Ok(())
    })
}

/// Hold character `i` standing where it is (true: it stops over one cycle and stands) or
/// let it walk on (false).
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_hold_standing(
    crowd: *mut PrimoCrowd,
    i: usize,
    hold: bool,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { character(crowd, i) }?;
        Ok(c.crowd.hold_standing(i, hold)?)
    })
}

/// Send character `i` through the `n_points` ground points `xz_m` (`x z` pairs, metres) in
/// turn; it stops and stands at the last. No points: it walks on. The runtime's navigation
/// (avoiding the others, radius 0.3 m) steers every character from the first goal or path
/// on; it refuses to start while two characters stand closer than two radii.
///
/// # Safety
/// `crowd` a live crowd handle; `xz_m` `2 * n_points` readable doubles (null when 0).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_path(
    crowd: *mut PrimoCrowd,
    i: usize,
    xz_m: *const f64,
    n_points: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { character(crowd, i) }?;
        let len = n_points
            .checked_mul(2)
            .ok_or_else(|| invalid(format!("n_points {n_points} is too large")))?;
        // SAFETY: per the function's contract.
        let xz = unsafe { slice_arg(xz_m, len, "xz_m") }?;
        let u = c.metres_per_unit;
        let points = xz.chunks_exact(2).map(|p| [p[0] / u, p[1] / u]).collect();
        match c.nav.as_mut() {
            Some(nav) => nav.set_waypoints(i, points)?,
            None => {
                // Made on the first goal or path, and kept only when it takes this one.
                let plans = vec![AgentPlan::default(); c.crowd.len()];
                let mut nav = Navigation::new(&c.crowd, c.nav_params.clone(), plans)?;
                nav.set_parallel(c.parallel);
                nav.set_waypoints(i, points)?;
                c.nav = Some(nav);
            }
        }
        Ok(())
    })
}

/// Send character `i` to the ground point `(x_m, z_m)`: `primo_crowd_set_path` of one point.
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_set_goal(
    crowd: *mut PrimoCrowd,
    i: usize,
    x_m: f64,
    z_m: f64,
) -> PrimoStatus {
    let xz = [x_m, z_m];
    // SAFETY: two readable doubles; the crowd per the function's contract.
    unsafe { primo_crowd_set_path(crowd, i, xz.as_ptr(), 1) }
}

/// Characters that reached their goal (0 without goals or for a null crowd).
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_goals_reached(crowd: *const PrimoCrowd) -> usize {
    guard_value(0, || {
        // SAFETY: per the function's contract.
        let c = unsafe { crowd.as_ref() }?;
        Some(c.nav.as_ref().map_or(0, Navigation::goals_reached))
    })
}

/// Morph character `i` to the style mix `mix` (`run`, or `walk=0.5,run=0.5`: names of its
/// model's styles) over `over_secs` seconds (0: at once).
///
/// # Safety
/// `crowd` a live crowd handle; `mix` a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_morph_style(
    crowd: *mut PrimoCrowd,
    i: usize,
    mix: *const c_char,
    over_secs: f64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, text) = unsafe { (character(crowd, i)?, str_arg(mix, "mix")?) };
        let names = c.crowd.character_model(i).style_names().to_vec();
        let mix = StyleMix::parse(text, &names)?;
        Ok(c.crowd.morph_style(i, mix, over_secs)?)
    })
}

/// Schedule the events of an events file's text (`primo simulate --events`): dynamics lines
/// (`12.0 coupling off`, `15 k 0.2`, `perturb 3 1.0`), style switches (`8.0 all run`),
/// `play`, `command`, `stop` and `go` lines; `now` stands for the current time. Errors name
/// the line; then none is scheduled.
///
/// # Safety
/// `crowd` a live crowd handle; `text` a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_apply_events(
    crowd: *mut PrimoCrowd,
    text: *const c_char,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, text) = unsafe { (handle_mut(crowd, "crowd")?, str_arg(text, "text")?) };
        c.crowd.apply_events(text)?;
        Ok(())
    })
}

/// Command character `i` to the behaviour `name` (`gait`, or a gesture or move of its
/// character set): the arbitration switches when the command has held long enough.
///
/// # Safety
/// `crowd` a live crowd handle; `name` a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_command(
    crowd: *mut PrimoCrowd,
    i: usize,
    name: *const c_char,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, name) = unsafe { (character(crowd, i)?, str_arg(name, "name")?) };
        Ok(c.crowd.command(i, name)?)
    })
}

/// How many behaviours the crowd's characters can be commanded to or play (the gestures
/// and moves of its character sets; `gait` is always there besides them).
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_behaviour_count(crowd: *const PrimoCrowd) -> usize {
    // SAFETY: per the function's contract.
    guard_value(0, || {
        unsafe { crowd.as_ref() }.map(|c| c.crowd.overlay_names().len())
    })
}

/// Behaviour `k`'s name (for `primo_crowd_command` and `play` event lines), copied into
/// `buf` (`len` bytes, NUL terminated, cut to fit); `*needed` (when not null) gets the bytes
/// the whole name needs with its NUL.
///
/// # Safety
/// `crowd` a live crowd handle; `buf` null or `len` writable bytes; `needed` null or
/// writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_behaviour_name(
    crowd: *const PrimoCrowd,
    k: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle(crowd, "crowd") }?;
        let names = c.crowd.overlay_names();
        let name = names.get(k).ok_or_else(|| {
            invalid(format!(
                "behaviour {k} is out of range: the crowd has {}",
                names.len()
            ))
        })?;
        // SAFETY: per the function's contract.
        unsafe { crate::error::write_name(name, buf, len, needed) };
        Ok(())
    })
}

/// The Kuramoto dispersion of the group's phases (0: in step; NaN for a null crowd).
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_dispersion(crowd: *const PrimoCrowd) -> f64 {
    // SAFETY: per the function's contract.
    guard_value(f64::NAN, || {
        unsafe { crowd.as_ref() }.map(|c| c.crowd.dispersion())
    })
}

/// The contraction analysis of the crowd's network as it runs now into `*out`.
///
/// # Safety
/// `crowd` a live crowd handle; `out` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_stability(
    crowd: *const PrimoCrowd,
    out: *mut PrimoStability,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle(crowd, "crowd") }?;
        let r = c.crowd.stability()?;
        let gain = r.with_k.as_ref();
        let s = PrimoStability {
            members: r.n,
            mu: r.mu,
            lambda2: r.spectrum.lambda2,
            lambda_max: r.spectrum.lambda_max,
            k_min: r.k_min,
            k: c.crowd.network().k(),
            contracting: i32::from(gain.is_some_and(|g| g.contracting)),
            rate_bound_per_sec: gain.map_or(f64::NAN, |g| g.rate_bound_per_sec),
        };
        // SAFETY: per the function's contract.
        unsafe { write_out(out, "out", s) }
    })
}
