"""The rules layer decides every placement's outcome once: the Gymnasium env, the episode replay and
the planner's expander, driven through the same random action sequences, agree step by step."""

from __future__ import annotations

import numpy as np
import pytest

from drystone.envs import AssemblyEnv, make_config
from drystone.game import BuildState, Outcome, apply, decoded_action, replay, simultaneous_round, to_action
from drystone.plan.search import Expander
from drystone.sim import Action, EpisodeRecorder, Structure, catalogue
from drystone.sim.structure import default_solver
from drystone.tasks.layouts import gap_range


def _key(s: Structure) -> tuple[object, ...]:
    blocks = tuple((b.shape.name, b.offset) for b in s.blocks)
    return blocks, s.holds


def _random_episode(seed: int, setup: str) -> tuple[AssemblyEnv, list[tuple[BuildState, int, str, Structure]]]:
    """A random episode of legal actions; on odd seeds the mask removes colliding placements (longer
    episodes that end in falling releases or successes), on even seeds it does not (collisions and
    blocks outside the grid)."""
    env = AssemblyEnv(make_config(setup, encoder="none", remove_colliding=bool(seed % 2)))
    rng = np.random.default_rng(seed)
    lo, hi = gap_range(env.config.layout) or (1, 1)
    _, info = env.reset(seed=seed, options={"gap": int(rng.integers(lo, min(hi, 7) + 1))})
    steps = []
    while True:
        st = env.state
        assert st is not None
        legal = np.flatnonzero(info["action_mask"])
        a = int(rng.choice(legal))
        before = st
        _, _, term, trunc, info = env.step(a)
        assert env.state is not None
        steps.append((before, a, info["event"], env.state.structure))
        if term or trunc:
            return env, steps


@pytest.mark.parametrize("seed", range(12))
def test_env_replay_and_expander_agree_on_random_episodes(seed: int) -> None:
    env, steps = _random_episode(seed, "exp5.3" if seed % 4 < 2 else "exp5.1")
    aset = env.action_set
    rec = EpisodeRecorder(steps[0][0].structure)
    ex = Expander(aset.block_shapes, "last", start_ground=steps[0][0].task.start_ground)
    events = set()
    for before, a, event, after in steps:
        action = to_action(before, aset, a, np.ones(aset.n, np.int8))
        assert action is not None and action.placement is not None
        rec.record(action)
        # the planner's expander: the same transition
        shape = next(i for i, sh in enumerate(aset.block_shapes) if sh is action.placement.shape)
        t = ex.transition(before.structure, before.robot, shape, action.placement.offset)
        if event in ("timeout", "no_legal_action"):
            event = "placed"  # env-level endings; the rules saw a plain placement
        assert t.event == event
        assert _key(t.structure) == _key(after)
        events.add(event)
    # the episode replay of the same actions
    r = replay(rec.spec(), strict=False)
    assert len(r.frames) == len(steps) + 1
    for frame, (_, _, event, after) in zip(r.frames[1:], steps):
        want = {"success": Outcome.SUCCESS, "unstable_release": Outcome.FAILURE, "collision": Outcome.FAILURE,
                "out_of_bounds": Outcome.FAILURE}.get(event, Outcome.OK)
        assert frame.outcome is want
        assert _key(frame.structure) == _key(after)


def test_random_episodes_cover_every_outcome() -> None:
    seen = set()
    for seed in range(60):
        _, steps = _random_episode(seed, "exp5.1" if seed % 4 < 2 else "quick")
        seen |= {e for _, _, e, _ in steps}
    assert {"placed", "unstable_release", "collision", "out_of_bounds", "success"} <= seen


def test_known_solution_is_a_success_everywhere() -> None:
    """The linkh-hexagon-linkh arch of gap 3 through the rules, the replay and the env."""
    setup = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    moves = [(0, "linkh", (8, 0)), (1, "hexagon", (7, 0)), (0, "linkh", (5, 0))]
    s = setup
    stands = default_solver().solves  # noqa: F841 - the default solver exists
    events = []
    for robot, name, off in moves:
        t = apply(s, Action.place(robot, catalogue(name), off), lambda x: x.is_stable())
        events.append(t.event)
        s = t.structure
    assert events == ["placed", "placed", "success"] and s.holds == (-1, -1)
    rec = EpisodeRecorder(setup)
    for robot, name, off in moves:
        rec.place(robot, catalogue(name), off)
    assert replay(rec.spec()).success


def test_release_that_falls_and_unheld_block_that_falls() -> None:
    g = Structure.empty(15, 10).add_ground([(5, 0, 1)])
    s = g.place(catalogue("linkh"), (6, 1), held_by=0).structure  # hangs beside the ground, held
    stands = lambda x: x.is_stable()  # noqa: E731
    assert not stands(s.release(0))
    assert apply(s, Action.release(0), stands).event == "unstable_release"
    assert apply(s, Action.place(0, catalogue("hexagon"), (10, 3)), stands).event == "unstable_release"
    t = apply(g, Action.place(1, catalogue("linkh"), (6, 1), hold=False), stands)
    assert t.event == "falls_unheld" and t.failure
    two = g.add_ground([(12, 0, 1)])
    assert apply(two, Action.stay(1), stands).event == "stayed"
    assert apply(g, Action.stay(1), stands).event == "success"  # one ground: connected, and it stands


