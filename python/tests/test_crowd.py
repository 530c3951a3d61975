"""primo.Crowd against `primo simulate` (bit for bit, same seed), inputs, events, and arrays."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import primo
from conftest import SAMPLE, SAMPLE_MODEL, skip

FPS = 60.0


def read_phases_csv(path):
    lines = path.read_text().splitlines()
    return [[float(v) for v in line.split(",")] for line in lines[1:]]


def read_bvh_rows(path):
    rows = path.read_text().split("Frame Time:")[1].splitlines()[1:]
    return np.array([[float(v) for v in r.split()] for r in rows if r.strip()])


def record(crowd, frames):
    """What `primo simulate` records: a frame at t = 0, then one per step."""
    out = []
    rows = []
    for f in range(frames):
        if f > 0:
            crowd.step(1.0 / FPS)
        out.append([crowd.time_secs, *crowd.phases().tolist(), crowd.dispersion()])
        rows.append(crowd.bvh_row(0))
    return out, np.array(rows)


@pytest.mark.parametrize(
    "args, kwargs",
    [
        (["--characters", 5, "--graph", "ring", "--k", 0.5, "--seed", 3],
         dict(graph="ring", n=5, k=0.5, seed=3)),
        (["--characters", 4, "--graph", "all", "--k", 0.2, "--leader-alpha", 1.0, "--spacing", 80],
         dict(graph="all", n=3, k=0.2, leader_alpha=1.0, spacing=80.0)),
    ],
)
def test_simulate_equals_the_cli_bit_for_bit(cli, tmp_path, args, kwargs):
    out = tmp_path / "sim"
    events = tmp_path / "events.txt"
    events.write_text("0.5 perturb 1 90deg over 0\n1.0 k 0.8\n")
    j = cli.json("simulate", SAMPLE_MODEL, *args, "--seconds", 1.5, "--fps", FPS,
                 "--events", events, "--out", out)
    model = primo.load_model(SAMPLE_MODEL)
    crowd = primo.Crowd([model], events=events.read_text(), **kwargs)
    assert len(crowd) == j["characters"]
    frames = int(1.5 * FPS) + 1
    mine, rows = record(crowd, frames)
    theirs = read_phases_csv(out / "phases.csv")
    assert len(theirs) == frames
    assert mine == theirs  # every time, phase and dispersion, exactly
    assert crowd.dispersion() == j["final_dispersion"]
    assert mine[0][-1] == j["initial_dispersion"]
    # BVH rows as written (6 decimals).
    assert np.allclose(rows, read_bvh_rows(out / "character_000.bvh"), rtol=0, atol=5.1e-7)


def test_shared_model_equals_the_cli(cli, tmp_path, mocap):
    clip = mocap / "bandai2_walk_normal_001.bvh"
    if not clip.is_file():
        skip(f"{clip} is absent")
    model = primo.train(clip)
    model.save(tmp_path / "walk.primo.json")
    j = cli.json("simulate", tmp_path / "walk.primo.json", "--characters", 3, "--seconds", 1,
                 "--out", tmp_path / "sim")
    crowd = primo.Crowd(model, n=3)
    mine, _ = record(crowd, 61)
    assert mine == read_phases_csv(tmp_path / "sim" / "phases.csv")
    assert crowd.dispersion() == j["final_dispersion"]


def test_apply_equals_events_given_at_the_start(sample_model):
    a = primo.Crowd([sample_model], graph="chain", n=4, k=0.3,
                    events="0.5 perturb 2 1.2 over 0.25\n0.7 coupling off")
    b = primo.Crowd([sample_model], graph="chain", n=4, k=0.3)
    b.step(1 / 60, frames=15)
    b.apply("0.5 perturb 2 1.2 over 0.25\n0.7 coupling off")
    a.step(1 / 60, frames=15)
    a.step(1 / 60, frames=45)
    b.step(1 / 60, frames=45)
    assert np.array_equal(a.phases(), b.phases())
    assert np.array_equal(a.poses(), b.poses())
    # "now" is the crowd's current time.
    c = b.copy()
    b.apply("now perturb 0 90deg over 0")
    b.step(1 / 60)
    c.step(1 / 60)
    kicked = np.angle(np.exp(1j * (b.phases()[0] - c.phases()[0])))
    assert kicked == pytest.approx(np.pi / 2, abs=0.05)
    with pytest.raises(primo.PrimoError, match="before the current time"):
        b.apply("0.1 coupling on")
    with pytest.raises(primo.PrimoError, match="line 1"):
        b.apply("now explode")
    with pytest.raises(primo.PrimoError, match="out of range"):
        b.apply("now perturb 9 1.0")


def test_parallel_stepping_is_bit_identical(sample_model):
    seq = primo.Crowd([sample_model], graph="ring", n=5000, k=0.1, parallel=False)
    par = primo.Crowd([sample_model], graph="ring", n=5000, k=0.1, parallel=True)
    seq.step(1 / 60, frames=5)
    par.step(1 / 60, frames=5)
    assert np.array_equal(seq.poses(), par.poses())
    assert np.array_equal(seq.root_positions(), par.root_positions())
    assert np.array_equal(seq.phases(), par.phases())


def test_poses_out_fills_the_callers_array(sample_model):
    crowd = primo.Crowd(sample_model, graph="ring", n=6, k=0.5)
    assert crowd.channels == sample_model.channels
    assert len(crowd.channels) == crowd.poses().shape[1]
    out = np.empty((6, len(crowd.channels)))
    address = out.ctypes.data
    crowd.step(1 / 60, frames=10)
    got = crowd.poses(out=out)
    assert got is out and out.ctypes.data == address
    assert np.array_equal(out, crowd.poses())
    crowd.step(1 / 60)
    before = out.copy()
    crowd.poses(out)
    assert not np.array_equal(before, out)
    roots = np.zeros((6, 3))
    assert crowd.root_positions(out=roots) is roots
    assert np.all(roots[:, 1] > 0)  # pelvis above the floor
    with pytest.raises(primo.PrimoError, match="shape"):
        crowd.poses(out=np.empty((5, out.shape[1])))
    with pytest.raises(primo.PrimoError, match="C-contiguous"):
        crowd.poses(out=np.empty((out.shape[1], 6)).T)
    ro = np.empty_like(out)
    ro.flags.writeable = False
    with pytest.raises(primo.PrimoError, match="written"):
        crowd.poses(out=ro)
    # float32 (what an engine uploads) is filled too, each value rounded to nearest.
    narrow = np.full(out.shape, np.nan, dtype=np.float32)
    assert crowd.poses(out=narrow) is narrow
    assert np.array_equal(narrow, crowd.poses().astype(np.float32))
    assert crowd.root_positions(out=np.zeros((6, 3), np.float32))[0, 1] > 0
    with pytest.raises(primo.PrimoError, match="out: must be float64 or float32, got int64"):
        crowd.poses(out=np.zeros(out.shape, dtype=np.int64))
    with pytest.raises(primo.PrimoError, match="out: must be a numpy array, got list"):
        crowd.poses(out=[[0.0] * out.shape[1]] * 6)
    assert crowd.channels == crowd.character_channels(5)
    assert crowd.joints == sample_model.joints == crowd.character_joints(0)


def test_cadence_and_heading_inputs(sample_model):
    omega = sample_model.omega_rad_per_sec
    crowd = primo.Crowd(sample_model, graph="all", n=2, k=0.0, initial_phases_rad=[0.0, 0.0])
    crowd.set_cadence(1.2, index=1)
    crowd.set_heading([0.0, 1.0])
    crowd.step(1 / 60, frames=60)
    d = np.angle(np.exp(1j * (crowd.phases()[1] - crowd.phases()[0])))
    # RK4's phase error is below 1e-7 rad per 60 Hz step (ARCHITECTURE.md): 60 steps.
    assert d == pytest.approx(0.2 * omega * 1.0, abs=1e-5)
    h = crowd.headings()
    assert h[0] == pytest.approx(0.0, abs=1e-12)
    # On its way: the heading turns with inertia, critically damped (no overshoot), at most
    # pi/2 rad/s (primo_runtime::heading); within 1e-4 rad two seconds later.
    assert 0.9 < h[1] < 1.0
    crowd.step(1 / 60, frames=120)
    assert crowd.headings()[1] == pytest.approx(1.0, abs=1e-4)
    crowd.set_heading(None)
    with pytest.raises(primo.PrimoError, match="cadence"):
        crowd.set_cadence(float("nan"))
    # Outside the range the runtime plays: refused, not clamped without a word.
    with pytest.raises(primo.PrimoError, match=r"cadence: 10 is outside 0.75..1.25"):
        crowd.set_cadence(10.0)
    with pytest.raises(primo.PrimoError, match=r"cadence: 0.5 is outside"):
        crowd.set_cadence([1.0, 0.5])
    with pytest.raises(primo.PrimoError, match="heading_rad"):
        crowd.set_heading([0.0, float("nan")])
    with pytest.raises(primo.PrimoError, match="2 characters"):
        crowd.set_cadence([1.0, 1.0, 1.0])
    with pytest.raises(IndexError):
        crowd.set_cadence(1.0, index=2)


def test_world_positions_and_rows(sample_model):
    crowd = primo.Crowd(sample_model, n=3, k=0.5, leader_alpha=1.0)
    assert len(crowd) == 4 and crowd.is_leader(3) and not crowd.is_leader(0)
    w = crowd.world_positions(1)
    assert w.shape == (len(crowd.character_joints(1)), 3)
    assert np.allclose(w[0], crowd.root_positions()[1])
    with pytest.raises(IndexError, match="out of range"):
        crowd.bvh_row(4)
    with pytest.raises(IndexError):
        crowd.world_positions(10)


def test_bad_parameters(sample_model, tmp_path):
    with pytest.raises(primo.PrimoError, match="graph"):
        primo.Crowd(sample_model, graph="bogus", n=3)
    with pytest.raises(primo.PrimoError, match="n"):
        primo.Crowd(sample_model, graph="ring", n=0)
    with pytest.raises(primo.PrimoError, match="needs n"):
        primo.Crowd(sample_model, graph="ring")
    with pytest.raises(primo.PrimoError, match="k"):
        primo.Crowd(sample_model, n=3, k=float("nan"))
    with pytest.raises(primo.PrimoError, match="GB"):
        primo.Crowd(sample_model, n=10**9)
    with pytest.raises(primo.PrimoError, match="line 1"):
        primo.Crowd(sample_model, n=3, events="1.0 explode")
    with pytest.raises(primo.PrimoError, match="initial_phases_rad"):
        primo.Crowd(sample_model, n=3, initial_phases_rad=[0.0])
    with pytest.raises(primo.PrimoError, match="models"):
        primo.Crowd([], n=3)
    with pytest.raises(TypeError):
        primo.Crowd([1, 2], n=3)
    crowd = primo.Crowd(sample_model, n=3)
    with pytest.raises(primo.PrimoError, match="frame_time_secs"):
        crowd.step(float("nan"))
    edges = tmp_path / "edges.txt"
    edges.write_text("0 1\n1 2\n2 3\n")
    assert len(primo.Crowd(sample_model, graph=str(edges))) == 4


def test_models_by_path_and_mixed(sample_model, tmp_path):
    two = primo.train(SAMPLE, n_sources=2)
    crowd = primo.Crowd([sample_model, str(SAMPLE_MODEL), two], n=3)
    assert crowd.poses().shape == (3, len(sample_model.channels))


def test_no_crash_when_arrays_are_freed_while_a_crowd_lives(tmp_path):
    """Run in a child process: a crash there fails this test instead of killing pytest."""
    script = textwrap.dedent(
        f"""
        import gc, threading
        import numpy as np
        import primo
        model = primo.load_model({str(SAMPLE_MODEL)!r})
        crowd = primo.Crowd([model], graph="ring", n=3000, k=0.1)
        del model
        gc.collect()
        out = np.empty((len(crowd), len(crowd.channels)))
        for i in range(40):
            crowd.step(1 / 60)
            p = crowd.poses()
            crowd.poses(out=out)
            ph, roots, heads = crowd.phases(), crowd.root_positions(), crowd.headings()
            if i % 3 == 0:
                del out
                gc.collect()
                out = np.empty((len(crowd), len(crowd.channels)))
            del p, ph, roots, heads
            gc.collect()
        # Another thread reads while a long step runs without the GIL: an error, never a crash.
        errors = []
        t = threading.Thread(target=lambda: crowd.step(1 / 60, frames=120))
        t.start()
        while t.is_alive():
            try:
                crowd.poses()
            except RuntimeError as e:
                errors.append(e)
        t.join()
        assert np.all(np.isfinite(crowd.poses()))
        # Views of frozen objects outlive them.
        d = primo.decompose(np.random.default_rng(1).normal(size=(64, 4)), 0.01, sources=2)
        w = d.weights
        del d
        gc.collect()
        assert np.all(np.isfinite(w))
        del crowd
        gc.collect()
        print("ok", len(errors))
        """
    )
    p = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("ok")


def test_numpy_inputs_and_start_placement(sample_model):
    phases = np.array([0.0, 1.0, 2.0])
    positions = np.array([[0.0, 0.0], [300.0, 0.0], [0.0, 500.0]])
    crowd = primo.Crowd(sample_model, n=3, k=0.0, initial_phases_rad=phases,
                        positions=positions, headings_rad=np.array([0.0, 0.5, 1.0]),
                        omega_scale=np.ones(3))
    assert np.allclose(crowd.phases(), phases, atol=1e-12)
    roots = crowd.root_positions()
    assert np.allclose(roots[:, [0, 2]], positions, atol=30.0)  # the pelvis over its start
    assert np.allclose(crowd.headings(), [0.0, 0.5, 1.0])
    grid = primo.Crowd(sample_model, n=4, formation="grid", spacing=200.0)
    xz = grid.root_positions()[:, [0, 2]]
    assert len({round(v, 3) for v in xz[:, 1]}) == 2  # two rows
    with pytest.raises(primo.PrimoError, match="formation"):
        primo.Crowd(sample_model, n=4, formation="circle")


def record_all(crowd, frames):
    """`record`, with every character's BVH rows."""
    out = []
    rows = [[] for _ in range(len(crowd))]
    for f in range(frames):
        if f > 0:
            crowd.step(1.0 / FPS)
        out.append([crowd.time_secs, *crowd.phases().tolist(), crowd.dispersion()])
        for i in range(len(crowd)):
            rows[i].append(crowd.bvh_row(i))
    return out, [np.array(r) for r in rows]


