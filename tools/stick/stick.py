#!/usr/bin/env python3
"""Draw BVH frames as stick figures (side and front views) into one SVG, pure Python.

    python3 tools/stick/stick.py CLIP.bvh OUT.svg --times 1.0 2.0 ... [--label TEXT]

Each time gets a column: the side view (the direction of travel over the second before the
first time drawn, horizontal) above, the front view below; the floor is the line y = 0; left limbs red, right blue. For
looking at what primo writes next to its source.
"""
import argparse
import math
import re


def side(name):
    """`L`, `R` or None: Left.., LeftArm, L_Arm, LArm (CMU), Arm_L, Arm.L (Bandai, Blender)."""
    for s, word in (("L", "Left"), ("R", "Right")):
        if word in name or re.match(f"^{s}[A-Z_]", name) or re.search(f"[_.]{s}$", name):
            return s
    return None


def parse(path):
    text = open(path).read().split()
    i = 0
    joints = []
    stack = []
    while text[i] != "MOTION":
        t = text[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": text[i + 1], "parent": stack[-1] if stack else None,
                           "offset": [0, 0, 0], "channels": [], "end": None})
            i += 2
        elif t == "End":
            i += 2
            # { OFFSET x y z }
            off = [float(text[i + 2]), float(text[i + 3]), float(text[i + 4])]
            joints[stack[-1]]["end"] = off
            i += 6
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[-1]["offset"] = [float(text[i + 1]), float(text[i + 2]), float(text[i + 3])]
            i += 4
        elif t == "CHANNELS":
            n = int(text[i + 1])
            joints[-1]["channels"] = text[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    frames = int(text[i + 2])
    ft = float(text[i + 5])
    vals = list(map(float, text[i + 6:]))
    nch = sum(len(j["channels"]) for j in joints)
    rows = [vals[f * nch:(f + 1) * nch] for f in range(frames)]
    return joints, ft, rows


def matmul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(3)) for c in range(3)] for r in range(3)]


def rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def apply(m, v):
    return [sum(m[r][k] * v[k] for k in range(3)) for r in range(3)]


def fk(joints, row):
    out = []
    k = 0
    for j in joints:
        t = list(j["offset"])
        r = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for ch in j["channels"]:
            v = row[k]
            k += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] = v
            else:
                r = matmul(r, rot(ch[0], v))
        if j["parent"] is None:
            out.append((r, t))
        else:
            pr, pt = out[j["parent"]]
            p = apply(pr, t)
            out.append((matmul(pr, r), [pt[0] + p[0], pt[1] + p[1], pt[2] + p[2]]))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bvh")
    ap.add_argument("out")
    ap.add_argument("--times", type=float, nargs="+", required=True)
    ap.add_argument("--label", default="")
    a = ap.parse_args()
    joints, ft, rows = parse(a.bvh)
    cell, scale = 220, 1.0
    w = cell * len(a.times)
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{2 * cell + 30}" '
           f'font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>']
    svg.append(f'<text x="5" y="15">{a.label}</text>')
    for c, t in enumerate(a.times):
        f = min(len(rows) - 1, max(0, int(round(t / ft))))
        pose = fk(joints, rows[f])
        pts = [p[1] for p in pose]
        hx, hz = pts[0][0], pts[0][2]
        # The direction of travel over the second before the first time drawn.
        f0 = min(len(rows) - 1, max(0, int(round(a.times[0] / ft))))
        first = fk(joints, rows[max(0, f0 - int(round(1.0 / ft)))])[0][1]
        last = fk(joints, rows[f0])[0][1]
        dx, dz = last[0] - first[0], last[2] - first[2]
        n = math.hypot(dx, dz)
        if n < 1e-6:
            # No travel (a gesture in place): BVH characters face +Z.
            dx, dz, n = 0.0, 1.0, 1.0
        along, across = (dx / n, dz / n), (-dz / n, dx / n)
        # Height of the pelvis decides the scale: fit 2.2 pelvis heights in the cell.
        top = max(p[1] for p in pts)
        scale = (cell - 40) / max(top, 1e-9)
        for view, (yoff, axis) in enumerate([(20, along), (cell + 20, across)]):
            x0 = c * cell + cell / 2
            y0 = yoff + cell - 20

            def sx(p, axis=axis):
                return x0 + ((p[0] - hx) * axis[0] + (p[2] - hz) * axis[1]) * scale

            def sy(p):
                return y0 - p[1] * scale

            svg.append(f'<line x1="{c * cell + 5}" y1="{y0}" x2="{(c + 1) * cell - 5}" y2="{y0}" stroke="#999"/>')
            for k, j in enumerate(joints):
                if j["parent"] is not None:
                    p, q = pts[j["parent"]], pts[k]
                    col = "#c33" if side(j["name"]) == "L" else ("#33c" if side(j["name"]) == "R" else "#333")
                    svg.append(f'<line x1="{sx(p):.1f}" y1="{sy(p):.1f}" x2="{sx(q):.1f}" y2="{sy(q):.1f}" stroke="{col}" stroke-width="2"/>')
                if j["end"] is not None:
                    r, tp = pose[k]
                    e = apply(r, j["end"])
                    q = [tp[0] + e[0], tp[1] + e[1], tp[2] + e[2]]
                    svg.append(f'<line x1="{sx(tp):.1f}" y1="{sy(tp):.1f}" x2="{sx(q):.1f}" y2="{sy(q):.1f}" stroke="#555" stroke-width="1.5"/>')
            view_name = "side" if view == 0 else "front"
            svg.append(f'<text x="{c * cell + 8}" y="{yoff + 12}">t = {t:.2f} s, {view_name}</text>')
    svg.append("</svg>")
    open(a.out, "w").write("\n".join(svg))


if __name__ == "__main__":
    main()
