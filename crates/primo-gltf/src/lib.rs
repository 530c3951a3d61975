//! # primo-gltf
//!
//! Writes animated skeletons as glTF 2.0: per character a node hierarchy (one node per joint
//! and per End Site, so importers such as Blender and Godot see bones, not empties), a skin
//! that lists every one of those nodes with inverse bind matrices of the rest pose, and one
//! animation holding every character's rotations (XYZW unit quaternions) and translations
//! (for joints with position channels), with strictly increasing float times in seconds.
//! Each character also gets a body: a skinned mesh of capsules along its bones
//! ([`body::capsules`], the same capsules the viewer of `primo demo` draws), every capsule
//! bound rigidly to one joint, so that any glTF viewer shows a person moving.
//! Lengths are metres and +Y is up; convert Z-up clips before exporting.
#![warn(missing_docs)]

pub mod body;

use nalgebra::Vector3;
use primo_bvh::{Bvh, parent_from_joint};
use serde_json::{Value, json};

/// Errors of the exporter.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// Nothing to export, or inconsistent input.
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

/// One character to export.
pub struct Character<'a> {
    /// Node name prefix.
    pub name: String,
    /// The clip (skeleton and motion, Y-up).
    pub bvh: &'a Bvh,
    /// Metres per unit of the clip's lengths.
    pub metres_per_unit: f64,
}

/// Vertices around each capsule of a body mesh, and latitude steps per hemisphere.
pub const BODY_SEGMENTS: usize = 10;
/// Latitude steps per hemisphere of each capsule.
pub const BODY_RINGS: usize = 4;

/// Base colours of the bodies, by character (sRGB-ish linear factors).
const PALETTE: [[f64; 3]; 6] = [
    [0.80, 0.36, 0.20],
    [0.20, 0.45, 0.75],
    [0.30, 0.62, 0.30],
    [0.75, 0.60, 0.15],
    [0.55, 0.30, 0.65],
    [0.20, 0.60, 0.62],
];

#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    accessors: Vec<Value>,
    views: Vec<Value>,
}

impl Builder {
    /// Append an accessor; `what` names the data in the error for a non-finite value (glTF
    /// holds finite floats only).
    fn push(
        &mut self,
        what: &dyn Fn() -> String,
        data: &[f32],
        kind: &str,
        count: usize,
        minmax: Option<(Vec<f32>, Vec<f32>)>,
    ) -> Result<usize, GltfError> {
        if let Some(at) = data.iter().position(|v| !v.is_finite()) {
            return Err(GltfError::InvalidInput(format!(
                "{} has a value that is not a finite 32-bit float ({} at element {at}): glTF cannot hold it",
                what(),
                data[at]
            )));
        }
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        for v in data {
            self.bin.extend_from_slice(&v.to_le_bytes());
        }
        self.views
            .push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4 }));
        let mut acc = json!({
            "bufferView": self.views.len() - 1,
            "componentType": 5126,
            "count": count,
            "type": kind,
        });
        if let Some((min, max)) = minmax {
            acc["min"] = json!(min);
            acc["max"] = json!(max);
        }
        self.accessors.push(acc);
        Ok(self.accessors.len() - 1)
    }

    /// Append an accessor of unsigned integers (`u16` when `wide` is false) for a buffer view
    /// with `target` (34962 vertex attributes, 34963 indices).
    fn push_uint(
        &mut self,
        data: &[u32],
        wide: bool,
        kind: &str,
        count: usize,
        target: u32,
    ) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        for &v in data {
            if wide {
                self.bin.extend_from_slice(&v.to_le_bytes());
            } else {
                self.bin.extend_from_slice(&(v as u16).to_le_bytes());
            }
        }
        let bytes = self.bin.len() - offset;
        self.views.push(
            json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes, "target": target }),
        );
        self.accessors.push(json!({
            "bufferView": self.views.len() - 1,
            "componentType": if wide { 5125 } else { 5123 },
            "count": count,
            "type": kind,
        }));
        self.accessors.len() - 1
    }

    /// Mark the buffer view of accessor `acc` as vertex data.
    fn vertex_target(&mut self, acc: usize) {
        if let Some(view) = self.accessors[acc]["bufferView"].as_u64() {
            self.views[view as usize]["target"] = json!(34962);
        }
    }
}