@pytest.mark.parametrize(
    "args, kwargs",
    [
        (["--scenario", "crossing", "--characters", 8],
         dict(scenario="crossing", n=8)),
        (["--scenario", "follow-path", "--characters", 4, "--k", 0.5, "--radius", 40, "--seed", 5],
         dict(scenario="follow-path", n=4, k=0.5, radius=40.0, seed=5)),
    ],
)
def test_navigation_scenarios_equal_the_cli_bit_for_bit(cli, tmp_path, args, kwargs):
    out = tmp_path / "sim"
    seconds = 2.0
    j = cli.json("simulate", SAMPLE_MODEL, *args, "--seconds", seconds, "--fps", FPS,
                 "--out", out)
    crowd = primo.Crowd(primo.load_model(SAMPLE_MODEL), **kwargs)
    assert len(crowd) == j["characters"]
    frames = int(seconds * FPS) + 1
    mine, rows = record_all(crowd, frames)
    assert mine == read_phases_csv(out / "phases.csv")
    assert crowd.dispersion() == j["final_dispersion"]
    # Where everyone walked (the root translation and heading are in the rows).
    for i, r in enumerate(rows):
        theirs = read_bvh_rows(out / f"character_{i:03}.bvh")
        assert np.allclose(r, theirs, rtol=0, atol=5.1e-7), f"character {i}"
    assert crowd.navigation() == {k: j[k] for k in ("radius", "goals", "goals_reached",
                                                    "min_distance")}
    assert j["min_distance"] is not None  # the characters came near each other
    # Asking changes nothing.
    assert crowd.navigation() == crowd.navigation()
    assert primo.Crowd(primo.load_model(SAMPLE_MODEL), n=3).navigation() is None


