#!/usr/bin/env bash
# Builds the viewer's engine, crates/primo-wasm, for wasm32-unknown-unknown and copies it to
# crates/primo-cli/assets/primo_wasm.wasm, which `primo demo` embeds in index.html (committed,
# so that the demo works on machines without the wasm target). CI runs this and compares.
#
#   tools/build-wasm.sh            build and copy
#   tools/build-wasm.sh --check    build into target/ only; exit 1 if the committed asset differs
#
# Paths are remapped so that the bytes do not depend on where the checkout or cargo's home
# is: with the same rustc (recorded in assets/primo_wasm.toolchain) the build is
# byte-for-byte reproducible.
set -euo pipefail
cd "$(dirname "$0")/.."
check=0
[ "${1:-}" = "--check" ] && check=1
if command -v rustup >/dev/null 2>&1 && ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi
cargo_home=${CARGO_HOME:-$HOME/.cargo}
# Replaces .cargo/config.toml's target rustflags, so the getrandom backend is repeated here.
CARGO_ENCODED_RUSTFLAGS=$(printf '%s\037' --cfg 'getrandom_backend="unsupported"' \
  "--remap-path-prefix=$PWD=/primo" "--remap-path-prefix=$cargo_home=/cargo")
export CARGO_ENCODED_RUSTFLAGS=${CARGO_ENCODED_RUSTFLAGS%$'\037'}
cargo build --locked -p primo-wasm --target wasm32-unknown-unknown --profile wasm
built=target/wasm32-unknown-unknown/wasm/primo_wasm.wasm
asset=crates/primo-cli/assets/primo_wasm.wasm
echo "built $built: $(wc -c < "$built") bytes, $(rustc --version)"
if [ $check -eq 1 ]; then
  if cmp -s "$built" "$asset"; then
    echo "the committed $asset is this build"
    exit 0
  fi
  echo "the committed $asset differs from this build (recorded with $(cat "${asset%.wasm}.toolchain" 2>/dev/null || echo '?'))"
  exit 1
fi
cp "$built" "$asset"
rustc --version > "${asset%.wasm}.toolchain"
echo "copied to $asset"
