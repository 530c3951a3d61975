//! `primo demo [--out DIR]`: train on the bundled sample, run the paper's nine scenarios,
//! write models, BVH files, figures and a report.

use crate::limits::{self, num};
use crate::outdir::OutDir;
use crate::plot::{Chart, Series, Style};
use crate::simulate::bvh_error;
use anyhow::{Context, Result, bail};
use primo_bvh::{Bvh, WriteOptions};
use primo_dynamics::{LeaderSpec, analyse, fit_exponential};
use primo_learn::{TrainParams, train};
use primo_model::Primitive;
use primo_runtime::Crowd;
use primo_runtime::record::{Take, record};
use primo_runtime::scenario::{PAPER, paper};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The bundled sample (regenerate: `primo synth walk --seed 1 -o data/sample_walk.bvh`).
pub const SAMPLE: &str = "data/sample_walk.bvh";

/// Arguments of `primo demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "demo")]
    out: PathBuf,
    /// Train on this clip instead of the bundled sample.
    #[arg(long)]
    bvh: Option<PathBuf>,
    /// Seconds per scenario.
    #[arg(long, default_value_t = 30.0)]
    seconds: f64,
    /// Frames per second of the BVH output.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
}

/// Longest `--seconds` (every scenario's frames are kept in memory for the viewer).
pub const MAX_SECONDS: f64 = 600.0;

/// The offline viewer; its three tokens are replaced by three.js, the data and the engine.
const VIEWER: &str = include_str!("../assets/viewer.html");
/// three.js, the parts the viewer uses (tools/three-vendor; MIT licence in its header).
const THREE_JS: &str = include_str!("../assets/three.min.js");
/// The viewer's engine: crates/primo-wasm built for wasm32-unknown-unknown
/// (tools/build-wasm.sh; CI rebuilds it from source).
const ENGINE_WASM: &[u8] = include_bytes!("../assets/primo_wasm.wasm");

/// Frames per second of the viewer's embedded positions.
const VIEWER_FPS: f64 = 15.0;

/// One scenario for the viewer: world positions (mm, joints then End Sites) of every character
/// at `VIEWER_FPS`, the points' parents and names, the body capsules
/// ([`primo_gltf::body::capsules`], `[a, b, t0, t1, radius_m]`), which characters lead, the
/// dispersion, the stability numbers, and per character optional extras the viewer draws
/// (`characters[i]`: `style`, `goal` `[x, z]` and `path` `[[x, z], ...]`, metres; none in the
/// paper's scenarios).
fn viewer_data(
    id: &str,
    label: &str,
    clips: &[Bvh],
    crowd: &Crowd,
    take: &Take,
    fps: f64,
    stability: serde_json::Value,
) -> Result<serde_json::Value> {
    let step = ((fps / VIEWER_FPS).round() as usize).max(1);
    let sk = &clips[0].skeleton;
    let mut parents: Vec<i64> = sk
        .joints
        .iter()
        .map(|j| j.parent.map(|p| p as i64).unwrap_or(-1))
        .collect();
    for (i, j) in sk.joints.iter().enumerate() {
        for _ in &j.end_sites {
            parents.push(i as i64);
        }
    }
    let frames: Vec<usize> = (0..clips[0].frames()).step_by(step).collect();
    let mut positions = Vec::with_capacity(clips.len());
    for clip in clips {
        let mut per_frame = Vec::with_capacity(frames.len());
        let mut world = Vec::new();
        for &f in &frames {
            clip.world_from_joint_into(f, &mut world)?;
            let mut v: Vec<i64> = Vec::with_capacity(parents.len() * 3);
            let mm = |x: f64| (x * clip.unit.metres_per_unit() * 1000.0).round() as i64;
            for w in &world {
                let p = w.translation.vector;
                v.extend([mm(p.x), mm(p.y), mm(p.z)]);
            }
            for (ji, j) in clip.skeleton.joints.iter().enumerate() {
                for e in &j.end_sites {
                    let p = world[ji] * nalgebra::Point3::from(*e);
                    v.extend([mm(p.x), mm(p.y), mm(p.z)]);
                }
            }
            per_frame.push(v);
        }
        positions.push(per_frame);
    }
    let dispersion: Vec<f64> = frames.iter().map(|&f| take.phases[f].dispersion).collect();
    let capsules = primo_gltf::body::viewer_capsules(sk, clips[0].unit.metres_per_unit());
    let mut names: Vec<String> = sk.joints.iter().map(|j| j.name.clone()).collect();
    for j in &sk.joints {
        names.extend((0..j.end_sites.len()).map(|e| format!("{}_end{e}", j.name)));
    }
    Ok(serde_json::json!({
        "id": id,
        "label": label,
        "fps": fps / step as f64,
        "frames": frames.len(),
        "parents": parents,
        "names": names,
        "capsules": capsules,
        "leaders": (0..clips.len()).map(|i| crowd.is_leader(i)).collect::<Vec<_>>(),
        "characters": [],
        "positions": positions,
        "dispersion": dispersion,
        "stability": stability,
    }))
}

