//! The BVH reader.
//!
//! A hand-written, allocation-bounded reader over bytes. It accepts LF, CRLF, lone CR and
//! mixed line endings, tabs, exponent-form numbers, trailing white space, `End Site` in any
//! letter case, any channel count and order per joint, several ROOTs, and motion rows wrapped
//! over several lines. Every error names the 1-based line and column of the offending token.
//! A declared frame count that disagrees with the rows present is a warning: the complete
//! rows are used.

use crate::channel::Channel;
use crate::error::BvhError;
use crate::skeleton::{Bvh, Joint, LengthUnit, Motion, Skeleton};
use nalgebra::Vector3;
use std::path::Path;

/// Deepest joint nesting accepted (guards against pathological input).
pub const MAX_DEPTH: usize = 1024;

/// Parse BVH text.
///
/// ```
/// let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3 10 20 30\n";
/// let bvh = primo_bvh::parse(text.as_bytes()).unwrap();
/// assert_eq!(bvh.skeleton.joints.len(), 1);
/// assert_eq!(bvh.frames(), 1);
/// ```
pub fn parse(input: &[u8]) -> Result<Bvh, BvhError> {
    Parser::new(input).parse()
}

/// Read and parse a BVH file; errors name the file.
///
/// Files larger than [`MAX_FILE_BYTES`] and binary data (a NUL byte, as in `/dev/zero`) are
/// refused before they are read whole.
pub fn read_file(path: impl AsRef<Path>) -> Result<Bvh, BvhError> {
    let path = path.as_ref();
    let bytes = read_capped(path, MAX_FILE_BYTES, "a BVH file")?;
    parse(&bytes).map_err(|e| e.with_path(path))
}

/// Largest BVH file [`read_file`] reads: 1 GiB (parsing needs about twice that in memory).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Read a text file of at most `max_bytes`, refusing larger files (by their size when the
/// system knows it, else after reading `max_bytes`) and binary data (a NUL byte in the
/// first 64 KiB, checked before reading on: `/dev/zero` is refused at once). `what` names the
/// kind of file in messages ("a BVH file").
pub fn read_capped(path: &Path, max_bytes: u64, what: &str) -> Result<Vec<u8>, BvhError> {
    use std::io::Read as _;
    let io = |source| BvhError::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = |size: String| BvhError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(format!(
            "{size} is too large for {what} (primo reads at most {} MiB)",
            max_bytes >> 20
        )),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::from(std::io::ErrorKind::IsADirectory)));
    }
    if meta.is_file() && meta.len() > max_bytes {
        return Err(too_large(format!("{} bytes", meta.len())));
    }
    let mut reader = file.take(max_bytes + 1);
    let mut bytes = Vec::with_capacity(if meta.is_file() {
        meta.len() as usize
    } else {
        0
    });
    let mut chunk = vec![0u8; 64 << 10];
    let mut checked = false;
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(io(e)),
        };
        bytes.extend_from_slice(&chunk[..n]);
        if !checked && (bytes.len() >= chunk.len() || n < chunk.len()) {
            checked = true;
            if let Some(at) = bytes.iter().position(|&b| b == 0) {
                return Err(io(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("binary data (a NUL byte at offset {at}), not {what}"),
                )));
            }
        }
        if bytes.len() as u64 > max_bytes {
            return Err(too_large(format!("more than {max_bytes} bytes")));
        }
    }
    Ok(bytes)
}

struct Token<'a> {
    text: &'a [u8],
    line: usize,
    column: usize,
}

struct Parser<'a> {
    input: &'a [u8],
    pos: usize,
    line: usize,
    line_start: usize,
}

fn show(token: &[u8]) -> String {
    let s = String::from_utf8_lossy(token);
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    out.escape_debug().to_string()
}

impl<'a> Parser<'a> {
    fn new(input: &'a [u8]) -> Self {
        // Skip a UTF-8 byte-order mark.
        let pos = if input.starts_with(&[0xEF, 0xBB, 0xBF]) {
            3
        } else {
            0
        };
        Parser {
            input,
            pos,
            line: 1,
            line_start: pos,
        }
    }

