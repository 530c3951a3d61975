#!/usr/bin/env bash
# The Python package's CI step (README "Python"): build and install ./python from source into
# a fresh virtual environment, then run its tests. The extension is built in release mode into
# the workspace's target/ (CARGO_TARGET_DIR), so the primo crates that `cargo test --workspace
# --release` compiled are reused, and the tests find target/release/primo there.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
venv="$CARGO_TARGET_DIR/python-ci-venv"
rm -rf "$venv"
if ! python3 -m venv "$venv" 2>/dev/null; then
  # Debian's python3 needs python3-venv for ensurepip.
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv
  rm -rf "$venv"
  python3 -m venv "$venv"
fi
"$venv/bin/python" --version
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install ./python pytest numpy
(cd "$CARGO_TARGET_DIR" && "$venv/bin/python" -c "import primo; print('import primo', primo.__version__)")
echo "-- [+${SECONDS}s] rustfmt and clippy of the binding crate (not a workspace member)"
cargo fmt --manifest-path python/Cargo.toml -- --check
PYO3_PYTHON="$venv/bin/python" cargo clippy --manifest-path python/Cargo.toml -- -D warnings
echo "-- [+${SECONDS}s] pytest"
"$venv/bin/pytest" python/tests
