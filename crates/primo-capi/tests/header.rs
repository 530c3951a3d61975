//! The committed C header is what cbindgen makes of the crate now: CI fails when a function
//! changed and `include/primo.h` did not (regenerate with
//! `PRIMO_BLESS=1 cargo test -p primo-capi --test header`).
#![allow(missing_docs, clippy::unwrap_used)]

use std::path::Path;

#[test]
fn the_committed_header_is_current() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut made = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen reads the crate")
        .write(&mut made);
    let made = String::from_utf8(made).unwrap();
    let path = dir.join("include/primo.h");
    if std::env::var_os("PRIMO_BLESS").is_some() {
        std::fs::write(&path, &made).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == made,
        "include/primo.h is stale: regenerate it with `PRIMO_BLESS=1 cargo test -p primo-capi --test header` and commit it"
    );
    for f in [
        "primo_api_version",
        "primo_crowd_local_transforms",
        "primo_last_error",
    ] {
        assert!(made.contains(f), "{f} is in the header");
    }
}
