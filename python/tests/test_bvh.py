"""primo.read_bvh / Bvh against `primo inspect --json` and `primo convert`."""

import gc
import math

import numpy as np
import pytest

import primo
from conftest import SAMPLE

TEXT = """HIERARCHY
ROOT Hips
{
\tOFFSET 1 2 3
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Knee
\t{
\t\tOFFSET 0 -10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -5 0
\t\t}
\t}
}
MOTION
Frames: 4
Frame Time: 0.5
0 90 0 170 0 0 0 0 10
1 90 0 179 0 0 0 0 20
2 90 0 -179 0 0 0 0 30
3 90 0 -170 90 0 0 0 40
"""


def test_header_matches_inspect(cli):
    b = primo.read_bvh(SAMPLE)
    info = cli.json("inspect", SAMPLE)
    assert b.joints == [j["name"] for j in info["joint_list"]]
    assert [b.joints[p] if p is not None else None for p in b.parents] == [
        j["parent"] for j in info["joint_list"]
    ]
    per_joint = {}
    for c in b.channels:
        joint, name = c.rsplit(".", 1)
        per_joint.setdefault(joint, []).append(name)
    assert [per_joint.get(j, []) for j in b.joints] == [
        j["channels"] for j in info["joint_list"]
    ]
    assert b.frames == info["frames"] == len(b)
    assert b.frame_time_secs == info["frame_time_secs"]
    assert b.duration_secs == info["duration_secs"]
    assert b.up_axis == info["up_axis"]
    assert b.unit == info["unit"]
    assert b.warnings == info["warnings"]
    assert b.name == "sample_walk.bvh"


def test_motion_is_a_read_only_view_of_the_file_values():
    b = primo.read_bvh(SAMPLE)
    m = b.motion
    assert m.shape == (b.frames, len(b.channels))
    assert not m.flags.writeable
    assert m.base is not None  # a view onto the clip, not a copy
    with pytest.raises(ValueError):
        m[0, 0] = 1.0
    rows = SAMPLE.read_text().split("Frame Time:")[1].splitlines()[1:]
    file_values = np.array([[float(v) for v in r.split()] for r in rows if r.strip()])
    assert np.array_equal(m, file_values)
    # The view outlives the Python object it came from.
    del b
    gc.collect()
    assert np.array_equal(m, file_values)


def test_rotation_curves_are_radians_unwrapped():
    b = primo.parse_bvh(TEXT)
    assert b.rotation_channels == [
        "Hips.Zrotation",
        "Hips.Xrotation",
        "Hips.Yrotation",
        "Knee.Zrotation",
        "Knee.Xrotation",
        "Knee.Yrotation",
    ]
    c = b.rotation_curves()
    assert c.shape == (4, 6)
    # 170, 179, -179, -170 degrees unwrap to 170, 179, 181, 190.
    assert np.allclose(np.degrees(c[:, 0]), [170, 179, 181, 190], atol=1e-9)
    assert np.allclose(c[:, 5], np.radians([10, 20, 30, 40]), atol=1e-15)
    sample = primo.read_bvh(SAMPLE)
    rot = [i for i, n in enumerate(sample.channels) if n.endswith("rotation")]
    expect = np.unwrap(np.radians(sample.motion[:, rot]), axis=0)
    assert np.allclose(sample.rotation_curves(), expect, rtol=0, atol=1e-12)


