//! `primo compare SOURCE.bvh SIMULATED.bvh... [--json] [--plot FILE.svg]`: simulated clips
//! judged against their source clip, as an animator sees them (`primo_learn::compare`).

use crate::plot::{Chart, Series, Style};
use anyhow::{Context, Result};
use primo_learn::compare::{CompareParams, Comparison, FileComparison, MotionFigures};
use std::path::{Path, PathBuf};

/// Arguments of `primo compare`.
#[derive(clap::Args)]
pub struct Args {
    /// The source clip (what the model was trained on).
    source: PathBuf,
    /// Simulated clips of the same skeleton (`primo simulate` output); several are
    /// characters of one simulation.
    #[arg(required = true)]
    simulated: Vec<PathBuf>,
    /// Print one JSON object (figures with their `source_` twins, `files`, `warnings`).
    #[arg(long)]
    json: bool,
    /// Draw the pelvis forward speed over the gait cycle, source against primo (each the
    /// mean over its cycles; phase 0 = left foot down) as SVG into this file.
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn read(path: &Path) -> Result<primo_bvh::Bvh> {
    let bvh = primo_bvh::read_file(path)?;
    for w in &bvh.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(bvh)
}

/// Run `primo compare`.
pub fn run(a: Args) -> Result<()> {
    crate::output::note_inputs(
        std::iter::once(a.source.as_path()).chain(a.simulated.iter().map(|p| p.as_path())),
    );
    let source = read(&a.source)?;
    let simulated = a
        .simulated
        .iter()
        .map(|p| read(p))
        .collect::<Result<Vec<_>>>()?;
    let names: Vec<String> = a
        .simulated
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let source_name = a.source.display().to_string();
    let pairs: Vec<(&primo_bvh::Bvh, &str)> = simulated
        .iter()
        .zip(&names)
        .map(|(b, n)| (b, n.as_str()))
        .collect();
    let bar = crate::output::spinner("comparing");
    let c = primo_learn::compare((&source, &source_name), &pairs, &CompareParams::default())?;
    bar.finish_and_clear();
    for w in &c.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(path) = &a.plot {
        crate::output::write_atomic(path, plot(&c).to_svg().as_bytes())
            .with_context(|| format!("writing the plot {}", path.display()))?;
    }
    if a.json {
        return crate::output::print_json(&c.to_json());
    }
    print_text(&c);
    Ok(())
}

/// The speed-over-cycle chart: the source against primo (the mean over the files).
fn plot(c: &Comparison) -> Chart {
    let curve = |v: &[f64]| -> Vec<(f64, f64)> {
        let n = v.len().saturating_sub(1).max(1) as f64;
        v.iter()
            .enumerate()
            .map(|(i, s)| (i as f64 / n, *s))
            .collect()
    };
    let primo_label = if c.files.len() == 1 {
        "primo".to_string()
    } else {
        format!("primo (mean of {} files)", c.files.len())
    };
    Chart {
        title: "Pelvis forward speed over the gait cycle".into(),
        x_label: "phase (cycles from the left foot's touch-down)".into(),
        y_label: "forward speed (cm/s)".into(),
        series: vec![
            Series {
                label: "source".into(),
                points: curve(&c.source.speed_over_cycle_cm_per_sec),
                style: Style::Line,
                colour: 0,
            },
            Series {
                label: primo_label,
                points: curve(&c.mean.figures.speed_over_cycle_cm_per_sec),
                style: Style::Dashed,
                colour: 1,
            },
        ],
    }
}

fn num(v: Option<f64>, decimals: usize) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.decimals$}"))
}

