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
        assert!(frame_count(f64::NAN, 60.0).is_err());
    }
}
