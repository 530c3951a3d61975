//! Issue 20: output directories never eat user data, a kill during a replace leaves the old
//! or the new output whole, adversarial inputs are refused cleanly (exit 2, never a panic,
//! an abort or a hang), and everything primo writes reads back through primo.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use common::{TempDir, primo, primo_exe};
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn golden() -> PathBuf {
    common::repo_root().join("tests/golden/model_v1.primo.json")
}

/// `primo simulate` of the golden model: two characters, half a second at 10 fps.
fn small_run(seed: u32, out: &Path) -> Vec<String> {
    [
        "simulate",
        golden().to_str().unwrap(),
        "--characters",
        "2",
        "--seconds",
        "0.5",
        "--fps",
        "10",
        "--seed",
        &seed.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

fn run_in(dir: &Path, args: &[String]) -> std::process::Output {
    Command::new(primo_exe())
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

/// Every file of a directory (names, including dot files, to contents).
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// Entries of `dir` that are primo temporaries (`.NAME.primo-...`).
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".primo-tmp-") || n.contains(".primo-old-"))
        .collect()
}

fn assert_refused(out: &std::process::Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert!(err.starts_with("error: "), "{what}: {err}");
    err
}

#[test]
fn the_users_file_survives_every_out_trick() {
    let tmp = TempDir::new("out-tricks");
    let t = &tmp.0;
    let docs = t.join("Documents");
    std::fs::create_dir_all(&docs).unwrap();
    std::fs::write(docs.join("taxes.txt"), "tax").unwrap();
    std::fs::write(t.join("notes.txt"), "keep").unwrap();
    std::os::unix::fs::symlink(&docs, t.join("link")).unwrap();
    std::os::unix::fs::symlink(t.join("nowhere"), t.join("dangling")).unwrap();
    let before_docs = snapshot(&docs);
    let sim = |out: &str| small_run(1, Path::new(out));
    let demo = |out: &str| -> Vec<String> {
        [
            "demo",
            "--bvh",
            common::repo_root()
                .join("data/sample_walk.bvh")
                .to_str()
                .unwrap(),
            "--seconds",
            "5",
            "--out",
            out,
        ]
        .map(String::from)
        .to_vec()
    };
    let tricks: Vec<(PathBuf, &str, &str)> = vec![
        (t.clone(), "typo/../Documents", "missing directory"),
        (t.clone(), "fresh/..", "missing directory"),
        (t.clone(), "a/b/../../Documents", "missing directory"),
        (t.clone(), "Documents", "taxes.txt"),
        (t.clone(), "Documents/..", "current directory"),
        (t.clone(), "Documents/../Documents", "taxes.txt"),
        (docs.clone(), "../notes.txt", "not a directory"),
        (t.clone(), "Documents/taxes.txt", "not a directory"),
        (docs.clone(), ".", "current directory"),
        (docs.clone(), "..", "current directory"),
        (docs.clone(), "../Documents", "current directory"),
        (t.clone(), "link", "symbolic link"),
        (t.clone(), "link/", "symbolic link"),
        (t.clone(), "link/.", "symbolic link"),
        (t.clone(), "dangling", "symbolic link"),
        (t.clone(), "/", "cannot replace"),
    ];
    // Issue 33 item 2: `figure --out` goes through the same rules (refused before its runs).
    let figure = |out: &str| -> Vec<String> {
        ["figure", "fig4", "--trials", "2", "--out", out]
            .map(String::from)
            .to_vec()
    };
    for (cwd, out, needle) in &tricks {
        for args in [sim(out), demo(out), figure(out)] {
            let r = run_in(cwd, &args);
            let err = assert_refused(&r, &format!("{} --out {out}", args[0]));
            assert!(err.contains(needle), "--out {out}: {err}");
            assert_eq!(snapshot(&docs), before_docs, "--out {out}");
            assert_eq!(
                std::fs::read_to_string(t.join("notes.txt")).unwrap(),
                "keep"
            );
        }
    }
    assert!(!t.join("typo").exists() && !t.join("fresh").exists() && !t.join("a").exists());
    assert!(!t.join("nowhere").exists());
    // An earlier output with a file the user added is not replaced; the file is named.
    let out1 = t.join("out1");
    common::assert_success(&run_in(t, &sim("out1")), "first run");
    std::fs::write(out1.join("mine.txt"), "mine").unwrap();
    let err = assert_refused(&run_in(t, &sim("out1")), "user file in output");
    assert!(err.contains("mine.txt"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out1.join("mine.txt")).unwrap(),
        "mine"
    );
    // A subdirectory is refused too.
    std::fs::remove_file(out1.join("mine.txt")).unwrap();
    std::fs::create_dir(out1.join("sub")).unwrap();
    std::fs::write(out1.join("sub/deep.txt"), "deep").unwrap();
    let err = assert_refused(&run_in(t, &sim("out1")), "directory in output");
    assert!(err.contains("sub"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out1.join("sub/deep.txt")).unwrap(),
        "deep"
    );
    std::fs::remove_dir_all(out1.join("sub")).unwrap();
    // `--out .` from inside an earlier output keeps it (and the working directory).
    let before = snapshot(&out1);
    let err = assert_refused(&run_in(&out1, &sim(".")), "--out . inside output");
    assert!(err.contains("current directory"), "{err}");
    assert_eq!(snapshot(&out1), before);
    // A clean earlier output is replaced; nothing is left beside it.
    let r = run_in(t, &{
        let mut a = sim("out1");
        assert_eq!(a[2], "--characters");
        a[3] = "3".into();
        a
    });
    common::assert_success(&r, "replacing an output");
    assert!(out1.join("character_002.bvh").is_file());
    assert!(temporaries(t).is_empty(), "{:?}", temporaries(t));
    assert_eq!(snapshot(&docs), before_docs);
}

