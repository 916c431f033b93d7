"""Run labels on the learning figures: short, and distinct for every row of the experiment grids."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from drystone.train.report import figure_label

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, FIGURES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _grid_labels(module) -> list[str]:
    return sorted({f"{p}+{t}" if t else p for p, _, _, t in module.GRID})


def test_figure_labels_keep_the_experiment_and_shorten_the_rest():
    assert figure_label("exp5.3-sac-cpu+demos-both-bc20-half") == "5.3 sac+both-bc20-half"
    assert figure_label("exp5.1-exit") == "5.1 exit"
    assert figure_label("quick-exit") == "quick-exit"


def test_every_row_of_the_exit_grid_gets_its_own_bar():
    module = _script("run_exit")
    labels = _grid_labels(module)
    assert {"exp5.1-exit", "exp5.2-exit", "exp5.3-exit"} <= set(labels)
    assert len({figure_label(lb) for lb in labels}) == len(labels)
    assert set(module.FIGURE_ROWS) <= set(labels)  # the figure's rows are rows of the grid


def test_run_exit_refuses_a_row_or_seeds_it_cannot_run(monkeypatch, capsys):
    import pytest

    module = _script("run_exit")
    for argv, message in ((["--seeds", "3"], "--seeds needs --only"),
                          (["--only", "nope"], "is not a row of GRID"),
                          (["--only", "exp5.3-exit", "--seeds", "x"], "comma-separated integers"),
                          (["--only", "exp5.3-exit", "--seeds", "9"], "has none of the seeds")):
        monkeypatch.setattr("sys.argv", ["run_exit.py", *argv])
        with pytest.raises(SystemExit) as stop:
            module.main()
        assert stop.value.code == 2 and message in capsys.readouterr().err, argv


def test_rerunning_some_seeds_of_a_row_keeps_everything_else_committed():
    """``run_exit.py --only ROW --seeds S``: the row's other seeds and every other row keep their
    committed results; of the fresh runs only the rerun ones are taken (others found under --root,
    stale or partial, are ignored)."""
    module = _script("run_exit")

    def run(label, seed, tag):
        return {"label": label, "seed": seed, "tag": tag}

    committed = [run("a", 0, "old"), run("a", 1, "old"), run("b", 0, "old")]
    fresh = [run("a", 1, "new"), run("a", 0, "stale"), run("b", 0, "stale")]
    merged = module.merge_runs(committed, fresh, "a", {1})
    assert sorted((r["label"], r["seed"], r["tag"]) for r in merged) == [
        ("a", 0, "old"), ("a", 1, "new"), ("b", 0, "old")]
    # the whole row: every seed of it from the fresh runs, the other rows untouched
    merged = module.merge_runs(committed, fresh, "a", None)
    assert sorted((r["label"], r["seed"], r["tag"]) for r in merged) == [
        ("a", 0, "stale"), ("a", 1, "new"), ("b", 0, "old")]
