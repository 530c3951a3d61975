"""primo.stability / primo.sync_rate: the CLI's --json objects, exactly."""

import numpy as np
import pytest

import primo


def cli_args(**kw):
    args = []
    for k, v in kw.items():
        args += [f"--{k.replace('_', '-')}", v]
    return args


@pytest.mark.parametrize(
    "graph, n, k, extra",
    [
        ("chain", 3, 1.0, {}),
        ("ring", 6, 0.5, {}),
        ("star", 5, None, {}),
        ("all", 4, 0.01, {"leader_alpha": 1.0}),
        ("all", 4, 0.4, {"leader_alpha": 0.5, "mu": 2.0}),
        ("chain", 2500, 0.5, {}),
    ],
)
def test_stability_equals_cli(cli, graph, n, k, extra):
    py = primo.stability(graph, n, k, **extra)
    args = ["stability", "--graph", graph, "--n", n] + cli_args(**extra)
    if k is not None:
        args += ["--k", k]
    assert py == cli.json(*args)


def test_stability_edge_list_and_targets(cli, tmp_path):
    edges = tmp_path / "g.txt"
    edges.write_text("directed\n0 1 2.0\n1 2\n2 0\n2 3 0.5\n")
    assert primo.stability(str(edges), k=1.0) == cli.json(
        "stability", "--graph", edges, "--k", 1.0
    )
    py = primo.stability("ring", 5, 0.5, leader_alpha=2.0, leader_targets=[0, 2])
    assert py == cli.json("stability", "--graph", "ring", "--n", 5, "--k", 0.5,
                          "--leader-alpha", 2.0, "--leader-targets", "0,2")
    assert py["group_condition_applies"] is False


@pytest.mark.parametrize(
    "graph, n, k, extra",
    [
        ("ring", 6, 1.0, {"trials": 10, "seconds": 5.0}),
        ("all", 4, 0.5, {"leader_alpha": 1.0, "trials": 8, "seconds": 4.0, "seed": 7}),
        ("chain", 5, 2.0, {"trials": 6, "seconds": 3.0, "average": "log-r", "step_secs": 0.01}),
    ],
)
def test_sync_rate_equals_cli(cli, graph, n, k, extra):
    py = primo.sync_rate(graph, n, k, **extra)
    assert py == cli.json("sync-rate", "--graph", graph, "--n", n, "--k", k, *cli_args(**extra))
    assert py["rate_per_sec"] > 0


def test_sync_rate_curves(tmp_path, cli):
    d = primo.sync_rate("ring", 5, 1.0, trials=4, seconds=3.0, curves=True)
    assert d["times_secs"].shape == d["log_mean_dispersion"].shape
    assert d["times_secs"][0] == 0.0
    assert d["log_mean_dispersion"][0] == d["initial_log_dispersion"]
    csv = tmp_path / "c.csv"
    cli.run("sync-rate", "--graph", "ring", "--n", 5, "--k", 1.0, "--trials", 4,
            "--seconds", 3.0, "--csv", csv)
    table = np.genfromtxt(csv, delimiter=",", names=True)
    assert np.array_equal(table["mean_log_dispersion"], d["mean_log_dispersion"])


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: primo.stability("ring", 1, 1.0), "n"),
        (lambda: primo.stability("ring", None, 1.0), "needs n"),
        (lambda: primo.stability("nope", 4, 1.0), "unknown graph"),
        (lambda: primo.stability("all", 4, float("nan")), "k"),
        (lambda: primo.stability("all", 4, 1.0, mu=0.0), "mu"),
        (lambda: primo.stability("all", 4, 1.0, leader_alpha=float("nan")), "leader_alpha"),
        (lambda: primo.stability("all", 4, 1.0, leader_targets=[0]), "leader_alpha"),
        (lambda: primo.stability("all", 4, 1.0, leader_alpha=1.0, leader_targets=[9]), "out of range"),
        (lambda: primo.stability("all", 4, leader_alpha=1.0), "needs k"),
        (lambda: primo.sync_rate("ring", 5), "k"),
        (lambda: primo.sync_rate("ring", 5, float("inf")), "k"),
        (lambda: primo.sync_rate("ring", 5, 1.0, trials=0), "trials"),
        (lambda: primo.sync_rate("ring", 5, 1.0, seconds=float("nan")), "seconds"),
        (lambda: primo.sync_rate("ring", 5, 1.0, average="geo"), "average"),
        (lambda: primo.sync_rate("ring", 5, 1.0, omega_rad_per_sec=float("nan")), "omega"),
        (lambda: primo.sync_rate("ring", 5, 1.0, trials=10**9), "trials"),
    ],
)
def test_bad_parameters_raise_primo_error(call, name):
    with pytest.raises(primo.PrimoError, match=name):
        call()


def test_malformed_edge_list(tmp_path):
    edges = tmp_path / "bad.txt"
    edges.write_text("0 1\n1 x\n")
    with pytest.raises(primo.PrimoError, match="bad.txt: line 2"):
        primo.stability(str(edges), k=1.0)