TOLERANCE_CM = 50.0  # NavParams::goal_tolerance by default, 0.5 m


def test_waypoints_send_a_character_to_a_goal(sample_model):
    crowd = primo.Crowd(sample_model, scenario="circle", n=2)
    assert np.all(np.isnan(crowd.arrival_secs()))
    start = crowd.root_positions()[0, [0, 2]]
    goal = start + 150.0 * np.array([np.sin(crowd.headings()[0]), np.cos(crowd.headings()[0])])
    crowd.set_waypoints(0, [tuple(goal)])
    for _ in range(600):
        crowd.step(1 / 60)
        if not np.isnan(crowd.arrival_secs()[0]):
            break
    arrived = crowd.arrival_secs()
    assert 0.5 < arrived[0] < 10.0
    # Seen by the navigation at the start of the step just taken.
    assert arrived[0] == pytest.approx(crowd.time_secs - 1 / 60, abs=1e-9)
    assert np.isnan(arrived[1])  # still on its way across the 16 m circle
    # Within the goal tolerance then, and one frame's walk (< 3 cm) on.
    assert np.linalg.norm(crowd.root_positions()[0, [0, 2]] - goal) <= TOLERANCE_CM + 3.0
    # It stands there (it arrives once it has come to rest): over two more seconds its
    # pelvis moves no more than the standing sway.
    here = crowd.root_positions()[0, [0, 2]].copy()
    for _ in range(120):
        crowd.step(1 / 60)
    assert np.linalg.norm(crowd.root_positions()[0, [0, 2]] - here) <= 4.0
    # A new goal starts it again from standing, and it stands there.
    crowd.set_waypoints(0, [tuple(start)])
    assert np.isnan(crowd.arrival_secs()[0])
    for _ in range(1200):
        crowd.step(1 / 60)
        if not np.isnan(crowd.arrival_secs()[0]):
            break
    assert not np.isnan(crowd.arrival_secs()[0])
    assert np.linalg.norm(crowd.root_positions()[0, [0, 2]] - start) <= TOLERANCE_CM + 3.0
    with pytest.raises(primo.PrimoError, match="waypoint 0"):
        crowd.set_waypoints(1, [(float("nan"), 0.0)])
    with pytest.raises(IndexError):
        crowd.set_waypoints(5, [(0.0, 0.0)])


