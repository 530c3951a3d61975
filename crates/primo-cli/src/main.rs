//! `primo`: train movement primitives on BVH files, analyse coupled dynamics, simulate groups.
//!
//! One module per subcommand; each returns `anyhow::Result` and the error is reported once,
//! here, with exit code 2.
#![warn(missing_docs)]

mod arbitrate;
mod bench;
mod compare;
mod convert;
mod decompose;
mod demo;
mod explain;
mod export;
mod figure;
mod graph_arg;
mod inspect;
mod inspect_model;
mod limits;
mod outdir;
mod output;
mod play;
mod play_sequence;
mod plot;
mod simulate;
mod stability;
mod sync_rate;
mod synth;
mod train;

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
    /// The main job: train on the bundled sample, run the paper's nine scenarios, write a report.
    Demo(demo::Args),
    /// Summarise a BVH file: skeleton, channels, frames, up axis, root travel, warnings.
    Inspect(inspect::Args),
    /// What a model file holds: a character set's behaviours (kind, period or duration,
    /// styles, VAF), or one model's.
    InspectModel(inspect_model::Args),
    /// Rewrite a BVH file: change the up axis, scale, or re-express rotations in another order.
    Convert(convert::Args),
    /// Anechoic sources of a clip's joint-angle curves: VAF against PCA, per-joint VAF, period.
    Decompose(decompose::Args),
    /// Explain a clip with a model's shared sources: VAF, the nearest styles, the best blend.
    Explain(explain::Args),
    /// Learn a movement primitive from a clip (a gait, a move played once, a gesture), or a
    /// character set of several behaviours (--behaviour NAME=FILE), and write a model file.
    Train(train::Args),
    /// Judge simulated clips against their source: speed, flight, backwards steps, jerk,
    /// heading drift, foot slide, the floor, closest approach (means over several files).
    ///
    /// Simulated clips judged against their source clip on the same skeleton, in the world
    /// frame (the heading is not taken out): travel speed (cm/s) and its ratio to the
    /// source's, airborne fraction, backwards fraction, forward-speed variation (std/mean),
    /// pelvis jerk (cm/s^3; depends on the frame rate, so compare clips written at the same
    /// rate), heading drift (degrees), yaw acceleration (RMS, rad/s^2), stance slide (cm per
    /// 60 Hz frame) and lowest point (cm; the source's from its own floor, a simulated
    /// clip's from primo's floor at 0). Lengths are taken as centimetres.
    ///
    /// With several simulated files (characters of one simulation, in one world frame) the
    /// figures printed and the top-level --json figures are the means over the files, and
    /// the closest approach (the distance between two bodies' bone segments) is the minimum
    /// over pairs of files and frames; --json lists each file's own figures under `files`.
    /// Definitions: README "Comparing with the source" and primo_learn::compare.
    Compare(compare::Args),
    /// Simulate a group of characters playing learned primitives; write BVH files and phases.
    Simulate(simulate::Args),
    /// Export BVH clips or models as one glTF 2.0 scene (nodes, skins, one animation).
    Export(export::Args),
    /// Play one model (or one behaviour of a character set) alone into a clip: a gait for
    /// some cycles, a move played once, a gesture.
    Play(play::Args),
    /// Measure character-frames per second of a crowd.
    Bench(bench::Args),
    /// Generate a synthetic clip (`walk`) that primo makes itself.
    Synth(synth::Args),
    /// Contraction bounds of a coupled oscillator network: lambda2, k_min, guaranteed rates.
    Stability(stability::Args),
    /// Measure how fast a network synchronises from random starts (Kuramoto dispersion).
    SyncRate(sync_rate::Args),
    /// Reproduce the paper's Figures 4 and 5 (SVG and CSV).
    Figure(figure::Args),
    /// Run a character's behaviour arbitration over commands: transitions, weights, and its
    /// contraction (rates, metric condition, the flicker-free frequency).
    Arbitrate(arbitrate::Args),
}

/// Keep running on SIGXFSZ (a file-size limit, `ulimit -f`): the write then fails with "File
/// too large", which is reported like any other error, and temporaries are cleaned up.
fn ignore_file_size_signal() {
    #[cfg(unix)]
    {
        // A handler that only sets a flag: the signal no longer kills the process.
        let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let _ = signal_hook::flag::register(signal_hook::consts::SIGXFSZ, flag);
    }
}

/// Whether a panic is `print!` failing on a closed pipe (the reader, e.g. `head`, is done).
fn is_closed_pipe_panic(info: &std::panic::PanicHookInfo<'_>) -> bool {
    let payload = info.payload();
    let text = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    text.starts_with("failed printing to std") && text.contains("Broken pipe")
}

/// A closed standard output or error (`primo inspect FILE | head`) ends the program quietly
/// with exit code 0, as the reader wanted no more: `print!` panics on it (Rust ignores
/// SIGPIPE), so the panic hook exits before anything is printed; other panics keep the
/// default report.
fn end_quietly_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if is_closed_pipe_panic(info) {
            std::process::exit(0);
        }
        default(info);
    }));
}

/// Whether an error comes from writing to a closed pipe.
fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The error and its causes, each once: a cause whose text the message before it already
/// ends with (an OS error repeated by a wrapper) is not printed again.
fn report(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if text.is_empty() || out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

fn main() {
    ignore_file_size_signal();
    end_quietly_on_closed_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(a) => demo::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::InspectModel(a) => inspect_model::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Decompose(a) => decompose::run(a),
        Command::Train(a) => train::run(a),
        Command::Explain(a) => explain::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Export(a) => export::run(a),
        Command::Play(a) => play::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Stability(a) => stability::run(a),
        Command::SyncRate(a) => sync_rate::run(a),
        Command::Arbitrate(a) => arbitrate::run(a),
        Command::Figure(a) => figure::run(a),
    };
    if let Err(e) = result {
        if is_closed_pipe(&e) {
            std::process::exit(0);
        }
        eprintln!("error: {}", limits::tidy_message(&report(&e)));
        std::process::exit(2);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn each_error_is_reported_once() {
        let io = std::io::Error::from_raw_os_error(21);
        let e = anyhow::Error::new(primo_bvh::BvhError::Io {
            path: "out".into(),
            source: io,
        })
        .context("writing out");
        let text = super::report(&e);
        assert_eq!(text.matches("os error 21").count(), 1, "{text}");
        assert!(text.starts_with("writing out: out: "), "{text}");
    }
}
