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
