//! Models: loaded from a path or from bytes (a model file or a character set), and what an
//! engine binds its skeleton with (joint names, parents, bind transforms, the pelvis).

use crate::error::{
    PrimoStatus, Result, guard, guard_value, handle, invalid, slice_arg, slice_out, str_arg,
    write_out,
};
use primo_runtime::bind::write_transform;
use primo_runtime::{CharacterModel, ModelFile, TRANSFORM_FLOATS};
use std::ffi::c_char;
use std::sync::Arc;

/// A loaded model: the gait its characters walk and, from a character set, the gestures
/// and moves they can play. Opaque; free with `primo_model_free`.
pub struct PrimoModel {
    pub(crate) model: Arc<CharacterModel>,
    pub(crate) overlays: Vec<(String, ModelFile)>,
}

impl PrimoModel {
    fn from_document(doc: primo_model::Document) -> Result<PrimoModel> {
        let loaded = primo_runtime::build::load_document(doc)?;
        Ok(PrimoModel {
            model: Arc::new(loaded.model),
            overlays: loaded.overlays,
        })
    }

    pub(crate) fn metres_per_unit(&self) -> f64 {
        self.model.unit().metres_per_unit()
    }

    fn joint(&self, joint: usize) -> Result<&primo_bvh::Joint> {
        let joints = &self.model.bind_skeleton().joints;
        joints.get(joint).ok_or_else(|| {
            invalid(format!(
                "joint {joint} is out of range: the model has {} joints",
                joints.len()
            ))
        })
    }
}

fn boxed(out: *mut *mut PrimoModel, model: PrimoModel) -> Result<()> {
    let p = Box::into_raw(Box::new(model));
    // SAFETY: `out` was checked writable by the caller's contract; on failure the box is
    // reclaimed.
    if let Err(e) = unsafe { write_out(out, "out", p) } {
        // SAFETY: `p` came from `Box::into_raw` just above and was not handed out.
        drop(unsafe { Box::from_raw(p) });
        return Err(e);
    }
    Ok(())
}

/// Load a model file or a character set (`.primo.json`) from `path` into `*out`. Errors
/// name the file (`PRIMO_STATUS_IO` when it cannot be read, `PRIMO_STATUS_MODEL` when it is
/// malformed or of a format version this library does not read, naming both versions).
///
/// # Safety
/// `path` must be a NUL-terminated string; `out` a writable pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_load(
    path: *const c_char,
    out: *mut *mut PrimoModel,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let path = unsafe { str_arg(path, "path") }?;
        let doc = primo_model::Document::read(path)
            .map_err(|e| e.with_path(std::path::Path::new(path)))?;
        boxed(out, PrimoModel::from_document(doc)?)
    })
}

/// Load a model file or a character set from the `len` bytes at `bytes` (its JSON text, as
/// an engine's asset system hands it over) into `*out`.
///
/// # Safety
/// `bytes` must point to `len` readable bytes; `out` a writable pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_load_bytes(
    bytes: *const u8,
    len: usize,
    out: *mut *mut PrimoModel,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let bytes = unsafe { slice_arg(bytes, len, "bytes") }?;
        let text =
            std::str::from_utf8(bytes).map_err(|e| invalid(format!("bytes are not UTF-8: {e}")))?;
        boxed(
            out,
            PrimoModel::from_document(primo_model::Document::from_json(text)?)?,
        )
    })
}

/// Free a model (null is ignored). Crowds made from it keep what they need.
///
/// # Safety
/// `model` must be null or a handle from `primo_model_load*` not yet freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_free(model: *mut PrimoModel) {
    if !model.is_null() {
        // SAFETY: a handle from `boxed`, freed once.
        drop(unsafe { Box::from_raw(model) });
    }
}

/// Joints of the model's bind skeleton (0 for a null model).
///
/// # Safety
/// `model` must be null or a live model handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_joint_count(model: *const PrimoModel) -> usize {
    // SAFETY: per the function's contract.
    guard_value(0, || {
        unsafe { model.as_ref() }.map(|m| m.model.bind_skeleton().joints.len())
    })
}

/// The bind skeleton's pelvis joint (the joint the root motion moves), or `SIZE_MAX` for a
/// null model. The root joint is always 0.
///
/// # Safety
/// `model` must be null or a live model handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_pelvis_joint(model: *const PrimoModel) -> usize {
    // SAFETY: per the function's contract.
    guard_value(usize::MAX, || {
        unsafe { model.as_ref() }.map(|m| m.model.pelvis_joint())
    })
}

