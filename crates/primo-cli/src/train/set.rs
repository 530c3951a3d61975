//! `primo train --behaviour NAME=FILE.bvh ... -o SET.primo.json` and
//! `primo train --behaviours MANIFEST.json -o SET.primo.json`: a character set, several
//! behaviours of one skeleton learned one after the other into one format-version-7 file.
//!
//! The manifest (paths relative to its folder):
//!
//! ```json
//! {"behaviours": [
//!   {"name": "walk", "file": "walk.bvh"},
//!   {"name": "walks", "files": ["walk_a.bvh", "walk_b.bvh"], "style_names": ["a", "b"]},
//!   {"name": "wave", "file": "wave.bvh", "kind": "enter_loop_leave"},
//!   {"name": "bow", "file": "bow.bvh", "kind": "once", "start_secs": 0.5, "end_secs": 3.9}
//! ]}
//! ```
//!
//! A `file` that is a model (`.json`; `SET.primo.json#NAME` for a behaviour of another set)
//! goes in as it was trained, so a set can be put together from models trained one by one.
//! `kind` is `auto` (the default: a gait, else a gesture, else a move played once),
//! `periodic`, `once` or `enter_loop_leave`; `start_secs`, `end_secs`, `period_secs` and
//! `keep_turn` are the flags of one clip's training. `--sources`, `--feet` and `--min-vaf`
//! apply to every behaviour.

use super::{Args, Command, file_name, hinted, train_params};
use anyhow::{Context, Result, bail};
use primo_learn::KindChoice;
use primo_model::{Behaviour, CharacterSet};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// One behaviour to learn.
struct Entry {
    name: String,
    files: Vec<PathBuf>,
    kind: KindChoice,
    start_secs: Option<f64>,
    end_secs: Option<f64>,
    period_secs: Option<f64>,
    keep_turn: Option<bool>,
    style_names: Option<Vec<String>>,
}

impl Entry {
    fn new(name: String, files: Vec<PathBuf>) -> Entry {
        Entry {
            name,
            files,
            kind: KindChoice::Auto,
            start_secs: None,
            end_secs: None,
            period_secs: None,
            keep_turn: None,
            style_names: None,
        }
    }
}

/// `NAME=FILE` or `NAME=A.bvh,B.bvh` (styles of one gait).
fn from_flags(list: &[String]) -> Result<Vec<Entry>> {
    list.iter()
        .map(|item| {
            let Some((name, files)) = item.split_once('=') else {
                bail!("--behaviour takes NAME=FILE.bvh (or NAME=A.bvh,B.bvh for styles of one gait), got `{item}`");
            };
            let files: Vec<PathBuf> = files
                .split(',')
                .map(str::trim)
                .filter(|f| !f.is_empty())
                .map(PathBuf::from)
                .collect();
            if files.is_empty() {
                bail!("--behaviour {item}: no file after `=`");
            }
            Ok(Entry::new(name.trim().to_string(), files))
        })
        .collect()
}

