"""Each documented install runs what its page documents (README "Install", docs/scale.md).

A fresh venv per install would cost minutes; instead each test runs the commands in a subprocess in
which the packages *outside* that install cannot be imported (a stub package of the same name that
raises ``ModuleNotFoundError`` on import sits first on ``PYTHONPATH``), so a command that reaches for
a package its install does not have fails here as it would on the user's machine.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("torch")

OPTIONAL = ("torch", "torch_geometric", "tensorboard", "tqdm", "ray", "numba")
INSTALLS: dict[str, set[str]] = {
    # the packages each documented install brings, of the optional ones
    "core": set(),
    "learn": {"torch", "tensorboard", "tqdm", "numba"},
    "ray": {"torch", "ray"},
}


def _stubs(where: Path, install: str) -> Path:
    folder = where / f"without-{install}"
    for name in OPTIONAL:
        if name in INSTALLS[install]:
            continue
        pkg = folder / name
        pkg.mkdir(parents=True, exist_ok=True)
        (pkg / "__init__.py").write_text(
            f"raise ModuleNotFoundError(\"No module named '{name}' (blocked by tests/test_installs.py)\", "
            f"name={name!r})\n"
        )
    return folder


def _run(install: str, where: Path, *args: str, code: str | None = None) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(_stubs(where, install))}
    cmd = [sys.executable, "-c", code] if code is not None else [sys.executable, "-m", "drystone", *args]
    return subprocess.run(cmd, cwd=where, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Path:
    where = tmp_path_factory.mktemp("installs")
    shutil.copytree(ROOT / "examples", where / "examples")
    return where


def test_the_stub_really_blocks(fresh: Path) -> None:
    run = _run("core", fresh, code="import torch")
    assert run.returncode != 0 and "blocked by tests/test_installs.py" in run.stderr


def test_the_core_install_checks_renders_plans_and_makes_environments(fresh: Path) -> None:
    for args in (
        ("check", "examples/arch-links-gap3.json"),
        ("render", "examples/episodes/arch-gap3.json", "-o", "core/arch.html"),
        ("render", "examples/cantilever-released.json", "-o", "core/cantilever.png"),
        ("plan", "--gap", "2", "--setup", "quick", "-o", "core/plan.json", "--gif", "core/plan.gif"),
    ):
        run = _run("core", fresh, *args)
        assert run.returncode == 0, f"{args}: {run.stderr}"
    assert (fresh / "core" / "plan.gif").is_file()
    run = _run("core", fresh, code="import gymnasium as gym, drystone\n"
                                   "env = gym.make('drystone/Quick-v0'); env.reset(seed=0); print('ok')")
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr
    run = _run("core", fresh, code="import drystone.envs as e; e.parallel_env('exp5.2').reset(seed=0); print('ok')")
    assert run.returncode == 0, run.stderr


def test_the_core_install_says_which_extra_a_learner_needs(fresh: Path) -> None:
    run = _run("core", fresh, "train", "--preset", "quick-sac", "--out", "core/run")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "torch is not installed" in lines[0] and "pip install 'drystone[learn]'" in lines[0]


@pytest.fixture(scope="module")
def cnn_run(fresh: Path) -> Path:
    """A few episodes of quick-sac trained with the `learn` install (no torch_geometric, no Ray)."""
    run = _run("learn", fresh, "train", "--preset", "quick-sac", "--set", "episodes=10", "--set", "eval_every=0",
               "--no-progress", "--out", "learn/run")
    assert run.returncode == 0, run.stderr
    assert "TensorBoard is not installed" not in run.stderr
    return fresh / "learn" / "run"


def test_the_learn_install_trains_and_evaluates_a_cnn_learner(fresh: Path, cnn_run: Path) -> None:
    assert (cnn_run / "checkpoint.pt").is_file()
    assert list((cnn_run / "tb").glob("events.*")), "the learn install writes TensorBoard event files"
    run = _run("learn", fresh, "eval", str(cnn_run), "--episodes", "1")
    assert run.returncode == 0, run.stderr


def test_the_learn_install_names_the_graph_extra(fresh: Path) -> None:
    run = _run("learn", fresh, "train", "--preset", "quick-sac", "--set", "encoder=graph", "--set", "episodes=2",
               "--no-progress", "--out", "learn/graph")
    assert run.returncode == 2
    assert "torch_geometric is not installed" in run.stderr and "pip install 'drystone[graph]'" in run.stderr


def test_the_ray_install_evaluates_and_trains_a_cnn_learner(fresh: Path, cnn_run: Path) -> None:
    # docs/scale.md: `pip install -e '.[ray]'` alone (no torch_geometric, TensorBoard, tqdm or numba: the
    # optimiser's torch path)
    run = _run("ray", fresh, "eval", str(cnn_run), "--episodes", "1")
    assert run.returncode == 0, run.stderr
    run = _run("ray", fresh, "train", "--preset", "quick-sac", "--set", "episodes=3", "--set", "eval_every=0",
               "--out", "ray/run")
    assert run.returncode == 0, run.stderr
    assert "TensorBoard is not installed" in run.stderr  # said, not silent


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is not installed (make test-ray runs this)")
def test_the_ray_install_evaluates_on_ray(fresh: Path, cnn_run: Path) -> None:
    run = _run("ray", fresh, "eval", str(cnn_run), "--episodes", "1", "--gaps", "1", "--ray",
               "--ray-temp", "/tmp/ray-inst")
    assert run.returncode == 0, run.stderr
