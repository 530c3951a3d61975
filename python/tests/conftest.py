"""Shared fixtures: the repository's sample clip, the `primo` binary (built if missing) and the
shared mocap folder (tests that need it skip with a visible reason when it is absent; under CI,
`$CI` set as `.ci/run` does, a missing input fails instead, as in the Rust tests)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

# Test the installed package: `python -m pytest` run inside python/ puts the source folder
# (python/primo, without the compiled extension) first on sys.path.
_SOURCE = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _SOURCE]
sys.modules.pop("primo", None)

import primo  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "data" / "sample_walk.bvh"
SAMPLE_MODEL = REPO / "data" / "sample_walk.primo.json"


def under_ci() -> bool:
    """`$CI` set to anything but empty, `0` or `false` (primo_test_support::under_ci)."""
    return os.environ.get("CI", "") not in ("", "0", "false")


def skip(reason: str) -> None:
    """Skip with the reason; under CI, fail instead (CI has every input)."""
    if under_ci():
        pytest.fail(f"would skip under CI: {reason}")
    pytest.skip(reason)


def _target_dir() -> Path:
    target = os.environ.get("CARGO_TARGET_DIR")
    return Path(target) if target else REPO / "target"


@pytest.fixture(scope="session")
def primo_bin() -> Path:
    """The CLI from `target/release` (or `$CARGO_TARGET_DIR/release`), built when missing."""
    exe = _target_dir() / "release" / "primo"
    if not exe.is_file():
        subprocess.run(
            ["cargo", "build", "--release", "-p", "primo-cli"], cwd=REPO, check=True
        )
    assert exe.is_file(), f"{exe} was not built"
    return exe


class Cli:
    """Runs the `primo` binary."""

    def __init__(self, exe: Path):
        self.exe = exe

    def run(self, *args, check=True) -> subprocess.CompletedProcess:
        p = subprocess.run(
            [str(self.exe), *map(str, args)],
            capture_output=True,
            text=True,
            cwd=REPO,
        )
        if check and p.returncode != 0:
            raise AssertionError(f"primo {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    def json(self, *args) -> dict:
        return json.loads(self.run(*args, "--json").stdout)


@pytest.fixture(scope="session")
def cli(primo_bin) -> Cli:
    return Cli(primo_bin)


@pytest.fixture(scope="session")
def mocap() -> Path:
    """`$PRIMO_MOCAP_DIR` or `../shared/mocap` beside the checkout."""
    d = Path(os.environ.get("PRIMO_MOCAP_DIR", REPO.parent / "shared" / "mocap"))
    if not d.is_dir():
        skip(f"shared mocap folder {d} is absent (set PRIMO_MOCAP_DIR)")
    return d


@pytest.fixture(scope="session")
def sample_model() -> "primo.Model":
    """The bundled sample model, trained here (the same bytes as data/sample_walk.primo.json)."""
    return primo.train(SAMPLE)
