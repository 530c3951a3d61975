"""Train a movement primitive on the bundled sample walk, play it for a ring of walkers whose
coupling provably synchronises them, and watch their phases converge.

    python python/examples/train_and_simulate.py [--out DIR] [--plot]

Writes DIR/dispersion.csv (time, dispersion) and DIR/walk.primo.json (DIR is out/example by
default); with --plot and matplotlib installed, also DIR/dispersion.png.
"""

import argparse
from pathlib import Path

import numpy as np

import primo

REPO = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out") / "example")
    ap.add_argument("--plot", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. The clip: joint angles in radians, world positions by forward kinematics.
    clip = primo.read_bvh(REPO / "data" / "sample_walk.bvh")
    curves = clip.rotation_curves()
    print(f"{clip.name}: {len(clip.joints)} joints, {clip.frames} frames, "
          f"curves {curves.shape}, up axis {clip.up_axis}")

    # 2. Anechoic sources of the span train uses.
    prepared = clip.prepared_curves()
    d = primo.decompose(prepared["curves"], prepared["frame_time_secs"], sources=3)
    print(f"3 anechoic sources explain {100 * d.vaf:.2f} % "
          f"({prepared['cycles']} cycles of {prepared['period_secs']:.3f} s)")

    # 3. The primitive (the same model as `primo train`).
    model = primo.train(clip)
    r = model.report
    print(f"primitive: period {r['period_secs']:.3f} s, VAF {100 * r['vaf_primitive']:.2f} %, "
          f"feet {', '.join(r['feet'])}")
    model.save(args.out / "walk.primo.json")

    # 4. What contraction theory guarantees for 8 walkers on a ring with k = 0.5 ...
    bound = primo.stability("ring", 8, 0.5)
    print(f"ring of 8, k = 0.5: lambda2 {bound['lambda2']:.3f}, contracting "
          f"{bound['contracting']}, guaranteed rate {bound['rate_bound_per_sec']:.3f} /s")

    # 5. ... and what a crowd does: step 20 s at 60 Hz, kick one walker at 10 s.
    crowd = primo.Crowd(model, graph="ring", n=8, k=0.5, seed=1)
    crowd.apply("10.0 perturb 3 90deg over 0.5")
    poses = np.empty((len(crowd), len(crowd.channels)))  # filled in place every frame
    rows = []
    for frame in range(20 * 60 + 1):
        if frame:
            crowd.step(1 / 60)
        crowd.poses(out=poses)
        rows.append((crowd.time_secs, crowd.dispersion()))
        if frame % 120 == 0:
            print(f"t = {crowd.time_secs:5.2f} s  dispersion {crowd.dispersion():.3e}")
    table = np.array(rows)
    np.savetxt(args.out / "dispersion.csv", table, delimiter=",",
               header="time_secs,dispersion", comments="")
    # The knee channel that moves most over the learned cycle (a knee's other axes stay put).
    cycle = model.joint_angles(list(np.linspace(0, 2 * np.pi, 64, endpoint=False)))
    knees = [c for c, name in enumerate(crowd.channels) if "Knee" in name]
    knee = max(knees, key=lambda c: np.ptp(cycle[:, c]))
    print(f"{crowd.channels[knee]} now (rad): {np.round(poses[:, knee], 3)}")

    if args.plot:
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib is not installed: no plot")
            return
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.semilogy(table[:, 0], np.maximum(table[:, 1], 1e-16))
        ax.set_xlabel("time (s)")
        ax.set_ylabel("dispersion")
        fig.tight_layout()
        fig.savefig(args.out / "dispersion.png", dpi=100)


if __name__ == "__main__":
    main()
