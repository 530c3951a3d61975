"""Character-frames per second of primo.Crowd stepped from Python, next to `primo bench`.

    python python/benchmarks/bench_crowd.py [--characters 100000] [--seconds 5] [--graph ring]
                                            [--scenario circle] [--primo target/release/primo]
                                            [--repeat 3] [--json]

The same set-up as `primo bench`: the bundled sample model (data/sample_walk.primo.json), a
graph of N characters with k * lambda_max = 0.4, random initial phases (seed 1), 60 Hz,
parallel stepping; the crowd is built before the clock starts (with --scenario, that
navigation scenario instead, as `primo bench --scenario`). Four ways of stepping from Python
are timed: one `crowd.step(1/60)` call per frame (a Python loop), the same loop also reading
every pose into a preallocated array (`crowd.poses(out=...)`), one `crowd.step(1/60,
frames=F)` call, and the Python loop on one thread (`parallel=False`). With --primo, `primo
bench --json` runs in between, and the ratios of the Python loops' figures to primo bench's
(all cores, and one thread) are printed. Each figure is the best of --repeat runs; each ratio
is the median over the repeats of the ratio within one repeat (primo bench and the Python runs
back to back), which is steadier than the ratio of the bests when the machine is shared.
"""

import argparse
import json
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

import primo

REPO = Path(__file__).resolve().parents[2]


def lambda_max_bound(graph: str, n: int) -> float:
    """primo_dynamics::Graph::lambda_max_bound for the standard kinds (primo bench's k)."""
    return {"all": float(n), "chain": 4.0, "ring": 4.0, "star": 2.0 * (n - 1)}[graph]


def run_python(model, args, frames, mode):
    parallel = mode != "loop, one thread"
    if args.scenario:
        crowd = primo.Crowd(model, scenario=args.scenario, n=args.characters, parallel=parallel)
    else:
        k = 0.4 / lambda_max_bound(args.graph, args.characters)
        crowd = primo.Crowd(model, graph=args.graph, n=args.characters, k=k, parallel=parallel)
    out = np.empty((len(crowd), len(crowd.channels())))
    dt = 1.0 / 60.0
    t = time.perf_counter()
    if mode in ("loop", "loop, one thread"):
        for _ in range(frames):
            crowd.step(dt)
    elif mode == "loop+poses":
        for _ in range(frames):
            crowd.step(dt)
            crowd.poses(out=out)
    else:
        crowd.step(dt, frames=frames)
    return frames * args.characters / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--characters", type=int, default=100_000)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--graph", default="ring", choices=["all", "chain", "ring", "star"])
    ap.add_argument("--scenario", choices=["circle", "crossing", "follow-path"],
                    help="time a navigation scenario instead of --graph")
    ap.add_argument("--primo", type=Path, help="the primo binary, to run `primo bench` too")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    frames = int(args.seconds * 60)
    model = primo.load_model(REPO / "data" / "sample_walk.primo.json")
    best = {"loop": 0.0, "loop+poses": 0.0, "one call": 0.0, "loop, one thread": 0.0}
    bench = None
    ratios, ratios_single = [], []
    for _ in range(args.repeat):
        if args.primo:
            what = (["--scenario", args.scenario] if args.scenario else ["--graph", args.graph])
            p = subprocess.run(
                [str(args.primo), "bench", "--characters", str(args.characters),
                 "--seconds", str(args.seconds), *what, "--json"],
                capture_output=True, text=True, check=True,
            )
            b = json.loads(p.stdout)
            if bench is None:
                bench = b
            for key in ("character_frames_per_sec", "character_frames_per_sec_single_thread"):
                bench[key] = max(bench[key], b[key])
        now = {mode: run_python(model, args, frames, mode) for mode in best}
        for mode in best:
            best[mode] = max(best[mode], now[mode])
        if args.primo:
            ratios.append(now["loop"] / b["character_frames_per_sec"])
            ratios_single.append(
                now["loop, one thread"] / b["character_frames_per_sec_single_thread"])
    result = {
        "characters": args.characters,
        "frames": frames,
        "graph": None if args.scenario else args.graph,
        "scenario": args.scenario,
        "python_character_frames_per_sec": best["loop"],
        "python_single_thread_character_frames_per_sec": best["loop, one thread"],
        "python_with_poses_character_frames_per_sec": best["loop+poses"],
        "python_one_call_character_frames_per_sec": best["one call"],
    }
    if bench is not None:
        result["primo_bench_character_frames_per_sec"] = bench["character_frames_per_sec"]
        result["primo_bench_single_thread_character_frames_per_sec"] = (
            bench["character_frames_per_sec_single_thread"])
        result["ratio"] = statistics.median(ratios)
        result["ratio_single_thread"] = statistics.median(ratios_single)
        result["ratios"] = ratios
        result["ratios_single_thread"] = ratios_single
    if args.json:
        print(json.dumps(result, indent=2))
        return
    what = f"scenario {args.scenario}" if args.scenario else f"{args.graph} graph"
    print(f"{args.characters} characters, {what}, {frames} frames (best of {args.repeat}):")
    print(f"  primo.Crowd, step() per frame from Python: {best['loop'] / 1e6:.2f} M character-frames/s")
    print(f"  ... and poses(out=) every frame:           {best['loop+poses'] / 1e6:.2f} M")
    print(f"  one step(frames={frames}) call:              {best['one call'] / 1e6:.2f} M")
    print(f"  step() per frame, one thread:              {best['loop, one thread'] / 1e6:.2f} M")
    if bench is not None:
        print(f"  primo bench:                               {bench['character_frames_per_sec'] / 1e6:.2f} M"
              f" (one thread {bench['character_frames_per_sec_single_thread'] / 1e6:.2f} M)")
        print(f"  Python loop / primo bench (median of {args.repeat}):"
              f" {100 * result['ratio']:.0f} % (all cores),"
              f" {100 * result['ratio_single_thread']:.0f} % (one thread)")


if __name__ == "__main__":
    main()