/// Kill `primo simulate` at 20 random steps of replacing an output (the hidden
/// `PRIMO_DEBUG_OUT_STEPS` hook pauses after every step of the directory write, so the kill
/// lands exactly there): the final name always holds the complete old or the complete new
/// output, and the next run cleans up what the killed one left.
#[test]
fn a_kill_during_a_replace_leaves_the_old_or_the_new_output() {
    let tmp = TempDir::new("kill");
    let t = &tmp.0;
    std::fs::write(t.join("notes.txt"), "keep").unwrap();
    let out = t.join("out");
    let (ref_a, ref_b) = (t.join("ref_a"), t.join("ref_b"));
    common::assert_success(&run_in(t, &small_run(1, &ref_a)), "reference A");
    common::assert_success(&run_in(t, &small_run(2, &ref_b)), "reference B");
    let (a, b) = (snapshot(&ref_a), snapshot(&ref_b));
    assert_ne!(a, b);
    // Run B over A, stopping after `kill_at` steps (None: answer every step).
    let stepped = |kill_at: Option<usize>| -> (usize, bool) {
        let mut child = Command::new(primo_exe())
            .current_dir(t)
            .args(small_run(2, &out))
            .env("PRIMO_DEBUG_OUT_STEPS", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        let stderr = std::io::BufReader::new(child.stderr.take().unwrap());
        let mut steps = 0;
        let mut killed = false;
        for line in stderr.lines() {
            let line = line.unwrap();
            if !line.starts_with("primo-debug-step: ") {
                continue;
            }
            if Some(steps) == kill_at {
                child.kill().unwrap();
                killed = true;
                break;
            }
            steps += 1;
            let _ = stdin.write_all(b"\n");
        }
        drop(stdin);
        let status = child.wait().unwrap();
        assert!(killed || status.success(), "stepped run failed");
        (steps, killed)
    };
    let reset = || {
        common::assert_success(&run_in(t, &small_run(1, &out)), "writing A");
        assert_eq!(snapshot(&out), a);
        assert!(temporaries(t).is_empty(), "{:?}", temporaries(t));
    };
    reset();
    let (steps, _) = stepped(None);
    assert_eq!(snapshot(&out), b);
    assert!(steps >= 8, "{steps} steps");
    let mut seed: u64 = 20;
    let mut outcomes = (0, 0);
    for _ in 0..20 {
        reset();
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let at = (seed >> 33) as usize % steps;
        let (_, killed) = stepped(Some(at));
        assert!(killed);
        let now = snapshot(&out);
        if now == a {
            outcomes.0 += 1;
        } else if now == b {
            outcomes.1 += 1;
        } else {
            panic!(
                "killed after step {at}: {} holds neither output: {:?}",
                out.display(),
                now.keys().collect::<Vec<_>>()
            );
        }
        assert_eq!(
            std::fs::read_to_string(t.join("notes.txt")).unwrap(),
            "keep"
        );
    }
    assert!(
        outcomes.0 > 0 && outcomes.1 > 0,
        "kills before and after the swap: {outcomes:?}"
    );
    reset();
}

#[test]
fn stale_temporaries_go_only_when_their_owner_is_gone() {
    let tmp = TempDir::new("stale");
    let t = &tmp.0;
    let out = t.join("out");
    common::assert_success(&run_in(t, &small_run(1, &out)), "first run");
    let dead = {
        let mut c = Command::new("true").spawn().unwrap();
        let pid = c.id();
        c.wait().unwrap();
        pid
    };
    let make = |name: &str, files: &[&str], extra: Option<&str>| {
        let d = t.join(name);
        std::fs::create_dir(&d).unwrap();
        let mut marker = String::from("primo output directory\n");
        for f in files {
            marker.push_str(&format!("file {f}\n"));
            std::fs::write(d.join(f), "x").unwrap();
        }
        std::fs::write(d.join(".primo-simulate"), marker).unwrap();
        if let Some(e) = extra {
            std::fs::write(d.join(e), "user").unwrap();
        }
        d
    };
    let dead_tmp = make(&format!(".out.primo-tmp-{dead}"), &["a.bvh"], None);
    let live_tmp = make(
        &format!(".out.primo-tmp-{}", std::process::id()),
        &["a.bvh"],
        None,
    );
    let dead_old = make(
        &format!(".out.primo-old-{dead}"),
        &["b.bvh"],
        Some("user.txt"),
    );
    let r = run_in(t, &small_run(2, &out));
    common::assert_success(&r, "second run");
    assert!(!dead_tmp.exists(), "the dead run's temporary is cleaned");
    assert!(live_tmp.join("a.bvh").is_file(), "a live owner's is kept");
    // The dead run's old directory holds a file primo did not write: only that is left.
    assert_eq!(
        std::fs::read_dir(&dead_old).unwrap().count(),
        2,
        "user.txt and the marker stay"
    );
    assert!(dead_old.join("user.txt").is_file() && !dead_old.join("b.bvh").exists());
    assert!(String::from_utf8_lossy(&r.stderr).contains("user.txt"));
}

/// Model text from the golden file with `edit` applied to its JSON.
fn model_with(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(golden()).unwrap()).unwrap();
    edit(&mut v);
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    p
}

