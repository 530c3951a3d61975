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

/// Why a joint name cannot be written so that the reader gets it back, if it cannot. The
/// reader takes the rest of the `ROOT`/`JOINT` line as the name, words joined by one space,
/// up to a `{`: so a name must be non-empty, hold no control characters (tabs, line breaks)
/// and no spaces but single ones between words, and no word may end in `{`.
pub fn joint_name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("is empty")
    } else if name.chars().any(|c| c.is_ascii_control()) {
        // ASCII only, as the reader: it keeps other characters (C1 controls included) as
        // they are, so they read back (found by fuzzing).
        Some("holds control characters (tabs, line breaks)")
    } else if name.starts_with(' ') || name.ends_with(' ') || name.contains("  ") {
        Some("has leading, trailing or double spaces")
    } else if name.split(' ').any(|w| w.ends_with('{')) {
        Some("has a word ending in `{`")
    } else {
        None
    }
}

/// Check that a skeleton can be written as BVH that [`crate::parse`] reads back: parents
/// precede children, names are unique tokens ([`joint_name_problem`]), a joint has at most six
/// distinct channels, nesting stays within [`crate::MAX_DEPTH`], offsets are finite.
pub fn check_writable(skeleton: &Skeleton) -> Result<(), BvhError> {
    let bad = |message: String| Err(BvhError::Unwritable(message));
    let mut depth = vec![0usize; skeleton.joints.len()];
    let mut names = std::collections::HashSet::with_capacity(skeleton.joints.len());
    for (i, j) in skeleton.joints.iter().enumerate() {
        if let Some(problem) = joint_name_problem(&j.name) {
            return bad(format!("joint {i}'s name {:?} {problem}", j.name));
        }
        if !names.insert(j.name.as_str()) {
            return bad(format!("joint name `{}` is used twice", j.name));
        }
        if let Some(p) = j.parent {
            if p >= i {
                return bad(format!(
                    "joint `{}`'s parent {p} does not precede it",
                    j.name
                ));
            }
            depth[i] = depth[p] + 1;
            if depth[i] >= crate::parse::MAX_DEPTH {
                return bad(format!(
                    "joint `{}` is nested {} levels deep; the reader takes at most {}",
                    j.name,
                    depth[i] + 1,
                    crate::parse::MAX_DEPTH
                ));
            }
        }
        if j.channels.len() > 6 {
            return bad(format!(
                "joint `{}` has {} channels; BVH allows at most 6",
                j.name,
                j.channels.len()
            ));
        }
        for (k, c) in j.channels.iter().enumerate() {
            if j.channels[..k].contains(c) {
                return bad(format!("joint `{}` lists channel {c} twice", j.name));
            }
        }
        let finite = |v: &nalgebra::Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&j.offset) || !j.end_sites.iter().all(finite) {
            return bad(format!("joint `{}` has a non-finite offset", j.name));
        }
    }
    Ok(())
}

/// The `MOTION` header's frame time: positive and finite.
fn check_frame_time(frame_time_secs: f64) -> Result<(), BvhError> {
    if frame_time_secs.is_finite() && frame_time_secs > 0.0 {
        Ok(())
    } else {
        Err(BvhError::Unwritable(format!(
            "Frame Time must be finite and > 0, got {frame_time_secs}"
        )))
    }
}

/// The BVH text up to and including the `Frame Time:` line, for `frames` rows to follow
/// (streamed writers put each row with [`push_row`] after it). Checks the skeleton first
/// ([`check_writable`]). Linear in the number of joints.
pub fn header_string(
    skeleton: &Skeleton,
    frames: usize,
    frame_time_secs: f64,
    options: WriteOptions,
) -> Result<String, BvhError> {
    check_writable(skeleton)?;
    check_frame_time(frame_time_secs)?;
    let d = options.decimals;
    let mut out = String::with_capacity(64 * skeleton.joints.len() + 64);
    out.push_str("HIERARCHY\n");
    let children = skeleton.child_lists();
    for (i, j) in skeleton.joints.iter().enumerate() {
        if j.parent.is_none() {
            write_joint(skeleton, &children, i, d, &mut out);
        }
    }
    out.push_str("MOTION\n");
    let _ = writeln!(out, "Frames: {frames}");
    let _ = writeln!(out, "Frame Time: {}", format_frame_time(frame_time_secs));
    Ok(out)
}