def test_bad_navigation_set_ups(sample_model):
    with pytest.raises(primo.PrimoError, match="scenario.*circle, crossing, follow-path"):
        primo.Crowd(sample_model, scenario="movie1")
    for kwargs, name in [
        (dict(graph="ring"), "graph"),
        (dict(leader_alpha=1.0), "leader_alpha"),
        (dict(spacing=50.0), "spacing"),
        (dict(positions=[(0.0, 0.0)] * 24), "positions"),
        (dict(heading_rad=0.0), "heading_rad"),
    ]:
        with pytest.raises(primo.PrimoError, match=f"invalid {name}: .*sets it itself"):
            primo.Crowd(sample_model, scenario="circle", **kwargs)
    with pytest.raises(primo.PrimoError, match="radius"):
        primo.Crowd(sample_model, scenario="circle", radius=float("nan"))
    with pytest.raises(primo.PrimoError, match="radius.*needs navigation"):
        primo.Crowd(sample_model, n=3, radius=30.0)
    with pytest.raises(primo.PrimoError, match="at least 2"):
        primo.Crowd(sample_model, scenario="circle", n=1)
    with pytest.raises(primo.PrimoError, match="GB"):
        primo.Crowd(sample_model, scenario="crossing", n=10**9)
    with pytest.raises(primo.PrimoError, match="k"):
        primo.Crowd(sample_model, scenario="circle", k=float("nan"))
    crowd = primo.Crowd(sample_model, scenario="circle", n=4)
    with pytest.raises(primo.PrimoError, match="navigation sets"):
        crowd.set_cadence(1.1)
    with pytest.raises(primo.PrimoError, match="navigation sets"):
        crowd.set_heading(0.3, index=1)
    plain = primo.Crowd(sample_model, n=3)
    with pytest.raises(primo.PrimoError, match="does not navigate"):
        plain.set_waypoints(0, [(0.0, 0.0)])
    with pytest.raises(primo.PrimoError, match="does not navigate"):
        plain.arrival_secs()