/// `x` with `decimals` decimals; a value that rounds to zero is written without a sign
/// (`0.000`, never `-0.000`).
fn fixed(x: f64, decimals: usize) -> String {
    let t = format!("{x:.decimals$}");
    match t.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => t,
    }
}

/// The viewer page: `template` with its tokens replaced in one pass (what is inserted is never
/// searched for tokens): three.js, the data (JSON with `<` escaped, so no `</script>` can
/// end the script early) and the engine (base64).
pub fn viewer_page(template: &str, data: &serde_json::Value) -> Result<String> {
    let json = serde_json::to_string(data)?.replace('<', "\\u003c");
    let wasm = primo_gltf::base64(ENGINE_WASM);
    let parts: [(&str, &str); 3] = [
        ("/*PRIMO_THREE*/", THREE_JS),
        ("/*PRIMO_DATA*/null", &json),
        ("/*PRIMO_WASM*/", &wasm),
    ];
    let mut out = String::with_capacity(template.len() + THREE_JS.len() + json.len() + wasm.len());
    let mut rest = template;
    for (token, value) in parts {
        let Some(at) = rest.find(token) else {
            bail!("the viewer template has no {token}");
        };
        out.push_str(&rest[..at]);
        out.push_str(value);
        rest = &rest[at + token.len()..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Round-off noise (|x| < 1e-12) shown as zero, not -0.000.
fn snap(x: f64) -> f64 {
    if x.abs() < 1e-12 { 0.0 } else { x }
}

/// The stability table as an SVG figure.
fn stability_table(rows: &[[String; 6]]) -> String {
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let head = [
        "scenario",
        "setup",
        "contracting",
        "bound rate /s",
        "measured rate /s",
        "final dispersion",
    ];
    let cols = [0.0, 80.0, 640.0, 740.0, 850.0, 980.0];
    let (w, h) = (1100.0, 60.0 + 24.0 * rows.len() as f64);
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"10\" y=\"20\" font-size=\"14\">Contraction bounds against measured convergence (mu = 1)</text>\n"
    );
    for (c, x) in head.iter().zip(cols) {
        let _ = writeln!(
            o,
            "<text x=\"{}\" y=\"44\" font-weight=\"bold\">{c}</text>",
            10.0 + x
        );
    }
    for (r, row) in rows.iter().enumerate() {
        let y = 68.0 + 24.0 * r as f64;
        if r % 2 == 0 {
            let _ = writeln!(
                o,
                "<rect x=\"5\" y=\"{}\" width=\"{}\" height=\"24\" fill=\"#f1f1ee\"/>",
                y - 16.0,
                w - 10.0
            );
        }
        for (cell, x) in row.iter().zip(cols) {
            let _ = writeln!(o, "<text x=\"{}\" y=\"{y}\">{}</text>", 10.0 + x, esc(cell));
        }
    }
    o.push_str("</svg>\n");
    o
}

/// Run `primo demo`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs(a.bvh.as_deref());
    if !(a.seconds.is_finite() && (5.0..=MAX_SECONDS).contains(&a.seconds)) {
        bail!(
            "--seconds must be between 5 and {MAX_SECONDS}, got {}",
            num(a.seconds)
        );
    }
    if !(a.fps.is_finite() && (1.0..=240.0).contains(&a.fps)) {
        bail!("--fps must be between 1 and 240, got {}", num(a.fps));
    }
    let frames = limits::frame_count(a.seconds, a.fps)?;
    // Refuse a bad --out before training.
    OutDir::check(&a.out)?;
    let clip = a.bvh.clone().unwrap_or_else(|| PathBuf::from(SAMPLE));
    if !clip.is_file() {
        bail!(
            "{} not found: run the demo from the repository root, or make the sample with `primo synth walk -o {SAMPLE}`",
            clip.display()
        );
    }
    let bar = crate::output::spinner("training");
    let bvh = primo_bvh::read_file(&clip)?;
    let name = clip
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let report = train(&bvh, &name, &TrainParams::new(), &|s| {
        bar.set_message(format!("training: {s}"))
    })
    .map_err(|e| crate::train::hinted(e, crate::train::Command::Demo, &clip))?;
    let model = Primitive::new(report.model.clone())?;
    let mut out = OutDir::begin(&a.out)?;
    let mut files = 0usize;
    let mut put = |out: &mut OutDir, name: &str, bytes: &[u8]| -> Result<()> {
        files += 1;
        out.write(name, bytes)
    };
    put(
        &mut out,
        "model.primo.json",
        report.model.to_json().as_bytes(),
    )?;
    let mut md = String::new();
    let m = &report.model.metrics;
    let _ = writeln!(md, "# primo demo\n");
    let _ = writeln!(
        md,
        "Trained on `{}`: period {:.3} s, {} cycles, {} moving channels; VAF {:.2} % (anechoic), {:.2} % (primitive through the SVRs), RMS error {:.2} deg, {} support vectors.\n",
        clip.display(),
        report.model.period_secs,
        report.model.clip.cycles,
        report.channels_used,
        100.0 * m.vaf_sources,
        100.0 * m.vaf_primitive,
        m.rms_error_deg,
        m.support_vectors
    );
    let _ = writeln!(
        md,
        "## Scenarios: contraction bounds against measured convergence\n"
    );
    let _ = writeln!(
        md,
        "| scenario | setup | lambda2 | k_min | contracting | bound rate /s | leader tracked | measured rate /s | final dispersion |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut curves = Vec::new();
    let mut table_rows: Vec<[String; 6]> = Vec::new();
    let mut viewer_scenarios: Vec<serde_json::Value> = Vec::new();
    for id in PAPER {
        let id = id.to_string();
        bar.set_message(format!("simulating {id}"));
        let setup = paper(&id)?;
        let leader = setup.leader_alpha.map(|alpha| LeaderSpec {
            alpha,
            targets: None,
        });
        let bound = analyse(&setup.graph, 1.0, Some(setup.k), leader.as_ref())?;
        let mut crowd = Crowd::new(vec![model.clone()], setup.params())?;
        let take = record(&mut crowd, frames, a.fps, None)?;
        let clips: Vec<Bvh> = take.characters.iter().map(|c| c.clip.clone()).collect();
        for (i, b) in clips.iter().enumerate() {
            let name = format!("{id}_character_{i:03}.bvh");
            let text = primo_bvh::write_string(b, WriteOptions { decimals: 4 })
                .map_err(|e| bvh_error(&out.shown(&name), &b.skeleton, a.fps, e))?;
            put(&mut out, &name, text.as_bytes())?;
        }
        let characters: Vec<primo_gltf::Character> = take
            .characters
            .iter()
            .map(|c| primo_gltf::Character {
                name: c.name.clone(),
                bvh: &c.clip,
                metres_per_unit: c.clip.unit.metres_per_unit(),
            })
            .collect();
        let glb = primo_gltf::build(&characters)
            .with_context(|| format!("writing {}", out.shown(&format!("{id}.glb"))))?
            .to_glb();
        put(&mut out, &format!("{id}.glb"), &glb)?;
        let csv = take
            .phases_csv()
            .with_context(|| format!("writing {}", out.shown(&format!("{id}_phases.csv"))))?;
        put(&mut out, &format!("{id}_phases.csv"), csv.as_bytes())?;
        // Measured rate of this single run: the exponential regime of ln R after coupling is on.
        let t0 = setup
            .events
            .iter()
            .filter(|e| matches!(e.kind, primo_dynamics::EventKind::Coupling(true)))
            .map(|e| e.time_secs)
            .fold(0.0, f64::max);
        let (times, logs): (Vec<f64>, Vec<f64>) = take
            .phases
            .iter()
            .filter(|p| p.time_secs >= t0)
            .map(|p| (p.time_secs - t0, p.dispersion.max(1e-300).ln()))
            .unzip();
        let fit = fit_exponential(&times, &logs);
        let gk = bound.with_k.as_ref();
        viewer_scenarios.push(viewer_data(
            &id,
            &setup.label,
            &clips,
            &crowd,
            &take,
            a.fps,
            serde_json::json!({
                "lambda2": bound.spectrum.lambda2,
                "k_min": bound.k_min,
                "contracting": gk.map(|g| g.contracting),
                "rate_bound_per_sec": gk.map(|g| snap(g.rate_bound_per_sec)),
                "measured_rate_per_sec": fit.filter(|f| f.converged).map(|f| f.rate_per_sec),
            }),
        )?);
        let final_d = take.phases.last().map(|p| p.dispersion).unwrap_or(0.0);
        let _ = writeln!(
            md,
            "| {id} | {} | {} | {} | {} | {} | {} | {} | {:.2e} |",
            setup.label,
            fixed(bound.spectrum.lambda2, 3),
            fixed(bound.k_min, 3),
            gk.map(|g| if g.contracting { "yes" } else { "no" })
                .unwrap_or("-"),
            gk.map(|g| fixed(g.rate_bound_per_sec, 3))
                .unwrap_or_else(|| "-".into()),
            gk.and_then(|g| g.leader.as_ref())
                .map(|l| if l.tracks_leader { "yes" } else { "no" })
                .unwrap_or("-"),
            fit.map(|f| if f.converged {
                fixed(f.rate_per_sec, 3)
            } else {
                format!("{} (no exponential regime)", fixed(f.rate_per_sec, 3))
            })
            .unwrap_or_else(|| "-".into()),
            final_d
        );
        table_rows.push([
            id.clone(),
            setup.label.clone(),
            gk.map(|g| if g.contracting { "yes" } else { "no" })
                .unwrap_or("-")
                .to_string(),
            gk.map(|g| fixed(g.rate_bound_per_sec, 3))
                .unwrap_or_default(),
            fit.map(|f| {
                if f.converged {
                    fixed(f.rate_per_sec, 3)
                } else {
                    "no decay".into()
                }
            })
            .unwrap_or_default(),
            format!("{final_d:.1e}"),
        ]);
        curves.push((
            id,
            take.phases
                .iter()
                .map(|p| (p.time_secs, p.dispersion.max(1e-12).log10()))
                .collect::<Vec<_>>(),
        ));
    }
    let chart = Chart {
        title: "Dispersion over time (log10), the paper's nine scenarios".into(),
        x_label: "time (s)".into(),
        y_label: "log10 dispersion".into(),
        series: curves
            .into_iter()
            .enumerate()
            .map(|(i, (id, points))| Series {
                label: id,
                points,
                style: Style::Line,
                colour: i,
            })
            .collect(),
    };
    put(&mut out, "dispersion.svg", chart.to_svg().as_bytes())?;
    put(
        &mut out,
        "stability.svg",
        stability_table(&table_rows).as_bytes(),
    )?;
    let mut sources: Vec<Series> = (0..model.n_sources())
        .map(|j| Series {
            label: format!("source {}", j + 1),
            points: Vec::new(),
            style: Style::Line,
            colour: j,
        })
        .collect();
    for k in 0..=200 {
        let phi = std::f64::consts::TAU * k as f64 / 200.0;
        for (j, s) in sources.iter_mut().enumerate() {
            s.points
                .push((k as f64 / 200.0, model.source(j, [phi.cos(), phi.sin()])));
        }
    }
    let svg = Chart {
        title: "Learned sources over one cycle (through the SVRs)".into(),
        x_label: "phase (cycles)".into(),
        y_label: "source".into(),
        series: sources,
    }
    .to_svg();
    put(&mut out, "sources.svg", svg.as_bytes())?;
    let _ = writeln!(
        md,
        "\nThe bounds are sufficient conditions (contraction theory, `mu = 1`); measured rates come from one run per scenario with seeded random initial phases, fitted as in `primo sync-rate` (from the moment coupling is on). Figures: `dispersion.svg`, `sources.svg`, `stability.svg`. Motion: `movieN_character_XXX.bvh` (load in Blender or three.js) and `movieN.glb` (all characters of a scenario; glTF 2.0), phases in `movieN_phases.csv`."
    );
    put(&mut out, "report.md", md.as_bytes())?;
    let data = serde_json::json!({
        "format": 2,
        "model": {
            "name": format!("model.primo.json ({name})"),
            "json": report.model.to_json(),
        },
        "scenarios": viewer_scenarios,
    });
    let html = viewer_page(VIEWER, &data)?;
    put(&mut out, "index.html", html.as_bytes())?;
    bar.set_message("writing");
    out.commit()?;
    bar.finish_and_clear();
    println!(
        "trained on {} and ran movie1..movie9 ({files} files)",
        clip.display(),
    );
    println!("report: {}", a.out.join("report.md").display());
    println!("open {} in a browser", a.out.join("index.html").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_never_writes_minus_zero() {
        assert_eq!(fixed(-2.2e-16, 3), "0.000");
        assert_eq!(fixed(-0.0004, 3), "0.000");
        assert_eq!(fixed(-0.0, 3), "0.000");
        assert_eq!(fixed(-0.0006, 3), "-0.001");
        assert_eq!(fixed(-0.667, 3), "-0.667");
        assert_eq!(fixed(1.0, 3), "1.000");
        assert_eq!(fixed(-3.0, 0), "-3");
        assert_eq!(fixed(-0.2, 0), "0");
    }

    /// Tokens are replaced once each, in order; what is inserted is left alone, and `<` in the
    /// data cannot close the script.
    #[test]
    fn the_page_is_assembled_in_one_pass() {
        let data = serde_json::json!({ "name": "</script><!--/*PRIMO_WASM*/" });
        let page = viewer_page(
            "<script>/*PRIMO_THREE*/</script><script>const D = /*PRIMO_DATA*/null; const W = \"/*PRIMO_WASM*/\";</script>",
            &data,
        )
        .unwrap();
        assert!(page.starts_with("<script>/*! three.js"));
        assert!(page.contains(r#"const D = {"name":"\u003c/script>\u003c!--/*PRIMO_WASM*/"};"#));
        assert!(page.ends_with(&format!(
            "const W = \"{}\";</script>",
            primo_gltf::base64(ENGINE_WASM)
        )));
        assert_eq!(page.matches("</script>").count(), 2);
        assert!(!THREE_JS.to_ascii_lowercase().contains("</script"));
        let e = viewer_page("no tokens", &data).unwrap_err();
        assert_eq!(e.to_string(), "the viewer template has no /*PRIMO_THREE*/");
        // The engine is a WebAssembly module.
        assert_eq!(&ENGINE_WASM[..4], b"\0asm");
    }
}
