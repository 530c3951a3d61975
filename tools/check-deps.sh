#!/usr/bin/env bash
# The runtime side (what a game links, and the browser build of it) must not pull in training
# code.
set -euo pipefail
cd "$(dirname "$0")/.."
status=0
for crate in primo-dynamics primo-bvh; do
  if ! cargo metadata --format-version 1 --no-deps >/dev/null 2>&1; then
    echo "cargo metadata failed"; exit 1
  fi
  tree=$(cargo tree -p "$crate" -e normal --prefix none 2>/dev/null | cut -d' ' -f1 | sort -u)
  for banned in linfa linfa-svm argmin rustfft primo-fourier primo-anechoic primo-learn ndarray clap; do
    if printf '%s\n' "$tree" | grep -qx "$banned"; then
      echo "FAIL: $crate depends on $banned"; status=1
    fi
  done
done
for crate in primo-model primo-runtime primo-wasm primo-capi; do
  if cargo tree -p "$crate" >/dev/null 2>&1; then
    tree=$(cargo tree -p "$crate" -e normal --prefix none | cut -d' ' -f1 | sort -u)
    for banned in linfa linfa-svm argmin argmin-math rustfft primo-fourier primo-anechoic primo-learn clap; do
      if printf '%s\n' "$tree" | grep -qx "$banned"; then
        echo "FAIL: $crate depends on $banned"; status=1
      fi
    done
  fi
done
[ $status -eq 0 ] && echo "dependency boundary OK"
exit $status
