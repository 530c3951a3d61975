//! Embedding the runtime: load a model, step a crowd every frame, read poses.
//!
//! ```sh
//! cargo run --release -p primo-runtime --features parallel --example crowd -- [MODEL] [N]
//! ```
//!
//! Plays `MODEL` (default: the bundled `data/sample_walk.primo.json`) for `N` characters
//! (default 1000) coupled all-to-all, 10 s at 60 Hz, and prints the synchrony and one character's pose.
#![allow(missing_docs)]

use primo_dynamics::{Graph, GraphKind};
use primo_runtime::{Crowd, CrowdParams, Formation};
use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/sample_walk.primo.json"
        )
        .to_string()
    });
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1000);
    let model = primo_model::Primitive::read(&path)?;
    let graph = Graph::standard(GraphKind::AllToAll, n)?;
    // Contraction guarantees synchrony for k > mu / lambda_2; all-to-all has lambda_2 = n and
    // the model's mu is 1. Ten times the bound:
    let k = 10.0 / n as f64;
    let mut params = CrowdParams::new(graph, k);
    params.formation = Formation::Grid;
    params.spacing = 150.0;
    let mut crowd = Crowd::new(vec![model], params)?;
    crowd.set_parallel(true);
    let mut world = Vec::new();
    let mut scratch = primo_runtime::BindScratch::default();
    let mut locals = vec![0f32; crowd.joint_start(n) * primo_runtime::TRANSFORM_FLOATS];
    let start = std::time::Instant::now();
    for frame in 0..600 {
        crowd.step(1.0 / 60.0)?;
        if frame % 120 == 0 {
            println!(
                "t = {:4.1} s: dispersion {:.4}",
                crowd.time_secs(),
                crowd.dispersion()
            );
        }
    }
    let secs = start.elapsed().as_secs_f64();
    crowd.write_local_transforms(1.0, &mut scratch, &mut locals)?;
    crowd.world_from_joint(0, &mut world);
    let pose = crowd.pose(0);
    println!(
        "{n} characters x 600 frames in {secs:.2} s ({:.1} M character-frames/s)",
        (n * 600) as f64 / secs / 1e6
    );
    println!(
        "character 0: root at {:.1?}, {} rotation channels, first joint {:?} at {:.1?}",
        pose.root_position.as_slice(),
        pose.rotations_rad.len(),
        crowd.bind_skeleton(0).joints[0].name,
        world[0].translation.vector.as_slice()
    );
    Ok(())
}
