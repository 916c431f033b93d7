"""Lifted training tasks (``train_lift``): a ground raised into the air keeps its place in the plane."""

from __future__ import annotations

import numpy as np
import pytest
from test_envs import recipe_action  # (tests/ is on the path, as for the other tests' shared helpers)

import drystone.envs as de
from drystone.sim.lattice import SQRT3_2, cell_vertices
from drystone.tasks.layouts import KNOWN_RECIPES, RandomGap, lifted_task, make_gap
from drystone.train.config import ConfigError, TrainConfig


def _extent(ground) -> tuple[float, float, float]:
    """(leftmost x, rightmost x, lowest y) of a ground's cells in the plane."""
    v = cell_vertices(ground.cells).reshape(-1, 2)
    return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min())


@pytest.mark.parametrize("gap,rows", [(1, 2), (5, 4), (12, 6), (12, -6), (3, -2)])
def test_a_lifted_ground_moves_straight_up_and_keeps_the_free_span(gap, rows):
    layout = RandomGap(30, 20, (1, 19))
    task = make_gap(layout, gap)
    lifted = lifted_task(task, rows)
    assert lifted.gap == gap and lifted.start_ground == task.start_ground and lifted.solution is None
    start = task.start_ground
    for i, (g0, g1) in enumerate(zip(task.structure.grounds, lifted.structure.grounds, strict=True)):
        (l0, r0, y0), (l1, r1, y1) = _extent(g0), _extent(g1)
        raised = (i == start) == (rows > 0)
        assert y1 == pytest.approx(y0 + (abs(rows) * SQRT3_2 if raised else 0.0))
        # the edge that faces the gap stays where it was (a raised wide ground loses cells at the grid's left)
        assert r1 == pytest.approx(r0) if i != start else (l1, r1) == pytest.approx((l0, r0))
    # free span between the grounds in the plane: unchanged
    assert _extent(lifted.structure.grounds[1 - start])[1] == pytest.approx(_extent(task.structure.grounds[1 - start])[1])
    if rows < 0:  # the raised wide ground is the layout's ground of gap + |rows| / 2 (the same ground type)
        key = make_gap(layout, gap - rows // 2).structure.grounds[0].shape.key
        assert lifted.structure.grounds[0].shape.key == key
    else:
        assert lifted.structure.grounds[start].shape.key == task.structure.grounds[start].shape.key
    assert lifted_task(task, 0) is task


def test_a_lift_that_cannot_keep_the_grounds_in_place_is_refused():
    task = make_gap(RandomGap(20, 15, (1, 10)), 3)
    with pytest.raises(ValueError, match="even number of rows"):
        lifted_task(task, 3)
    with pytest.raises(ValueError, match="top of the 15-high grid"):
        lifted_task(task, 14)
    with pytest.raises(ValueError, match="ground 0 leaves"):
        lifted_task(task, -40)


@pytest.mark.parametrize("gap", sorted(KNOWN_RECIPES))
def test_lifting_both_grounds_is_a_translation_and_a_known_construction_still_succeeds(gap):
    """Lifting the start ground and then the other by the same rows moves the whole task up: the
    recipe's actions (relative to the last block) bridge it, in the air, exactly as on the ground."""
    env = de.AssemblyEnv(de.make_config("exp5.1"))
    base = make_gap(env.config.layout, gap)
    task = lifted_task(lifted_task(base, 4), -4)
    env.reset(seed=0, options={"task": task})
    for step in KNOWN_RECIPES[gap]:
        a = recipe_action(env, *step)
        assert env.action_masks()[a]
        _, _, term, _, info = env.step(a)
    assert term and info["success"] and info["gap"] == gap
    assert env.state.structure.blocks[0].cells[:, 1].min() >= 4  # built in the air, on the raised triangle


def test_a_ledge_start_is_not_bridged_by_the_flat_construction():
    """The lift changes the task: the flat recipe of gap 3 does not reach the ground below a raised start."""
    env = de.AssemblyEnv(de.make_config("exp5.1"))
    env.reset(seed=0, options={"task": lifted_task(make_gap(env.config.layout, 3), 4)})
    info = {"success": False}
    for step in KNOWN_RECIPES[3]:
        a = recipe_action(env, *step)
        if not env.action_masks()[a]:
            break
        _, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert not info["success"]


def test_training_tasks_draw_every_lift_and_refuse_grounds_the_action_set_lacks():
    from drystone.train.environments import TrainingTasks, make_env
    from drystone.train.presets import get_preset

    env = make_env(get_preset("exp5.3-exit").with_overrides(["train_gaps=1,12"]))
    tasks = TrainingTasks(env, list(range(1, 13)), 0, 4)
    assert tasks.lifts == [0, 2, -2, 4, -4] and tasks.varied
    rng = np.random.default_rng(0)
    draws = [tasks.draw(rng, 7) for _ in range(60)]
    assert {v["lift"] for v, _ in draws} == {0, 2, -2, 4, -4}
    assert all(("task" in o) == (v["lift"] != 0) for v, o in draws)
    assert all(o["task"].structure.grounds[1].cells[0, 1] == v["lift"] for v, o in draws if v["lift"] > 0)
    assert len(tasks.starts(7)) == 5
    quick = make_env(get_preset("quick-exit"))
    with pytest.raises(ConfigError, match="gap 2 lifted by -2 rows"):
        TrainingTasks(quick, [1, 2], 0, 2)  # the raised wide ground of gap 2 is the quick layout's gap 3: none
    for bad in ("train_lift=-2", "train_lift=3"):
        with pytest.raises(ConfigError, match="train_lift must be an even number"):
            TrainConfig().with_overrides([bad])


def test_an_exit_run_trains_on_lifted_tasks_and_logs_the_lift(tmp_path):
    pytest.importorskip("torch")
    from drystone.train.presets import get_preset
    from drystone.train.records import read_csv
    from drystone.train.runs import make_trainer

    cfg = get_preset("quick-exit").with_overrides(["train_gaps=1,1", "train_lift=2", "episodes=8", "eval_every=0",
                                                   "exit_updates=5", "exit_rollouts=4"])
    tr = make_trainer(cfg, tmp_path / "exit", tensorboard=False)
    result = tr.run()
    tr.close()
    rows = read_csv(tmp_path / "exit" / "episodes.csv")
    assert {r["gap"] for r in rows} == {"1"}
    assert {r["lift"] for r in rows} <= {"0", "2", "-2"} and len({r["lift"] for r in rows}) >= 2
    assert set(result.last_eval["greedy"]) == {1, 2}  # evaluated on the layout's own tasks