def test_the_greeting_scenario_is_the_clis(sample_model):
    # Its gestures play between the steps (primo simulate SET --scenario greeting).
    with pytest.raises(primo.PrimoError, match="primo simulate SET --scenario greeting"):
        primo.Crowd(sample_model, scenario="greeting", n=4)


def test_a_walk_turns_into_a_run_as_the_cli_does(cli, mocap, tmp_path):
    # One gait trained on a walk and a run (styles `walk`, `run`); an events line or
    # morph_style switches between them over a second, as `primo simulate --events` does.
    styles = mocap / "styles"
    if not styles.is_dir():
        skip(f"{styles} is absent")
    path = tmp_path / "gaits.primo.json"
    cli.json("train", styles / "bandai2_walk_normal_001.bvh",
             styles / "bandai2_run_normal_001.bvh", "-o", path)
    events = tmp_path / "events.txt"
    events.write_text("at 1.0 all run\n")
    out = tmp_path / "sim"
    cli.json("simulate", path, "--characters", 1, "--k", 1, "--seconds", 3, "--fps", FPS,
             "--events", events, "--out", out)
    model = primo.load_model(path)
    crowd = primo.Crowd([model], graph="all", n=1, k=1.0)
    assert crowd.style_names() == ["walk", "run"]
    assert crowd.style_weights(0) == {"walk": 1.0}
    crowd.apply(events.read_text())
    mine, rows = record(crowd, int(3 * FPS) + 1)
    assert mine == read_phases_csv(out / "phases.csv")
    assert np.allclose(rows, read_bvh_rows(out / "character_000.bvh"), rtol=0, atol=5.1e-7)
    assert crowd.style_weights(0) == {"run": 1.0}
    # Given at construction, the same line does the same.
    built = primo.Crowd([model], graph="all", n=1, k=1.0, events=events.read_text())
    mine2, _ = record(built, int(3 * FPS) + 1)
    assert mine2 == mine
    with pytest.raises(primo.PrimoError, match="line 2: play, command, stop and go lines"):
        primo.Crowd([model], graph="all", n=1, events="1.0 k 0.5\n2.0 stop 0\n")
    # The same switch back by a call, halfway after half a second.
    crowd.morph_style("walk", over_secs=1.0)
    crowd.step(1 / FPS, frames=30)
    w = crowd.style_weights(0)
    assert 0.3 < w["walk"] < 0.7 and abs(w["walk"] + w["run"] - 1.0) < 1e-12, w
    with pytest.raises(primo.PrimoError, match="no style `jog`"):
        crowd.morph_style("jog")
    with pytest.raises(primo.PrimoError, match="duration_secs"):
        crowd.morph_style("run", over_secs=-1.0)


