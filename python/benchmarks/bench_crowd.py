"""Character-frames per second of primo.Crowd stepped from Python, next to `primo bench`.

    python python/benchmarks/bench_crowd.py [--characters 100000] [--seconds 5] [--graph ring]
                                            [--primo target/release/primo] [--repeat 3] [--json]

The same set-up as `primo bench`: the bundled sample model (data/sample_walk.primo.json), a
graph of N characters with k * lambda_max = 0.4, random initial phases (seed 1), 60 Hz,
parallel stepping; the crowd is built before the clock starts. Three ways of stepping from
Python are timed: one `crowd.step(1/60)` call per frame (a Python loop), the same loop also
reading every pose into a preallocated array (`crowd.poses(out=...)`), and one
`crowd.step(1/60, frames=F)` call. With --primo, `primo bench --json` runs in between, and
the ratio of the Python loop's figure to primo bench's is printed. Each figure is the best of
--repeat runs (the machine is shared).
"""

import argparse
import json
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
    k = 0.4 / lambda_max_bound(args.graph, args.characters)
    crowd = primo.Crowd(model, graph=args.graph, n=args.characters, k=k, parallel=True)
    out = np.empty((len(crowd), len(crowd.channels())))
    dt = 1.0 / 60.0
    t = time.perf_counter()
    if mode == "loop":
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
    ap.add_argument("--primo", type=Path, help="the primo binary, to run `primo bench` too")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    frames = int(args.seconds * 60)
    model = primo.load_model(REPO / "data" / "sample_walk.primo.json")
    best = {"loop": 0.0, "loop+poses": 0.0, "one call": 0.0}
    bench = None
    for _ in range(args.repeat):
        if args.primo:
            p = subprocess.run(
                [str(args.primo), "bench", "--characters", str(args.characters),
                 "--seconds", str(args.seconds), "--graph", args.graph, "--json"],
                capture_output=True, text=True, check=True,
            )
            b = json.loads(p.stdout)
            if bench is None or b["character_frames_per_sec"] > bench["character_frames_per_sec"]:
                bench = b
        for mode in best:
            best[mode] = max(best[mode], run_python(model, args, frames, mode))
    result = {
        "characters": args.characters,
        "frames": frames,
        "graph": args.graph,
        "python_character_frames_per_sec": best["loop"],
        "python_with_poses_character_frames_per_sec": best["loop+poses"],
        "python_one_call_character_frames_per_sec": best["one call"],
    }
    if bench is not None:
        result["primo_bench_character_frames_per_sec"] = bench["character_frames_per_sec"]
        result["ratio"] = best["loop"] / bench["character_frames_per_sec"]
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"{args.characters} characters, {args.graph} graph, {frames} frames (best of {args.repeat}):")
    print(f"  primo.Crowd, step() per frame from Python: {best['loop'] / 1e6:.2f} M character-frames/s")
    print(f"  ... and poses(out=) every frame:           {best['loop+poses'] / 1e6:.2f} M")
    print(f"  one step(frames={frames}) call:              {best['one call'] / 1e6:.2f} M")
    if bench is not None:
        print(f"  primo bench:                               {bench['character_frames_per_sec'] / 1e6:.2f} M"
              f" (one thread {bench['character_frames_per_sec_single_thread'] / 1e6:.2f} M)")
        print(f"  Python loop / primo bench: {100 * result['ratio']:.0f} %")


if __name__ == "__main__":
    main()
