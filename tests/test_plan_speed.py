"""The planner's speed-ups keep its answers: lazy beam levels, backtracking, interleaving; cold solves."""

from __future__ import annotations

import numpy as np
import pytest

import drystone.envs as de
from drystone.plan import PORTFOLIO, BeamSearch, Plan
from drystone.plan.search import Expander, _Level, _Node
from drystone.sim import feasible_placements
from drystone.sim.physics import StaticsSolver


def _task(setup: str, gap: int):
    cfg = de.make_config(setup)
    return cfg, cfg.layout.make(gap)


def test_a_lazy_level_hands_out_the_children_an_eager_beam_keeps():
    """The first ``beam_width`` children of a lazy level are the ``beam_width`` best of every node's
    ``children_per_node`` best viable children (what the plain beam search kept), in score order."""
    cfg, task = _task("exp5.3", 9)
    h, _, per_node, _ = PORTFOLIO[0]
    root = Expander(cfg.block_shapes, "last", h, task.start_ground, seed=3)
    first = root.children(task.structure, 0, 6)
    # a second level: the children of the first level's children
    nodes = [_Node(c.structure, c.robot, 1, (c.move,), c.score) for c in first]
    for width in (4, 12, 24):
        eager_ex = Expander(cfg.block_shapes, "last", h, task.start_ground, seed=11)
        eager = []
        eager_seen: set[tuple[object, ...]] = set()
        for n in nodes:
            eager += [c.score for c in eager_ex.children(n.structure, n.robot, per_node, eager_seen)]
        eager.sort()
        lazy_ex = Expander(cfg.block_shapes, "last", h, task.start_ground, seed=11)
        seen: set[tuple[object, ...]] = set()
        expanded = [(n, c) for n in nodes if (c := lazy_ex.candidates(n.structure, n.robot)) is not None]
        level = _Level(lazy_ex, expanded, 1, per_node, seen)
        assert level.finishers(lambda: False) is None
        got = [n.score for n in level.take(width, lambda: False)]
        # (a transposition reached from two nodes has the same score up to the 1e-6 tie-breaking jitter)
        assert got == pytest.approx(eager[:width], abs=1e-5)
        assert got == sorted(got)
        assert lazy_ex.generated <= eager_ex.generated
    # the lazy level checks fewer children than the eager beam for a small beam
    assert lazy_ex.generated < eager_ex.generated or width >= len(eager)


def test_backtracking_turns_a_dead_end_into_a_plan():
    """Gap 13 of exp 5.3: the first portfolio beam dies (its arches join the grounds but cannot stand);
    with backtracking the same beam finds a plan of at most 10 blocks (the portfolio's best before)."""
    cfg, task = _task("exp5.3", 13)
    h, width, children, backtracks = PORTFOLIO[0]
    assert backtracks > 0
    plain = BeamSearch(cfg.block_shapes, "last", width, children, cfg.max_blocks, h, 0, task.start_ground)
    dead = plain.search(task.structure, 60.0)
    assert not isinstance(dead, Plan) and dead.backtracks == 0
    bt = BeamSearch(cfg.block_shapes, "last", width, children, cfg.max_blocks, h, 0, task.start_ground, backtracks)
    found = bt.search(task.structure, 60.0)
    assert isinstance(found, Plan), found
    assert found.n_blocks <= 10 and found.stats.backtracks > 0
    assert found.structure.connected and found.structure.is_stable()


def test_backtracking_is_deterministic():
    cfg, task = _task("exp5.1", 6)
    h, width, children, backtracks = PORTFOLIO[0]
    a, b = (BeamSearch(cfg.block_shapes, "last", width, children, cfg.max_blocks, h, 5, task.start_ground,
                       backtracks).search(task.structure, 60.0) for _ in range(2))
    assert isinstance(a, Plan) and isinstance(b, Plan)
    assert a.moves == b.moves and a.stats.lp_solves == b.stats.lp_solves


def _branching_structures(seed: int, n: int = 40):
    """Structures of a random search tree (siblings, cousins, ancestors), in a random order."""
    cfg, task = _task("exp5.3", 6)
    rng = np.random.default_rng(seed)
    out = [task.structure]
    while len(out) < n:
        parent = out[int(rng.integers(len(out)))]
        fp = feasible_placements(parent, cfg.block_shapes)
        if len(fp) == 0:
            continue
        q = int(rng.integers(len(fp)))
        robot = parent.n_blocks % 2
        s = parent.place(cfg.block_shapes[int(fp.shape[q])], (int(fp.offset[q, 0]), int(fp.offset[q, 1])),
                         held_by=robot).structure
        out.append(s)
    order = rng.permutation(len(out))
    return [out[i] for i in order]


@pytest.mark.parametrize("seed", [0, 1])
def test_a_cold_solver_gives_forces_that_do_not_depend_on_its_history(seed):
    """``StaticsSolver(warm=False)`` (the graph encoder's) returns exactly a fresh solver's forces for
    every structure of a search tree, in any order: the robot features are a function of the state."""
    cold = StaticsSolver(warm=False)
    for s in _branching_structures(seed):
        a = s.stability(cold, forces=True)
        b = s.stability(StaticsSolver(), forces=True)
        assert a.status == b.status
        if a.stable and s.n_blocks:
            assert np.array_equal(a.robot_values, b.robot_values)
            assert np.array_equal(a.contact_values, b.contact_values)
    assert cold.cold_loads == cold.solves  # every model loaded from scratch


def _beam(cfg, task, entry: int) -> BeamSearch:
    h, width, children, backtracks = PORTFOLIO[entry]
    return BeamSearch(cfg.block_shapes, cfg.mode, width, children, cfg.max_blocks, h, 0, task.start_ground, backtracks)


def test_one_interleaved_search_is_the_search_itself():
    from drystone.plan.search import Interleaved

    cfg, task = _task("exp5.3", 7)
    alone = _beam(cfg, task, 1).search(task.structure, 60.0)
    inter = Interleaved([_beam(cfg, task, 1)]).search(task.structure, 60.0)
    assert isinstance(alone, Plan) and isinstance(inter, Plan)
    assert alone.moves == inter.moves and alone.stats.lp_solves == inter.stats.lp_solves


def test_interleaving_finds_the_short_bridge_and_counts_every_search():
    """exp 5.2 gap 3 (hexagons, any support): the first weighting alone builds 15 blocks; run beside the
    second, the portfolio returns the second's 5-block bridge, and its LP count adds both searches'."""
    from drystone.plan import plan
    from drystone.plan.search import Interleaved

    cfg, task = _task("exp5.2", 3)
    first = _beam(cfg, task, 0).search(task.structure, 60.0)
    assert isinstance(first, Plan) and first.n_blocks > 10
    solver = StaticsSolver()
    inter = Interleaved([_beam(cfg, task, 0), _beam(cfg, task, 1)], (3.0, 1.0)).search(task.structure, 60.0,
                                                                                       solver=solver)
    assert isinstance(inter, Plan) and inter.n_blocks <= 5
    assert inter.stats.lp_solves > solver.solves  # the second search's own solver counted too
    result = plan(task.structure, cfg.block_shapes, mode=cfg.mode, start_ground=task.start_ground,
                  max_blocks=cfg.max_blocks)
    assert result.plan is not None and result.plan.n_blocks <= 5 and len(result.attempts) == 1