def test_local_transforms_are_the_bind_skeletons_forward_kinematics():
    model = primo.load_model(str(SAMPLE_MODEL))
    crowd = primo.Crowd([model], graph="ring", n=3, k=0.5, seed=1)
    for _ in range(30):
        crowd.step(1 / 60)
    joints = len(crowd.character_joints(0))
    locals_ = crowd.local_transforms(units="metres")
    assert locals_.dtype == np.float32 and locals_.shape == (3 * joints, 7)
    assert crowd.joint_start(1) == joints
    q = locals_[:, 3:]
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
    # The root joint (0) of character 0 carries its pelvis position (metres).
    assert np.allclose(locals_[0, :3], crowd.root_positions()[0] * 0.01, atol=1e-5)
    out = np.zeros((3 * joints, 7), np.float32)
    assert crowd.local_transforms(out=out) is not None
    assert np.allclose(out[:, 3:], q, atol=1e-6)
    with pytest.raises(primo.PrimoError, match="out"):
        crowd.local_transforms(out=np.zeros((3, 7), np.float32))
    with pytest.raises(primo.PrimoError, match="units"):
        crowd.local_transforms(units="feet")


def test_reported_root_motion_and_teleports():
    model = primo.load_model(str(SAMPLE_MODEL))
    crowd = primo.Crowd([model], graph="ring", n=3, k=0.5, seed=1)
    crowd.set_root_motion("reported")
    start = crowd.root_positions()[1].copy()
    walked = np.zeros(2)
    heading = crowd.headings()[1]
    for _ in range(120):
        crowd.step(1 / 60)
        dx, _, dz, turn = crowd.root_motion()[1]
        s, c = np.sin(heading), np.cos(heading)
        walked += [c * dx + s * dz, -s * dx + c * dz]
        heading += turn
    assert np.linalg.norm(walked) > 30.0
    end = crowd.root_positions()[1]
    assert np.linalg.norm(start[[0, 2]] + walked - end[[0, 2]]) < 5.0
    crowd.teleport(1, 1000.0, 0.0, heading_rad=1.0)
    crowd.step(1 / 60)
    assert np.abs(crowd.root_motion()[1, [0, 2]]).max() < 10.0
    assert abs(crowd.root_positions()[1][0] - 1000.0) < 20.0
    with pytest.raises(primo.PrimoError, match="mode"):
        crowd.set_root_motion("teleported")


