"""Open primo's glTF (or BVH) in Blender: the importer fix Debian's Blender 3.4 needs, and the
scene's frame range set to the animation's.

    blender --python tools/blender-check/primo_import.py -- out/walk.gltf [FPS]
    blender -b --python tools/blender-check/primo_import.py -- out/walk.glb 30   # headless

FPS (default: primo's 30 frames per second) is set on the scene before the import, so that
frame f is time f / FPS. Blender 3.4 runs on Python 3.11 with numpy 1.24; its glTF importer
uses numpy.bool, which numpy 1.24 removed, and its BVH importer opens files with the "U" mode
Python 3.11 removed: both are patched here for the import only. glTF carries no frame range,
so Blender keeps its own 1-250; this sets it to the imported actions' keys (a 52-frame take
gets 0-51).
"""

import builtins
import math
import sys

import bpy


def fix_numpy():
    """numpy.bool for the glTF importer of Blender 3.4 on numpy 1.24 (numpy 2 has it again)."""
    import numpy

    if not hasattr(numpy, "bool"):
        numpy.bool = bool


def set_fps(fps):
    scene = bpy.context.scene
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps


def set_frame_range():
    """The scene's frame range: every imported action's keys. Returns (start, end) or None."""
    ranges = [a.frame_range for a in bpy.data.actions]
    if not ranges:
        return None
    scene = bpy.context.scene
    scene.frame_start = int(math.floor(min(r[0] for r in ranges) + 1e-6))
    scene.frame_end = int(math.ceil(max(r[1] for r in ranges) - 1e-6))
    scene.frame_set(scene.frame_start)
    return scene.frame_start, scene.frame_end


def import_gltf(path):
    fix_numpy()
    bpy.ops.import_scene.gltf(filepath=str(path))
    return set_frame_range()


def import_bvh(path, **options):
    builtins_open = builtins.open

    def open_without_u(file, mode="r", *args, **kwargs):
        if isinstance(mode, str):
            mode = mode.replace("U", "")
        return builtins_open(file, mode, *args, **kwargs)

    builtins.open = open_without_u
    try:
        bpy.ops.import_anim.bvh(filepath=str(path), **options)
    finally:
        builtins.open = builtins_open
    return set_frame_range()


def main(args):
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        return
    path = args[0]
    set_fps(float(args[1]) if len(args) > 1 else 30.0)
    if path.lower().endswith(".bvh"):
        got = import_bvh(path, update_scene_fps=False, update_scene_duration=True)
    else:
        got = import_gltf(path)
    print(f"primo_import: {path}: frames {got[0]}-{got[1]}" if got else f"primo_import: {path}: no animation")


if __name__ == "__main__" and "--" in sys.argv:
    main(sys.argv[sys.argv.index("--") + 1:])