/// The rows of the text table: label, source value, primo value.
fn rows(s: &MotionFigures, f: &FileComparison) -> Vec<(&'static str, String, String)> {
    let p = &f.figures;
    vec![
        (
            "travel speed (cm/s)",
            num(Some(s.speed_cm_per_sec), 1),
            format!(
                "{}  (ratio {})",
                num(Some(p.speed_cm_per_sec), 1),
                num(f.speed_ratio, 3)
            ),
        ),
        (
            "airborne fraction",
            num(Some(s.airborne_fraction), 3),
            num(Some(p.airborne_fraction), 3),
        ),
        (
            "backwards fraction",
            num(Some(s.backwards_fraction), 3),
            num(Some(p.backwards_fraction), 3),
        ),
        (
            "forward-speed variation (std/mean)",
            num(s.speed_variation, 3),
            num(p.speed_variation, 3),
        ),
        (
            "pelvis jerk (cm/s^3)",
            num(Some(s.pelvis_jerk_cm_per_sec3), 0),
            num(Some(p.pelvis_jerk_cm_per_sec3), 0),
        ),
        (
            "heading drift (deg)",
            num(Some(s.heading_drift_deg), 1),
            num(Some(p.heading_drift_deg), 1),
        ),
        (
            "yaw acceleration RMS (rad/s^2)",
            num(Some(s.yaw_accel_rms_rad_per_sec2), 2),
            num(Some(p.yaw_accel_rms_rad_per_sec2), 2),
        ),
        (
            "stance slide (cm per 60 Hz frame)",
            num(s.stance_slide_cm_per_frame, 2),
            num(p.stance_slide_cm_per_frame, 2),
        ),
        (
            "lowest point (cm above the floor)",
            num(Some(s.lowest_point_cm), 1),
            num(Some(p.lowest_point_cm), 1),
        ),
        (
            "trunk turn rate p99, fastest joint (deg/s)",
            trunk_max(s),
            format!(
                "{}  (largest ratio {})",
                trunk_max(p),
                num(p.trunk_turn_rate_ratio(s), 2)
            ),
        ),
        (
            "head jitter on the pelvis (cm)",
            num(Some(s.head_jitter_cm), 3),
            num(Some(p.head_jitter_cm), 3),
        ),
        (
            "head jitter in the world (cm)",
            num(Some(s.head_world_jitter_cm), 3),
            num(Some(p.head_world_jitter_cm), 3),
        ),
    ]
}

/// The trunk joint that turns fastest (99th percentile): `value (joint)`.
fn trunk_max(f: &MotionFigures) -> String {
    f.trunk_turn_rate_p99_deg_per_sec
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or("-".to_string(), |(n, v)| format!("{v:.1} ({n})"))
}

fn print_text(c: &Comparison) {
    let s = &c.source;
    let describe = |f: &MotionFigures| {
        format!(
            "{:.0} fps, {:.1} s, gait cycle {:.3} s{}, floor at {:.1} cm",
            1.0 / f.frame_time_secs,
            f.frames as f64 * f.frame_time_secs,
            f.cycle_secs,
            if f.cycle_detected {
                ""
            } else {
                " (none found)"
            },
            f.floor_cm
        )
    };
    println!("source {} ({})", s.name, describe(s));
    if c.files.len() == 1 {
        println!(
            "primo  {} ({})",
            c.files[0].figures.name,
            describe(&c.files[0].figures)
        );
    } else {
        println!(
            "primo  {} files, figures are means over them",
            c.files.len()
        );
    }
    println!("  {:<36} {:>12}  primo", "", "source");
    for (label, src, sim) in rows(s, &c.mean) {
        println!("  {label:<36} {src:>12}  {sim}");
    }
    if let Some(a) = &c.closest_approach {
        println!(
            "  {:<36} {:>12}  {:.1}  ({} and {} at {:.2} s)",
            "closest approach (cm)",
            "-",
            a.distance_cm,
            c.files[a.files.0].figures.name,
            c.files[a.files.1].figures.name,
            a.time_secs
        );
        println!("  per file:");
        for f in &c.files {
            let p = &f.figures;
            println!(
                "    {}: speed ratio {}, airborne {:.3}, backwards {:.3}, slide {} cm, lowest {:.1} cm, closest {} cm",
                p.name,
                num(f.speed_ratio, 3),
                p.airborne_fraction,
                p.backwards_fraction,
                num(p.stance_slide_cm_per_frame, 2),
                p.lowest_point_cm,
                num(f.closest_approach_cm, 1)
            );
        }
    }
}