/// The manifest's entries; errors name the manifest and the entry.
fn from_manifest(path: &Path) -> Result<Vec<Entry>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let value: Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a JSON behaviours manifest", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let Some(list) = value.get("behaviours").and_then(Value::as_array) else {
        bail!(
            "{}: needs a `behaviours` array (README \"Character sets\")",
            path.display()
        );
    };
    let mut out = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let at = |what: String| anyhow::anyhow!("{}: behaviours[{i}]: {what}", path.display());
        let Some(obj) = item.as_object() else {
            return Err(at("must be an object".into()));
        };
        const KEYS: [&str; 9] = [
            "name",
            "file",
            "files",
            "kind",
            "start_secs",
            "end_secs",
            "period_secs",
            "keep_turn",
            "style_names",
        ];
        if let Some(k) = obj.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(at(format!(
                "unknown key `{k}` (it takes {})",
                KEYS.join(", ")
            )));
        }
        let name = obj
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| at("`name` must be a string".into()))?;
        let strings = |key: &str| -> Result<Option<Vec<String>>> {
            match obj.get(key) {
                None => Ok(None),
                Some(Value::String(s)) if key == "file" => Ok(Some(vec![s.clone()])),
                Some(Value::Array(a)) if key != "file" => a
                    .iter()
                    .map(|v| {
                        v.as_str()
                            .map(str::to_string)
                            .ok_or_else(|| at(format!("`{key}` must hold strings")))
                    })
                    .collect::<Result<Vec<_>>>()
                    .map(Some),
                Some(_) => Err(at(format!(
                    "`{key}` must be {}",
                    if key == "file" {
                        "a string"
                    } else {
                        "an array of strings"
                    }
                ))),
            }
        };
        let files = match (strings("file")?, strings("files")?) {
            (Some(f), None) | (None, Some(f)) if !f.is_empty() => f,
            (Some(_), Some(_)) => return Err(at("give `file` or `files`, not both".into())),
            _ => return Err(at("needs `file` (or `files` for styles of one gait)".into())),
        };
        let mut e = Entry::new(
            name.to_string(),
            files.iter().map(|f| dir.join(f)).collect(),
        );
        e.kind = match obj.get("kind").map(|k| k.as_str()) {
            None | Some(Some("auto")) => KindChoice::Auto,
            Some(Some("periodic")) => KindChoice::Periodic,
            Some(Some("once")) => KindChoice::Once,
            Some(Some("enter_loop_leave")) => KindChoice::Gesture,
            Some(other) => {
                return Err(at(format!(
                    "`kind` is {}: it takes auto, periodic, once or enter_loop_leave",
                    other.map_or("not a string".to_string(), |s| format!("`{s}`"))
                )));
            }
        };
        let secs = |key: &str| -> Result<Option<f64>> {
            match obj.get(key) {
                None | Some(Value::Null) => Ok(None),
                Some(v) => v
                    .as_f64()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| at(format!("`{key}` must be a number of seconds"))),
            }
        };
        e.start_secs = secs("start_secs")?;
        e.end_secs = secs("end_secs")?;
        e.period_secs = secs("period_secs")?;
        e.keep_turn = match obj.get("keep_turn") {
            None => None,
            Some(Value::Bool(b)) => Some(*b),
            Some(_) => return Err(at("`keep_turn` must be true or false".into())),
        };
        e.style_names = strings("style_names")?;
        out.push(e);
    }
    Ok(out)
}

/// Run `primo train` for a character set.
pub(super) fn run(a: &Args, sources: usize) -> Result<()> {
    for (given, flag) in [
        (!a.files.is_empty(), "FILE arguments"),
        (a.once, "--once"),
        (a.gesture, "--gesture"),
        (a.span.start.is_some(), "--start"),
        (a.span.end.is_some(), "--end"),
        (a.span.period.is_some(), "--period"),
        (a.style_names.is_some(), "--style-names"),
        (a.target_vaf.is_some(), "--target-vaf"),
    ] {
        if given {
            bail!(
                "{flag} cannot be given with --behaviour/--behaviours: give each behaviour's kind, span and period in a manifest (--behaviours MANIFEST.json; README \"Character sets\")"
            );
        }
    }
    let entries = match &a.behaviours {
        Some(path) => {
            if !a.behaviour.is_empty() {
                bail!("give --behaviour flags or --behaviours MANIFEST.json, not both");
            }
            crate::output::note_inputs([path.as_path()]);
            from_manifest(path)?
        }
        None => from_flags(&a.behaviour)?,
    };
    if entries.is_empty() {
        bail!("a character set needs at least one behaviour");
    }
    // Names are checked before any training starts.
    for (i, e) in entries.iter().enumerate() {
        primo_model::check_name(&e.name).map_err(|m| anyhow::anyhow!("behaviour name {m}"))?;
        if entries[..i].iter().any(|o| o.name == e.name) {
            bail!("behaviour `{}` is named twice", e.name);
        }
        if let Some(n) = &e.style_names
            && n.len() != e.files.len()
        {
            bail!(
                "behaviour `{}`: style_names has {} names for {} files",
                e.name,
                n.len(),
                e.files.len()
            );
        }
    }
    crate::output::note_inputs(
        entries
            .iter()
            .flat_map(|e| e.files.iter().map(|f| f.as_path())),
    );
    let bar = crate::output::spinner("training");
    let mut behaviours = Vec::with_capacity(entries.len());
    for e in &entries {
        let model =
            learn(a, sources, e, &bar).with_context(|| format!("behaviour `{}`", e.name))?;
        behaviours.push(Behaviour {
            name: e.name.clone(),
            model,
        });
    }
    bar.finish_and_clear();
    let producer = format!("primo {}", env!("CARGO_PKG_VERSION"));
    let set = CharacterSet::new(&producer, behaviours)
        .with_context(|| format!("making the character set {}", a.out.display()))?;
    set.write(&a.out)?;
    if a.json {
        return crate::output::print_json(&json!({
            "out": a.out.display().to_string(),
            "kind": primo_model::SET_KIND,
            "behaviours": set
                .behaviours
                .iter()
                .zip(&entries)
                .map(|(b, e)| {
                    let mut j = crate::inspect_model::behaviour_json(&b.name, &b.model);
                    if let Some(o) = j.as_object_mut() {
                        o.insert(
                            "files".into(),
                            json!(e.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>()),
                        );
                    }
                    j
                })
                .collect::<Vec<_>>(),
        }));
    }
    println!("{} behaviours -> {}", set.behaviours.len(), a.out.display());
    for b in &set.behaviours {
        println!(
            "  {}",
            crate::inspect_model::behaviour_line(&b.name, &b.model)
        );
    }
    Ok(())
}