    fn error_at(&self, line: usize, column: usize, message: impl Into<String>) -> BvhError {
        BvhError::Parse {
            path: None,
            line,
            column,
            message: message.into(),
        }
    }

    fn error_here(&self, message: impl Into<String>) -> BvhError {
        self.error_at(self.line, self.pos - self.line_start + 1, message)
    }

    /// Skip white space; returns true when a line break was crossed.
    #[inline]
    fn skip_space(&mut self) -> bool {
        let mut crossed = false;
        while let Some(&b) = self.input.get(self.pos) {
            match b {
                b' ' | b'\t' | 0x0C | 0x0B => self.pos += 1,
                b'\n' => {
                    self.pos += 1;
                    self.line += 1;
                    self.line_start = self.pos;
                    crossed = true;
                }
                b'\r' => {
                    self.pos += 1;
                    if self.input.get(self.pos) == Some(&b'\n') {
                        self.pos += 1;
                    }
                    self.line += 1;
                    self.line_start = self.pos;
                    crossed = true;
                }
                _ => break,
            }
        }
        crossed
    }

    #[inline]
    fn next_token(&mut self) -> Option<Token<'a>> {
        self.skip_space();
        self.token_here()
    }

    #[inline]
    fn token_here(&mut self) -> Option<Token<'a>> {
        let start = self.pos;
        while let Some(&b) = self.input.get(self.pos) {
            if matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0C | 0x0B) {
                break;
            }
            self.pos += 1;
        }
        if self.pos == start {
            return None;
        }
        Some(Token {
            text: &self.input[start..self.pos],
            line: self.line,
            column: start - self.line_start + 1,
        })
    }

    /// The next token on the current line, if any.
    fn next_on_line(&mut self) -> Option<Token<'a>> {
        let save = (self.pos, self.line, self.line_start);
        if self.skip_space() {
            (self.pos, self.line, self.line_start) = save;
            return None;
        }
        self.token_here()
    }

    fn expect_token(&mut self, what: &str) -> Result<Token<'a>, BvhError> {
        match self.next_token() {
            Some(t) => Ok(t),
            None => Err(self.error_here(format!("unexpected end of file: expected {what}"))),
        }
    }

    fn expect_keyword(&mut self, keyword: &str) -> Result<Token<'a>, BvhError> {
        let t = self.expect_token(&format!("`{keyword}`"))?;
        if t.text.eq_ignore_ascii_case(keyword.as_bytes()) {
            Ok(t)
        } else {
            Err(self.error_at(
                t.line,
                t.column,
                format!("expected `{keyword}`, found `{}`", show(t.text)),
            ))
        }
    }

    fn number(&self, t: &Token<'a>, what: &str) -> Result<f64, BvhError> {
        match parse_f64(t.text) {
            Some(v) if v.is_finite() => Ok(v),
            Some(_) => Err(self.error_at(
                t.line,
                t.column,
                format!("{what} must be finite, found `{}`", show(t.text)),
            )),
            None => Err(self.error_at(
                t.line,
                t.column,
                format!("expected a number ({what}), found `{}`", show(t.text)),
            )),
        }
    }

    fn vector(&mut self, what: &str) -> Result<Vector3<f64>, BvhError> {
        let mut v = [0.0; 3];
        for (i, slot) in v.iter_mut().enumerate() {
            let t = self.expect_token(&format!("{what} component {}", i + 1))?;
            *slot = self.number(&t, what)?;
        }
        Ok(Vector3::new(v[0], v[1], v[2]))
    }

    /// A joint name: the rest of the line, up to an opening brace.
    fn joint_name(&mut self, keyword: &Token<'a>) -> Result<(String, bool), BvhError> {
        let mut parts: Vec<String> = Vec::new();
        let mut brace = false;
        while let Some(t) = self.next_on_line() {
            if t.text == b"{" {
                brace = true;
                break;
            }
            if let Some(stripped) = t.text.strip_suffix(b"{") {
                parts.push(String::from_utf8_lossy(stripped).into_owned());
                brace = true;
                break;
            }
            parts.push(String::from_utf8_lossy(t.text).into_owned());
        }
        let name = parts.join(" ");
        if name.is_empty() {
            return Err(self.error_at(
                keyword.line,
                keyword.column,
                format!(
                    "`{}` needs a joint name on the same line",
                    show(keyword.text)
                ),
            ));
        }
        if name.bytes().any(|b| b.is_ascii_control()) {
            return Err(self.error_at(
                keyword.line,
                keyword.column,
                "joint name contains control characters",
            ));
        }
        Ok((name, brace))
    }

    fn parse(mut self) -> Result<Bvh, BvhError> {
        let first = match self.next_token() {
            Some(t) => t,
            None => return Err(self.error_at(1, 1, "empty file: expected `HIERARCHY`")),
        };
        if !first.text.eq_ignore_ascii_case(b"HIERARCHY") {
            let message = if first
                .text
                .iter()
                .any(|b| !b.is_ascii() || b.is_ascii_control())
            {
                "not a BVH file (binary data): expected `HIERARCHY`".to_string()
            } else {
                format!("expected `HIERARCHY`, found `{}`", show(first.text))
            };
            return Err(self.error_at(first.line, first.column, message));
        }
        let skeleton = self.hierarchy()?;
        let mut warnings = Vec::new();
        let motion = self.motion(&skeleton, &mut warnings)?;
        Ok(Bvh {
            skeleton,
            motion,
            warnings,
            unit: LengthUnit::Centimetres,
        })
    }

    fn hierarchy(&mut self) -> Result<Skeleton, BvhError> {
        let mut joints: Vec<Joint> = Vec::new();
        // Per open joint: (index, offset seen, channels seen, line of its CHANNELS).
        struct Open {
            index: usize,
            offset_seen: bool,
            channels_seen: bool,
        }
        let mut stack: Vec<Open> = Vec::new();
        let mut names: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
        let mut next_channel = 0usize;
        let mut last_channels: Option<(usize, usize)> = None; // (line, declared) of the last CHANNELS
        loop {
            let t = match self.next_token() {
                Some(t) => t,
                None => {
                    return Err(self.error_here(if stack.is_empty() {
                        "unexpected end of file: expected `ROOT` or `MOTION`".to_string()
                    } else {
                        format!(
                            "unexpected end of file inside joint `{}`: expected `}}`",
                            joints[stack[stack.len() - 1].index].name
                        )
                    }));
                }
            };
            let kw = t.text;
            if stack.is_empty() {
                if kw.eq_ignore_ascii_case(b"MOTION") {
                    if joints.is_empty() {
                        return Err(self.error_at(
                            t.line,
                            t.column,
                            "`MOTION` before any `ROOT`: the hierarchy is empty",
                        ));
                    }
                    break;
                }
                if !kw.eq_ignore_ascii_case(b"ROOT") {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!(
                            "expected `ROOT` or `MOTION`, found `{}`{}",
                            show(kw),
                            if kw == b"}" {
                                " (unbalanced braces)"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
            }
            if kw.eq_ignore_ascii_case(b"ROOT") || kw.eq_ignore_ascii_case(b"JOINT") {
                if kw.eq_ignore_ascii_case(b"ROOT") && !stack.is_empty() {
                    return Err(self.error_at(t.line, t.column, "`ROOT` inside another joint"));
                }
                if let Some(open) = stack.last()
                    && !open.offset_seen
                {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!(
                            "joint `{}` has no OFFSET before its children",
                            joints[open.index].name
                        ),
                    ));
                }
                if stack.len() >= MAX_DEPTH {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!("joints nested deeper than {MAX_DEPTH} levels"),
                    ));
                }
                let (name, brace) = self.joint_name(&t)?;
                if let Some(&first_line) = names.get(&name) {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!(
                            "duplicate joint name `{name}` (first defined on line {first_line})"
                        ),
                    ));
                }
                if !brace {
                    let b = self.expect_token("`{`")?;
                    if b.text != b"{" {
                        return Err(self.error_at(
                            b.line,
                            b.column,
                            format!(
                                "expected `{{` after joint `{name}`, found `{}`",
                                show(b.text)
                            ),
                        ));
                    }
                }
                names.insert(name.clone(), t.line);
                joints.push(Joint {
                    name,
                    parent: stack.last().map(|o| o.index),
                    offset: Vector3::zeros(),
                    channels: Vec::new(),
                    end_sites: Vec::new(),
                    first_channel: next_channel,
                });
                stack.push(Open {
                    index: joints.len() - 1,
                    offset_seen: false,
                    channels_seen: false,
                });
                continue;
            }
            // Inside a joint body (stack is non-empty here).
            let Some(open) = stack.last_mut() else {
                return Err(self.error_at(t.line, t.column, "internal: empty joint stack"));
            };
            let jname = joints[open.index].name.clone();
            if kw.eq_ignore_ascii_case(b"OFFSET") {
                if open.offset_seen {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!("second OFFSET in joint `{jname}`"),
                    ));
                }
                open.offset_seen = true;
                let idx = open.index;
                joints[idx].offset = self.vector("OFFSET")?;
            } else if kw.eq_ignore_ascii_case(b"CHANNELS") {
                if open.channels_seen {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!("second CHANNELS in joint `{jname}`"),
                    ));
                }
                open.channels_seen = true;
                let idx = open.index;
                let n_tok = self.expect_token("the channel count")?;
                let n = std::str::from_utf8(n_tok.text)
                    .ok()
                    .and_then(|s| s.parse::<usize>().ok())
                    .ok_or_else(|| {
                        self.error_at(
                            n_tok.line,
                            n_tok.column,
                            format!(
                                "expected the channel count (a whole number), found `{}`",
                                show(n_tok.text)
                            ),
                        )
                    })?;
                if n > 6 {
                    return Err(self.error_at(
                        n_tok.line,
                        n_tok.column,
                        format!("CHANNELS {n}: a joint has at most 6 channels"),
                    ));
                }
                let mut channels = Vec::with_capacity(n);
                for k in 0..n {
                    let c = self.expect_token(&format!("channel {} of {n}", k + 1))?;
                    let ch = Channel::from_name(c.text).ok_or_else(|| {
                        self.error_at(
                            c.line,
                            c.column,
                            format!(
                                "CHANNELS {n} in joint `{jname}`: expected channel {} (Xposition ... Zrotation), found `{}`",
                                k + 1,
                                show(c.text)
                            ),
                        )
                    })?;
                    if channels.contains(&ch) {
                        return Err(self.error_at(
                            c.line,
                            c.column,
                            format!("channel `{ch}` listed twice in joint `{jname}`"),
                        ));
                    }
                    channels.push(ch);
                }
                next_channel += n;
                joints[idx].channels = channels;
                last_channels = Some((t.line, n));
            } else if kw.eq_ignore_ascii_case(b"End") {
                let site = self.expect_token("`Site`")?;
                if !site.text.eq_ignore_ascii_case(b"Site") {
                    return Err(self.error_at(
                        site.line,
                        site.column,
                        format!("expected `Site` after `End`, found `{}`", show(site.text)),
                    ));
                }
                let b = self.expect_token("`{`")?;
                if b.text != b"{" {
                    return Err(self.error_at(
                        b.line,
                        b.column,
                        format!("expected `{{` after `End Site`, found `{}`", show(b.text)),
                    ));
                }
                self.expect_keyword("OFFSET")?;
                let v = self.vector("End Site OFFSET")?;
                let close = self.expect_token("`}`")?;
                if close.text != b"}" {
                    return Err(self.error_at(
                        close.line,
                        close.column,
                        format!(
                            "expected `}}` to close `End Site`, found `{}`",
                            show(close.text)
                        ),
                    ));
                }
                let idx = open.index;
                joints[idx].end_sites.push(v);
            } else if kw == b"}" {
                if !open.offset_seen {
                    return Err(self.error_at(
                        t.line,
                        t.column,
                        format!("joint `{jname}` has no OFFSET"),
                    ));
                }
                stack.pop();
            } else if kw.eq_ignore_ascii_case(b"MOTION") {
                return Err(self.error_at(
                    t.line,
                    t.column,
                    format!("`MOTION` inside joint `{jname}`: a `}}` is missing"),
                ));
            } else if kw == b"{" {
                return Err(self.error_at(
                    t.line,
                    t.column,
                    format!("unexpected `{{` in joint `{jname}`"),
                ));
            } else if Channel::from_name(kw).is_some() {
                let detail = match last_channels {
                    Some((line, n)) => format!(" (CHANNELS on line {line} declared {n})"),
                    None => String::new(),
                };
                return Err(self.error_at(
                    t.line,
                    t.column,
                    format!(
                        "unexpected channel name `{}`: more channels than declared{detail}",
                        show(kw)
                    ),
                ));
            } else {
                return Err(self.error_at(
                    t.line,
                    t.column,
                    format!(
                        "unknown keyword `{}` in joint `{jname}`: expected OFFSET, CHANNELS, JOINT, End Site or `}}`",
                        show(kw)
                    ),
                ));
            }
        }
        Ok(Skeleton { joints })
    }

    fn motion(
        &mut self,
        skeleton: &Skeleton,
        warnings: &mut Vec<String>,
    ) -> Result<Motion, BvhError> {
        // `Frames:` (or `Frames: N` / `Frames:N`)
        let t = self.expect_token("`Frames:`")?;
        let frames_tok = if t.text.eq_ignore_ascii_case(b"Frames:") {
            self.expect_token("the frame count")?
        } else if t.text.len() > 7 && t.text[..7].eq_ignore_ascii_case(b"Frames:") {
            Token {
                text: &t.text[7..],
                line: t.line,
                column: t.column + 7,
            }
        } else if t.text.eq_ignore_ascii_case(b"Frames") {
            let colon = self.expect_token("`:`")?;
            if colon.text != b":" {
                return Err(self.error_at(colon.line, colon.column, "expected `Frames:`"));
            }
            self.expect_token("the frame count")?
        } else {
            return Err(self.error_at(
                t.line,
                t.column,
                format!("expected `Frames:`, found `{}`", show(t.text)),
            ));
        };
        let declared: u64 = std::str::from_utf8(frames_tok.text)
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
            .ok_or_else(|| {
                self.error_at(
                    frames_tok.line,
                    frames_tok.column,
                    format!(
                        "expected the frame count (a whole number), found `{}`",
                        show(frames_tok.text)
                    ),
                )
            })?;
        // `Frame Time:` value
        let f = self.expect_keyword("Frame")?;
        let time_kw = self.expect_token("`Time:`")?;
        let value_tok = if time_kw.text.eq_ignore_ascii_case(b"Time:") {
            self.expect_token("the frame time")?
        } else if time_kw.text.len() > 5 && time_kw.text[..5].eq_ignore_ascii_case(b"Time:") {
            Token {
                text: &time_kw.text[5..],
                line: time_kw.line,
                column: time_kw.column + 5,
            }
        } else {
            return Err(self.error_at(
                f.line,
                f.column,
                format!(
                    "expected `Frame Time:`, found `Frame {}`",
                    show(time_kw.text)
                ),
            ));
        };
        let frame_time_secs = self.number(&value_tok, "frame time")?;
        if frame_time_secs <= 0.0 {
            return Err(self.error_at(
                value_tok.line,
                value_tok.column,
                format!("frame time must be positive, found {frame_time_secs}"),
            ));
        }

        let channels = skeleton.channel_count();
        // Bound the allocation by what the input can hold (each value takes >= 2 bytes).
        let remaining = self.input.len() - self.pos;
        let cap = (declared as usize)
            .saturating_mul(channels)
            .min(remaining / 2 + 1);
        let mut values: Vec<f64> = Vec::with_capacity(cap);
        let mut last_line = self.line;
        while let Some(tok) = self.next_token() {
            last_line = tok.line;
            match parse_f64(tok.text) {
                Some(v) if v.is_finite() => values.push(v),
                Some(_) => {
                    return Err(self.error_at(
                        tok.line,
                        tok.column,
                        format!(
                            "non-finite value `{}` in frame {} (channel {})",
                            show(tok.text),
                            values.len().checked_div(channels).unwrap_or(0) + 1,
                            values.len().checked_rem(channels).unwrap_or(0) + 1
                        ),
                    ));
                }
                None => {
                    return Err(self.error_at(
                        tok.line,
                        tok.column,
                        format!(
                            "expected a number in frame {} (channel {} of {channels}), found `{}`",
                            values.len().checked_div(channels).unwrap_or(0) + 1,
                            values.len().checked_rem(channels).unwrap_or(0) + 1,
                            show(tok.text)
                        ),
                    ));
                }
            }
        }
        if channels == 0 {
            if !values.is_empty() {
                return Err(self.error_at(
                    last_line,
                    1,
                    "motion values present but the hierarchy declares no channels",
                ));
            }
            if declared > 0 {
                warnings.push(format!(
                    "the hierarchy has no channels; {declared} declared frames carry no values"
                ));
            }
            return Ok(Motion {
                frame_time_secs,
                channels: 0,
                values,
            });
        }
        let rows = values.len() / channels;
        let extra = values.len() % channels;
        if extra != 0 {
            warnings.push(format!(
                "the last motion row is incomplete ({extra} of {channels} values, ending on line {last_line}); it was dropped"
            ));
            values.truncate(rows * channels);
        }
        if rows as u64 != declared {
            warnings.push(format!(
                "`Frames: {declared}` but the file holds {rows} complete motion rows; using {rows}"
            ));
        }
        values.shrink_to_fit();
        Ok(Motion {
            frame_time_secs,
            channels,
            values,
        })
    }
}

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parse a decimal number. A fast path handles plain `[-+]digits[.digits]` with at most 15
/// significant digits exactly (Clinger's fast path: an exact integer divided by an exact power
/// of ten rounds correctly); everything else goes through the standard library.
#[inline]
pub(crate) fn parse_f64(text: &[u8]) -> Option<f64> {
    let (neg, digits) = match text.first() {
        Some(b'-') => (true, &text[1..]),
        Some(b'+') => (false, &text[1..]),
        _ => (false, text),
    };
    let mut mantissa: u64 = 0;
    let mut n_digits = 0usize;
    let mut frac_digits = 0usize;
    let mut seen_dot = false;
    let mut fast = !digits.is_empty();
    for &b in digits {
        match b {
            b'0'..=b'9' => {
                mantissa = mantissa * 10 + (b - b'0') as u64;
                if mantissa != 0 {
                    n_digits += 1;
                }
                if seen_dot {
                    frac_digits += 1;
                }
                if n_digits > 15 || frac_digits > 22 {
                    fast = false;
                    break;
                }
            }
            b'.' if !seen_dot => seen_dot = true,
            _ => {
                fast = false;
                break;
            }
        }
    }
    if fast && (digits.len() > usize::from(seen_dot)) {
        let v = mantissa as f64 / POW10[frac_digits];
        return Some(if neg { -v } else { v });
    }
    slow_parse(text)
}

