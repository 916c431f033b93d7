"""Statics: facts §4.10 regression values, closed-form cases, solution validity, error statuses."""

import math

import numpy as np
import pytest
from conftest import gap_layout, random_structure, two_triangles

from drystone.sim import Physics, StaticsSolver, Status, Structure, catalogue
from drystone.sim.physics import contact_geometry

H = catalogue("hexagon")


def single_triangle(x=10, physics=None):
    return Structure.empty(20, 15, physics).add_ground([(x, 0, 1)])


def on_triangle(physics=None):
    return single_triangle(physics=physics).place_relative(0, 0, H, 0, 0).structure


# ---------------------------------------------------------------- facts §4.10
def test_hexagon_on_a_triangle_corner_forces_3_and_3():
    res = on_triangle().stability(forces=True)
    assert res.stable
    cf = res.contact_forces()
    np.testing.assert_allclose(cf.normal, [3.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(cf.friction, [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(cf.point, [[10.1, 0.0], [10.9, 0.0]], atol=1e-12)  # kernel 0.2


def test_cantilever_unstable_then_stable_with_robot_fy_6():
    s = on_triangle()
    two = s.place_relative(1, 0, H, 0, 4).structure
    assert not two.is_stable()
    held = two.with_holds((1, -1))
    res = held.stability(forces=True)
    assert res.stable
    np.testing.assert_allclose(res.robot_values[0], [0, 0, 6, 0, 0, 0], atol=1e-9)
    assert res.robot_force(0) == pytest.approx((0.0, 6.0), abs=1e-9)


def test_two_stacked_hexagons_stable():
    s = on_triangle().place_relative(1, 0, H, 0, 0).structure
    assert s.is_stable()


def test_link_on_a_single_triangle_is_unstable():
    s = single_triangle().place_relative(0, 0, catalogue("linkr"), 0, 0).structure
    assert not s.is_stable()


@pytest.mark.parametrize("mu, first_unstable", [(0.5, 6), (0.7, 8)])
def test_diagonal_chain_with_the_two_newest_held(mu, first_unstable):
    s = single_triangle(physics=Physics(friction=mu)).place_relative(0, 0, H, 0, 0).structure
    n = 1
    while True:
        s = s.place_relative(s.n_grounds + s.n_blocks - 1, 0, H, 0, 4).structure
        n += 1
        ok = s.with_holds((n - 1, n - 2)).is_stable()
        if not ok:
            break
        assert n < 12
    assert n == first_unstable


def test_three_hexagon_arch_across_gap_3():
    s = two_triangles(3)
    assert s.dstar[0, 1] == pytest.approx(3.0)
    s = s.place_relative(1, 0, H, 0, 0).structure
    s = s.place_relative(2, 0, H, 0, 5).structure
    s = s.place_relative(3, 0, H, 0, 1).structure
    assert s.connected and s.dstar[0, 1] == pytest.approx(0.0)  # vertex contact counts
    assert not s.is_stable()
    res = s.with_holds((2, -1)).stability(forces=True)
    assert res.stable
    fx, fy = res.robot_force(0)
    assert fx == pytest.approx(2.05, abs=0.01) and fy == pytest.approx(8.9, abs=0.01)


# ---------------------------------------------------------------- closed form
def test_hexagon_on_flat_wide_ground_carries_its_weight():
    s = Structure.empty(20, 15).add_ground([(i, 0, 1) for i in range(8)])
    s = s.place_relative(0, 3, H, 0, 0).structure
    res = s.stability(forces=True)
    cf = res.contact_forces()
    assert res.stable
    assert cf.force[:, 1].sum() == pytest.approx(6.0)
    assert cf.force[:, 0].sum() == pytest.approx(0.0, abs=1e-9)
    assert res.objective == pytest.approx(6.0)  # min Σ variables = pure compression


def test_stacking_load_path():
    s = on_triangle()
    for _ in range(3):
        s = s.place_relative(s.n_grounds + s.n_blocks - 1, 0, H, 0, 0).structure
    res = s.stability(forces=True)
    cf = res.contact_forces()
    ground = cf.support == 0
    assert cf.normal[ground].sum() == pytest.approx(24.0)  # 4 hexagons of mass 6
    # each interface carries the weight of everything above it
    per_iface = np.bincount(cf.interface, weights=cf.normal)
    np.testing.assert_allclose(per_iface, [24, 18, 12, 6], atol=1e-9)


def test_density_scales_weight():
    s = Structure.empty(20, 15, Physics(density=2.5)).add_ground([(10, 0, 1)])
    s = s.place_relative(0, 0, H, 0, 0).structure
    assert s.stability(forces=True).contact_forces().normal.sum() == pytest.approx(15.0)


def floating(physics):
    """A hexagon held in the air by robot 0, touching nothing: the robot carries exactly (0, 6)."""
    s = Structure.empty(20, 15, physics).add_ground([(10, 0, 1)])
    return s.place(H, (3, 5), held_by=0).structure


@pytest.mark.parametrize("limit, stable", [(6.0, True), (6.0 + 1e-3, True), (6.0 - 1e-4, False), (5.0, False)])
def test_robot_at_the_limit_force(limit, stable):
    s = floating(Physics(robot_max_force=(1000.0, limit)))
    assert s.is_stable() is stable
    if stable:
        assert s.stability(forces=True).robot_force(0) == pytest.approx((0.0, 6.0))


def test_robot_torque_is_zero_by_default():
    res = floating(Physics()).stability(forces=True)
    assert res.stable and res.robot_torque(0) == pytest.approx(0.0, abs=1e-9)


def test_robot_force_pair_bounds_x_and_y_separately():
    assert floating(Physics(robot_max_force=(0.0, 1000.0))).is_stable()
    assert not floating(Physics(robot_max_force=(1000.0, 0.0))).is_stable()


def torque_case(physics):
    """A held linkh in the air with a hexagon sitting on its right top side: the robot must
    balance the hexagon's weight off its centroid with a torque 6·(cx_hex − cx_link)."""
    s = Structure.empty(20, 15, physics).add_ground([(0, 0, 1)])
    s = s.place(catalogue("linkh"), (6, 4), held_by=0).structure
    return s.place_relative(1, 1, H, 0, 0).structure


def test_robot_torque_limit():
    assert not torque_case(Physics(robot_max_torque=0.0)).is_stable()
    s = torque_case(Physics(robot_max_torque=1000.0))
    res = s.stability(forces=True)
    assert res.stable
    expected = 6.0 * (s.block(1).centroid[0] - s.block(0).centroid[0])
    assert abs(expected) > 0.1
    assert res.robot_torque(0) == pytest.approx(expected, abs=1e-9)
    assert res.robot_force(0) == pytest.approx((0.0, 12.0), abs=1e-9)
    assert not torque_case(Physics(robot_max_torque=abs(expected) - 1e-3)).is_stable()
    assert {f.kind for f in torque_case(Physics()).failure_points()} == {"robot_torque"}


def test_per_block_friction_is_used_for_its_interfaces():
    # a hexagon leaning at the upper-left of a held hexagon needs friction of its own
    s = on_triangle().place_relative(1, 0, H, 0, 5, held_by=0, friction=0.0).structure
    s2 = on_triangle().place_relative(1, 0, H, 0, 5, held_by=0, friction=10.0).structure
    assert s.is_stable() and s2.is_stable()


def test_contact_geometry_tables():
    n, t, p = contact_geometry(np.array([[0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 1, 1], [0, 0, 1, 2]]), 0.2)
    r = math.sqrt(3) / 2
    np.testing.assert_allclose(n, [[0, 1], [0, -1], [-r, -0.5], [r, -0.5]], atol=1e-12)
    np.testing.assert_allclose(t, [[1, 0], [-1, 0], [0.5, -r], [0.5, r]], atol=1e-12)
    np.testing.assert_allclose(p[0], [[0.1, 0], [0.9, 0]], atol=1e-12)


# ---------------------------------------------------------------- validity of every solution
def _check_solution(s: Structure, res) -> None:
    """Independent check: per-block equilibrium from the contact list, friction cones, bounds."""
    cf = res.contact_forces()
    g = s.n_grounds
    mu_of = [b.friction if b.friction is not None else s.physics.friction for b in s.blocks]
    assert (cf.normal >= -1e-9).all()
    mu = np.array([mu_of[b] for b in cf.block])
    assert (np.abs(cf.friction) <= mu * cf.normal + 1e-6).all()
    fsum = np.zeros((s.n_blocks, 2))
    msum = np.zeros(s.n_blocks)
    torque = cf.point[:, 0] * cf.force[:, 1] - cf.point[:, 1] * cf.force[:, 0]
    for c in range(len(cf.block)):
        fsum[cf.block[c]] += cf.force[c]
        msum[cf.block[c]] += torque[c]
        if cf.support[c] >= g:
            fsum[cf.support[c] - g] -= cf.force[c]
            msum[cf.support[c] - g] -= torque[c]
    fx_max, fy_max = s.physics.robot_max_force
    for n, b in enumerate(s.holds):
        if b < 0:
            assert np.allclose(res.robot_values[n], 0)
            continue
        fx, fy = res.robot_force(n)
        assert abs(fx) <= fx_max + 1e-6 and abs(fy) <= fy_max + 1e-6
        m = res.robot_torque(n)
        assert abs(m) <= s.physics.robot_max_torque + 1e-6
        c = s.block(b).centroid
        fsum[b] += (fx, fy)
        msum[b] += c[0] * fy - c[1] * fx + m
    for b, blk in enumerate(s.blocks):
        mass = s.physics.density * blk.shape.n_cells
        np.testing.assert_allclose(fsum[b], [0.0, mass], atol=1e-6)
        np.testing.assert_allclose(msum[b], mass * blk.centroid[0], atol=1e-6)


@pytest.mark.parametrize("seed", range(25))
def test_every_feasible_solution_meets_equalities_and_cones(seed):
    rng = np.random.default_rng(seed)
    s = random_structure(rng, int(rng.integers(1, 12)), gap_layout(int(rng.integers(1, 8))), hold_prob=0.8)
    res = s.stability(forces=True)
    assert res.status in (Status.STABLE, Status.UNSTABLE)
    if res.stable:
        _check_solution(s, res)
    else:
        assert s.failure_points(), "an unstable structure must name failure points"


def test_stable_structure_has_no_failure_points():
    assert on_triangle().failure_points() == []


def test_cantilever_failure_points_name_the_contacts():
    s = on_triangle().place_relative(1, 0, H, 0, 4).structure
    kinds = {(f.block, f.kind) for f in s.failure_points()}
    assert (1, "tension") in kinds and all(k in ("tension", "friction") for _, k in kinds)


def test_held_block_needing_torque_is_named():
    # a link on a single triangle held by a robot without torque: the robot force alone balances it,
    # but with the force limit at 0 the soft LP must call on the robot
    s = single_triangle(physics=Physics(robot_max_force=(0.0, 0.0)))
    s = s.place_relative(0, 0, catalogue("linkr"), 0, 0, held_by=0).structure
    kinds = {f.kind for f in s.failure_points()}
    assert kinds & {"robot_force", "robot_torque", "tension", "friction"}


# ---------------------------------------------------------------- solver behaviour
def test_warm_and_cold_solves_agree():
    rng = np.random.default_rng(7)
    warm = StaticsSolver()
    s = gap_layout(4)
    shapes = [catalogue(n) for n in ("hexagon", "linkr", "linkl", "linkh")]
    from drystone.sim import feasible_placements

    for step in range(15):
        fp = feasible_placements(s, shapes)
        q = int(rng.integers(len(fp)))
        s = s.place(shapes[int(fp.shape[q])], tuple(int(v) for v in fp.offset[q]), held_by=step % 2).structure
        for holds in (s.holds, (s.holds[0], -1), (-1, s.holds[1]), (-1, -1)):
            t = s.with_holds(holds)
            a = t.stability(warm, forces=True)
            b = t.stability(StaticsSolver(), forces=True)
            assert a.status == b.status
            if a.stable:
                assert a.objective == pytest.approx(b.objective, rel=1e-7, abs=1e-7)
    assert warm.cold_loads < warm.solves  # the warm path was used


def test_small_models_load_from_scratch_large_ones_extend():
    """Below ``warm_min_blocks`` every model is loaded from scratch; from it on, a model extending the
    last one is loaded incrementally; the verdicts and objectives agree with a fresh solver."""
    rng = np.random.default_rng(3)
    shapes = [catalogue(n) for n in ("hexagon", "linkr", "linkl", "linkh")]
    from drystone.sim import feasible_placements
    from drystone.sim.physics import WARM_MIN_BLOCKS

    solver = StaticsSolver()
    assert solver.warm_min_blocks == WARM_MIN_BLOCKS
    s = gap_layout(6)
    loads = []
    for _ in range(WARM_MIN_BLOCKS + 4):
        fp = feasible_placements(s, shapes)
        q = int(np.argmin(fp.offset[:, 1] + rng.random(len(fp))))
        s = s.place(shapes[int(fp.shape[q])], tuple(int(v) for v in fp.offset[q])).structure
        before = solver.cold_loads
        a, b = s.stability(solver, forces=True), s.stability(StaticsSolver(), forces=True)
        assert a.status == b.status
        if a.stable:
            assert a.objective == pytest.approx(b.objective, rel=1e-7, abs=1e-7)
        loads.append((s.n_blocks, solver.cold_loads - before))
    assert all(cold == 1 for n, cold in loads if n < WARM_MIN_BLOCKS)
    assert all(cold == 0 for n, cold in loads if n > WARM_MIN_BLOCKS)  # (the first at the threshold may load)


def test_solver_failure_is_an_error_status_not_stable(monkeypatch):
    from drystone.sim import physics

    limit = {"simplex_iteration_limit": 0, "ipm_iteration_limit": 0}
    monkeypatch.setattr(physics, "_FALLBACK_OPTIONS", (limit,))
    s = on_triangle().place_relative(1, 0, H, 0, 4, held_by=0).structure
    solver = StaticsSolver()
    solver._h.setOptionValue("simplex_iteration_limit", 0)
    res = s.stability(solver)
    assert res.status is Status.ERROR and not res.stable
    with pytest.raises(RuntimeError, match="solver failed"):
        s.is_stable(solver)


def test_empty_structure_is_stable():
    assert Structure.empty(5, 5).add_ground([(1, 0, 1)]).is_stable()


def test_a_warm_solve_that_errors_is_retried_from_scratch():
    class Flaky(StaticsSolver):
        calls = 0

        def _run(self, model, holds, forces):
            Flaky.calls += 1
            if Flaky.calls == 2:  # the first warm solve
                self._model = None
                from drystone.sim.physics import StaticsResult
                return StaticsResult(Status.ERROR, "Unknown", holds, model)
            return super()._run(model, holds, forces)

    solver = Flaky(warm_min_blocks=0)
    s = on_triangle()
    assert s.stability(solver).stable
    s2 = s.place_relative(1, 0, H, 0, 0).structure
    res = s2.stability(solver)
    assert res.stable and solver.retries == 1 and solver.cold_loads == 2


def test_numerically_hard_lp_falls_back_instead_of_failing():
    # friction 1e-5 makes HiGHS's dual simplex (no presolve) return "Unknown" on this structure
    from test_properties import random_case

    s = random_case(7, 6, 1, Physics(friction=1e-5))
    solver = StaticsSolver()
    res = s.stability(solver)
    assert res.status is Status.UNSTABLE and solver.retries >= 1


def test_worked_example_of_docs_physics():
    s = on_triangle().place_relative(1, 0, H, 0, 0, held_by=0).structure
    res = s.stability(forces=True)
    assert res.objective == pytest.approx(12.0)
    np.testing.assert_allclose(res.robot_values[0], [0, 0, 6, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(res.contact_values, [3, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 0], atol=1e-9)
    free = s.release(0).stability(forces=True)
    assert free.objective == pytest.approx(18.0)
    np.testing.assert_allclose(free.contact_values, [6, 0, 0, 6, 0, 0, 3, 0, 0, 3, 0, 0], atol=1e-9)
    assert s.model.n_rows == 10 and s.model.n_cols == 12


@pytest.mark.parametrize("seed", range(5))
def test_precomputed_columns_equal_the_direct_assembly(seed):
    """Structure.place translates per-shape column tables; StaticsModel.add_block builds from
    absolute sides. Both must give the same matrix."""
    from drystone.sim import StaticsModel, lattice

    s = random_structure(np.random.default_rng(seed), 10, gap_layout(5), hold_prob=0)
    model = StaticsModel()
    occ = s.occupancy()
    g = s.n_grounds
    for b, blk in enumerate(s.blocks):
        across = lattice.side_neighbour(blk.sides)
        ok = (across[:, 0] >= 0) & (across[:, 0] < s.width) & (across[:, 1] >= 0) & (across[:, 1] < s.height)
        owner = np.full(len(across), -1)
        owner[ok] = occ[across[ok, 0], across[ok, 1], across[ok, 2]]
        earlier = (owner >= 0) & (owner < g + b)
        sup = owner[earlier]
        model = model.add_block(6.0, blk.centroid, 0.5, across[earlier], sup, np.where(sup >= g, sup - g, -1), 0.2)
    np.testing.assert_allclose(model.value.array, s.model.value.array, atol=1e-12)
    assert (model.row_index.array == s.model.row_index.array).all()
    np.testing.assert_allclose(model.row_lower, s.model.row_lower)
    np.testing.assert_allclose(model.iface_points, s.model.iface_points, atol=1e-12)


def test_physics_validation():
    assert Physics(robot_max_force=500).robot_max_force == (500.0, 500.0)
    with pytest.raises(ValueError, match="robots"):
        Physics(robots=10**8)
    with pytest.raises(ValueError, match="robot_max_force"):
        Physics(robot_max_force=(1.0, 2.0, 3.0))
    s = on_triangle()
    with pytest.raises(ValueError):
        s.dstar[0, 0] = 5.0  # read-only: shared with every branch
