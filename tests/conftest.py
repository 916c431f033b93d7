"""Shared helpers: layouts of the thesis and random structures built by relative placement."""

from __future__ import annotations

import numpy as np
import pytest

from drystone.sim import Physics, Structure, catalogue, feasible_placements

BLOCKS = ("hexagon", "linkr", "linkl", "linkh")


def gap_layout(gap: int, width: int = 20, height: int = 15, physics: Physics | None = None) -> Structure:
    """The thesis's ``random_gap`` layout: wide ground at x = 0 (region 0), triangle at W − 1 (region 1)."""
    s = Structure.empty(width, height, physics)
    s = s.add_ground([(i, 0, 1) for i in range(width - gap - 1)])
    return s.add_ground([(width - 1, 0, 1)])


def two_triangles(gap: int, left: int = 5, width: int = 20, height: int = 15,
                  physics: Physics | None = None) -> Structure:
    """Two single-triangle grounds ``gap`` side lengths apart."""
    s = Structure.empty(width, height, physics)
    return s.add_ground([(left, 0, 1)]).add_ground([(left + gap + 1, 0, 1)])


def random_structure(rng: np.random.Generator, n_blocks: int, base: Structure,
                     names: tuple[str, ...] = BLOCKS, hold_prob: float = 0.5) -> Structure:
    """Grow ``base`` by up to ``n_blocks`` random fitting relative placements, then random holds."""
    shapes = [catalogue(n) for n in names]
    s = base
    for _ in range(n_blocks):
        fp = feasible_placements(s, shapes)
        if len(fp) == 0:
            break
        q = int(rng.integers(len(fp)))
        s = s.place(shapes[int(fp.shape[q])], (int(fp.offset[q, 0]), int(fp.offset[q, 1]))).structure
    holds = [-1] * len(s.holds)
    if s.n_blocks:
        for n in range(len(holds)):
            if rng.random() < hold_prob:
                b = int(rng.integers(s.n_blocks))
                if b not in holds:
                    holds[n] = b
    return s.with_holds(tuple(holds))


@pytest.fixture
def hexagon():
    return catalogue("hexagon")


def pytest_terminal_summary(terminalreporter, exitstatus, config):  # noqa: ANN001 - pytest's hook
    """One clear line for the slow tier (the learning thresholds), whatever else the run printed."""
    outcomes: dict[str, list[str]] = {}
    for key in ("passed", "failed", "skipped", "error"):
        for rep in terminalreporter.stats.get(key, []):
            if getattr(rep, "when", "call") in ("call", "setup") and "slow" in getattr(rep, "keywords", {}):
                outcomes.setdefault(key, []).append(rep.nodeid)
    if not outcomes:
        return
    counts = ", ".join(f"{len(v)} {k}" for k, v in outcomes.items())
    terminalreporter.write_sep("=", f"slow tier (learning thresholds): {counts}")
    for key in ("failed", "error"):
        for nodeid in outcomes.get(key, []):
            terminalreporter.write_line(f"  {key.upper()}: {nodeid}")


def assert_same_runs(a, b) -> None:
    """Two training-run directories wrote the same logs (``wall_s`` aside) and end with the same weights
    (the "resumed = uninterrupted" check of the training tests)."""
    import torch

    from drystone.train.checkpoints import CHECKPOINT_NAME, load_checkpoint
    from drystone.train.records import read_csv

    for name in ("episodes.csv", "train.csv", "eval.csv"):
        ra, rb = ([{k: v for k, v in r.items() if k != "wall_s"} for r in read_csv(d / name)] for d in (a, b))
        assert len(ra) > 0 and ra == rb, name
    ca, cb = (load_checkpoint(d / CHECKPOINT_NAME) for d in (a, b))
    for sa, sb in zip(ca["agents"], cb["agents"], strict=True):
        for k, v in sa["learner"]["modules"].items():
            assert torch.equal(v, sb["learner"]["modules"][k]), k


class Crash(Exception):
    """A crash in a training callback (no cleanup, no final checkpoint)."""


def crash_stop_resume(cfg, out, crash_at: int = 7, stop_at: int = 10) -> tuple[int, int, object]:
    """Train ``cfg`` in ``out`` the hard way: crash after episode ``crash_at``, resume, stop gracefully
    (Ctrl-C) after episode ``stop_at``, resume to the end.  Returns the checkpoint's episode after the
    crash and after the stop, and the final run result."""
    from drystone.train.checkpoints import CHECKPOINT_NAME, load_checkpoint
    from drystone.train.trainer import Trainer

    def crash(t) -> None:
        if t.episode == crash_at:
            raise Crash

    def episode() -> int:
        return int(load_checkpoint(out / CHECKPOINT_NAME)["counters"]["episode"])

    tr = Trainer(cfg, out, tensorboard=False)
    with pytest.raises(Crash):
        tr.run(crash)
    tr.close()
    after_crash = episode()
    tr = Trainer.resume(out, tensorboard=False)
    assert tr.episode == after_crash
    tr.run(lambda t: t.request_stop() if t.episode == stop_at else None)
    tr.close()
    after_stop = episode()
    tr = Trainer.resume(out, tensorboard=False)
    result = tr.run()
    tr.close()
    return after_crash, after_stop, result


class SlowClock:
    """``time.perf_counter`` of a machine 1 000× slower: every reading is 1 s later than the last."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        self.now += 1.0
        return self.now


def slow_clock(monkeypatch) -> None:  # noqa: ANN001 - pytest's MonkeyPatch
    """From now on the whole process reads the clock of a machine 1 000× slower (:class:`SlowClock`);
    the planner (``drystone.plan``) reads ``time.perf_counter``, so its seconds budgets end at once."""
    import time

    monkeypatch.setattr(time, "perf_counter", SlowClock())
