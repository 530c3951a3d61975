"""primo.decompose against `primo decompose --json` (bit for bit on the same curves)."""

import gc

import numpy as np
import pytest

import primo
from conftest import SAMPLE, skip


def per_joint_vaf(curves, recon, channels):
    out = {}
    for c, name in enumerate(channels):
        joint = name.rsplit(".", 1)[0]
        col = curves[:, c]
        res = np.sum((col - recon[:, c]) ** 2)
        var = np.sum((col - col.mean()) ** 2)
        r, v = out.get(joint, (0.0, 0.0))
        out[joint] = (r + res, v + var)
    return {j: (1 - r / v if v > 0 else 1.0) for j, (r, v) in out.items()}


def check_against_cli(cli, clip, mode, sources=3):
    b = primo.read_bvh(clip)
    p = b.prepared_curves(mode)
    d = primo.decompose(p["curves"], p["frame_time_secs"], sources=sources, mode=mode)
    j = cli.json("decompose", clip, "--mode", mode, "--sources", sources)
    assert d.vaf == j["vaf"]
    assert d.iterations == j["iterations"]
    assert d.converged == j["converged"]
    assert d.stop_reason == j["stop_reason"]
    assert d.last_relative_change == j["last_relative_change"]
    assert p["curves"].shape == (j["frames_used"], j["channels_used"])
    assert p["span_start_secs"] == j["span_start_secs"]
    assert p["span_end_secs"] == j["span_end_secs"]
    assert p["period_secs"] == j["period_secs"]
    assert p["cycles"] == j["cycles"]
    assert p["span_score"] == j["span_score"]
    joint = per_joint_vaf(p["curves"], d.reconstruct(), p["channels"])
    assert joint.keys() == j["per_joint_vaf"].keys()
    for k, v in joint.items():
        assert v == pytest.approx(j["per_joint_vaf"][k], abs=1e-12)
    return p, d


def test_periodic_equals_cli(cli):
    p, d = check_against_cli(cli, SAMPLE, "periodic")
    assert d.vaf > 0.95
    assert d.mode == "periodic"


def test_linear_equals_cli(cli):
    check_against_cli(cli, SAMPLE, "linear", sources=2)


def test_shared_walk_equals_cli(cli, mocap):
    clip = mocap / "cmu_02_02_walk_daz.bvh"
    if not clip.is_file():
        skip(f"{clip} is absent")
    check_against_cli(cli, clip, "periodic")


def test_arrays_are_views_with_the_model_shapes():
    p = primo.read_bvh(SAMPLE).prepared_curves()
    x = p["curves"]
    d = primo.decompose(x, p["frame_time_secs"], sources=3)
    frames, channels = x.shape
    assert d.sources.shape == (frames, 3)
    assert d.weights.shape == (channels, 3)
    assert d.delays_secs.shape == (channels, 3)
    assert d.means.shape == (channels,)
    for a in (d.sources, d.weights, d.delays_secs, d.means):
        assert not a.flags.writeable and a.base is not None
    assert d.weights.base is d.delays_secs.base  # both views of the same fit
    # The reconstruction explains what the fit says it explains.
    r = d.reconstruct()
    vaf = 1 - np.sum((x - r) ** 2) / np.sum((x - x.mean(axis=0)) ** 2)
    assert vaf == pytest.approx(d.vaf, abs=1e-9)
    assert np.allclose(d.means, x.mean(axis=0), atol=1e-9)
    # The sources have unit variance and are what sources_at interpolates.
    assert np.allclose(d.sources.std(axis=0), 1.0, atol=1e-6)
    s = d.sources_at(np.arange(frames) * p["frame_time_secs"])
    assert np.allclose(s, d.sources, atol=1e-9)
    # Views outlive the Decomposition.
    w = d.weights
    copy = np.array(w)
    del d
    gc.collect()
    assert np.array_equal(w, copy)


def test_plain_numpy_input_and_seeded_restarts():
    t = np.arange(200) * 0.01
    x = np.stack(
        [np.sin(2 * np.pi * (t - 0.05 * c)) + 0.3 * np.cos(4 * np.pi * t) * c for c in range(5)],
        axis=1,
    )
    d1 = primo.decompose(x.tolist(), 0.01, sources=2, restarts=2, seed=7)
    d2 = primo.decompose(np.asfortranarray(x), 0.01, sources=2, restarts=2, seed=7)
    assert d1.vaf == d2.vaf
    assert np.array_equal(d1.weights, d2.weights)
    assert d1.vaf > 0.99


def test_bad_input_raises_primo_error():
    x = np.random.default_rng(1).normal(size=(50, 4))
    with pytest.raises(primo.PrimoError, match="sources"):
        primo.decompose(x, 0.01, sources=0)
    with pytest.raises(primo.PrimoError, match="sources"):
        primo.decompose(x, 0.01, sources=5)
    with pytest.raises(primo.PrimoError, match="mode"):
        primo.decompose(x, 0.01, mode="circular")
    with pytest.raises(primo.PrimoError, match="2-D"):
        primo.decompose(x[:, 0], 0.01)
    y = x.copy()
    y[7, 2] = np.nan
    with pytest.raises(primo.PrimoError, match="non-finite value NaN in channel 2, frame 7"):
        primo.decompose(y, 0.01)
    with pytest.raises(primo.PrimoError, match="frame_time_secs"):
        primo.decompose(x, float("nan"))
    with pytest.raises(primo.PrimoError, match="8 frames"):
        primo.decompose(x[:5], 0.01, sources=1)
    with pytest.raises(primo.PrimoError, match="mode"):
        primo.read_bvh(SAMPLE).prepared_curves("circular")
    with pytest.raises(primo.PrimoError, match="period_secs"):
        primo.read_bvh(SAMPLE).prepared_curves(period_secs=float("nan"))


def test_transposed_curves_are_named():
    p = primo.read_bvh(SAMPLE).prepared_curves()
    with pytest.warns(UserWarning, match=r"look transposed.*curves\.T"):
        primo.decompose(p["curves"].T, p["frame_time_secs"], sources=3)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        primo.decompose(p["curves"], p["frame_time_secs"], sources=3)
        # Fewer frames than channels is no sign of a transposed array by itself.
        short = p["curves"][:30]
        assert short.shape[0] < short.shape[1]
        primo.decompose(short, p["frame_time_secs"], sources=1, mode="linear")
