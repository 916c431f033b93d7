"""Translated training tasks (``train_shift``): the shifted task is the same task elsewhere on the grid."""

from __future__ import annotations

import numpy as np
import pytest

import drystone.envs as de
from drystone.game.actions import Decoded
from drystone.tasks.layouts import KNOWN_RECIPES, CenteredGap, RandomGap, make_gap, shifted_task
from drystone.train.config import ConfigError, TrainConfig


def _span(task) -> tuple[int, int]:
    """(rightmost x of the left ground, leftmost x of the right ground)."""
    left, right = task.structure.grounds
    return int(left.cells[:, 0].max()), int(right.cells[:, 0].min())


@pytest.mark.parametrize("gap,shift", [(1, 1), (3, 4), (10, 9)])
def test_a_shifted_task_keeps_its_gap_and_moves_every_ground(gap, shift):
    layout = RandomGap(30, 20, (1, 19))
    task = make_gap(layout, gap)
    moved = shifted_task(task, -shift)
    (l0, r0), (l1, r1) = _span(task), _span(moved)
    assert (l1, r1) == (l0 - shift, r0 - shift) and r1 - l1 == r0 - l0
    assert moved.gap == gap and moved.start_ground == task.start_ground
    # the left ground loses the cells that left the grid, the start ground (the triangle) none
    assert len(moved.structure.grounds[0].cells) == len(task.structure.grounds[0].cells) - shift
    assert len(moved.structure.grounds[1].cells) == len(task.structure.grounds[1].cells)
    # the shifted wide ground is the layout's ground of gap + shift
    assert moved.structure.grounds[0].shape.key == make_gap(layout, gap + shift).structure.grounds[0].shape.key
    assert shifted_task(task, 0) is task


def test_a_shift_that_would_clip_the_start_ground_is_refused():
    task = make_gap(RandomGap(20, 15, (1, 10)), 3)
    with pytest.raises(ValueError, match="ground 1 leaves the 20-wide grid"):
        shifted_task(task, 1)  # the triangle sits at the grid's right edge
    with pytest.raises(ValueError, match="ground 0 leaves"):
        shifted_task(task, -20)
    with pytest.raises(ValueError, match="start ground"):
        shifted_task(make_gap(CenteredGap(15, 15, (1, 7)), 3), 1)  # its wide right ground would lose a cell


@pytest.mark.parametrize("gap", sorted(KNOWN_RECIPES))
def test_a_known_construction_succeeds_on_the_shifted_task(gap):
    """Translation invariance of the whole game: the recipe's actions are relative to the last block."""
    env = de.AssemblyEnv(de.make_config("exp5.1"))
    task = shifted_task(make_gap(env.config.layout, gap), -3)
    env.reset(seed=0, options={"task": task})
    for name, k, j, i in KNOWN_RECIPES[gap]:
        st = env.state
        sup = st.last_element
        d = Decoded(st.robot, False, sup, env.action_set.support_type(st.structure, sup),
                    env.config.blocks.index(name), j, i, k)
        a = env.action_set.encode(st.structure, d)
        assert env.action_masks()[a]
        _, _, term, _, info = env.step(a)
    assert term and info["success"] and info["gap"] == gap
    xs = env.state.structure.blocks[0].cells[:, 0]
    assert xs.max() <= env.config.layout.width - 1 - 3  # built where the shifted triangle is


def test_training_tasks_draw_nothing_without_a_shift_and_refuse_unknown_grounds():
    from drystone.train.environments import TrainingTasks, make_env
    from drystone.train.presets import get_preset

    env = make_env(get_preset("quick-sac"))
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert TrainingTasks(env, [1, 2], 0).draw(rng, 2) == ({}, {"gap": 2})
    assert rng.bit_generator.state == state  # runs without a shift keep their generator streams
    tasks = TrainingTasks(env, [1], 1)
    draws = {tasks.draw(rng, 1)[0]["shift"] for _ in range(20)}
    assert draws == {0, 1}
    assert [len(t.structure.grounds[0].cells) for t in tasks.starts(1)] == [8, 7]
    with pytest.raises(ConfigError, match="gap 2 shifted by 1"):
        TrainingTasks(env, [1, 2], 1)  # gap 2 + 1 is no ground type of the quick layout (gaps 1-2)
    with pytest.raises(ConfigError, match="train_shift must be >= 0"):
        TrainConfig().with_overrides(["train_shift=-1"])