def test_characters_join_and_leave_with_stable_handles():
    model = primo.load_model(str(SAMPLE_MODEL))
    crowd = primo.Crowd([model], graph="chain", n=3, k=0.5, seed=1)
    first, second, third = crowd.ids()
    for _ in range(30):
        crowd.step(1 / 60)
    new = crowd.add_character(600.0, 0.0, heading_rad=0.5, phase_rad=1.0)
    assert new not in (first, second, third)
    assert len(crowd) == 4 and crowd.index_of(new) == 3
    assert abs(crowd.headings()[3] - 0.5) < 1e-9
    root = crowd.root_positions()[3]
    assert abs(root[0] - 600.0) < 20.0 and abs(root[2]) < 20.0
    crowd.remove_character(first)
    assert crowd.index_of(first) is None
    assert crowd.index_of(second) == 0 and crowd.index_of(new) == 2
    for _ in range(30):
        crowd.step(1 / 60)
    assert crowd.local_transforms().shape[0] == crowd.joint_start(3)
    with pytest.raises(primo.PrimoError, match="model"):
        crowd.add_character(0.0, 0.0, model=1)
    with pytest.raises(primo.PrimoError, match="position"):
        crowd.add_character(float("nan"), 0.0)
    with pytest.raises(primo.PrimoError, match="character"):
        crowd.remove_character(first)
    assert len(crowd) == 3
    crowd.remove_character(second)
    crowd.remove_character(crowd.ids()[1])
    with pytest.raises(primo.PrimoError, match="last member"):
        crowd.remove_character(crowd.ids()[0])


def test_navigation_takes_in_a_character_that_joins():
    model = primo.load_model(str(SAMPLE_MODEL))
    crowd = primo.Crowd([model], scenario="crossing", n=4, seed=1)
    n = len(crowd)
    new = crowd.add_character(5000.0, 5000.0)
    assert len(crowd) == n + 1
    i = crowd.index_of(new)
    crowd.set_waypoints(i, [(5000.0, 5400.0)])
    for _ in range(60 * 10):
        crowd.step(1 / 60)
    root = crowd.root_positions()[i]
    assert np.hypot(root[0] - 5000.0, root[2] - 5400.0) < 60.0, root