/// Append one motion row (values separated by a space, then a newline). A non-finite value
/// is refused ([`BvhError::NonFinite`], naming the frame and channel index): BVH holds
/// numbers only.
pub fn push_row(
    out: &mut String,
    frame: usize,
    row: &[f64],
    options: WriteOptions,
) -> Result<(), BvhError> {
    if let Some((k, v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(BvhError::NonFinite {
            frame,
            channel: k,
            value: *v,
        });
    }
    for (k, v) in row.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        push_number(out, *v, options.decimals);
    }
    out.push('\n');
    Ok(())
}

/// The BVH text of a clip. Refuses what the reader could not read back: see
/// [`check_writable`] and [`push_row`].
pub fn write_string(bvh: &Bvh, options: WriteOptions) -> Result<String, BvhError> {
    let d = options.decimals;
    let mut out = header_string(
        &bvh.skeleton,
        bvh.frames(),
        bvh.motion.frame_time_secs,
        options,
    )?;
    out.reserve(bvh.motion.values.len() * (d + 5));
    for f in 0..bvh.frames() {
        push_row(&mut out, f, bvh.motion.row(f), options)?;
    }
    Ok(out)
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

/// One joint and its subtree, iteratively (depth-first, children in file order).
fn write_joint(sk: &Skeleton, children: &[Vec<usize>], root: usize, d: usize, out: &mut String) {
    // (joint, depth, opened): a joint is visited twice, to open it and to close it.
    let mut stack = vec![(root, 0usize, false)];
    while let Some((index, depth, opened)) = stack.pop() {
        let j = &sk.joints[index];
        let indent = "\t".repeat(depth);
        if opened {
            for e in &j.end_sites {
                let _ = writeln!(out, "{indent}\tEnd Site");
                let _ = writeln!(out, "{indent}\t{{");
                let _ = write!(out, "{indent}\t\tOFFSET ");
                push_vec(out, e, d);
                out.push('\n');
                let _ = writeln!(out, "{indent}\t}}");
            }
            let _ = writeln!(out, "{indent}}}");
            continue;
        }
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
        stack.push((index, depth, true));
        for &child in children[index].iter().rev() {
            stack.push((child, depth + 1, false));
        }
    }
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
    write_atomic(path.as_ref(), write_string(bvh, options)?.as_bytes())
}

/// Write bytes to `path` through a temporary file in the same directory and a rename.
///
/// The temporary file has an unpredictable name of fixed length ([`temp_name`]:
/// `.primo-PID-RANDOM.tmp`, 40 characters at most, so every name the file system takes for
/// `path` can be written) and is created exclusively (`O_CREAT | O_EXCL`: a file or link
/// already at that name is never opened or followed), so nobody can make primo write
/// through a link planted beside the output. Leftovers of primo's own temporary files in
/// that directory whose process is gone ([`owner_alive`]; a `kill -9` during a write) are
/// removed first: this form, and the `.NAME.tmpPID` of earlier versions for the same
/// `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), BvhError> {
    let io = |source| BvhError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    remove_stale_temporaries(&dir, file_name.as_deref());
    let mut attempt = 0u64;
    let (tmp, mut f) = loop {
        let tmp = dir.join(temp_name(attempt));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 16 => {
                attempt += 1;
            }
            Err(e) => return Err(io(e)),
        }
    };
    let result = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// An unpredictable temporary file name for this process: `.primo-PID-RANDOM.tmp`, `RANDOM`
/// 16 hexadecimal digits from the process's randomly keyed hasher, the time and `salt`.
pub fn temp_name(salt: u64) -> String {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(salt);
    h.write_u64(COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed));
    if let Ok(t) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(t.as_nanos());
    }
    format!(".primo-{}-{:016x}.tmp", std::process::id(), h.finish())
}

