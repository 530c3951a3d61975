"""primo.train / Model / load_model against `primo train --json` and its model file."""

import json

import numpy as np
import pytest

import primo
from conftest import SAMPLE, SAMPLE_MODEL, skip


def test_report_and_file_equal_the_cli(cli, tmp_path, sample_model):
    out = tmp_path / "cli.primo.json"
    j = cli.json("train", SAMPLE, "-o", out)
    report = sample_model.report
    assert report["model"] is None
    assert report.keys() == j.keys()
    assert {k: v for k, v in report.items() if k != "model"} == {
        k: v for k, v in j.items() if k != "model"
    }
    mine = tmp_path / "py.primo.json"
    sample_model.save(mine)
    assert sample_model.report["model"] == str(mine)
    assert mine.read_bytes() == out.read_bytes()
    # The bundled model is this training's output.
    assert mine.read_bytes() == SAMPLE_MODEL.read_bytes()
    assert sample_model.to_json() == out.read_text()


def test_parameters_by_their_train_params_names(cli, tmp_path):
    out = tmp_path / "cli.primo.json"
    j = cli.json("train", SAMPLE, "-o", out, "--sources", 2, "--min-vaf", 0.5, "--start", 0.5)
    m = primo.train(str(SAMPLE), n_sources=2, min_vaf=0.5, start_secs=0.5)
    assert {k: v for k, v in m.report.items() if k != "model"} == {
        k: v for k, v in j.items() if k != "model"
    }
    assert m.to_json() == out.read_text()
    assert m.n_sources == 2


def test_one_clip_in_a_list_or_a_bvh(sample_model):
    assert primo.train([SAMPLE]).to_json() == sample_model.to_json()
    assert primo.train(primo.read_bvh(SAMPLE)).to_json() == sample_model.to_json()


def test_several_clips_are_refused_for_now():
    with pytest.raises(primo.PrimoError, match="only one clip is supported"):
        primo.train([SAMPLE, SAMPLE])
    with pytest.raises(primo.PrimoError, match="no clip"):
        primo.train([])


def test_unknown_and_mistyped_parameters_are_type_errors():
    with pytest.raises(TypeError, match="sources"):
        primo.train(SAMPLE, sources=3)
    with pytest.raises(TypeError, match="min_vaf"):
        primo.train(SAMPLE, min_vaf="high")
    with pytest.raises(TypeError, match="bogus"):
        primo.train(SAMPLE, period={"bogus": 1})


@pytest.mark.parametrize(
    "params, name",
    [
        ({"min_vaf": float("nan")}, "min_vaf"),
        ({"period_secs": float("nan")}, "period_secs"),
        ({"start_secs": float("nan")}, "start_secs"),
        ({"c_grid": [float("nan")]}, "c_grid"),
        ({"max_cycle_stretch": float("inf")}, "max_cycle_stretch"),
        ({"n_sources": 0}, "n_sources"),
        ({"feet": ("LeftFoot", "LeftFoot")}, "feet"),
        ({"period": {"min_strength": float("nan")}}, "period"),
    ],
)
def test_impossible_parameters_name_the_train_params_field(params, name):
    with pytest.raises(primo.PrimoError, match=name):
        primo.train(SAMPLE, **params)


def test_quality_gate_and_its_message(cli, tmp_path):
    with pytest.raises(primo.PrimoError) as e:
        primo.train(SAMPLE, min_vaf=0.9999)
    msg = str(e.value)
    assert "below the quality gate" in msg and "min_vaf" in msg
    p = cli.run("train", SAMPLE, "-o", tmp_path / "m.json", "--min-vaf", 0.9999, check=False)
    assert p.returncode == 2 and not (tmp_path / "m.json").exists()


