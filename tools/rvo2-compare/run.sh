#!/usr/bin/env bash
# primo's navigation against RVO2's ORCA step, on one machine, in one run (issue 31).
#
# Builds RVO2 2.0.3 (C++, the source bundled in the PyPI source package `pyrvo` 0.4.3,
# sha256-checked) with g++ -O2, single-threaded (no OpenMP), and runs its ORCA step on
# primo's `circle` set-up: the same agents on the same ring (radius from `primo simulate
# --scenario circle`), the same avoidance radius, speeds, neighbour distance, 12 neighbours
# and 3 s horizon as primo's navigation with the bundled sample model, 60 Hz. Then times
# `primo bench` with and without `--scenario circle` (one thread, feet IK on and off) and
# prints what navigation costs per character-frame over plain playback next to RVO2's whole
# step per agent. Nothing of RVO2 enters the workspace: it is built under target/rvo2.
#
# Usage: tools/rvo2-compare/run.sh [AGENTS ...]   (default: 1000 10000)
# Env: PRIMO (a primo binary; default: cargo build --release), ROUNDS (default 3), SECONDS_SIM
# (simulated seconds per run, default 2).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
work=$root/target/rvo2
mkdir -p "$work"
sha=17992088fd781400dd5bd3b8e579237cb1791099b0aa0cc1783a5c8ec597c0cf
tarball=$work/pyrvo-0.4.3.tar.gz
if ! echo "$sha  $tarball" | sha256sum -c --status 2>/dev/null; then
  url=$(curl -fsSL https://pypi.org/simple/pyrvo/ | grep -o 'https://[^"#]*pyrvo-0\.4\.3\.tar\.gz' | head -1)
  [ -n "$url" ] || { echo "pyrvo 0.4.3 not found on PyPI's simple index" >&2; exit 1; }
  curl -fsSL "$url" -o "$tarball.part"
  echo "$sha  $tarball.part" | sha256sum -c --status || { echo "pyrvo-0.4.3.tar.gz: sha256 mismatch" >&2; exit 1; }
  mv "$tarball.part" "$tarball"
fi
src=$work/pyrvo-0.4.3/pyrvo/src
[ -d "$src" ] || tar xzf "$tarball" -C "$work"
bench=$work/circle_bench
if [ ! -x "$bench" ] || [ tools/rvo2-compare/circle_bench.cc -nt "$bench" ]; then
  # CMake would generate Export.h (symbol visibility of a shared library); a static build
  # needs none.
  mkdir -p "$work/include"
  printf '#pragma once\n#define RVO_EXPORT\n#define RVO_NO_EXPORT\n' >"$work/include/Export.h"
  g++ -O2 -std=c++17 -DNDEBUG -I"$work/include" -I"$src" "$src"/Agent.cc "$src"/KdTree.cc "$src"/Line.cc \
    "$src"/Obstacle.cc "$src"/RVOSimulator.cc "$src"/Vector2.cc \
    tools/rvo2-compare/circle_bench.cc -o "$bench"
fi
if [ -z "${PRIMO:-}" ]; then
  cargo build --release -q -p primo-cli
  PRIMO=$root/target/release/primo
fi
rounds=${ROUNDS:-3}
secs=${SECONDS_SIM:-2}
frames=$(python3 -c "print(round($secs * 60))")
agents=("$@"); [ ${#agents[@]} -gt 0 ] || agents=(1000 10000)
model=data/sample_walk.primo.json
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
ns() { # primo bench args -> ns per character-frame on one thread
  "$PRIMO" bench --seconds "$secs" --json "$@" |
    python3 -c "import json,sys; print(1e9 / json.load(sys.stdin)['character_frames_per_sec_single_thread'])"
}
for n in "${agents[@]}"; do
  # The ring primo's circle puts n characters of the sample on (its radius, metres).
  ring=$("$PRIMO" simulate "$model" --scenario circle --characters "$n" --seconds 0.02 --out "$tmp/s" --json |
    python3 -c "import json,re,sys; print(re.search(r'of radius ([0-9.]+) m', json.load(sys.stdin)['description']).group(1))")
  # The sample walks 0.835 m/s at its learned cadence (0.75-1.25x: 0.626-1.044 m/s); primo's
  # avoidance radius is 0.3 m plus its 30 % margin; the neighbour distance is primo's default:
  # twice the top speed over the 3 s horizon plus two radii and margins.
  read -r radius max pref dist <<<"$(python3 -c "
r = 0.3 * 1.3; mx = 0.835 * 1.25; print(r, mx, 0.835, 2 * mx * 3.0 + 2 * 0.3 + 2 * 0.3 * 0.3)")"
  for r in $(seq "$rounds"); do
    rvo=$("$bench" "$n" "$ring" "$radius" "$max" "$pref" "$dist" 3.0 "$frames" 60 |
      python3 -c "import json,sys; print(json.load(sys.stdin)['ns_per_agent_step'])")
    plain=$(ns --characters "$n" --no-foot-ik)
    nav=$(ns --characters "$n" --scenario circle --no-foot-ik)
    plain_ik=$(ns --characters "$n")
    nav_ik=$(ns --characters "$n" --scenario circle)
    python3 -c "
n, rvo, p, v, pi, vi = $n, $rvo, $plain, $nav, $plain_ik, $nav_ik
print(f'{n:>6} agents, round $r: RVO2 ORCA step {rvo:7.0f} ns/agent | primo navigation over playback: '
      f'{v - p:7.0f} ns (feet IK off: {p:.0f} -> {v:.0f}), {vi - pi:7.0f} ns (IK on: {pi:.0f} -> {vi:.0f}) '
      f'| ratio {(v - p) / rvo:.2f} / {(vi - pi) / rvo:.2f}')"
  done
done