/// Whether process `pid` may still be running: `false` only when `/proc` says it is gone
/// (Linux); `true` for this process and wherever that cannot be known.
pub fn owner_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if Path::new("/proc/self").exists() {
        return Path::new(&format!("/proc/{pid}")).exists();
    }
    true
}

/// The owner's PID when `name` is one of primo's temporary file names: `.primo-PID-RANDOM.tmp`
/// ([`temp_name`]), or `.FILE.tmpPID` of earlier versions when `FILE` is `for_file`.
fn temporary_owner(name: &str, for_file: Option<&str>) -> Option<u32> {
    if let Some(rest) = name.strip_prefix(".primo-")
        && let Some(rest) = rest.strip_suffix(".tmp")
        && let Some((pid, random)) = rest.split_once('-')
        && random.len() == 16
        && random.bytes().all(|b| b.is_ascii_hexdigit())
    {
        return pid.parse().ok();
    }
    let file = for_file?;
    let rest = name
        .strip_prefix('.')?
        .strip_prefix(file)?
        .strip_prefix(".tmp")?;
    if !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit()) {
        return rest.parse().ok();
    }
    None
}

/// Remove primo's own temporary files in `dir` whose process is gone (not directories; a
/// link is removed, never followed). Failures are ignored: they are only leftovers.
fn remove_stale_temporaries(dir: &Path, for_file: Option<&str>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let name = e.file_name();
        let Some(pid) = temporary_owner(&name.to_string_lossy(), for_file) else {
            continue;
        };
        if !owner_alive(pid) && e.file_type().is_ok_and(|t| !t.is_dir()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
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

    #[test]
    fn temporary_names_are_short_unpredictable_and_recognised() {
        let (a, b) = (temp_name(0), temp_name(0));
        assert_ne!(a, b);
        assert!(a.len() <= 40, "{a}");
        assert_eq!(temporary_owner(&a, None), Some(std::process::id()));
        assert_eq!(temporary_owner(".o.bvh.tmp123", Some("o.bvh")), Some(123));
        assert_eq!(temporary_owner(".o.bvh.tmp123", Some("p.bvh")), None);
        assert_eq!(temporary_owner(".primo-12-xyz.tmp", None), None);
        assert_eq!(temporary_owner("notes.txt", Some("notes.txt")), None);
    }
}

#[cfg(test)]
mod writable_tests {
    use crate::{Channel, EulerOrder, Joint, Skeleton, WriteOptions};
    use nalgebra::Vector3;

    fn joint(name: &str, parent: Option<usize>, channels: Vec<Channel>) -> Joint {
        Joint {
            name: name.into(),
            parent,
            offset: Vector3::new(0.0, 1.0, 0.0),
            channels,
            end_sites: vec![],
            first_channel: 0,
        }
    }

    fn rot() -> Vec<Channel> {
        EulerOrder::parse("ZXY")
            .unwrap()
            .0
            .map(Channel::Rotation)
            .to_vec()
    }

    fn clip(sk: Skeleton, values: Vec<f64>) -> crate::Bvh {
        let channels = sk.channel_count();
        crate::Bvh {
            skeleton: sk,
            motion: crate::Motion {
                frame_time_secs: 0.1,
                channels,
                values,
            },
            warnings: vec![],
            unit: crate::LengthUnit::Centimetres,
        }
    }

    #[test]
    fn what_cannot_be_read_back_is_refused() {
        let ok = |names: &[&str]| {
            let mut joints = vec![joint(names[0], None, rot())];
            for (i, n) in names.iter().enumerate().skip(1) {
                joints.push(joint(n, Some(i - 1), rot()));
            }
            let mut sk = Skeleton { joints };
            sk.renumber_channels();
            sk
        };
        // Names the reader gets back, and ones it does not.
        assert!(
            super::check_writable(&ok(&["Hips", "Left Arm", "a}b", "x\u{82}\u{fffd}"])).is_ok()
        );
        for bad in ["", "a\nROOT x", "a\tb", " a", "a ", "a  b", "a{", "a{ b"] {
            let e = super::check_writable(&ok(&["Hips", bad])).unwrap_err();
            assert!(e.to_string().contains("name"), "{bad:?}: {e}");
        }
        let e = super::check_writable(&ok(&["Hips", "Hips"])).unwrap_err();
        assert!(e.to_string().contains("twice"), "{e}");
        // Seven channels, a repeated channel.
        let mut seven = rot();
        seven.extend(rot());
        seven.push(Channel::Position(crate::Axis::X));
        let sk = Skeleton {
            joints: vec![joint("Hips", None, seven)],
        };
        assert!(
            super::check_writable(&sk)
                .unwrap_err()
                .to_string()
                .contains("6")
        );
        let mut twice = rot();
        twice[1] = twice[0];
        let sk = Skeleton {
            joints: vec![joint("Hips", None, twice)],
        };
        assert!(
            super::check_writable(&sk)
                .unwrap_err()
                .to_string()
                .contains("twice")
        );
        // Nesting deeper than the reader takes.
        let names: Vec<String> = (0..=crate::MAX_DEPTH).map(|i| format!("j{i}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let e = super::check_writable(&ok(&refs)).unwrap_err();
        assert!(e.to_string().contains("levels deep"), "{e}");
        assert!(super::check_writable(&ok(&refs[..crate::MAX_DEPTH])).is_ok());
        // The deepest writable chain reads back.
        let deep = clip(
            ok(&refs[..crate::MAX_DEPTH]),
            vec![0.0; 3 * crate::MAX_DEPTH],
        );
        let text = super::write_string(&deep, WriteOptions::default()).unwrap();
        assert_eq!(
            crate::parse(text.as_bytes()).unwrap().skeleton.joints.len(),
            crate::MAX_DEPTH
        );
        // Non-finite motion values and frame times.
        let c = clip(ok(&["Hips"]), vec![0.0, f64::INFINITY, 0.0]);
        let e = super::write_string(&c, WriteOptions::default()).unwrap_err();
        assert!(e.to_string().contains("frame 0, channel 1 is inf"), "{e}");
        let mut c = clip(ok(&["Hips"]), vec![0.0; 3]);
        c.motion.frame_time_secs = f64::NAN;
        let e = super::write_string(&c, WriteOptions::default()).unwrap_err();
        assert!(
            e.to_string()
                .contains("Frame Time must be finite and > 0, got NaN"),
            "{e}"
        );
    }

    /// Found by fuzzing: invalid UTF-8 in a name reads as U+FFFD and `C2 82` as the C1 control
    /// U+0082; the writer must write what the reader accepted, and it reads back.
    #[test]
    fn names_with_non_ascii_bytes_round_trip() {
        let mut text = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n JOINT Kne".to_vec();
        text.extend_from_slice(&[0xC2, 0x82, 0xFF, 0xFE]);
        text.extend_from_slice(
            b"\n {\n  OFFSET 1 -2 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3\n",
        );
        let bvh = crate::parse(&text).unwrap();
        let out = super::write_string(&bvh, WriteOptions::default()).unwrap();
        let back = crate::parse(out.as_bytes()).unwrap();
        assert_eq!(back.skeleton.joints[1].name, bvh.skeleton.joints[1].name);
    }

    #[test]
    fn writing_is_linear_in_joints() {
        // 100k joints under one root (a flat fan) and a chain mixture: the writer visits each
        // joint once (the quadratic version took tens of seconds here).
        let n = 100_000;
        let mut joints = vec![joint("root", None, rot())];
        for i in 1..n {
            joints.push(joint(&format!("j{i}"), Some((i - 1) / 2), vec![]));
        }
        let mut sk = Skeleton { joints };
        sk.renumber_channels();
        let text = super::write_string(&clip(sk, vec![0.0; 3]), WriteOptions::default()).unwrap();
        let back = crate::parse(text.as_bytes()).unwrap();
        assert_eq!(back.skeleton.joints.len(), n);
        let lists = back.skeleton.child_lists();
        assert_eq!(lists[0].len(), 2);
        assert_eq!(lists.iter().map(Vec::len).sum::<usize>(), n - 1);
    }
}