/// Every input of issue 20 that panicked, aborted or hung exits 2 with a message, leaves no
/// output and no temporary.
#[test]
fn adversarial_inputs_are_refused_cleanly() {
    let tmp = TempDir::new("adversarial");
    let t = &tmp.0;
    let g = golden();
    let g = g.to_str().unwrap();
    let out = t.join("o");
    let o = out.to_str().unwrap();
    let write = |name: &str, text: &str| {
        let p = t.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let ev_k = write("k.txt", "0.5 k 1e300\n");
    let ev_perturb = write("perturb.txt", "0 perturb 0 1e300\n");
    write("user.txt", "mine");
    let far_paths = write(
        "far.json",
        r#"{"format": "primo-paths", "version": 1, "characters": [{"start": [9.2e18, 0], "waypoints": [[0, 100]]}]}"#,
    );
    let ev_omega = write("omega.txt", "0.5 omega all 1e308\n");
    let edges_max = write("max.txt", "0 18446744073709551615\n");
    let edges_big = write("big.txt", "0 1\n0 100000000000\n");
    let sample = common::repo_root().join("data/sample_walk.bvh");
    let sample_text = std::fs::read_to_string(&sample).unwrap();
    let sample_str = sample.to_str().unwrap();
    // `sync-rate` on a ring of 4 at k = 1 with `extra` flags.
    let sync = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = vec!["sync-rate", "--graph", "ring", "--n", "4", "--k", "1"];
        v.extend_from_slice(extra);
        v
    };
    let frame_time = |ft: &str| {
        let text: String = sample_text
            .lines()
            .map(|l| {
                if l.starts_with("Frame Time:") {
                    format!("Frame Time: {ft}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        write(&format!("ft{ft}.bvh"), &text)
    };
    let (tiny, huge) = (frame_time("1e-20"), frame_time("1e300"));
    let models: Vec<(PathBuf, &str)> = vec![
        (
            model_with(t, "period.json", |v| {
                v["period_secs"] = 1e-10.into();
                v["omega_rad_per_sec"] = (std::f64::consts::TAU / 1e-10).into();
            }),
            "period_secs",
        ),
        (
            model_with(t, "delay.json", |v| {
                v["channels"][4]["delays_secs"][0] = 1e308.into()
            }),
            "delays_secs",
        ),
        (
            model_with(t, "coef.json", |v| {
                v["sources"][0]["coefficients"][0] = 1e308.into()
            }),
            "coefficients",
        ),
        (
            model_with(t, "svs.json", |v| {
                v["sources"][0]["support_vectors"] =
                    vec![serde_json::json!([1.0, 0.0]); 10_000].into();
                v["sources"][0]["coefficients"] = vec![serde_json::json!(0.1); 10_000].into();
            }),
            "support vectors",
        ),
        (
            model_with(t, "joints.json", |v| {
                let knee = v["skeleton"]["joints"][1].clone();
                let joints = v["skeleton"]["joints"].as_array_mut().unwrap();
                for i in 0..20_000 {
                    let mut j = knee.clone();
                    j["name"] = format!("j{i}").into();
                    joints.push(j);
                }
            }),
            "20002 joints",
        ),
        (
            model_with(t, "names.json", |v| {
                v["skeleton"]["joints"][1]["name"] = "Hips".into()
            }),
            "skeleton.joints[1].name",
        ),
        (
            model_with(t, "inject.json", |v| {
                v["skeleton"]["joints"][1]["name"] = "Knee\nMOTION".into()
            }),
            "control characters",
        ),
        (
            model_with(t, "feet.json", |v| v["feet"][1]["joint"] = 1.into()),
            "feet must differ",
        ),
    ];
    let mut cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "simulate",
                g,
                "--characters",
                "9223372036854775807",
                "--out",
                o,
            ],
            "memory",
        ),
        (
            vec!["simulate", g, "--characters", "100000000", "--out", o],
            "memory",
        ),
        (
            vec!["simulate", g, "--seconds", "1e308", "--out", o],
            "frames",
        ),
        (
            vec!["simulate", g, "--seconds", "1e9", "--out", o],
            "frames",
        ),
        (vec!["simulate", g, "--k", "1e9", "--out", o], "stiffness"),
        (
            vec!["simulate", g, "--leader-alpha", "1e9", "--out", o],
            "alpha = 1e9",
        ),
        (
            vec!["simulate", g, "--events", &ev_k, "--out", o],
            "stiffness",
        ),
        (
            vec!["simulate", g, "--events", &ev_omega, "--out", o],
            "omega up to",
        ),
        (
            vec!["simulate", g, "--spacing", "1e308", "--out", o],
            "spacing",
        ),
        (vec!["simulate", "/dev/zero", "--out", o], "binary"),
        (
            vec!["simulate", g, "--graph", &edges_max, "--out", o],
            "too large",
        ),
        (vec!["inspect", "/dev/zero"], "binary"),
        // Issue 33 item 8: bounded like every other size, naming the flag and the limit.
        (
            vec!["synth", "walk", "--cycles", "9223372036854775807", "-o", o],
            "invalid --cycles 9223372036854775807: primo synth writes 2 to 1000 cycles",
        ),
        (
            vec!["synth", "walk", "--cycles", "1000000", "-o", o],
            "invalid --cycles 1000000",
        ),
        (
            vec!["synth", "walk", "--cycles", "1", "-o", o],
            "invalid --cycles 1",
        ),
        (vec!["train", "/dev/zero", "-o", o], "binary"),
        (vec!["stability", "--graph", &edges_max], "too large"),
        (vec!["stability", "--graph", &edges_big], "too large"),
        (vec!["bench", "--characters", "10000000"], "memory"),
        (vec!["bench", "--seconds", "1e308"], "frames"),
        (vec!["train", &tiny, "-o", o], "frame_time_secs"),
        (vec!["train", &huge, "-o", o], "frame_time_secs"),
        (vec!["decompose", &tiny], "frame_time_secs"),
        (
            vec!["decompose", &huge, "--mode", "linear"],
            "frame_time_secs",
        ),
        (
            vec!["sync-rate", "--graph", "ring", "--n", "4", "--k", "1e308"],
            "stiffness",
        ),
        (
            vec![
                "sync-rate",
                "--graph",
                "ring",
                "--n",
                "6",
                "--k",
                "1",
                "--trials",
                "1000000000",
            ],
            "bytes",
        ),
        (
            vec![
                "sync-rate",
                "--graph",
                "ring",
                "--n",
                "100000000",
                "--k",
                "1",
                "--trials",
                "2",
            ],
            "bytes",
        ),
        (
            vec![
                "train",
                sample.to_str().unwrap(),
                "--feet",
                "LeftAnkle,LeftAnkle",
                "-o",
                o,
            ],
            "feet",
        ),
        // Issue 33 item 14: nonsense refused, naming what is wrong.
        (
            vec![
                "train",
                sample.to_str().unwrap(),
                "--feet",
                "Head,Neck",
                "-o",
                o,
            ],
            "`Head` is not a foot",
        ),
        (
            vec![
                "train",
                sample.to_str().unwrap(),
                "--target-vaf",
                "0.9",
                "-o",
                o,
            ],
            "--target-vaf applies only with --sources auto",
        ),
        (
            vec!["simulate", g, "--events", &ev_perturb, "--out", o],
            "angle 1e300 rad is too large",
        ),
        (
            vec![
                "stability",
                "--graph",
                "ring",
                "--n",
                "4",
                "--leader-alpha",
                "1",
                "--leader-targets",
                "0,0",
            ],
            "follower 0 is listed twice",
        ),
        // Issue 33 items 9, 11, 12: the flag the user gave is named; OS errors say what was
        // expected.
        (sync(&["--step-secs", "1e-308"]), "invalid --step-secs"),
        (sync(&["--step-secs", "1e300"]), "invalid --step-secs"),
        (sync(&["--sample-secs", "1e-308"]), "invalid --sample-secs"),
        (vec!["convert", sample_str, "."], "is a directory"),
        (vec!["convert", sample_str, "Docs/"], "is a directory"),
        (vec!["train", sample_str, "-o", "."], "-o . is a directory"),
        (
            vec!["convert", sample_str, "user.txt/x.bvh"],
            "user.txt is a file",
        ),
        (
            vec!["simulate", g, "--out", "user.txt/x"],
            "user.txt is a file",
        ),
        (
            vec!["figure", "fig4", "--out", "user.txt"],
            "not a directory",
        ),
        (
            vec![
                "simulate",
                g,
                "--scenario",
                "circle",
                "--radius",
                "100000",
                "--out",
                o,
            ],
            "--radius 100000: scenario circle",
        ),
        (
            vec!["simulate", g, "--paths", &far_paths, "--out", o],
            "character 0: start",
        ),
        (
            sync(&["--seconds", "1e308"]),
            "invalid --seconds: must be in (0, 8.64e4] s (synchrony sets in within seconds), got 1e308",
        ),
        // Issue 33 item 10: numbers as a person reads them.
        (
            vec!["stability", "--graph", "ring", "--n", "4", "--mu", "1e308"],
            "got 1e308",
        ),
        (
            vec![
                "train",
                sample.to_str().unwrap(),
                "--start",
                "1e308",
                "-o",
                o,
            ],
            "1e308",
        ),
        (
            vec![
                "train",
                sample.to_str().unwrap(),
                "--min-vaf",
                "1e308",
                "-o",
                o,
            ],
            "got 1e308",
        ),
    ]
    .into_iter()
    .map(|(a, n)| (a.into_iter().map(String::from).collect(), n))
    .collect();
    for (m, needle) in &models {
        cases.push((
            ["simulate", m.to_str().unwrap(), "--out", o]
                .map(String::from)
                .to_vec(),
            needle,
        ));
    }
    for (args, needle) in &cases {
        let r = run_in(t, args);
        let err = assert_refused(&r, &format!("{args:?}"));
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("00000000000000000000"), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left output");
        assert!(temporaries(t).is_empty(), "{args:?}: {:?}", temporaries(t));
    }
}

/// What primo writes, primo reads: simulate's BVH (also with a joint name holding a space)
/// and CSV, convert's and synth's BVH, train's model, export's glTF without `null` or `inf`.
#[test]
fn every_output_reads_back() {
    let tmp = TempDir::new("readback");
    let t = &tmp.0;
    let spaced = model_with(t, "spaced.json", |v| {
        v["skeleton"]["joints"][1]["name"] = "Left Knee".into()
    });
    let inspect = |p: &Path| -> serde_json::Value {
        let r = primo(&["inspect", "--json", p.to_str().unwrap()]);
        common::assert_success(&r, &format!("inspect {}", p.display()));
        serde_json::from_slice(&r.stdout).unwrap()
    };
    for (model, chars) in [
        (golden(), 3usize),
        (common::repo_root().join("data/sample_walk.primo.json"), 2),
        (spaced.clone(), 2),
    ] {
        let out = t.join(format!(
            "sim-{}",
            model.file_stem().unwrap().to_string_lossy()
        ));
        let r = primo(&[
            "simulate",
            model.to_str().unwrap(),
            "--characters",
            &chars.to_string(),
            "--seconds",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        common::assert_success(&r, "simulate");
        for i in 0..chars {
            let v = inspect(&out.join(format!("character_{i:03}.bvh")));
            assert_eq!(v["frames"], 121);
            assert_eq!(v["warnings"].as_array().unwrap().len(), 0, "{v}");
        }
        let csv = std::fs::read_to_string(out.join("phases.csv")).unwrap();
        assert_eq!(csv.lines().count(), 122);
        for line in csv.lines().skip(1) {
            assert_eq!(line.split(',').count(), chars + 2);
            assert!(
                line.split(',')
                    .all(|x| x.parse::<f64>().unwrap().is_finite())
            );
        }
    }
    let v = inspect(&t.join("sim-spaced/character_000.bvh"));
    assert!(v.to_string().contains("Left Knee"), "{v}");
    // convert and synth.
    let synth = t.join("walk.bvh");
    common::assert_success(
        &primo(&["synth", "walk", "-o", synth.to_str().unwrap()]),
        "synth",
    );
    inspect(&synth);
    let conv = t.join("conv.bvh");
    common::assert_success(
        &primo(&[
            "convert",
            synth.to_str().unwrap(),
            conv.to_str().unwrap(),
            "--scale",
            "0.01",
            "--order",
            "XYZ",
        ]),
        "convert",
    );
    inspect(&conv);
    // A scale that overflows is refused, naming the output, and writes nothing.
    let bad = t.join("bad.bvh");
    let r = primo(&[
        "convert",
        synth.to_str().unwrap(),
        bad.to_str().unwrap(),
        "--scale",
        "1e308",
    ]);
    let err = assert_refused(&r, "convert --scale 1e308");
    assert!(err.contains("bad.bvh"), "{err}");
    assert!(!bad.exists());
    // train's model loads into simulate.
    let model = t.join("m.primo.json");
    common::assert_success(
        &primo(&[
            "train",
            synth.to_str().unwrap(),
            "-o",
            model.to_str().unwrap(),
        ]),
        "train",
    );
    common::assert_success(
        &primo(&[
            "simulate",
            model.to_str().unwrap(),
            "--seconds",
            "1",
            "--out",
            t.join("from-trained").to_str().unwrap(),
        ]),
        "simulate the trained model",
    );
    // export: finite numbers only.
    let gltf = t.join("x.gltf");
    common::assert_success(
        &primo(&[
            "export",
            spaced.to_str().unwrap(),
            conv.to_str().unwrap(),
            "--gltf",
            gltf.to_str().unwrap(),
        ]),
        "export",
    );
    let text = std::fs::read_to_string(&gltf).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    // No null anywhere in the JSON (serde writes a non-finite number as null), and no
    // non-finite float in the buffer.
    fn no_null(v: &serde_json::Value) -> bool {
        match v {
            serde_json::Value::Null => false,
            serde_json::Value::Array(a) => a.iter().all(no_null),
            serde_json::Value::Object(o) => o.values().all(no_null),
            _ => true,
        }
    }
    assert!(no_null(&doc), "glTF holds null");
    assert!(doc["nodes"].as_array().unwrap().len() > 2);
    let uri = doc["buffers"][0]["uri"].as_str().unwrap();
    let b64 = uri.split_once("base64,").unwrap().1;
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let mut bytes = Vec::new();
    for chunk in b64.as_bytes().chunks(4) {
        let n = chunk.iter().take_while(|&&c| c != b'=').count();
        let v = chunk[..n]
            .iter()
            .fold(0u32, |acc, &c| (acc << 6) | value(c) as u32)
            << (6 * (4 - n));
        bytes.extend(&v.to_be_bytes()[1..n]);
    }
    // Every float accessor's bytes are finite f32 values.
    for acc in doc["accessors"].as_array().unwrap() {
        if acc["componentType"] != 5126 {
            continue;
        }
        let view = &doc["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
            + acc["byteOffset"].as_u64().unwrap_or(0) as usize;
        let per = match acc["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            _ => 1,
        };
        let count = acc["count"].as_u64().unwrap() as usize * per;
        for k in 0..count {
            let b = &bytes[start + 4 * k..start + 4 * k + 4];
            let v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            assert!(v.is_finite(), "accessor {acc}: value {k} is {v}");
        }
    }
}

/// A file-size limit (`ulimit -f`) makes the write fail with "File too large", reported once,
/// with nothing left behind (SIGXFSZ used to kill primo silently).
#[test]
fn a_file_size_limit_is_reported_and_cleaned_up() {
    let tmp = TempDir::new("xfsz");
    let t = &tmp.0;
    let out = t.join("big");
    let r = Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 64 && exec \"$0\" \"$@\"")
        .arg(primo_exe())
        .args(small_run(1, &out).iter().map(|s| {
            if s == "0.5" {
                "60".to_string()
            } else {
                s.clone()
            }
        }))
        .output()
        .unwrap();
    let err = assert_refused(&r, "ulimit -f");
    assert!(err.contains("File too large"), "{err}");
    assert_eq!(err.matches("File too large").count(), 1, "{err}");
    assert!(!out.exists());
    assert!(temporaries(t).is_empty(), "{:?}", temporaries(t));
}

#[test]
fn errors_are_reported_once_and_name_the_file() {
    let tmp = TempDir::new("errors");
    let t = &tmp.0;
    let r = primo(&["inspect", t.to_str().unwrap()]);
    let err = assert_refused(&r, "inspect DIR").to_lowercase();
    assert_eq!(err.matches("is a directory").count(), 1, "{err}");
    assert!(err.contains(t.to_str().unwrap()), "{err}");
    let r = primo(&[
        "simulate",
        t.to_str().unwrap(),
        "--out",
        t.join("o").to_str().unwrap(),
    ]);
    let err = assert_refused(&r, "simulate DIR").to_lowercase();
    assert_eq!(err.matches("is a directory").count(), 1, "{err}");
    // An OS error from a write (a directory where the output file goes) is not doubled.
    let synth = t.join("walk.bvh");
    common::assert_success(
        &primo(&["synth", "walk", "-o", synth.to_str().unwrap()]),
        "synth",
    );
    // Issue 33 item 12: said in words, not as the OS's error.
    let r = primo(&["convert", synth.to_str().unwrap(), t.to_str().unwrap()]);
    let err = assert_refused(&r, "convert into a directory");
    assert_eq!(err.matches("is a directory").count(), 1, "{err}");
    assert!(
        err.contains("wants a file name") && !err.contains("os error"),
        "{err}"
    );
    let missing = t.join("missing.primo.json");
    let r = primo(&[
        "simulate",
        missing.to_str().unwrap(),
        "--out",
        t.join("o").to_str().unwrap(),
    ]);
    let err = assert_refused(&r, "missing model");
    assert!(err.contains("missing.primo.json"), "{err}");
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
    // Huge numbers are printed in exponent form, not as 300-digit decimals.
    let r = primo(&[
        "simulate",
        golden().to_str().unwrap(),
        "--seconds",
        "1e300",
        "--out",
        t.join("o").to_str().unwrap(),
    ]);
    let err = assert_refused(&r, "--seconds 1e300");
    assert!(err.len() < 300 && err.contains("1e300"), "{err}");
}

/// Issue 33 items 1, 3, 5, 13: no output over an input, primo's own leftovers recognised and
/// removed (only when their process is gone), every name the file system takes writable.
#[test]
fn outputs_never_replace_inputs_and_temporaries_stay_out_of_the_way() {
    let tmp = TempDir::new("temporaries");
    let t = &tmp.0;
    let sample = common::repo_root().join("data/sample_walk.bvh");
    let clip = t.join("clip.bvh");
    std::fs::copy(&sample, &clip).unwrap();
    let original = std::fs::read(&clip).unwrap();
    let c = clip.to_str().unwrap();
    // The same file by another name counts too.
    std::os::unix::fs::symlink(&clip, t.join("alias.bvh")).unwrap();
    for args in [
        vec!["train", c, "-o", c],
        vec!["train", c, "-o", "alias.bvh"],
        vec!["convert", c, c],
        vec!["convert", "clip.bvh", "./clip.bvh"],
    ] {
        let args: Vec<String> = args.into_iter().map(String::from).collect();
        let err = assert_refused(&run_in(t, &args), &format!("{args:?}"));
        assert!(err.contains("an input of this run"), "{args:?}: {err}");
        assert_eq!(std::fs::read(&clip).unwrap(), original, "{args:?}");
    }
    // Leftovers of killed runs: gone when their process is (a PID above Linux's largest),
    // kept while it runs (this test's own PID), other dot files untouched.
    let dead = 4_194_305;
    let alive = std::process::id();
    let stale = [
        format!(".primo-{dead}-0123456789abcdef.tmp"),
        format!(".out.bvh.tmp{dead}"),
    ];
    let kept = [
        format!(".primo-{alive}-0123456789abcdef.tmp"),
        ".hidden".to_string(),
        format!(".other.bvh.tmp{dead}"),
    ];
    for n in stale.iter().chain(&kept) {
        std::fs::write(t.join(n), "left").unwrap();
    }
    let r = run_in(t, &["convert", "clip.bvh", "out.bvh"].map(String::from));
    common::assert_success(&r, "convert");
    for n in &stale {
        assert!(!t.join(n).exists(), "{n} was left");
    }
    for n in &kept {
        assert!(t.join(n).exists(), "{n} was removed");
    }
    // Every name the file system takes can be written: a 250-byte file and directory name.
    let long = format!("{}.bvh", "n".repeat(246));
    let r = run_in(
        t,
        &["convert".to_string(), "clip.bvh".to_string(), long.clone()],
    );
    common::assert_success(&r, "convert to a 250-byte name");
    assert!(t.join(&long).is_file());
    let long_dir = "d".repeat(250);
    let r = run_in(t, &small_run(1, Path::new(&long_dir)));
    common::assert_success(&r, "simulate into a 250-byte directory name");
    let r = run_in(t, &small_run(2, Path::new(&long_dir)));
    common::assert_success(&r, "replacing it");
    assert!(t.join(&long_dir).join("character_000.bvh").is_file());
    assert!(temporaries(t).is_empty(), "{:?}", temporaries(t));
    // Issue 33 item 1 as reported: a link planted at the temporary name the old scheme
    // predicted (`.NAME.tmpPID`, PID the `exec`ed primo's) is never written through.
    let victim = t.join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    let script = format!(
        "ln -s {} .m.primo.json.tmp$$ && exec {} train clip.bvh -o m.primo.json",
        victim.display(),
        primo_exe().display()
    );
    let r = Command::new("bash")
        .arg("-c")
        .arg(&script)
        .current_dir(t)
        .output()
        .unwrap();
    common::assert_success(&r, "train beside a planted link");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    let m = std::fs::symlink_metadata(t.join("m.primo.json")).unwrap();
    assert!(m.file_type().is_file(), "{m:?}");
    // A simulation's output directory may not hold its own inputs.
    let model = t.join("m.primo.json");
    std::fs::copy(golden(), &model).unwrap();
    let out = t.join("withinput");
    common::assert_success(&run_in(t, &small_run(1, &out)), "first run");
    let inside = out.join("events.txt");
    std::fs::write(&inside, "1 k 0.5\n").unwrap();
    let r = run_in(
        t,
        &[
            "simulate",
            model.to_str().unwrap(),
            "--events",
            inside.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from),
    );
    let err = assert_refused(&r, "an input inside --out");
    assert!(err.contains("events.txt"), "{err}");
    assert!(inside.is_file());
}

/// Issue 33 items 4, 14, 15: a read-only old output is refused up front (not as root, who
/// may write anywhere); a negative k is accepted with a warning saying what it is; a
/// disconnected graph's lambda2 is 0; `sync-rate` never prints an infinite offset.
#[test]
fn read_only_outputs_repulsive_coupling_and_degenerate_figures_are_explained() {
    let tmp = TempDir::new("explained");
    let t = &tmp.0;
    // Root may delete anything, so as root the runs drop to user `nobody` (setpriv), in a
    // directory anyone may write.
    let root = std::process::Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    let area = t.join("area");
    std::fs::create_dir(&area).unwrap();
    let mode = |p: &Path, m: u32| {
        let mut perm = std::fs::metadata(p).unwrap().permissions();
        std::os::unix::fs::PermissionsExt::set_mode(&mut perm, m);
        std::fs::set_permissions(p, perm).unwrap();
    };
    mode(t, 0o755);
    mode(&area, 0o777);
    let as_user = |args: &[String]| {
        let mut c = if root {
            let mut c = Command::new("setpriv");
            c.args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"]);
            c.arg(primo_exe());
            c
        } else {
            Command::new(primo_exe())
        };
        c.current_dir(&area).args(args).output().unwrap()
    };
    let out = area.join("prev");
    common::assert_success(&as_user(&small_run(1, &out)), "first run");
    mode(&out, 0o555);
    let err = assert_refused(&as_user(&small_run(2, &out)), "read-only output");
    assert!(err.contains("read-only") && err.contains("chmod"), "{err}");
    assert!(out.join("character_000.bvh").is_file());
    mode(&out, 0o755);
    // Writable again (by its owner), it is replaced.
    common::assert_success(&as_user(&small_run(2, &out)), "writable again");
    assert!(temporaries(&area).is_empty(), "{:?}", temporaries(&area));
    let r = primo(&["stability", "--graph", "ring", "--n", "4", "--k", "-1"]);
    common::assert_success(&r, "negative k");
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("--k -1 is negative: a repulsive coupling"),
        "{err}"
    );
    let edges = t.join("two_pairs.txt");
    std::fs::write(&edges, "0 1\n2 3\n").unwrap();
    let r = primo(&["stability", "--graph", edges.to_str().unwrap(), "--json"]);
    common::assert_success(&r, "disconnected graph");
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["lambda2"].as_f64(), Some(0.0), "{v}");
    let r = primo(&[
        "sync-rate",
        "--graph",
        "ring",
        "--n",
        "4",
        "--k",
        "0",
        "--trials",
        "2",
        "--seconds",
        "5",
    ]);
    common::assert_success(&r, "sync-rate k 0");
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(!text.contains("inf"), "{text}");
}
