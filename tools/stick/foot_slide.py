#!/usr/bin/env python3
"""The largest horizontal step of any foot or toe joint from one frame to the next (cm), per
BVH clip: how much the feet slide in a clip that should stand still.

    python3 tools/stick/foot_slide.py CLIP.bvh ...

Joints whose names start with Foot or Toes (the Bandai Namco rig); pure Python.
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import stick  # noqa: E402

for path in sys.argv[1:]:
    joints, ft, rows = stick.parse(path)
    feet = [i for i, j in enumerate(joints) if j["name"].startswith(("Foot", "Toes"))]
    prev, slide = None, 0.0
    for r in rows:
        pose = stick.fk(joints, r)
        pts = [pose[i][1] for i in feet]
        if prev:
            slide = max(slide, max(math.hypot(a[0] - b[0], a[2] - b[2]) for a, b in zip(pts, prev)))
        prev = pts
    print(f"{path}: {1 / ft:.0f} fps, largest foot step per frame {slide:.3f} cm")
