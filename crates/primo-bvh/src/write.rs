//! The BVH writer: LF line endings, tab indentation, every joint's own channel order.

use crate::error::BvhError;
use crate::skeleton::{Bvh, Skeleton};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Options for [`write_string`] and [`write_file`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// Decimals written for every value (6 by default, which round-trips within 5e-7).
    pub decimals: usize,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { decimals: 6 }
    }
}

/// The BVH text of a clip.
pub fn write_string(bvh: &Bvh, options: WriteOptions) -> String {
    let d = options.decimals;
    let mut out =
        String::with_capacity(64 * bvh.skeleton.joints.len() + bvh.motion.values.len() * (d + 5));
    out.push_str("HIERARCHY\n");
    let sk = &bvh.skeleton;
    for (i, j) in sk.joints.iter().enumerate() {
        if j.parent.is_none() {
            write_joint(sk, i, 0, d, &mut out);
        }
    }
    out.push_str("MOTION\n");
    let _ = writeln!(out, "Frames: {}", bvh.frames());
    let _ = writeln!(
        out,
        "Frame Time: {}",
        format_frame_time(bvh.motion.frame_time_secs)
    );
    for f in 0..bvh.frames() {
        let row = bvh.motion.row(f);
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                out.push(' ');
            }
            push_number(&mut out, *v, d);
        }
        out.push('\n');
    }
    out
}

fn format_frame_time(t: f64) -> String {
    // Shortest text that parses back to the same f64 (never exponent form: three.js and
    // Blender read plain decimals), so the frame rate survives exactly.
    let s = format!("{t}");
    if s.contains('.') { s } else { format!("{s}.0") }
}

fn push_number(out: &mut String, v: f64, decimals: usize) {
    // Avoid "-0.000000": it parses fine but is noise.
    let v = if v == 0.0 { 0.0 } else { v };
    let start = out.len();
    let _ = write!(out, "{v:.decimals$}");
    if out[start..].starts_with('-') && out[start + 1..].bytes().all(|b| b == b'0' || b == b'.') {
        out.remove(start);
    }
}

fn write_joint(sk: &Skeleton, index: usize, depth: usize, d: usize, out: &mut String) {
    let j = &sk.joints[index];
    let indent = "\t".repeat(depth);
    let kw = if j.parent.is_none() { "ROOT" } else { "JOINT" };
    let _ = writeln!(out, "{indent}{kw} {}", j.name);
    let _ = writeln!(out, "{indent}{{");
    let _ = write!(out, "{indent}\tOFFSET ");
    push_vec(out, &j.offset, d);
    out.push('\n');
    if !j.channels.is_empty() || j.parent.is_none() {
        let _ = write!(out, "{indent}\tCHANNELS {}", j.channels.len());
        for c in &j.channels {
            let _ = write!(out, " {}", c.name());
        }
        out.push('\n');
    }
    for child in sk.children(index) {
        write_joint(sk, child, depth + 1, d, out);
    }
    for e in &j.end_sites {
        let _ = writeln!(out, "{indent}\tEnd Site");
        let _ = writeln!(out, "{indent}\t{{");
        let _ = write!(out, "{indent}\t\tOFFSET ");
        push_vec(out, e, d);
        out.push('\n');
        let _ = writeln!(out, "{indent}\t}}");
    }
    let _ = writeln!(out, "{indent}}}");
}

fn push_vec(out: &mut String, v: &nalgebra::Vector3<f64>, d: usize) {
    push_number(out, v.x, d);
    out.push(' ');
    push_number(out, v.y, d);
    out.push(' ');
    push_number(out, v.z, d);
}

/// Write a clip atomically: the text goes to a temporary file beside `path`, which is then
/// renamed over it, so a failed write never leaves a half-written file.
pub fn write_file(
    bvh: &Bvh,
    path: impl AsRef<Path>,
    options: WriteOptions,
) -> Result<(), BvhError> {
    write_atomic(path.as_ref(), write_string(bvh, options).as_bytes())
}

/// Write bytes to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), BvhError> {
    let io = |source| BvhError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    let tmp = dir.join(format!(".{file_name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_tidy() {
        let mut s = String::new();
        push_number(&mut s, -0.0000001, 6);
        assert_eq!(s, "0.000000");
        s.clear();
        push_number(&mut s, -1.25, 3);
        assert_eq!(s, "-1.250");
        assert_eq!(format_frame_time(0.0083333), "0.0083333");
        assert_eq!(format_frame_time(0.5), "0.5");
        assert_eq!(format_frame_time(1.0), "1.0");
        // Found by fuzzing: a tiny frame time must not be written as 0.
        let tiny = 2.4e-16;
        assert_eq!(format_frame_time(tiny).parse::<f64>().unwrap(), tiny);
    }
}