def test_simultaneous_round_dynamic_collision_and_illegal() -> None:
    g = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    stands = lambda x: x.is_stable()  # noqa: E731
    hexa = catalogue("hexagon")
    same = {0: Action.place(0, hexa, (7, 0)), 1: Action.place(1, hexa, (7, 0))}
    rnd = simultaneous_round(g, same, stands)
    assert rnd.failure and rnd.events == {0: "placed", 1: "collision"}
    rnd = simultaneous_round(g, {0: None, 1: Action.place(1, hexa, (7, 0))}, stands)
    assert rnd.failure and rnd.events == {0: "illegal", 1: "not_placed"}
    assert rnd.step_outcome(1).failure is False and rnd.structure is g
    rnd = simultaneous_round(g, {0: Action.stay(0), 1: Action.place(1, hexa, (7, 0))}, stands)
    assert not rnd.failure and rnd.events == {0: "stayed", 1: "placed"}
    assert rnd.step_outcome(0).action == "stay" and rnd.structure.holds == (-1, 0)


def test_decoded_action_matches_the_env_placement() -> None:
    env = AssemblyEnv(make_config("exp5.3", encoder="none"))
    _, info = env.reset(seed=3, options={"gap": 4})
    assert env.state is not None
    s = env.state.structure
    for a in np.flatnonzero(info["action_mask"]).tolist():
        d = env.action_set.decode(s, a, env.state.task.start_ground)
        action = decoded_action(s, env.action_set, d)
        assert action.placement is not None
        if s.check_cells(action.placement.cells).value == "ok":
            break
    env.step(a)
    assert env.state.structure.n_blocks == 1
    assert action.placement is not None and env.state.structure.blocks[0].offset == action.placement.offset


# --------------------------------------------------------------------------- remembered verdicts


def test_remembered_verdicts_equal_the_lp_and_tell_structures_apart() -> None:
    """``VerdictMemo`` answers every release check of random episodes as a fresh LP does, answers a
    structure it has seen from memory, and keeps structures with other holds, other gaps or another
    friction apart; ``capacity`` bounds what it keeps (0: nothing)."""
    from drystone.game import VerdictMemo, verdict_key
    from drystone.sim.physics import StaticsSolver

    memo = VerdictMemo(StaticsSolver(), capacity=100_000)
    fresh = StaticsSolver(warm=False)
    env = AssemblyEnv(make_config("exp5.3", encoder="none", remove_colliding=True))
    rng = np.random.default_rng(11)
    checked, stable = 0, 0
    for episode in range(60):
        env.reset(seed=episode, options={"gap": int(rng.integers(1, 8))})
        while env.state is not None and not env.state.done:
            s = env.state.structure
            for r in range(len(s.holds)):
                if s.holds[r] >= 0:
                    released = s.release(r)
                    truth = released.is_stable(fresh)
                    assert memo(released) is truth
                    checked += 1
                    stable += truth
            env.step(int(rng.choice(env.unwrapped.legal_actions())))
    assert memo.hits > 0 and memo.misses == len(memo) and 0 < stable < checked
    # the same blocks, other holds / another gap / another friction: other keys
    env.reset(seed=0, options={"gap": 3})
    env.step(int(env.unwrapped.legal_actions()[0]))
    s = env.state.structure
    assert s.holds[0] >= 0
    assert verdict_key(s) != verdict_key(s.release(0))
    b = s.blocks[0]
    again = env.state.task.structure.place(b.shape, b.offset, held_by=0).structure
    assert verdict_key(again) == verdict_key(s)  # the same task, block and holds: the same key
    slippery = env.state.task.structure.place(b.shape, b.offset, held_by=0, friction=0.1).structure
    assert verdict_key(slippery) != verdict_key(s)
    env.reset(seed=0, options={"gap": 4})
    env.step(int(env.unwrapped.legal_actions()[0]))
    t = env.state.structure
    assert [(c.shape.name, c.offset) for c in t.blocks] == [(c.shape.name, c.offset) for c in s.blocks]
    assert verdict_key(t) != verdict_key(s)  # other grounds
    # bounded
    small = VerdictMemo(StaticsSolver(), capacity=3)
    none = VerdictMemo(StaticsSolver(), capacity=0)
    states = []
    env.reset(seed=1, options={"gap": 6})
    while not env.state.done:
        states.append(env.state.structure.release_all())
        env.step(int(env.unwrapped.legal_actions()[0]))
    for st in states:
        assert small(st) is none(st) is st.is_stable(fresh)
    assert len(small) == min(3, len(set(map(verdict_key, states)))) and len(none) == 0
