//! Resource caps of the CLI (README "Limits"): memory estimated before allocating, frame
//! counts, input file sizes.

use anyhow::{Result, bail};
use std::path::Path;

/// Most memory a run may be estimated to need (4 GiB).
pub const MAX_MEMORY_BYTES: u64 = 4 << 30;
/// Most frames one run writes or steps (`--seconds` x `--fps` + 1).
pub const MAX_FRAMES: usize = 10_000_000;
/// Largest events file (`--events`).
pub const MAX_EVENTS_FILE_BYTES: u64 = 16 << 20;
/// Largest edge-list file (`--graph FILE`).
pub const MAX_EDGE_FILE_BYTES: u64 = 256 << 20;

/// A number for messages: plain for ordinary magnitudes, exponent form otherwise (never a
/// 300-digit decimal).
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// An error message as a person reads it: every number written with more than 17 digits
/// (`1e308` printed in full; not a whole number of up to 20 digits, a count as typed) in
/// exponent form ([`num`]), and every word longer than 200
/// characters (a 100,000-character joint name) cut to its first 60 with its length.
pub fn tidy_message(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len().min(4096));
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        let n = word.chars().count();
        if n > 200 {
            out.extend(word.chars().take(60));
            out.push_str(&format!("... ({n} characters)"));
        } else {
            out.push_str(word);
        }
        word.clear();
    };
    let b: Vec<char> = msg.chars().collect();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let starts_number =
            c.is_ascii_digit() && (i == 0 || !(b[i - 1].is_alphanumeric() || b[i - 1] == '_'));
        if starts_number {
            let start = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            if i + 1 < b.len() && b[i] == '.' && b[i + 1].is_ascii_digit() {
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i + 1 < b.len() && (b[i] == 'e' || b[i] == 'E') {
                let mut j = i + 1;
                if j < b.len() && (b[j] == '-' || b[j] == '+') {
                    j += 1;
                }
                if j < b.len() && b[j].is_ascii_digit() {
                    i = j;
                    while i < b.len() && b[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let token: String = b[start..i].iter().collect();
            let digits = token
                .chars()
                .take_while(|c| *c != 'e' && *c != 'E')
                .filter(char::is_ascii_digit)
                .count();
            // A whole number a user can type as a count (up to 20 digits, `u64::MAX`) stays.
            let whole = token.bytes().all(|b| b.is_ascii_digit());
            match token.parse::<f64>() {
                Ok(v) if digits > 17 && !(whole && digits <= 20) => word.push_str(&num(v)),
                _ => word.push_str(&token),
            }
            continue;
        }
        if c.is_whitespace() {
            flush(&mut word, &mut out);
            out.push(c);
        } else {
            word.push(c);
        }
        i += 1;
    }
    flush(&mut word, &mut out);
    out
}

/// Bytes free to this user on the file system that would hold `path` (its nearest existing
/// ancestor; `None` where that cannot be known).
pub fn free_bytes_near(path: &std::path::Path) -> Option<u64> {
    let abs = std::env::current_dir().ok()?.join(path);
    let existing = abs.ancestors().find(|a| a.exists())?;
    #[cfg(target_os = "linux")]
    {
        let s = rustix::fs::statvfs(existing).ok()?;
        Some(s.f_bavail.saturating_mul(s.f_frsize))
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = existing;
        None
    }
}

/// A byte count for messages (`1.2 GB`).
pub fn bytes(v: f64) -> String {
    match v {
        v if v >= 1e9 => format!("{:.1} GB", v / 1e9),
        v if v >= 1e6 => format!("{:.1} MB", v / 1e6),
        v if v >= 1e3 => format!("{:.1} kB", v / 1e3),
        v => format!("{v:.0} bytes"),
    }
}

/// Frames of a run of `seconds` at `fps` (the first frame at t = 0 included), refused above
/// [`MAX_FRAMES`].
pub fn frame_count(seconds: f64, fps: f64) -> Result<usize> {
    let f = (seconds * fps).round();
    if !(f.is_finite() && f >= 0.0 && f < MAX_FRAMES as f64) {
        bail!(
            "--seconds {} at --fps {} is {} frames; a run may have at most {MAX_FRAMES}",
            num(seconds),
            num(fps),
            num(f)
        );
    }
    Ok(f as usize + 1)
}

/// Refuse a run whose estimated memory exceeds [`MAX_MEMORY_BYTES`].
pub fn check_memory(estimate_bytes: u64, what: &str) -> Result<()> {
    if estimate_bytes > MAX_MEMORY_BYTES {
        bail!(
            "{what} would need about {:.1} GB of memory; primo refuses runs estimated above {} GB",
            estimate_bytes as f64 / 1e9,
            MAX_MEMORY_BYTES as f64 / 1e9
        );
    }
    Ok(())
}

/// Read a text file of at most `max_bytes` (binary data and larger files refused, naming the
/// file).
pub fn read_text(path: &Path, max_bytes: u64, what: &str) -> Result<String> {
    let bytes = primo_bvh::read_capped(path, max_bytes, what)?;
    String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "{}: not UTF-8 text (byte {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_frames() {
        assert_eq!(num(20.0), "20");
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(1.5e-20), "1.5e-20");
        assert!(frame_count(1e308, 60.0).unwrap_err().to_string().len() < 200);
        assert_eq!(frame_count(1.0, 60.0).unwrap(), 61);
        let e = frame_count(f64::NAN, 60.0).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--seconds NaN at --fps 60 is NaN frames"),
            "{e}"
        );
    }
}
