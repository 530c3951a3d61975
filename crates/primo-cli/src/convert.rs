//! `primo convert IN OUT [--up y|z] [--scale S] [--order ZXY] [--decimals N] [--keep-channels]`

use anyhow::{Context, Result, bail};
use primo_bvh::{EulerOrder, UpAxis, WriteOptions};
use std::path::PathBuf;

/// Arguments of `primo convert`.
#[derive(clap::Args)]
pub struct Args {
    /// The BVH file to read.
    input: PathBuf,
    /// Where to write the result (written atomically).
    output: PathBuf,
    /// Target up axis; the source's is detected unless --from-up says otherwise.
    #[arg(long, value_parser = parse_up)]
    up: Option<UpAxis>,
    /// The source's up axis, when detection gets it wrong.
    #[arg(long, value_parser = parse_up)]
    from_up: Option<UpAxis>,
    /// Multiply every offset and position by this factor (e.g. 0.01 for cm -> m).
    #[arg(long)]
    scale: Option<f64>,
    /// Re-express every joint's rotation in this Euler order (forward kinematics unchanged).
    #[arg(long)]
    order: Option<EulerOrder>,
    /// Decimals written per value.
    #[arg(long, default_value_t = 6)]
    decimals: usize,
    /// Keep every joint's channels as they are. By default the output has position channels
    /// on the root only, with root OFFSET 0 0 0, so that three.js, Blender and primo place
    /// every joint alike (constant position channels fold into OFFSETs; a pelvis moving under
    /// a static root moves its translation up to the root).
    #[arg(long)]
    keep_channels: bool,
}

fn parse_up(s: &str) -> Result<UpAxis, String> {
    match s.to_ascii_lowercase().as_str() {
        "y" => Ok(UpAxis::Y),
        "z" => Ok(UpAxis::Z),
        _ => Err(format!("`{s}` is not an up axis (y or z)")),
    }
}

/// Run `primo convert`.
pub fn run(args: Args) -> Result<()> {
    crate::output::note_inputs([args.input.as_path()]);
    if args.decimals > 17 {
        bail!("--decimals {} is too many (at most 17)", args.decimals);
    }
    let mut bvh = primo_bvh::read_file(&args.input)?;
    if let Some(to) = args.up {
        let from = args.from_up.unwrap_or_else(|| bvh.detect_up_axis());
        bvh.convert_up_axis(from, to);
    }
    if let Some(s) = args.scale {
        bvh.scale(s).map_err(|e| anyhow::anyhow!("--scale: {e}"))?;
    }
    if let Some(order) = args.order {
        bvh.set_rotation_order(order);
    }
    if !args.keep_channels {
        bvh = bvh
            .to_portable()
            .with_context(|| format!("{}: root-only position channels", args.input.display()))?;
    }
    let text = primo_bvh::write_string(
        &bvh,
        WriteOptions {
            decimals: args.decimals,
        },
    )
    .with_context(|| format!("writing {}", args.output.display()))?;
    crate::output::write_atomic(&args.output, text.as_bytes())?;
    for w in &bvh.warnings {
        eprintln!("warning: {}: {w}", args.input.display());
    }
    println!(
        "wrote {} ({} frames, {} joints)",
        args.output.display(),
        bvh.frames(),
        bvh.skeleton.joints.len()
    );
    Ok(())
}
