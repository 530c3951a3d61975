//! Characters joining and leaving a running crowd, and their handles.

use crate::crowd::{PrimoCrowd, finite};
use crate::error::{
    PrimoStatus, Result, guard, guard_value, handle, handle_mut, invalid, slice_arg, slice_out,
    str_arg, write_out,
};
use primo_runtime::{CharacterId, NewCharacter, StyleMix};
use std::ffi::c_char;

/// A character to add (`primo_character_desc_default` fills the defaults).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PrimoCharacterDesc {
    /// Which of the crowd's models it plays: an index into the models given to
    /// `primo_crowd_new`.
    pub model: u32,
    /// Where it stands, metres on the ground.
    pub x_m: f64,
    /// Where it stands, metres on the ground.
    pub z_m: f64,
    /// Its heading, radians about +Y (0 faces +Z).
    pub heading_rad: f64,
    /// Its oscillator's phase, radians; NaN: drawn from the crowd's seed and its handle.
    pub phase_rad: f64,
    /// Multiplier of its model's eigenfrequency (1: the model's own).
    pub omega_scale: f64,
    /// Its style mix (`run`, `walk=0.5,run=0.5`: its model's style names); null for the
    /// model's first style.
    pub style: *const c_char,
    /// A behaviour to command at once (`gait` or a gesture's or move's name); null for none.
    pub behaviour: *const c_char,
}

/// Fill `*out` with the defaults: model 0 at the origin facing +Z, a seeded phase, the
/// model's own frequency and first style, no behaviour.
///
/// # Safety
/// `out` must be writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_character_desc_default(out: *mut PrimoCharacterDesc) -> PrimoStatus {
    guard(|| {
        let d = PrimoCharacterDesc {
            model: 0,
            x_m: 0.0,
            z_m: 0.0,
            heading_rad: 0.0,
            phase_rad: f64::NAN,
            omega_scale: 1.0,
            style: std::ptr::null(),
            behaviour: std::ptr::null(),
        };
        // SAFETY: per the function's contract.
        unsafe { write_out(out, "out", d) }
    })
}

/// The runtime's form of `d`, its fields named `{name}.x_m` and so on in errors.
///
/// # Safety
/// `d`'s strings are null or NUL-terminated.
unsafe fn new_character(
    c: &PrimoCrowd,
    d: &PrimoCharacterDesc,
    name: &str,
) -> Result<NewCharacter> {
    let model = d.model as usize;
    if model >= c.crowd.model_count() {
        return Err(invalid(format!(
            "{name}.model is {model}: the crowd has {} models",
            c.crowd.model_count()
        )));
    }
    let u = c.metres_per_unit;
    let field = |f: &str| format!("{name}.{f}");
    let mut n = NewCharacter::new(
        model,
        [
            finite(&field("x_m"), d.x_m)? / u,
            finite(&field("z_m"), d.z_m)? / u,
        ],
        finite(&field("heading_rad"), d.heading_rad)?,
    );
    n.phase_rad = if d.phase_rad.is_nan() {
        None
    } else {
        Some(finite(&field("phase_rad"), d.phase_rad)?)
    };
    n.omega_scale = finite(&field("omega_scale"), d.omega_scale)?;
    if !d.style.is_null() {
        // SAFETY: per the function's contract.
        let text = unsafe { str_arg(d.style, &field("style")) }?;
        let names = match c.crowd.model(model) {
            Some(m) => m.style_names().to_vec(),
            None => Vec::new(),
        };
        n.style = Some(
            StyleMix::parse(text, &names)
                .map_err(|e| invalid(format!("{}: {e}", field("style"))))?,
        );
    }
    if !d.behaviour.is_null() {
        // SAFETY: per the function's contract.
        n.behaviour = Some(unsafe { str_arg(d.behaviour, &field("behaviour")) }?.to_string());
    }
    Ok(n)
}

/// Add every character of `all` through the runtime's one all-or-none path; a refusal names
/// `names(k)` for the character refused.
fn add_all(
    c: &mut PrimoCrowd,
    all: &[NewCharacter],
    names: &dyn Fn(usize) -> String,
) -> Result<Vec<u64>> {
    primo_runtime::navigation::add_characters(&mut c.crowd, c.nav.as_mut(), all)
        .map(|ids| ids.into_iter().map(|id| id.0).collect())
        .map_err(|(k, e)| invalid(format!("{}: {e}", names(k))))
}