fn slow_parse(text: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(text).ok()?;
    // Only decimal forms: reject Rust's extra spellings such as "inf"/"NaN" by a character
    // check, but let them through as non-finite so that the caller can name them.
    let lower = s.to_ascii_lowercase();
    let body = lower.trim_start_matches(['+', '-']);
    if matches!(body, "nan" | "inf" | "infinity") {
        return Some(f64::NAN);
    }
    if !s
        .bytes()
        .all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E'))
    {
        return None;
    }
    s.parse::<f64>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_forms() {
        for (s, v) in [
            ("1", 1.0),
            ("-0.5", -0.5),
            (".0083333", 0.0083333),
            ("+3.25", 3.25),
            ("1e-5", 1e-5),
            ("-2.5E+02", -250.0),
            ("1.", 1.0),
            ("0.123456789012345", 0.123456789012345),
            ("12345678901234567890", 12345678901234567890.0),
        ] {
            assert_eq!(parse_f64(s.as_bytes()), Some(v), "{s}");
        }
        for s in ["abc", "1.2.3", "-", ".", "1e", "0x10", "--1"] {
            assert_eq!(parse_f64(s.as_bytes()), None, "{s}");
        }
        assert!(parse_f64(b"nan").is_some_and(f64::is_nan));
        assert!(parse_f64(b"1e999").is_some_and(f64::is_infinite));
    }

    #[test]
    fn fast_path_matches_std_parse() {
        let mut x: u64 = 0x9E3779B97F4A7C15;
        for _ in 0..20000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = (x as i64 as f64) / 1e13;
            let s = format!("{v:.6}");
            assert_eq!(parse_f64(s.as_bytes()), s.parse::<f64>().ok(), "{s}");
        }
    }
}
