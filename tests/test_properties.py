"""Invariants of the statics (hypothesis): translation, mirror symmetry, monotonicity."""

from dataclasses import replace

import numpy as np
from conftest import random_structure
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drystone.sim import Physics, Structure, catalogue, lattice, mirrored_name
from drystone.sim.shapes import match_translation

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
WIDE = 60


def base_layout(gap: int, physics: Physics | None = None) -> Structure:
    s = Structure.empty(WIDE, 15, physics)
    return s.add_ground([(i, 0, 1) for i in range(10, 20)]).add_ground([(20 + gap, 0, 1)])


def rebuild(s: Structure, physics: Physics | None = None, dx: int = 0, mirror_axis: int | None = None) -> Structure:
    """The same structure translated by ``dx`` or mirrored, built from scratch."""

    def move(cells: np.ndarray) -> np.ndarray:
        c = cells.copy()
        c[:, 0] += dx
        return c if mirror_axis is None else lattice.mirror_cells(c, mirror_axis)

    out = Structure.empty(s.width, s.height, physics or s.physics)
    for g in s.grounds:
        out = out.add_ground(move(g.cells).tolist())
    for b in s.blocks:
        cells = move(b.cells)
        shape = b.shape if mirror_axis is None else catalogue(mirrored_name(b.shape.name))
        offset = match_translation(shape, cells)
        assert offset is not None
        out = out.place(shape, offset, friction=b.friction).structure
    return out.with_holds(s.holds)


def random_case(seed: int, n: int, gap: int, physics: Physics | None = None) -> Structure:
    return random_structure(np.random.default_rng(seed), n, base_layout(gap, physics), hold_prob=0.6)


def verdict(s: Structure):
    res = s.stability(forces=True)
    return res.stable, s.connected, (round(res.objective, 6) if res.stable else None)


cases = given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 9), gap=st.integers(1, 8))


@SETTINGS
@cases
def test_translation_along_x_keeps_the_verdict(seed, n, gap):
    s = random_case(seed, n, gap)
    xs = np.concatenate([e.cells for e in s.elements])[:, 0]
    for dx in (-7, 3, 11):
        if xs.min() + dx < 0 or xs.max() + dx >= s.width:
            continue
        t = rebuild(s, dx=dx)
        assert verdict(t) == verdict(s)
        np.testing.assert_allclose(t.dstar, s.dstar, atol=1e-9)


@SETTINGS
@cases
def test_mirror_image_keeps_the_verdict(seed, n, gap):
    s = random_case(seed, n, gap)
    xy = np.concatenate([e.cells for e in s.elements])
    lo, hi = int((xy[:, 0] + xy[:, 1]).min()), int((xy[:, 0] + xy[:, 1]).max())
    m = rebuild(s, mirror_axis=lo + hi + 1)
    assert verdict(m) == verdict(s)
    np.testing.assert_allclose(m.dstar, s.dstar, atol=1e-9)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 9), gap=st.integers(1, 8),
       mu=st.floats(0.0, 1.0), extra=st.floats(0.0, 1.0))
def test_more_friction_never_breaks_a_stable_structure(seed, n, gap, mu, extra):
    s = random_case(seed, n, gap, Physics(friction=mu))
    if s.is_stable():
        assert rebuild(s, Physics(friction=mu + extra)).is_stable()


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 9), gap=st.integers(1, 8),
       force=st.floats(0.0, 50.0), extra=st.floats(0.0, 100.0), torque=st.floats(0.0, 5.0))
def test_stronger_robots_never_break_a_stable_structure(seed, n, gap, force, extra, torque):
    p = Physics(robot_max_force=(force, force), robot_max_torque=torque)
    s = random_case(seed, n, gap, p)
    if s.is_stable():
        stronger = replace(p, robot_max_force=(force + extra, force + extra), robot_max_torque=torque + extra)
        assert rebuild(s, stronger).is_stable()


@SETTINGS
@cases
def test_releasing_never_stabilises(seed, n, gap):
    s = random_case(seed, n, gap)
    if not s.is_stable():
        assert not s.release_all().is_stable()


@SETTINGS
@cases
def test_every_feasible_solution_meets_equalities_and_cones(seed, n, gap):
    from test_physics import _check_solution

    s = random_case(seed, n, gap)
    res = s.stability(forces=True)
    if res.stable:
        _check_solution(s, res)