/// Metres per model unit (0.01 for a model of centimetres), or 0 for a null model. Every
/// length the API takes or gives is in metres already.
///
/// # Safety
/// `model` must be null or a live model handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_metres_per_unit(model: *const PrimoModel) -> f64 {
    // SAFETY: per the function's contract.
    guard_value(0.0, || {
        unsafe { model.as_ref() }.map(PrimoModel::metres_per_unit)
    })
}

/// Joint `joint`'s name, copied into `buf` (`len` bytes, NUL terminated, cut to fit);
/// `*needed` (when not null) gets the bytes the whole name needs with its NUL.
///
/// # Safety
/// `model` a live model handle; `buf` null or `len` writable bytes; `needed` null or
/// writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_joint_name(
    model: *const PrimoModel,
    joint: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let m = unsafe { handle(model, "model") }?;
        let name = &m.joint(joint)?.name;
        // SAFETY: per the function's contract.
        unsafe { crate::error::write_name(name, buf, len, needed) };
        Ok(())
    })
}

/// The index of the joint named `name` into `*joint`; `PRIMO_STATUS_INVALID_ARGUMENT` when
/// the model has no such joint.
///
/// # Safety
/// `model` a live model handle; `name` a NUL-terminated string; `joint` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_find_joint(
    model: *const PrimoModel,
    name: *const c_char,
    joint: *mut usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let (m, name) = unsafe { (handle(model, "model")?, str_arg(name, "name")?) };
        let joints = &m.model.bind_skeleton().joints;
        let index = joints
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| invalid(format!("the model has no joint named `{name}`")))?;
        // SAFETY: per the function's contract.
        unsafe { write_out(joint, "joint", index) }
    })
}

/// Every joint's parent into `out` (`len` must be the joint count): -1 for the root.
///
/// # Safety
/// `model` a live model handle; `out` `len` writable elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_joint_parents(
    model: *const PrimoModel,
    out: *mut i32,
    len: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let m = unsafe { handle(model, "model") }?;
        let joints = &m.model.bind_skeleton().joints;
        check_len(len, joints.len(), "joints", 1)?;
        // SAFETY: per the function's contract.
        let out = unsafe { slice_out(out, len, "out") }?;
        for (o, j) in out.iter_mut().zip(joints) {
            *o = j.parent.map_or(-1, |p| p as i32);
        }
        Ok(())
    })
}

/// Every joint's bind local transform into `out` (7 floats per joint: translation in
/// metres, then the quaternion `x y z w`, which is the identity: BVH's rest pose).
///
/// # Safety
/// `model` a live model handle; `out` `len` writable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_bind_transforms(
    model: *const PrimoModel,
    out: *mut f32,
    len: usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let m = unsafe { handle(model, "model") }?;
        let joints = &m.model.bind_skeleton().joints;
        check_len(len, joints.len(), "joints", TRANSFORM_FLOATS)?;
        // SAFETY: per the function's contract.
        let out = unsafe { slice_out(out, len, "out") }?;
        for (o, j) in out.chunks_exact_mut(TRANSFORM_FLOATS).zip(joints) {
            let iso = nalgebra::Isometry3::translation(j.offset.x, j.offset.y, j.offset.z);
            write_transform(&iso, m.metres_per_unit(), o);
        }
        Ok(())
    })
}

/// The model's style names (a gait trained on several clips: `walk`, `run`, ...): how many.
///
/// # Safety
/// `model` must be null or a live model handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_style_count(model: *const PrimoModel) -> usize {
    // SAFETY: per the function's contract.
    guard_value(0, || {
        unsafe { model.as_ref() }.map(|m| m.model.style_names().len())
    })
}

/// Style `style`'s name, copied as `primo_model_joint_name` copies.
///
/// # Safety
/// As `primo_model_joint_name`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_model_style_name(
    model: *const PrimoModel,
    style: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PrimoStatus {
    guard(|| {
        // SAFETY: per the function's contract.
        let m = unsafe { handle(model, "model") }?;
        let names = m.model.style_names();
        let name = names.get(style).ok_or_else(|| {
            invalid(format!(
                "style {style} is out of range: the model has {}",
                names.len()
            ))
        })?;
        // SAFETY: per the function's contract.
        unsafe { crate::error::write_name(name, buf, len, needed) };
        Ok(())
    })
}

/// Refuse a buffer of `len` elements where `units` units of `per` elements are needed.
pub(crate) fn check_len(len: usize, units: usize, what: &str, per: usize) -> Result<()> {
    if len != units * per {
        return Err(invalid(format!(
            "out holds {len} elements; {units} {what} need {} ({per} each)",
            units * per
        )));
    }
    Ok(())
}