def test_sac_and_exit_runs_train_on_shifted_tasks_and_log_the_shift(tmp_path):
    pytest.importorskip("torch")
    from drystone.train.presets import get_preset
    from drystone.train.records import read_csv
    from drystone.train.runs import make_trainer

    runs = {
        "sac": get_preset("quick-sac").with_overrides(["train_gaps=1,1", "train_shift=1", "episodes=8",
                                                       "eval_every=0", "eval_episodes=1", "channels=4",
                                                       "batch_size=4"]),
        "exit": get_preset("quick-exit").with_overrides(["train_gaps=1,1", "train_shift=1", "episodes=8",
                                                         "eval_every=0", "exit_updates=5", "exit_rollouts=4"]),
    }
    for name, cfg in runs.items():
        tr = make_trainer(cfg, tmp_path / name, tensorboard=False)
        result = tr.run()
        tr.close()
        rows = read_csv(tmp_path / name / "episodes.csv")
        assert {r["gap"] for r in rows} == {"1"}, name
        assert {r["shift"] for r in rows} == {"0", "1"}, name
        assert set(result.last_eval["greedy"]) == {1, 2}, name  # evaluated on the unshifted tasks


def test_the_tip_centred_grid_sees_a_shifted_state_as_the_same_state():
    """``oi-tip`` windows of a state and of its translation agree wherever both lie on the grid, and the
    last block always sits in the window's middle column."""
    from drystone.encoders.grid import TipCentredGrid

    envs = [de.AssemblyEnv(de.make_config("exp5.1").with_(encoder="oi-tip")) for _ in range(2)]
    assert isinstance(envs[0].encoder, TipCentredGrid)
    width = envs[0].config.layout.width
    base = make_gap(envs[0].config.layout, 4)
    seen = []
    for env, task in zip(envs, (base, shifted_task(base, -5)), strict=True):
        obs, _ = env.reset(seed=0, options={"task": task})
        windows = [obs["observation"]]
        for name, k, j, i in KNOWN_RECIPES[4][:-1]:
            st = env.state
            d = Decoded(st.robot, False, st.last_element, env.action_set.support_type(st.structure, st.last_element),
                        env.config.blocks.index(name), j, i, k)
            obs, *_ = env.step(env.action_set.encode(st.structure, d))
            windows.append(obs["observation"])
            x = np.flatnonzero(obs["observation"][6:8].any(axis=(0, 2)))  # the "is last block" channels
            assert x.min() == width  # the last block's leftmost cell is in the middle column
        seen.append(windows)
    assert envs[0].observation_space["observation"].shape == (15, 2 * width + 1, envs[0].config.layout.height + 1)
    for a, b in zip(*seen, strict=True):
        both = (a[-1] > 0) & (b[-1] > 0)
        assert both.sum() > 0.7 * (a[-1] > 0).sum()
        assert np.array_equal(a[:-1][:, both], b[:-1][:, both])
        assert not np.array_equal(a[-1], b[-1])  # only the grid's edges moved


def test_the_local_grid_is_the_middle_of_the_tip_centred_window():
    """``oi-local`` (half width k = 8) equals the ``2k + 1`` middle columns of the ``oi-tip`` window at
    every state of random episodes, hides a far ground more than k columns from the last block, and
    rejects a half width below 1."""
    from drystone.encoders.grid import LOCAL_HALF_WIDTH, OrderIndependentGrid, TipCentredGrid, grid_encoder

    k = LOCAL_HALF_WIDTH
    env = de.AssemblyEnv(de.make_config("exp5.3").with_(encoder="oi-tip"))
    local = grid_encoder("oi-local", 30, 2, 2)
    w, h = env.config.layout.width, env.config.layout.height
    assert local.shape(w, h) == (15, 2 * k + 1, h + 1)
    assert de.AssemblyEnv(de.make_config("exp5.3").with_(encoder="oi-local")).observation_space[
        "observation"].shape == (15, 2 * k + 1, h + 1)
    rng = np.random.default_rng(3)
    env.reset(seed=3)
    for _ in range(150):
        assert np.array_equal(env.encoder(env.state)[:, w - k : w + k + 1], local(env.state))
        _, _, term, trunc, _ = env.step(int(rng.choice(env.unwrapped.legal_actions())))
        if term or trunc:
            env.reset()
    # the empty task of gap 12: the far ground (cells x <= 16) is 13 columns from the start ground (x = 29)
    env.reset(seed=0, options={"task": make_gap(env.config.layout, 12)})
    seen = local(env.state)
    assert (seen[8:10] == 1).any()  # "is ground" channels: the start ground is in view ...
    assert not (seen[8:10, : k - 1] == 1).any()  # ... and no ground to the left of it
    near = local.__class__(local.base, 20)(env.state)
    assert (near[8:10, : 20 - 1] == 1).any()  # a wider window shows the far ground
    with pytest.raises(ValueError, match="half_width"):
        TipCentredGrid(OrderIndependentGrid(), 0)


