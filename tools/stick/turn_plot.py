#!/usr/bin/env python3
"""Plot, per frame, the largest local turn (degrees) of a set of joints in several BVH clips.

    python3 tools/stick/turn_plot.py OUT.svg --joints Shoulder_R UpperArm_R ... \
        --clip LABEL=CLIP.bvh[@OFFSET_FRAMES] ...

Each clip is one polyline (frame time from its file; `@N` shifts it right by N frames, to line
a gesture up with where it plays inside another clip). Prints each clip's largest value.
Pure Python, for BENCHMARKS.md.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import stick  # noqa: E402


def rot(axis, deg):
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return {"X": [[1, 0, 0], [0, c, -s], [0, s, c]], "Y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
            "Z": [[c, -s, 0], [s, c, 0], [0, 0, 1]]}[axis]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def angle(a, b):
    t = sum(a[i][j] * b[i][j] for i in range(3) for j in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (t - 1) / 2))))


def local(joint, row, base):
    m = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    for k, ch in enumerate(joint["channels"]):
        if ch.endswith("rotation"):
            m = mul(m, rot(ch[0], row[base + k]))
    return m


def turns(path, names):
    joints, ft, rows = stick.parse(path)
    bases, b = [], 0
    for j in joints:
        bases.append(b)
        b += len(j["channels"])
    pick = [i for i, j in enumerate(joints) if j["name"] in names]
    out = [0.0]
    for f in range(1, len(rows)):
        out.append(max(angle(local(joints[i], rows[f], bases[i]),
                             local(joints[i], rows[f - 1], bases[i])) for i in pick))
    return ft, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--joints", nargs="+", required=True)
    ap.add_argument("--clip", nargs="+", required=True)
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    series = []
    for c in a.clip:
        label, path = c.split("=", 1)
        shift = 0
        if "@" in path:
            path, s = path.rsplit("@", 1)
            shift = int(s)
        ft, ys = turns(path, set(a.joints))
        series.append((label, ft, shift, ys))
        print(f"{label}: largest {max(ys):.2f} deg per frame")
    w, h, m = 900, 300, 45
    tmax = max((len(ys) + sh) * ft for _, ft, sh, ys in series)
    ymax = max(max(ys) for *_, ys in series) * 1.1
    colours = ["#333", "#c33", "#36c", "#393"]
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" '
           f'font-size="12"><rect width="100%" height="100%" fill="white"/>',
           f'<text x="{m}" y="16">{a.title}</text>',
           f'<line x1="{m}" y1="{h - m}" x2="{w - 10}" y2="{h - m}" stroke="#999"/>',
           f'<line x1="{m}" y1="{h - m}" x2="{m}" y2="25" stroke="#999"/>',
           f'<text x="{w / 2}" y="{h - 10}">seconds</text>',
           f'<text x="5" y="{h / 2}" transform="rotate(-90 12 {h / 2})">deg per frame</text>']
    for k in range(0, int(tmax) + 1):
        x = m + k / tmax * (w - m - 10)
        svg.append(f'<text x="{x - 3}" y="{h - m + 14}">{k}</text>')
    for k in range(0, int(ymax) + 1, 5):
        y = h - m - k / ymax * (h - m - 25)
        svg.append(f'<text x="{m - 20}" y="{y + 4}">{k}</text>')
    for n, (label, ft, shift, ys) in enumerate(series):
        pts = " ".join(f"{m + (i + shift) * ft / tmax * (w - m - 10):.1f},"
                       f"{h - m - y / ymax * (h - m - 25):.1f}" for i, y in enumerate(ys))
        col = colours[n % len(colours)]
        svg.append(f'<polyline fill="none" stroke="{col}" stroke-width="1.3" points="{pts}"/>')
        svg.append(f'<text x="{w - 230}" y="{30 + 16 * n}" fill="{col}">{label} (max {max(ys):.1f})</text>')
    svg.append("</svg>")
    open(a.out, "w").write("\n".join(svg))


if __name__ == "__main__":
    main()