def test_world_positions_by_forward_kinematics():
    b = primo.parse_bvh(TEXT)
    w = b.world_positions()
    assert w.shape == (4, 2, 3)
    # Position channels replace the root OFFSET.
    assert np.allclose(w[:, 0], [[0, 90, 0], [1, 90, 0], [2, 90, 0], [3, 90, 0]])
    # Frame 3: Hips Zrotation -170 then Xrotation 90 (ZXY order) applied to (0, -10, 0).
    rz, rx = math.radians(-170), math.radians(90)
    z = np.array([[math.cos(rz), -math.sin(rz), 0], [math.sin(rz), math.cos(rz), 0], [0, 0, 1]])
    x = np.array([[1, 0, 0], [0, math.cos(rx), -math.sin(rx)], [0, math.sin(rx), math.cos(rx)]])
    assert np.allclose(w[3, 1], w[3, 0] + z @ x @ np.array([0, -10, 0]), atol=1e-9)
    sample = primo.read_bvh(SAMPLE)
    ws = sample.world_positions()
    assert ws.shape == (sample.frames, len(sample.joints), 3)
    # Bones keep their lengths in every frame (joints without position channels).
    for j, p in enumerate(sample.parents):
        if p is None:
            continue
        lengths = np.linalg.norm(ws[:, j] - ws[:, p], axis=1)
        assert np.allclose(lengths, np.linalg.norm(sample.offsets[j]), atol=1e-9)


def test_write_gives_the_bytes_of_primo_convert(cli, tmp_path):
    b = primo.read_bvh(SAMPLE)
    b.write(tmp_path / "py.bvh")
    cli.run("convert", SAMPLE, tmp_path / "cli.bvh", "--keep-channels")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    b.write(tmp_path / "py_portable.bvh", portable=True, decimals=4)
    cli.run("convert", SAMPLE, tmp_path / "cli_portable.bvh", "--decimals", "4")
    assert (tmp_path / "py_portable.bvh").read_bytes() == (
        tmp_path / "cli_portable.bvh"
    ).read_bytes()
    back = primo.read_bvh(tmp_path / "py.bvh")
    assert back.joints == b.joints
    assert np.allclose(back.motion, b.motion, rtol=0, atol=5e-7)


def test_shared_clips_match_inspect(cli, mocap):
    clips = sorted(mocap.glob("*.bvh"))[:4]
    assert clips
    for clip in clips:
        b = primo.read_bvh(clip)
        info = cli.json("inspect", clip)
        assert b.frames == info["frames"]
        assert b.frame_time_secs == info["frame_time_secs"]
        assert b.joints == [j["name"] for j in info["joint_list"]]
        assert b.up_axis == info["up_axis"]


def test_malformed_bvh_raises_primo_error_with_the_clis_message(cli, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text(TEXT.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"))
    with pytest.raises(primo.PrimoError) as e:
        primo.read_bvh(bad)
    msg = str(e.value)
    assert "bad.bvh: line 9, column 14" in msg and "Wrotation" in msg
    p = cli.run("inspect", bad, check=False)
    assert p.returncode == 2
    assert msg in p.stderr
    with pytest.raises(primo.PrimoError, match="line 2"):
        primo.parse_bvh("HIERARCHY\nROOT\n")
    with pytest.raises(primo.PrimoError):
        primo.parse_bvh(TEXT.replace("0 90 0 170 0 0 0 0 10", "0 90 0 nan 0 0 0 0 10"))
    assert issubclass(primo.PrimoError, ValueError)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.bvh"):
        primo.read_bvh(tmp_path / "missing.bvh")


def test_write_refuses_what_it_cannot_write(tmp_path):
    b = primo.parse_bvh(TEXT)
    with pytest.raises(primo.PrimoError, match="decimals"):
        b.write(tmp_path / "x.bvh", decimals=40)
    with pytest.raises(FileNotFoundError):
        b.write(tmp_path / "no" / "such" / "dir" / "x.bvh")
    assert not list(tmp_path.iterdir())


def test_parse_bvh_takes_bytes_and_text():
    a = primo.parse_bvh(TEXT.encode(), name="clip.bvh")
    b = primo.parse_bvh(TEXT.replace("\n", "\r\n"))
    assert a.name == "clip.bvh" and np.array_equal(a.motion, b.motion)
    with pytest.raises(TypeError):
        primo.parse_bvh(42)
