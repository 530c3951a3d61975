#!/usr/bin/env bash
# Every library `cargo test --workspace --release` builds is built with the same features (and
# profile) by `cargo build --release` / `cargo run --release`, so running the main job first
# and the tests after it (README's two commands) rebuilds no dependency. Compares cargo's unit
# graphs (RUSTC_BOOTSTRAP for the unstable --unit-graph; nothing is compiled). The fix when it
# fails: add the features it names to primo-cli's feature-unification dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
RUSTC_BOOTSTRAP=1 cargo build --release --unit-graph -Z unstable-options >"$tmp/run.json"
RUSTC_BOOTSTRAP=1 cargo test --workspace --release --no-run --unit-graph -Z unstable-options >"$tmp/test.json"
RUSTC_BOOTSTRAP=1 cargo build --release -p primo-runtime --features parallel --example crowd \
  --unit-graph -Z unstable-options >"$tmp/example.json"
python3 - "$tmp/run.json" "$tmp/test.json" "$tmp/example.json" <<'PY'
import json, sys

def libs(path):
    out = {}
    for u in json.load(open(path))["units"]:
        kinds = u["target"]["kind"]
        if u["mode"] != "build" or not any(k in kinds for k in ("lib", "rlib", "proc-macro")):
            continue
        key = (tuple(sorted(u["features"])), u["profile"]["name"], u["profile"].get("debuginfo"), u["platform"])
        out.setdefault(u["pkg_id"], set()).add(key)
    return out

run, test, example = libs(sys.argv[1]), libs(sys.argv[2]), libs(sys.argv[3])
bad = [(k, sorted(test[k] - run[k])) for k in sorted(test) if k in run and not test[k] <= run[k]]
for k, extra in bad:
    print(f"rebuilt by the tests after `cargo run --release`: {k.split('/')[-1]} with {extra}")
# The runtime's example after the tests: every library it needs is one the tests built.
worse = [(k, sorted(example[k] - test.get(k, set()))) for k in sorted(example) if not example[k] <= test.get(k, set())]
for k, extra in worse:
    if "path+file" not in k or "primo-runtime" not in k:
        print(f"rebuilt by the crowd example after the tests: {k.split('/')[-1]} with {extra}")
worse = [w for w in worse if "path+file" not in w[0] or "primo-runtime" not in w[0]]
if bad or worse:
    sys.exit(1)
print(f"features agree: the tests reuse all {len(run)} libraries `cargo run --release` builds, "
      f"the crowd example every library the tests built")
PY