/// Add a character to the group between steps; its handle goes to `*out_id`. It joins the
/// coupling graph (all-to-all: coupled to everyone; chain: after the last member; ring:
/// between the last and the first; star: a leaf of the centre; edge list: no edges) before
/// the leader, which stays last. Under navigation it walks on until given a goal or path.
/// Errors name the field (`desc.model`, `desc.x_m`, `desc.style`, ...); then nothing
/// changed.
///
/// # Safety
/// `crowd` a live crowd handle; `desc` a readable `PrimoCharacterDesc` whose strings are
/// null or NUL-terminated; `out_id` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_add_character(
    crowd: *mut PrimoCrowd,
    desc: *const PrimoCharacterDesc,
    out_id: *mut u64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (c, d) = unsafe { (handle_mut(crowd, "crowd")?, handle(desc, "desc")?) };
        if out_id.is_null() {
            return Err(invalid("out_id is null"));
        }
        // SAFETY: per the function's contract.
        let n = unsafe { new_character(c, d, "desc") }?;
        let ids = add_all(c, &[n], &|_| "desc".to_string())?;
        // SAFETY: checked non-null above; writable per the function's contract.
        unsafe { write_out(out_id, "out_id", ids[0]) }
    })
}

/// Add `n` characters at once (`descs[0..n]`, as `primo_crowd_add_character` each), their
/// handles into `out_ids[0..n]` in order: all or none (a refusal names `descs[k]` and its
/// field; then nothing changed). Under navigation the navigation is brought up to date once
/// for all of them, which is what makes a wave of spawns cheaper than one call each.
///
/// # Safety
/// `crowd` a live crowd handle; `descs` `n` readable descriptions whose strings are null or
/// NUL-terminated; `out_ids` `n` writable handles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_add_characters(
    crowd: *mut PrimoCrowd,
    descs: *const PrimoCharacterDesc,
    n: usize,
    out_ids: *mut u64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle_mut(crowd, "crowd") }?;
        // SAFETY: per the function's contract.
        let ds = unsafe { slice_arg(descs, n, "descs") }?;
        // SAFETY: per the function's contract.
        let out = unsafe { slice_out(out_ids, n, "out_ids") }?;
        let all = ds
            .iter()
            .enumerate()
            // SAFETY: per the function's contract.
            .map(|(k, d)| unsafe { new_character(c, d, &format!("descs[{k}]")) })
            .collect::<Result<Vec<_>>>()?;
        let ids = add_all(c, &all, &|k| format!("descs[{k}]"))?;
        out.copy_from_slice(&ids);
        Ok(())
    })
}

/// Remove the character with handle `id` between steps. Its neighbours in a chain or ring
/// are joined; a star's centre is replaced by the next member; the leader may leave; the
/// group's last member may not (free the crowd). Refuses a handle no longer in the crowd.
///
/// # Safety
/// `crowd` must be a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_remove_character(
    crowd: *mut PrimoCrowd,
    id: u64,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle_mut(crowd, "crowd") }?;
        c.crowd.remove_character(CharacterId(id))?;
        if let Some(nav) = c.nav.as_mut() {
            nav.sync(&c.crowd)?;
        }
        Ok(())
    })
}

/// The index now (its place in every output) of the character with handle `id`, into
/// `*out_index`; refused once it left.
///
/// # Safety
/// `crowd` a live crowd handle; `out_index` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_character_index(
    crowd: *const PrimoCrowd,
    id: u64,
    out_index: *mut usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let c = unsafe { handle(crowd, "crowd") }?;
        let i = c.crowd.index_of(CharacterId(id)).ok_or_else(|| {
            invalid(format!(
                "handle {id} is not in the crowd (it left, or never joined)"
            ))
        })?;
        // SAFETY: per the function's contract.
        unsafe { write_out(out_index, "out_index", i) }
    })
}

/// The handle of character `i` (`UINT64_MAX` for a null crowd or `i` out of range).
///
/// # Safety
/// `crowd` must be null or a live crowd handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_crowd_character_id(crowd: *const PrimoCrowd, i: usize) -> u64 {
    guard_value(u64::MAX, || {
        // SAFETY: per the function's contract.
        let c = unsafe { crowd.as_ref() }?;
        (i < c.crowd.len()).then(|| c.crowd.character_id(i).0)
    })
}
