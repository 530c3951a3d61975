#!/usr/bin/env python3
"""Plot the pelvis's ground speed over time of BVH clips (smoothed over 0.1 s), into one SVG,
pure Python; optional vertical marks (a transition's start and end, seconds).

    python3 tools/stick/speed.py OUT.svg LABEL=CLIP.bvh ... [--marks 4 5 12 13] [--joint Hips]

The pelvis is the first joint named like `--joint` (default: Hips, else Pelvis, else the
root). For BENCHMARKS.md: what primo writes next to its source, or through a transition.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from stick import fk, parse  # noqa: E402


def pelvis_speed(path, joint):
    joints, ft, rows = parse(path)
    names = [j["name"].lower() for j in joints]
    wanted = [joint.lower()] if joint else ["hips", "pelvis"]
    k = next((i for i, n in enumerate(names) if any(w in n for w in wanted)), 0)
    pos = [fk(joints, r)[k][1] for r in rows]
    speed = [math.hypot(pos[f][0] - pos[f - 1][0], pos[f][2] - pos[f - 1][2]) / ft
             for f in range(1, len(pos))]
    half = max(1, round(0.05 / ft))
    smooth = []
    for f in range(len(speed)):
        window = speed[max(0, f - half):f + half + 1]
        smooth.append(sum(window) / len(window))
    return [(f + 1) * ft for f in range(len(speed))], smooth


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("clips", nargs="+", help="LABEL=CLIP.bvh")
    ap.add_argument("--marks", nargs="*", type=float, default=[])
    ap.add_argument("--joint", default=None)
    a = ap.parse_args()
    series = []
    for c in a.clips:
        label, path = c.split("=", 1)
        series.append((label, *pelvis_speed(path, a.joint)))
    w, h, pad = 760, 300, 50
    t_max = max(t[-1] for _, t, _ in series)
    v_max = max(max(v) for _, _, v in series) * 1.1
    x = lambda t: pad + (w - 2 * pad) * t / t_max
    y = lambda v: h - pad + (2 * pad - h) * v / v_max
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
             f'font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>',
             f'<line x1="{pad}" y1="{y(0)}" x2="{w - pad}" y2="{y(0)}" stroke="black"/>',
             f'<line x1="{pad}" y1="{y(0)}" x2="{pad}" y2="{pad}" stroke="black"/>']
    for m in a.marks:
        parts.append(f'<line x1="{x(m):.1f}" y1="{y(0)}" x2="{x(m):.1f}" y2="{pad}" '
                     f'stroke="#999" stroke-dasharray="4 3"/>')
    step = 100 if v_max > 300 else 50
    for v in range(0, int(v_max) + 1, step):
        parts.append(f'<text x="{pad - 6}" y="{y(v) + 4:.1f}" text-anchor="end">{v}</text>')
    for s in range(0, int(t_max) + 1, 2):
        parts.append(f'<text x="{x(s):.1f}" y="{h - pad + 16}" text-anchor="middle">{s}</text>')
    parts.append(f'<text x="{w / 2}" y="{h - 10}" text-anchor="middle">time (s)</text>')
    parts.append(f'<text x="{pad}" y="16">pelvis ground speed (units/s, 0.1 s mean)</text>')
    colours = ["#c03030", "#3060c0", "#30a050", "#a060c0"]
    for i, (label, t, v) in enumerate(series):
        pts = " ".join(f"{x(a):.1f},{y(b):.1f}" for a, b in zip(t, v))
        c = colours[i % len(colours)]
        parts.append(f'<polyline fill="none" stroke="{c}" stroke-width="1.3" points="{pts}"/>')
        parts.append(f'<text x="{pad + 10}" y="{32 + 14 * i}" fill="{c}">{label}</text>')
    parts.append("</svg>")
    with open(a.out, "w") as f:
        f.write("\n".join(parts))


if __name__ == "__main__":
    main()