@pytest.mark.parametrize("k", [4, 5])
def test_the_narrow_local_grids_are_the_middle_of_the_tip_centred_window(k):
    """``oi-local4`` / ``oi-local5`` are the ``2k + 1`` middle columns of the ``oi-tip`` window."""
    from drystone.encoders.grid import NARROW_HALF_WIDTHS, grid_encoder

    assert k in NARROW_HALF_WIDTHS
    env = de.AssemblyEnv(de.make_config("exp5.3").with_(encoder="oi-tip"))
    narrow = grid_encoder(f"oi-local{k}", 30, 2, 2)
    w, h = env.config.layout.width, env.config.layout.height
    assert narrow.shape(w, h) == (15, 2 * k + 1, h + 1)
    rng = np.random.default_rng(k)
    env.reset(seed=k)
    for _ in range(60):
        assert np.array_equal(env.encoder(env.state)[:, w - k : w + k + 1], narrow(env.state))
        _, _, term, trunc, _ = env.step(int(rng.choice(env.unwrapped.legal_actions())))
        if term or trunc:
            env.reset()


def test_the_horizon_grid_hides_only_what_lies_beyond_its_reach_ahead():
    """``oi-horizon`` is the ``oi-tip`` window with the columns more than 8 ahead of the last block (on
    the far ground's side) zeroed, and equal to it elsewhere, at every state of random episodes."""
    from drystone.encoders.grid import (
        LOCAL_HALF_WIDTH,
        OrderIndependentGrid,
        TipCentredGrid,
        _far_side,
        grid_encoder,
    )

    a = LOCAL_HALF_WIDTH
    env = de.AssemblyEnv(de.make_config("exp5.3").with_(encoder="oi-tip"))
    horizon = grid_encoder("oi-horizon", 30, 2, 2)
    w = env.config.layout.width
    rng = np.random.default_rng(5)
    env.reset(seed=5)
    for _ in range(150):
        full, seen = env.encoder(env.state), horizon(env.state)
        assert _far_side(env.state) == -1  # exp 5.3 builds from the right-hand ground to the left
        assert np.array_equal(seen[:, w - a :], full[:, w - a :])
        assert not seen[:, : w - a].any()
        _, _, term, trunc, _ = env.step(int(rng.choice(env.unwrapped.legal_actions())))
        if term or trunc:
            env.reset()
    # the empty task of gap 12: the start ground in view, the far ground (13 columns ahead) not
    env.reset(seed=0, options={"task": make_gap(env.config.layout, 12)})
    seen = horizon(env.state)
    assert (seen[8:10] == 1).any() and not (seen[8:10, : w - a] == 1).any()
    assert (env.encoder(env.state)[8:10, : w - a] == 1).any()
    with pytest.raises(ValueError, match="not both"):
        TipCentredGrid(OrderIndependentGrid(), 4, 4)
    with pytest.raises(ValueError, match="ahead"):
        TipCentredGrid(OrderIndependentGrid(), ahead=0)


def test_the_far_side_follows_the_grounds():
    """``_far_side`` is +1 when the other ground lies to the right of the start ground."""
    from drystone.encoders.grid import _far_side
    from drystone.game.state import BuildState

    task = make_gap(de.make_config("exp5.3").layout, 6)
    assert _far_side(BuildState(task.structure, task, 0, 0)) == -1
    flipped = type(task)(task.structure, 1 - task.start_ground, task.gap, None)
    assert _far_side(BuildState(task.structure, flipped, 0, 0)) == 1
