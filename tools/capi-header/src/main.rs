//! `cargo run --release --manifest-path tools/capi-header/Cargo.toml [-- --check]`: writes
//! `crates/primo-capi/include/primo.h` from the crate's source with cbindgen, or with
//! `--check` fails (exit 1) when the committed header is not what cbindgen makes now.

use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let check = std::env::args().any(|a| a == "--check");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates/primo-capi");
    let config = match cbindgen::Config::from_file(dir.join("cbindgen.toml")) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{}: {e}", dir.join("cbindgen.toml").display());
            return ExitCode::from(2);
        }
    };
    let bindings = match cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
    {
        Ok(b) => b,
        Err(e) => {
            eprintln!("cbindgen could not read {}: {e}", dir.display());
            return ExitCode::from(2);
        }
    };
    let mut made = Vec::new();
    bindings.write(&mut made);
    let path = dir.join("include/primo.h");
    let committed = std::fs::read(&path).unwrap_or_default();
    if check {
        if committed != made {
            eprintln!(
                "{} is stale: regenerate it with `cargo run --release --manifest-path tools/capi-header/Cargo.toml` and commit it",
                path.display()
            );
            return ExitCode::from(1);
        }
        println!("{} is current", path.display());
        return ExitCode::SUCCESS;
    }
    if committed != made {
        let tmp = path.with_extension("h.tmp");
        if let Err(e) = std::fs::write(&tmp, &made).and_then(|()| std::fs::rename(&tmp, &path)) {
            eprintln!("{}: {e}", path.display());
            return ExitCode::from(2);
        }
    }
    println!("wrote {}", path.display());
    ExitCode::SUCCESS
}