/// Whether a behaviour's file is a model trained before (`.json`, or `FILE.json#NAME`) rather
/// than a clip.
fn is_model_file(file: &Path) -> bool {
    let text = file.to_string_lossy();
    let base = match text.rsplit_once('#') {
        Some((base, _)) if !file.exists() => base.to_string(),
        _ => text.into_owned(),
    };
    base.to_ascii_lowercase().ends_with(".json")
}

/// Learn one behaviour's model (or read it, when its file is a model).
fn learn(
    a: &Args,
    sources: usize,
    e: &Entry,
    bar: &indicatif::ProgressBar,
) -> Result<primo_model::ModelFile> {
    let mut p = train_params(a, sources)?;
    p.start_secs = e.start_secs;
    p.end_secs = e.end_secs;
    p.period_secs = e.period_secs;
    if let Some(k) = e.keep_turn {
        p.keep_turn = k;
    }
    let progress = |stage: &str| bar.set_message(format!("{}: {stage}", e.name));
    if e.files.len() > 1 {
        if e.kind != KindChoice::Auto && e.kind != KindChoice::Periodic {
            bail!(
                "styles of one behaviour (several files) are gaits: its kind must be periodic or auto"
            );
        }
        let mut bvhs = Vec::with_capacity(e.files.len());
        for f in &e.files {
            bvhs.push(primo_bvh::read_file(f)?);
        }
        let files: Vec<String> = e.files.iter().map(|f| file_name(f)).collect();
        let names: Vec<String> = match &e.style_names {
            Some(n) => n.clone(),
            None => primo_learn::style_names_from_file_names(
                &files.iter().map(String::as_str).collect::<Vec<_>>(),
            ),
        };
        let clips = super::style_clips(&bvhs, &files, &names);
        let report = primo_learn::train_styles(
            &clips,
            &p,
            primo_learn::SourceCount::Fixed(sources),
            &progress,
        )
        .map_err(|err| hinted(err, Command::Train, &e.files[0]))?;
        return Ok(report.model);
    }
    let file = &e.files[0];
    if is_model_file(file) {
        // A model trained before goes in as it is (`FILE#NAME`: a set's behaviour).
        let m = crate::output::read_model(file)?;
        let want = match e.kind {
            KindChoice::Auto => None,
            KindChoice::Periodic => Some(primo_model::MotionKind::Periodic),
            KindChoice::Once => Some(primo_model::MotionKind::Once),
            KindChoice::Gesture => Some(primo_model::MotionKind::EnterLoopLeave),
        };
        if let Some(k) = want.filter(|k| *k != m.kind) {
            bail!(
                "{} is a {} model, the manifest says {}",
                file.display(),
                m.kind.as_str(),
                k.as_str()
            );
        }
        if e.start_secs.is_some() || e.end_secs.is_some() || e.period_secs.is_some() {
            bail!(
                "{} is a model trained already: its span and period cannot be given",
                file.display()
            );
        }
        return Ok(m);
    }
    let bvh = primo_bvh::read_file(file)?;
    let name = file_name(file);
    let note = |what: &str| {
        bar.suspend(|| {
            eprintln!(
                "note: behaviour `{}`: {name} has no clear period: learning it as {what}",
                e.name
            )
        })
    };
    let learned = primo_learn::train_any(&bvh, &name, &p, e.kind, &progress, &note)
        .map_err(|err| hinted(err, Command::Train, file))?;
    Ok(learned.into_model())
}