def approx_equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(approx_equal(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(approx_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return a == pytest.approx(b, rel=1e-15, abs=1e-300)
    return a == b


def test_load_model_round_trip(tmp_path, sample_model):
    path = tmp_path / "m.primo.json"
    sample_model.save(path)
    m = primo.load_model(path)
    # A loaded model reports what its file holds, with the training report's key names and
    # values; the period search's figures are training's alone.
    assert m.report["model"] == str(path)
    for key, value in m.report.items():
        if key != "model":
            assert approx_equal(value, sample_model.report[key]), key
    assert "period_candidates" in sample_model.report and "period_candidates" not in m.report
    assert {"period_secs", "vaf_primitive", "feet", "speed_per_sec"} <= m.report.keys()
    # serde_json (without its float_roundtrip feature) may read a number 1 ulp off what it
    # wrote, so the text can differ in a last digit; every value agrees to 1e-15.
    a, b = json.loads(m.to_json()), json.loads(sample_model.to_json())
    assert approx_equal(a, b)
    assert primo.load_model(path).to_json() == m.to_json()  # reading is deterministic
    assert m.joints == primo.read_bvh(SAMPLE).joints
    assert m.period_secs == sample_model.report["period_secs"]
    assert m.format_version == 4
    assert primo.Model.from_json(path.read_text()).to_json() == m.to_json()


def test_a_character_sets_behaviours_load_by_name(cli, tmp_path):
    path = tmp_path / "set.primo.json"
    cli.json("train", "--behaviour", f"walk={SAMPLE_MODEL}", "--behaviour",
             f"stroll={SAMPLE_MODEL}", "-o", path)
    one = primo.load_model(SAMPLE_MODEL)
    assert primo.load_model(path).to_json() == one.to_json()  # the first gait
    assert primo.load_model(path, behaviour="stroll").to_json() == one.to_json()
    with pytest.raises(primo.PrimoError, match="`run` is not in the set; it holds walk, stroll"):
        primo.load_model(path, "run")
    with pytest.raises(primo.PrimoError, match="one model, not a character set"):
        primo.load_model(SAMPLE_MODEL, "walk")


def test_joint_angles_on_the_limit_cycle(sample_model):
    phases = np.linspace(0, 2 * np.pi, 9)
    a = sample_model.joint_angles(phases)
    assert a.shape == (9, len(sample_model.channels))
    assert np.all(np.isfinite(a))
    assert np.allclose(a[0], a[-1], atol=1e-12)
    assert not np.allclose(a[0], a[4])
    with pytest.raises(primo.PrimoError, match="phases_rad"):
        sample_model.joint_angles([float("nan")])


def test_bad_model_files(tmp_path):
    good = json.loads(SAMPLE_MODEL.read_text())
    cases = {
        "version.json": (dict(good, format_version=8), "unsupported format_version 8: this primo reads format_version 1"),
        "format.json": (dict(good, format="other"), "not a primo model"),
        "period.json": (dict(good, period_secs=-1.0), "period_secs"),
    }
    for name, (value, message) in cases.items():
        (tmp_path / name).write_text(json.dumps(value))
        with pytest.raises(primo.PrimoError, match=message) as e:
            primo.load_model(tmp_path / name)
        assert name in str(e.value)
    (tmp_path / "broken.json").write_text('{"format": "primo-model",')
    with pytest.raises(primo.PrimoError, match="line 1"):
        primo.load_model(tmp_path / "broken.json")
    with pytest.raises(FileNotFoundError):
        primo.load_model(tmp_path / "missing.json")
    with pytest.raises(primo.PrimoError, match="format_version"):
        primo.Model.from_json(json.dumps(dict(good, format_version="1")))


def test_shared_walk_equals_the_cli(cli, tmp_path, mocap):
    clip = mocap / "bandai2_walk_normal_001.bvh"
    if not clip.is_file():
        skip(f"{clip} is absent")
    j = cli.json("train", clip, "-o", tmp_path / "cli.json")
    m = primo.train(clip)
    assert {k: v for k, v in m.report.items() if k != "model"} == {
        k: v for k, v in j.items() if k != "model"
    }
    assert m.to_json() == (tmp_path / "cli.json").read_text()


def test_feet_by_name(sample_model):
    feet = sample_model.report["feet"]
    m = primo.train(SAMPLE, feet=list(feet))
    assert m.to_json() == sample_model.to_json()
    with pytest.raises(TypeError, match="feet"):
        primo.train(SAMPLE, feet="LeftFoot")
    with pytest.raises(primo.PrimoError, match="feet"):
        primo.train(SAMPLE, feet=("NoSuchFoot", feet[1]))


def test_a_sets_behaviours_play_in_sequence(cli, mocap, tmp_path):
    # A walk (its standing pose) and a hand raise of the same skeleton, played in place as
    # commands ask (primo play SET --commands does the same; tests/cli.rs checks the figures).
    raise_clip = mocap / "behaviours" / "bandai2_raise-up-left-hand_normal_001.bvh"
    if not raise_clip.is_file():
        skip(f"{raise_clip} is not there")
    walk = mocap / "styles" / "bandai2_walk_normal_001.bvh"
    path = tmp_path / "set.primo.json"
    cli.json("train", "--behaviour", f"walk={walk}", "--behaviour", f"raise={raise_clip}",
             "-o", path)
    clip, transitions = primo.play_sequence(
        path, [(0.0, "stand"), (0.5, "raise"), (1.0, "stand")], seconds=5.0, fps=30.0)
    assert len(clip) == 5 * 30 + 1
    assert [(t["from"], t["to"]) for t in transitions] == [("stand", "raise"), ("raise", "stand")]
    # The raise plays whole: standing begins after it, though asked for at 1.0 s.
    assert transitions[1]["began_secs"] > transitions[0]["began_secs"] + 1.0
    assert transitions[0]["chosen_secs"] > 0.5
    with pytest.raises(primo.PrimoError, match="`walk` is a gait"):
        primo.play_sequence(path, [(0.0, "walk")])
    with pytest.raises(primo.PrimoError, match="does not play in place; there are stand, raise"):
        primo.play_sequence(path, [(0.0, "bow")])
    with pytest.raises(primo.PrimoError, match="commands"):
        primo.play_sequence(path, [(1.0, "raise"), (0.5, "stand")])
    with pytest.raises(primo.PrimoError, match="one model, not a character set"):
        primo.play_sequence(SAMPLE_MODEL, [(0.0, "stand")])
    # The same raise over a walker's arms in a crowd (Crowd.play); the other walks on as it
    # would without it.
    walker = primo.load_model(path)
    crowd = primo.Crowd([walker], graph="all", n=2, k=0.5)
    crowd.add_overlay("raise", primo.load_model(path, "raise"))
    assert crowd.overlays == ["raise"]
    plain = crowd.copy()
    crowd.play(0, "raise")
    crowd.step(1 / 30, frames=30)
    plain.step(1 / 30, frames=30)
    assert crowd.playing(0) == "raise" and crowd.playing(1) is None
    a, b = crowd.poses(), plain.poses()
    assert np.array_equal(a[1], b[1])
    assert np.abs(a[0] - b[0]).max() > 0.1
    with pytest.raises(primo.PrimoError, match="no overlay `kick`; there are raise"):
        crowd.play(0, "kick")
    # A set's gestures and moves at once, as primo simulate SET gives them.
    other = primo.Crowd([walker], graph="all", n=2, k=0.5)
    assert other.add_overlays(path) == ["raise"] and other.overlays == ["raise"]
    with pytest.raises(primo.PrimoError, match="given twice"):
        other.add_overlays(path)
    # Commands go through the arbitration: flipping ten times a second starts nothing.
    flips = plain.copy()
    for k in range(30):
        flips.command(1, "raise" if k % 2 == 0 else "gait")
        flips.step(1 / 30, frames=3)
        assert flips.playing(1) is None
    w = flips.behaviour_weights(1)
    assert set(w) == {"gait", "raise"} and abs(sum(w.values()) - 1.0) < 1e-9
    assert flips.selected_behaviour(1) == "gait" and flips.behaviour_weights(0) is None
    flips.command(1, "raise")
    flips.step(1 / 30, frames=15)
    assert flips.playing(1) == "raise" and flips.selected_behaviour(1) == "raise"
    with pytest.raises(primo.PrimoError, match="no behaviour `kick`; there are gait, raise"):
        flips.command(0, "kick")
    # Held standing, a walker stops where it is; an events line does the same.
    flips.hold_standing(0, True)
    flips.apply("now stop 1")
    flips.step(1 / 30, frames=90)
    a = flips.root_positions()
    flips.step(1 / 30, frames=30)
    assert np.abs(flips.root_positions() - a).max() < 5.0
    flips.hold_standing(0, False)
    with pytest.raises(primo.PrimoError, match="a gait"):
        crowd.add_overlay("stroll", walker)


def test_arbitration_bounds_match_the_cli(cli):
    b = primo.arbitration_bounds()
    assert b == cli.json("arbitrate", "--alternate", "walk,wave")["bounds"]
    assert b["flicker_free_above_hz"] < 10.0
    with pytest.raises(primo.PrimoError, match="margin"):
        primo.arbitration_bounds(margin=1.5)
