//! `primo`: train movement primitives on BVH files, analyse coupled dynamics, simulate groups.
//!
//! One module per subcommand; each returns `anyhow::Result` and the error is reported once,
//! here, with exit code 2.
#![warn(missing_docs)]

mod convert;
mod inspect;
mod output;

use clap::{Parser, Subcommand};

/// primo: learned movement primitives with provably stable coordination.
#[derive(Parser)]
#[command(name = "primo", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a BVH file: skeleton, channels, frames, up axis, root travel, warnings.
    Inspect(inspect::Args),
    /// Rewrite a BVH file: change the up axis, scale, or re-express rotations in another order.
    Convert(convert::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(a) => inspect::run(a),
        Command::Convert(a) => convert::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
