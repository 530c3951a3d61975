//! A corpus of malformed BVH variants: each must give an error naming the right line and
//! saying what was expected. And a property test: no mutation of a valid file panics.
#![allow(missing_docs, clippy::unwrap_used)]

use proptest::prelude::*;

const VALID: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 1 2 3 4 5 6
1 91 0 1 2 3 4 5 6
";

fn replace_line(n: usize, with: &str) -> String {
    VALID
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == n {
                with.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn truncate_after_line(n: usize) -> String {
    VALID.lines().take(n).collect::<Vec<_>>().join("\n")
}

/// (name, input, expected line, text the message must contain)
fn corpus() -> Vec<(&'static str, Vec<u8>, usize, &'static str)> {
    let s = |x: String| x.into_bytes();
    vec![
        ("empty file", vec![], 1, "empty file"),
        ("only white space", b"  \n\t\r\n".to_vec(), 1, "empty file"),
        (
            "binary garbage",
            vec![0x00, 0xff, 0x13, 0x37, 0x80, 0x01],
            1,
            "binary",
        ),
        (
            "wrong first keyword",
            s(replace_line(1, "HIERARCHIE")),
            1,
            "expected `HIERARCHY`",
        ),
        (
            "truncated after HIERARCHY",
            s(truncate_after_line(1)),
            1,
            "expected `ROOT`",
        ),
        (
            "truncated after ROOT",
            s(truncate_after_line(2)),
            2,
            "expected `{`",
        ),
        (
            "truncated in OFFSET",
            s(truncate_after_line(3) + "\n\tOFFSET 0 0"),
            4,
            "OFFSET component 3",
        ),
        (
            "truncated in CHANNELS",
            s(truncate_after_line(4) + "\n\tCHANNELS 6 Xposition"),
            5,
            "channel 2 of 6",
        ),
        (
            "truncated in joint body",
            s(truncate_after_line(9)),
            9,
            "inside joint `Spine`",
        ),
        (
            "truncated in End Site",
            s(truncate_after_line(11)),
            11,
            "OFFSET",
        ),
        (
            "truncated before MOTION",
            s(truncate_after_line(15)),
            15,
            "`MOTION`",
        ),
        (
            "truncated after MOTION",
            s(truncate_after_line(16)),
            16,
            "`Frames:`",
        ),
        (
            "truncated before Frame Time",
            s(truncate_after_line(17)),
            17,
            "`Frame`",
        ),
        (
            "JOINT without a name",
            s(replace_line(6, "\tJOINT")),
            6,
            "needs a joint name",
        ),
        (
            "ROOT without a name",
            s(replace_line(2, "ROOT")),
            2,
            "needs a joint name",
        ),
        (
            "close brace before open",
            s(replace_line(3, "}")),
            3,
            "expected `{`",
        ),
        (
            "missing closing brace",
            s(replace_line(14, "")),
            16,
            "`}` is missing",
        ),
        (
            "extra closing brace",
            s(replace_line(15, "}\n}")),
            16,
            "unbalanced braces",
        ),
        (
            "too few channel names",
            s(replace_line(9, "\t\tCHANNELS 3 Zrotation Xrotation")),
            10,
            "expected channel 3",
        ),
        (
            "too many channel names",
            s(replace_line(
                9,
                "\t\tCHANNELS 2 Zrotation Xrotation Yrotation",
            )),
            9,
            "more channels than declared",
        ),
        (
            "channel count not a number",
            s(replace_line(
                9,
                "\t\tCHANNELS three Zrotation Xrotation Yrotation",
            )),
            9,
            "channel count",
        ),
        (
            "channel count too large",
            s(replace_line(
                9,
                "\t\tCHANNELS 7 Zrotation Xrotation Yrotation",
            )),
            9,
            "at most 6",
        ),
        (
            "unknown channel name",
            s(replace_line(
                9,
                "\t\tCHANNELS 3 Zrotation Wrotation Yrotation",
            )),
            9,
            "`Wrotation`",
        ),
        (
            "duplicate channel",
            s(replace_line(
                9,
                "\t\tCHANNELS 3 Zrotation Zrotation Yrotation",
            )),
            9,
            "listed twice",
        ),
        (
            "bad OFFSET number",
            s(replace_line(8, "\t\tOFFSET 0 1o 0")),
            8,
            "`1o`",
        ),
        (
            "NaN in OFFSET",
            s(replace_line(8, "\t\tOFFSET 0 nan 0")),
            8,
            "finite",
        ),
        (
            "unknown keyword",
            s(replace_line(
                9,
                "\t\tROTATIONS 3 Zrotation Xrotation Yrotation",
            )),
            9,
            "unknown keyword `ROTATIONS`",
        ),
        (
            "duplicate joint name",
            s(replace_line(6, "\tJOINT Hips")),
            6,
            "duplicate joint name `Hips`",
        ),
        (
            "second OFFSET",
            s(replace_line(9, "\t\tOFFSET 1 2 3")),
            9,
            "second OFFSET",
        ),
        (
            "End without Site",
            s(replace_line(10, "\t\tEnd Point")),
            10,
            "`Site`",
        ),
        (
            "ROOT inside joint",
            s(replace_line(6, "\tROOT Spine")),
            6,
            "inside another joint",
        ),
        (
            "MOTION with no ROOT",
            b"HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0.1\n".to_vec(),
            2,
            "hierarchy is empty",
        ),
        (
            "Frames not a number",
            s(replace_line(17, "Frames: many")),
            17,
            "frame count",
        ),
        (
            "negative Frames",
            s(replace_line(17, "Frames: -2")),
            17,
            "frame count",
        ),
        (
            "Frame Time missing",
            s(replace_line(18, "Frame Rate: 30")),
            18,
            "`Frame Time:`",
        ),
        (
            "zero frame time",
            s(replace_line(18, "Frame Time: 0")),
            18,
            "positive",
        ),
        (
            "NaN frame time",
            s(replace_line(18, "Frame Time: NaN")),
            18,
            "finite",
        ),
        (
            "bad motion number",
            s(replace_line(20, "1 91 0 1 2 x3 4 5 6")),
            20,
            "frame 2 (channel 6 of 9)",
        ),
        (
            "nan in motion",
            s(replace_line(19, "0 90 0 1 nan 3 4 5 6")),
            19,
            "non-finite",
        ),
        (
            "inf in motion",
            s(replace_line(19, "0 90 0 1 2 inf 4 5 6")),
            19,
            "non-finite",
        ),
        (
            "overflowing number in motion",
            s(replace_line(19, "0 90 0 1 2 1e999 4 5 6")),
            19,
            "non-finite",
        ),
        (
            "keyword in motion",
            s(replace_line(20, "JOINT 1 2")),
            20,
            "expected a number",
        ),
        (
            "brace after End Site OFFSET missing",
            s(replace_line(13, "\t\tMOTION")),
            13,
            "close `End Site`",
        ),
    ]
}

#[test]
fn corpus_has_enough_variants() {
    assert!(corpus().len() >= 25);
}

#[test]
fn every_malformed_variant_names_its_line() {
    // The valid base parses.
    let ok = primo_bvh::parse(VALID.as_bytes()).unwrap();
    assert_eq!(ok.frames(), 2);
    for (name, input, line, needle) in corpus() {
        match primo_bvh::parse(&input) {
            Ok(_) => panic!("{name}: parsed without error"),
            Err(e) => {
                let msg = e.to_string();
                assert_eq!(e.line(), Some(line), "{name}: wrong line in `{msg}`");
                assert!(
                    msg.contains(needle),
                    "{name}: `{msg}` does not mention `{needle}`"
                );
                assert!(
                    msg.starts_with(&format!("line {line}, column ")),
                    "{name}: `{msg}`"
                );
            }
        }
    }
}

#[test]
fn file_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("primo-bvh-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.bvh");
    std::fs::write(&p, replace_line(8, "\t\tOFFSET 0 bad 0")).unwrap();
    let msg = primo_bvh::read_file(&p).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!("{}: line 8, column", p.display())),
        "{msg}"
    );
    let missing = primo_bvh::read_file(dir.join("missing.bvh"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("missing.bvh"), "{missing}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tolerated_oddities_are_warnings() {
    // Declared frame count too high, rows wrapped over lines, CRLF, an incomplete last row.
    let text = VALID
        .replace("Frames: 2", "Frames: 5")
        .replace("0 90 0 1 2 3 4 5 6\n", "0 90 0 1\n2 3 4 5 6\n")
        .replace('\n', "\r\n")
        + "7 8 9";
    let bvh = primo_bvh::parse(text.as_bytes()).unwrap();
    assert_eq!(bvh.frames(), 2);
    assert_eq!(
        bvh.motion.row(0),
        &[0.0, 90.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    );
    assert_eq!(bvh.warnings.len(), 2, "{:?}", bvh.warnings);
    assert!(bvh.warnings[0].contains("incomplete (3 of 9 values"));
    assert!(bvh.warnings[1].contains("`Frames: 5` but the file holds 2"));
    // `End site`, tabs after keywords, exponent numbers, lone CR line endings.
    let text = VALID
        .replace("End Site", "End site")
        .replace("Frames: 2", "Frames:\t2")
        .replace("1 91 0", "1e0 9.1E1 -0e-3")
        .replace('\n', "\r");
    let bvh = primo_bvh::parse(text.as_bytes()).unwrap();
    assert_eq!(bvh.motion.row(1)[..3], [1.0, 91.0, 0.0]);
    assert!(bvh.warnings.is_empty());
}

#[test]
fn huge_declared_frame_count_does_not_allocate() {
    let text = VALID.replace("Frames: 2", "Frames: 1000000000000");
    let bvh = primo_bvh::parse(text.as_bytes()).unwrap();
    assert_eq!(bvh.frames(), 2);
    assert!(bvh.motion.values.capacity() < 1000);
    assert!(bvh.warnings.iter().any(|w| w.contains("1000000000000")));
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let mut text = String::from("HIERARCHY\n");
    for i in 0..5000 {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 0 0\n"));
    }
    let text = text.replacen("JOINT", "ROOT", 1);
    let err = primo_bvh::parse(text.as_bytes()).unwrap_err().to_string();
    assert!(err.contains("nested deeper"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Byte edits of a valid file (replace, insert, delete, truncate) never panic, and every
    /// error names a line inside the input.
    #[test]
    fn mutations_never_panic(edits in prop::collection::vec((0usize..400, any::<u8>(), 0u8..4), 1..8)) {
        let mut bytes = VALID.as_bytes().to_vec();
        for (pos, byte, kind) in edits {
            let p = pos % (bytes.len() + 1);
            match kind {
                0 if p < bytes.len() => bytes[p] = byte,
                1 => bytes.insert(p, byte),
                2 if p < bytes.len() => { bytes.remove(p); }
                _ => bytes.truncate(p),
            }
        }
        match primo_bvh::parse(&bytes) {
            Ok(bvh) => {
                prop_assert_eq!(bvh.motion.values.len(), bvh.frames() * bvh.motion.channels);
                prop_assert!(bvh.motion.values.iter().all(|v| v.is_finite()));
                // Anything that parses also writes and re-parses.
                let text = primo_bvh::write_string(&bvh, primo_bvh::WriteOptions::default()).unwrap();
                prop_assert!(primo_bvh::parse(text.as_bytes()).is_ok());
            }
            Err(e) => {
                let lines = bytes.iter().filter(|&&b| b == b'\n' || b == b'\r').count() + 1;
                prop_assert!(e.line().is_some_and(|l| l >= 1 && l <= lines));
            }
        }
    }

    /// Token-level mutations: swap in keywords and numbers that confuse a parser.
    #[test]
    fn token_mutations_never_panic(picks in prop::collection::vec((0usize..200, 0usize..14), 1..5)) {
        const TOKENS: [&str; 14] = ["{", "}", "JOINT", "ROOT", "End", "Site", "OFFSET", "CHANNELS",
            "MOTION", "Frames:", "Time:", "nan", "-1e308", "99999999999999999999"];
        let mut toks: Vec<String> = VALID.split_whitespace().map(String::from).collect();
        for (pos, t) in picks {
            let p = pos % toks.len();
            toks[p] = TOKENS[t].to_string();
        }
        let text = toks.join("\n");
        let _ = primo_bvh::parse(text.as_bytes());
    }
}