/// The skinned body mesh of one character: capsules along its bones in the bind pose (every
/// rotation zero, joints at `rest` metres), each bound with weight 1 to its joint (skin joint
/// indices are joint indices: the skin lists the joints first).
fn body_mesh(
    b: &mut Builder,
    ch: &Character,
    rest: &[Vector3<f64>],
    material: usize,
) -> Result<Option<Value>, GltfError> {
    let sk = &ch.bvh.skeleton;
    let caps = body::capsules(sk, ch.metres_per_unit);
    // JOINTS_0 holds unsigned shorts at most.
    if caps.is_empty() || sk.joints.len() > usize::from(u16::MAX) {
        return Ok(None);
    }
    let lifts = body::sole_lifts(ch.bvh, &caps, ch.metres_per_unit);
    let t = body::capsule_template(BODY_SEGMENTS, BODY_RINGS);
    let nv = caps.len() * t.directions.len();
    let (mut pos, mut nrm) = (Vec::with_capacity(3 * nv), Vec::with_capacity(3 * nv));
    let (mut joints, mut weights) = (Vec::with_capacity(4 * nv), Vec::with_capacity(4 * nv));
    let mut indices = Vec::with_capacity(3 * caps.len() * t.triangles.len());
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for (c, lift) in caps.iter().zip(&lifts) {
        let (ends, [e1, u, e2]) = body::frame(c, rest);
        let first = (pos.len() / 3) as u32;
        for (d, &e) in t.directions.iter().zip(&t.ends) {
            let n = e1 * d[0] + u * d[1] + e2 * d[2];
            // The bind pose has every rotation zero, so the lift (in the joint's frame) is
            // added as it is.
            let p = ends[e as usize] + n * c.radius_m + lift;
            for k in 0..3 {
                let v = p[k] as f32;
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
                pos.push(v);
            }
            let n = n.normalize();
            nrm.extend_from_slice(&[n.x as f32, n.y as f32, n.z as f32]);
            joints.extend_from_slice(&[c.joint as u32, 0, 0, 0]);
            weights.extend_from_slice(&[1.0f32, 0.0, 0.0, 0.0]);
        }
        for tri in &t.triangles {
            indices.extend(tri.iter().map(|i| first + i));
        }
    }
    let pa = b.push(
        &|| format!("{}: the body's vertices", ch.name),
        &pos,
        "VEC3",
        nv,
        Some((lo.to_vec(), hi.to_vec())),
    )?;
    b.vertex_target(pa);
    let na = b.push(
        &|| format!("{}: the body's normals", ch.name),
        &nrm,
        "VEC3",
        nv,
        None,
    )?;
    b.vertex_target(na);
    let wa = b.push(
        &|| format!("{}: the body's weights", ch.name),
        &weights,
        "VEC4",
        nv,
        None,
    )?;
    b.vertex_target(wa);
    let ja = b.push_uint(&joints, false, "VEC4", nv, 34962);
    let ia = b.push_uint(&indices, nv > 65535, "SCALAR", indices.len(), 34963);
    Ok(Some(json!({
        "name": format!("{}-body", ch.name),
        "primitives": [{
            "attributes": { "POSITION": pa, "NORMAL": na, "JOINTS_0": ja, "WEIGHTS_0": wa },
            "indices": ia,
            "material": material,
        }],
    })))
}

/// The glTF document (JSON) and its binary buffer.
pub struct Document {
    /// The glTF JSON without the buffer's `uri`.
    pub json: Value,
    /// The binary buffer.
    pub bin: Vec<u8>,
}

