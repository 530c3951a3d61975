//! `primo inspect FILE [--json]`

use anyhow::Result;
use primo_bvh::Bvh;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `primo inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// The BVH file.
    file: PathBuf,
    /// Print one JSON object on stdout instead of text.
    #[arg(long)]
    json: bool,
}

/// Horizontal travel of the body: the pelvis joint's start-to-end distance and path length
/// in the ground plane.
struct Travel {
    joint: String,
    net: f64,
    path: f64,
    vertical_range: f64,
}

fn travel(bvh: &Bvh) -> Travel {
    let pelvis = bvh.pelvis_joint();
    let track = bvh.joint_track(pelvis);
    let up = match bvh.detect_up_axis() {
        primo_bvh::UpAxis::Y => 1,
        primo_bvh::UpAxis::Z => 2,
    };
    let ground = |v: &nalgebra::Vector3<f64>| {
        let mut g = *v;
        g[up] = 0.0;
        g
    };
    let (mut path, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
    for w in track.windows(2) {
        path += (ground(&w[1]) - ground(&w[0])).norm();
    }
    for p in &track {
        lo = f64::min(lo, p[up]);
        hi = f64::max(hi, p[up]);
    }
    let net = match (track.first(), track.last()) {
        (Some(a), Some(b)) => (ground(b) - ground(a)).norm(),
        _ => 0.0,
    };
    Travel {
        joint: bvh.skeleton.joints[pelvis].name.clone(),
        net,
        path,
        vertical_range: if track.is_empty() { 0.0 } else { hi - lo },
    }
}

fn order_name(j: &primo_bvh::Joint) -> String {
    let axes: String = j.rotation_axes().map(|a| a.letter()).collect();
    if axes.is_empty() {
        "-".to_string()
    } else {
        axes
    }
}

/// Run `primo inspect`.
pub fn run(args: Args) -> Result<()> {
    let bvh = primo_bvh::read_file(&args.file)?;
    let sk = &bvh.skeleton;
    let up = bvh.detect_up_axis();
    let t = travel(&bvh);
    let unit = bvh.unit.as_str();
    if args.json {
        let joints: Vec<_> = sk
            .joints
            .iter()
            .map(|j| {
                json!({
                    "name": j.name,
                    "parent": j.parent.map(|p| sk.joints[p].name.clone()),
                    "channels": j.channels.iter().map(|c| c.name()).collect::<Vec<_>>(),
                    "rotation_order": order_name(j),
                    "end_sites": j.end_sites.len(),
                })
            })
            .collect();
        crate::output::print_json(&json!({
            "file": args.file.display().to_string(),
            "joints": sk.joints.len(),
            "end_sites": sk.end_site_count(),
            "channels": sk.channel_count(),
            "frames": bvh.frames(),
            "frame_time_secs": bvh.frame_time_secs(),
            // Frame rates as people say them (0.0333333 s is 30 fps, not 30.00003).
            "fps": (1e3 / bvh.frame_time_secs()).round() / 1e3,
            "duration_secs": bvh.duration_secs(),
            "up_axis": up.as_str(),
            "unit": unit,
            "root": sk.joints[0].name,
            "root_travel": {
                "joint": t.joint,
                "net": t.net,
                "path_length": t.path,
                "vertical_range": t.vertical_range,
            },
            "joint_list": joints,
            "warnings": bvh.warnings,
        }))?;
        return Ok(());
    }
    println!("{}", args.file.display());
    println!(
        "  joints      {} (+{} End Sites), {} channels",
        sk.joints.len(),
        sk.end_site_count(),
        sk.channel_count()
    );
    println!(
        "  frames      {} at {:.3} fps (frame time {} s), {:.3} s",
        bvh.frames(),
        1.0 / bvh.frame_time_secs(),
        bvh.frame_time_secs(),
        bvh.duration_secs()
    );
    println!(
        "  up axis     {} (detected), unit {unit} (assumed)",
        up.as_str()
    );
    println!(
        "  root travel {:.1} {unit} net, {:.1} {unit} path, {:.1} {unit} vertical range (joint {})",
        t.net, t.path, t.vertical_range, t.joint
    );
    let mut orders: BTreeMap<String, usize> = BTreeMap::new();
    for j in &sk.joints {
        *orders.entry(order_name(j)).or_default() += 1;
    }
    let summary: Vec<String> = orders.iter().map(|(o, n)| format!("{o} x{n}")).collect();
    println!("  rotation orders {}", summary.join(", "));
    println!("  hierarchy:");
    for j in &sk.joints {
        let mut depth = 0;
        let mut p = j.parent;
        while let Some(i) = p {
            depth += 1;
            p = sk.joints[i].parent;
        }
        let chans: Vec<&str> = j.channels.iter().map(|c| c.name()).collect();
        println!("    {}{} [{}]", "  ".repeat(depth), j.name, chans.join(" "));
    }
    for w in &bvh.warnings {
        println!("  warning: {w}");
    }
    Ok(())
}
