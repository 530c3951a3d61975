"""Blender as a reader of primo's output: import BVH and glTF files headless and write where
Blender puts every joint at some frames.

    blender -b --factory-startup --python tools/blender-check/joints.py -- JOBS.json OUT.json

JOBS.json is a list of {"bvh": FILE} or {"gltf": FILE}, each with "frames" (motion rows,
0-based) and "fps". OUT.json gets, per job, {"file", "blender", "frames", "joints": {bone name:
[[x, y, z] per frame]}}: the heads of the armature's pose bones (a bone's head is its joint)
in world space, in the file's own frame. Blender imports both formats with +Z up (BVH with
axis_forward -Z and axis_up Y, glTF converting its +Y up); the script turns that back into
+Y up, (x, y, z)_file = (x, z, -y)_blender. BVH lengths stay in the file's unit
(global_scale 1); glTF is in metres. Row f is Blender frame 1 + f of a BVH (use_fps_scale
off) and frame f of a glTF (imported with the scene at the clip's fps, so that time f / fps
lands on frame f).

Two fixes for Debian's Blender 3.4, which runs on Python 3.11 with numpy 1.24: its BVH
importer opens files with the "U" mode Python 3.11 removed, and its glTF importer uses
numpy.bool, which numpy 1.24 removed (the glTF is imported by primo_import.py, the script
users run, which also sets the frame range: "frame_range" in OUT.json). With "all_frames": N a
glTF job also gets "lowest": the lowest point of the skinned body meshes at frames 0..N-1.
"""

import builtins
import json
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import primo_import  # noqa: E402  (the users' import script: its fixes and frame range)

builtins_open = builtins.open


def open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str):
        mode = mode.replace("U", "")
    return builtins_open(file, mode, *args, **kwargs)


def clear():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for coll in (bpy.data.armatures, bpy.data.meshes, bpy.data.actions, bpy.data.materials):
        for block in list(coll):
            coll.remove(block)


def run(job):
    scene = bpy.context.scene
    clear()
    fps = float(job["fps"])
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    if "bvh" in job:
        builtins.open = open_without_u
        try:
            bpy.ops.import_anim.bvh(
                filepath=job["bvh"],
                axis_forward="-Z",
                axis_up="Y",
                global_scale=1.0,
                rotate_mode="NATIVE",
                frame_start=1,
                use_fps_scale=False,
                update_scene_fps=False,
                update_scene_duration=True,
            )
        finally:
            builtins.open = builtins_open
        to_blender = lambda f: 1 + f
    else:
        frame_range = primo_import.import_gltf(job["gltf"])
        to_blender = lambda f: f
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    if not armatures:
        raise SystemExit("no armature imported from " + job.get("bvh", job.get("gltf", "?")))
    joints = {}
    # glTF: the lowest point of the evaluated (skinned) body meshes at every frame, +Y up.
    lowest = []
    if "gltf" in job:
        meshes = [o for o in scene.objects if o.type == "MESH"]
        for f in range(job.get("all_frames", 0)):
            scene.frame_set(to_blender(f))
            deps = bpy.context.evaluated_depsgraph_get()
            low = float("inf")
            for o in meshes:
                ev = o.evaluated_get(deps)
                m = ev.to_mesh()
                for v in m.vertices:
                    low = min(low, (ev.matrix_world @ v.co).z)
                ev.to_mesh_clear()
            lowest.append(low)
    for f in job["frames"]:
        scene.frame_set(to_blender(f))
        bpy.context.view_layer.update()
        for arm in armatures:
            for pb in arm.pose.bones:
                p = arm.matrix_world @ pb.head
                joints.setdefault(pb.name, []).append([p.x, p.z, -p.y])
    return {
        "file": job.get("bvh", job.get("gltf")),
        "blender": bpy.app.version_string,
        "frames": job["frames"],
        "joints": joints,
        "lowest": lowest,
        "frame_range": list(frame_range) if "gltf" in job and frame_range else None,
    }


def main():
    args = sys.argv[sys.argv.index("--") + 1:]
    with builtins_open(args[0]) as fh:
        jobs = json.load(fh)
    results = [run(job) for job in jobs]
    with builtins_open(args[1], "w") as fh:
        json.dump(results, fh)


main()