/// Build the document for some characters.
pub fn build(characters: &[Character]) -> Result<Document, GltfError> {
    if characters.is_empty() {
        return Err(GltfError::InvalidInput("no characters to export".into()));
    }
    let mut b = Builder::default();
    let mut nodes: Vec<Value> = Vec::new();
    let mut skins = Vec::new();
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut scene_roots = Vec::new();
    let mut meshes = Vec::new();
    let mut materials = Vec::new();
    for (ci, ch) in characters.iter().enumerate() {
        let bvh = ch.bvh;
        let sk = &bvh.skeleton;
        let frames = bvh.frames();
        if frames == 0 {
            return Err(GltfError::InvalidInput(format!(
                "{} has no frames",
                ch.name
            )));
        }
        if !bvh.frame_time_secs().is_finite() || bvh.frame_time_secs() <= 0.0 {
            return Err(GltfError::InvalidInput(format!(
                "{}: frame time must be > 0",
                ch.name
            )));
        }
        let s = ch.metres_per_unit;
        if !(s.is_finite() && s > 0.0) {
            return Err(GltfError::InvalidInput(format!(
                "{}: metres per unit must be finite and > 0, got {s}",
                ch.name
            )));
        }
        // Node translations and rotations go into the JSON as numbers: finite as f32.
        let f32_finite = |v: &[f64]| v.iter().all(|x| (*x as f32).is_finite());
        let char_node = nodes.len();
        nodes.push(json!({ "name": ch.name, "children": [] }));
        scene_roots.push(char_node);
        // Joint nodes, then End Site nodes.
        let first = nodes.len();
        let mut rest_world: Vec<Vector3<f64>> = Vec::new();
        let mut joint_nodes = Vec::new();
        for (i, j) in sk.joints.iter().enumerate() {
            let row0 = bvh.motion.row(0);
            let local = parent_from_joint(j, row0);
            let t = local.translation.vector * s;
            let q = local.rotation;
            if !f32_finite(&[t.x, t.y, t.z, q.i, q.j, q.k, q.w]) {
                return Err(GltfError::InvalidInput(format!(
                    "{}: joint {}'s rest pose is not finite as a 32-bit float: glTF cannot hold it",
                    ch.name, j.name
                )));
            }
            nodes.push(json!({
                "name": format!("{}-{}", ch.name, j.name),
                "translation": [t.x, t.y, t.z],
                "rotation": [q.i, q.j, q.k, q.w],
                "children": [],
            }));
            let world = match j.parent {
                Some(p) => rest_world[p] + j.offset * s,
                None => j.offset * s,
            };
            rest_world.push(world);
            joint_nodes.push(first + i);
        }
        let mut end_nodes = Vec::new();
        for (i, j) in sk.joints.iter().enumerate() {
            for (e, off) in j.end_sites.iter().enumerate() {
                let idx = nodes.len();
                let t = off * s;
                if !f32_finite(&[t.x, t.y, t.z]) {
                    return Err(GltfError::InvalidInput(format!(
                        "{}: an End Site of joint {} is not finite as a 32-bit float",
                        ch.name, j.name
                    )));
                }
                nodes.push(json!({ "name": format!("{}-{}_end{}", ch.name, j.name, e), "translation": [t.x, t.y, t.z] }));
                end_nodes.push((idx, i, rest_world[i] + off * s));
            }
        }
        // Children.
        for (i, j) in sk.joints.iter().enumerate() {
            let me = first + i;
            match j.parent {
                Some(p) => push_child(&mut nodes[first + p], me),
                None => push_child(&mut nodes[char_node], me),
            }
        }
        for &(idx, parent, _) in &end_nodes {
            push_child(&mut nodes[first + parent], idx);
        }
        // Skin: every joint and End Site, inverse bind = translation(-rest world position).
        let mut skin_joints: Vec<usize> = joint_nodes.clone();
        let mut positions: Vec<Vector3<f64>> = rest_world.clone();
        for &(idx, _, w) in &end_nodes {
            skin_joints.push(idx);
            positions.push(w);
        }
        let mut ibm = Vec::with_capacity(16 * positions.len());
        for p in &positions {
            ibm.extend_from_slice(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
            ibm.extend_from_slice(&[-p.x as f32, -p.y as f32, -p.z as f32, 1.0]);
        }
        let ibm_acc = b.push(
            &|| format!("{}: the inverse bind matrices", ch.name),
            &ibm,
            "MAT4",
            positions.len(),
            None,
        )?;
        let mut skin = json!({
            "name": format!("{}-skin", ch.name),
            "joints": skin_joints,
            "inverseBindMatrices": ibm_acc,
        });
        if sk.joints.iter().filter(|j| j.parent.is_none()).count() == 1 {
            skin["skeleton"] = json!(first);
        }
        skins.push(skin);
        // The body: a skinned mesh node at the scene's root (glTF ignores a skinned mesh
        // node's own transform).
        let colour = PALETTE[ci % PALETTE.len()];
        if let Some(mesh) = body_mesh(&mut b, ch, &positions, materials.len())? {
            materials.push(json!({
                "name": format!("{}-skin-colour", ch.name),
                "pbrMetallicRoughness": {
                    "baseColorFactor": [colour[0], colour[1], colour[2], 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.8,
                },
            }));
            meshes.push(mesh);
            scene_roots.push(nodes.len());
            nodes.push(json!({
                "name": format!("{}-body", ch.name),
                "mesh": meshes.len() - 1,
                "skin": skins.len() - 1,
            }));
        }
        // Animation.
        let dt = bvh.frame_time_secs();
        let times: Vec<f32> = (0..frames).map(|f| (f as f64 * dt) as f32).collect();
        for w in times.windows(2) {
            if w[1] <= w[0] {
                return Err(GltfError::InvalidInput(format!(
                    "{}: times are not strictly increasing in f32 ({} frames)",
                    ch.name, frames
                )));
            }
        }
        let last = *times.last().unwrap_or(&0.0);
        let input = b.push(
            &|| format!("{}: the frame times", ch.name),
            &times,
            "SCALAR",
            frames,
            Some((vec![0.0], vec![last])),
        )?;
        for (i, j) in sk.joints.iter().enumerate() {
            let mut rot = Vec::with_capacity(frames * 4);
            let mut pos = Vec::with_capacity(frames * 3);
            let mut prev: Option<nalgebra::UnitQuaternion<f64>> = None;
            for f in 0..frames {
                let local = parent_from_joint(j, bvh.motion.row(f));
                let mut q = local.rotation;
                // Keep consecutive quaternions in one hemisphere for smooth interpolation.
                if let Some(p) = prev
                    && p.coords.dot(&q.coords) < 0.0
                {
                    q = nalgebra::UnitQuaternion::new_unchecked(-q.into_inner());
                }
                prev = Some(q);
                rot.extend_from_slice(&[q.i as f32, q.j as f32, q.k as f32, q.w as f32]);
                let t = local.translation.vector * s;
                pos.extend_from_slice(&[t.x as f32, t.y as f32, t.z as f32]);
            }
            let out = b.push(
                &|| format!("{}: joint {}'s rotations", ch.name, j.name),
                &rot,
                "VEC4",
                frames,
                None,
            )?;
            samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": first + i, "path": "rotation" } }));
            if j.has_position_channels() {
                let out = b.push(
                    &|| format!("{}: joint {}'s translations", ch.name, j.name),
                    &pos,
                    "VEC3",
                    frames,
                    None,
                )?;
                samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
                channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": first + i, "path": "translation" } }));
            }
        }
    }
    // Drop empty children arrays (the schema wants at least one item).
    for n in &mut nodes {
        if n.get("children")
            .and_then(Value::as_array)
            .is_some_and(Vec::is_empty)
            && let Some(o) = n.as_object_mut()
        {
            o.remove("children");
        }
    }
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    let mut json = json!({
        "asset": { "version": "2.0", "generator": format!("primo {}", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": scene_roots }],
        "nodes": nodes,
        "skins": skins,
        "animations": [{ "name": "primo", "samplers": samplers, "channels": channels }],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{ "byteLength": b.bin.len() }],
    });
    if !meshes.is_empty() {
        json["meshes"] = json!(meshes);
        json["materials"] = json!(materials);
    }
    Ok(Document { json, bin: b.bin })
}

fn push_child(node: &mut Value, child: usize) {
    if let Some(c) = node.get_mut("children").and_then(Value::as_array_mut) {
        c.push(json!(child));
    }
}

impl Document {
    /// A `.gltf` text with the buffer embedded as a base64 data URI.
    pub fn to_gltf(&self) -> Vec<u8> {
        let mut json = self.json.clone();
        json["buffers"][0]["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            base64(&self.bin)
        ));
        let mut s = serde_json::to_string(&json).unwrap_or_default();
        s.push('\n');
        s.into_bytes()
    }

    /// A binary `.glb`.
    pub fn to_glb(&self) -> Vec<u8> {
        let mut js = serde_json::to_string(&self.json)
            .unwrap_or_default()
            .into_bytes();
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let total = 12 + 8 + js.len() + 8 + self.bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(js.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&js);
        out.extend_from_slice(&(self.bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&self.bin);
        out
    }
}

/// Standard base64 (RFC 4648, `+` and `/`, with `=` padding) of `data`: the embedded buffer
/// of a `.gltf`, and primo's one encoder (the demo viewer embeds its engine with it).
///
/// ```
/// assert_eq!(primo_gltf::base64(b"foobar"), "Zm9vYmFy");
/// assert_eq!(primo_gltf::base64(b"fo"), "Zm8=");
/// ```
pub fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        s.push(T[(n >> 18) as usize & 63] as char);
        s.push(T[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            T[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            T[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_known_values() {
        assert_eq!(super::base64(b""), "");
        assert_eq!(super::base64(b"f"), "Zg==");
        assert_eq!(super::base64(b"fo"), "Zm8=");
        assert_eq!(super::base64(b"foo"), "Zm9v");
        assert_eq!(super::base64(b"foobar"), "Zm9vYmFy");
    }

    /// Issue 20: `export` wrote `inf` and `null` into glTF. Values that do not fit a finite
    /// f32 are refused, naming the character and joint.
    #[test]
    fn non_finite_values_are_refused() {
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0 0 0 0\n1 2 3 10 20 30\n";
        let ok = primo_bvh::parse(text.as_bytes()).unwrap();
        fn c(bvh: &primo_bvh::Bvh) -> super::Character<'_> {
            super::Character {
                name: "walker".into(),
                bvh,
                metres_per_unit: 0.01,
            }
        }
        assert!(super::build(&[c(&ok)]).is_ok());
        for (frame, value) in [(1, 1e300), (1, f64::NAN), (0, 1e300)] {
            let mut bad = ok.clone();
            bad.motion.row_mut(frame)[0] = value;
            let e = super::build(&[c(&bad)]).err().unwrap().to_string();
            assert!(e.contains("walker") && e.contains("Hips"), "{e}");
        }
        let mut far = ok.clone();
        far.skeleton.joints[0].end_sites[0].x = 1e300;
        let e = super::build(&[c(&far)]).err().unwrap().to_string();
        assert!(
            e.contains("walker: an End Site of joint Hips is not finite"),
            "{e}"
        );
    }
}
