"""Planner: plans replay to success, small gaps are solved, transpositions merge, seeds reproduce."""

from __future__ import annotations

import numpy as np
import pytest

import drystone.envs as de
from conftest import slow_clock
from drystone.game.replay import replay
from drystone.plan import MCTS, BeamSearch, Expander, Plan, plan, plan_actions, plan_episode
from drystone.sim import catalogue


def replay_in_env(setup: str, gap: int, found: Plan, mode: str = "last") -> dict:
    env = de.AssemblyEnv(de.make_config(setup, mode=mode))
    env.reset(seed=0, options={"gap": gap})
    info = {}
    actions = plan_actions(found, env)
    for t, a in enumerate(actions):
        assert env._mask[a] == 1, f"step {t}: the planned action is not in the mask"
        _, _, terminated, truncated, info = env.step(a)
        assert not truncated
        assert terminated == (t == len(actions) - 1), f"step {t}: {info['event']}"
    return info


@pytest.mark.parametrize("gap", range(1, 7))
def test_beam_search_solves_small_gaps_on_exp51_and_replays(gap):
    cfg = de.make_config("exp5.1")
    task = cfg.layout.make(gap)
    result = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=30, algorithm="beam")
    assert result.plan is not None, f"gap {gap} not solved: {result.attempts}"
    assert replay_in_env("exp5.1", gap, result.plan)["event"] == "success"
    assert result.plan.structure.connected and result.plan.structure.is_stable()


def test_mcts_plans_replay_too():
    cfg = de.make_config("exp5.3")
    task = cfg.layout.make(5)
    found = MCTS(cfg.block_shapes, start_ground=task.start_ground, seed=1).search(task.structure, time_budget=30)
    assert isinstance(found, Plan)
    assert replay_in_env("exp5.3", 5, found)["event"] == "success"


def test_any_support_mode_plans_replay():
    cfg = de.make_config("exp5.1", mode="any")
    task = cfg.layout.make(4)
    result = plan(task.structure, cfg.block_shapes, mode="any", start_ground=task.start_ground, budget=30)
    assert result.plan is not None
    assert replay_in_env("exp5.1", 4, result.plan, mode="any")["event"] == "success"


def test_same_seed_same_plan():
    cfg = de.make_config("exp5.3")
    task = cfg.layout.make(7)
    a = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=30, seed=3)
    b = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=30, seed=3)
    assert a.plan is not None and b.plan is not None
    assert a.plan.moves == b.plan.moves


def test_transposition_key_merges_two_orders():
    cfg = de.make_config("exp5.1")
    s = cfg.layout.make(8).structure
    h = catalogue("hexagon")
    one = s.place(h, (3, 0)).structure.place(h, (8, 0)).structure
    two = s.place(h, (8, 0)).structure.place(h, (3, 0)).structure
    ex = Expander(cfg.block_shapes, mode="any")
    assert ex.key(one, 0) == ex.key(two, 0)
    assert ex.key(one, 0) != ex.key(one, 1)
    assert Expander(cfg.block_shapes, mode="last").key(one, 0) != Expander(cfg.block_shapes, mode="last").key(two, 0)
    # and the search uses it: in "any" mode many children are merged
    res = BeamSearch(cfg.block_shapes, mode="any", beam_width=8, max_blocks=3).search(s, time_budget=20)
    stats = res.stats if isinstance(res, Plan) else res
    assert stats.merged > 0


def test_plan_episode_replays_to_success():
    cfg = de.make_config("exp5.3")
    task = cfg.layout.make(10)
    result = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=60)
    assert result.plan is not None
    spec = plan_episode(task.structure, result.plan, cfg.block_shapes, gap=10, source="drystone plan")
    rep = replay(spec)
    assert rep.outcome.value == "success"
    assert len(spec.actions) == result.plan.n_blocks


def test_unsolvable_budget_reports_stats():
    cfg = de.make_config("exp5.3")
    task = cfg.layout.make(19)
    result = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=0.05)
    assert result.plan is None and result.attempts
    assert np.isfinite(result.attempts[0].best_dstar)


def test_plan_cli_writes_a_verified_episode(tmp_path, capsys):
    from drystone.cli import main
    from drystone.sim.episode_file import load_episode

    out = tmp_path / "bridge.json"
    assert main(["plan", "--gap", "4", "--setup", "exp5.1", "-o", str(out), "--budget", "30"]) == 0
    assert "4 blocks" in capsys.readouterr().out
    assert replay(load_episode(out)).outcome.value == "success"
    assert main(["plan", "--gap", "40", "--setup", "exp5.1", "-o", str(out)]) == 2
    assert "--gap must be in 1..10" in capsys.readouterr().err
    assert main(["plan", "--gap", "3", "--setup", "nope", "-o", str(out)]) == 2
    assert main(["plan", "--gap", "19", "--setup", "exp5.3", "-o", str(tmp_path / "x.json"), "--budget", "0.05"]) == 1
    assert "closest approach" in capsys.readouterr().err


def test_plan_help_documents_the_options(capsys):
    from drystone.cli import main

    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    text = capsys.readouterr().out
    for word in ("--gap", "--setup", "--mode", "--budget", "--seed", "--gif", "--html", "drystone.episode/1"):
        assert word in text


def test_demonstrations_are_environment_transitions():
    from drystone.plan.demos import demonstrations

    cfg = de.make_config("exp5.1")
    trans = list(demonstrations(cfg, gaps=[2, 4], budget=20))
    assert trans and trans[-1].done and trans[-1].reward > 4  # ends in the success bonus
    assert all(t.mask[t.action] == 1 for t in trans)
    assert sum(t.done for t in trans) == 2
    assert trans[0].obs.shape == (14, 21, 16)


def test_demonstrations_with_an_lp_budget_do_not_depend_on_the_machines_speed(monkeypatch):
    """With ``lp_budget`` a gap is planned by LP solves alone: on a clock that reads a second later at
    every call (a machine 1 000× slower) the demonstrations are those of this machine, where a
    seconds budget finds none."""
    from drystone.plan.demos import demonstrations
    from drystone.train.config import TrainConfig

    cfg = de.make_config("exp5.3")
    fast = list(demonstrations(cfg, gaps=[6], budget=5, lp_budget=3000))
    assert fast and fast[-1].done
    slow_clock(monkeypatch)
    assert list(demonstrations(cfg, gaps=[6], budget=5)) == []
    slow = list(demonstrations(cfg, gaps=[6], budget=5, lp_budget=3000))
    assert [t.action for t in slow] == [t.action for t in fast]
    assert all(np.array_equal(a.obs, b.obs) for a, b in zip(slow, fast, strict=True))
    # a preset that plans by LP solves goes back to seconds when only demo_budget is overridden
    base = TrainConfig(demos="both", demo_lp=15000)
    assert base.with_overrides(["demo_budget=20"]).demo_lp == 0
    assert base.with_overrides(["demo_budget=20", "demo_lp=100"]).demo_lp == 100


# ------------------------------------------------------------------ the search registry
def test_a_registered_search_plans_through_plan():
    from drystone.plan import SEARCHES, Heuristic, SearchProblem, register_search

    made: list[SearchProblem] = []

    def flat_beam(problem: SearchProblem) -> BeamSearch:
        made.append(problem)
        weights = Heuristic(dstar=1.0, force=0.5, sides=0.1, height=0.0)
        return BeamSearch(problem.shapes, problem.mode, beam_width=8, children_per_node=4,
                          max_blocks=problem.max_blocks, heuristic=weights, seed=problem.seed,
                          start_ground=problem.start_ground)

    register_search("test-flat-beam", flat_beam)
    try:
        with pytest.raises(ValueError, match="already registered"):
            register_search("test-flat-beam", flat_beam)
        cfg = de.make_config("exp5.1")
        task = cfg.layout.make(2)
        result = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=30, seed=2,
                      algorithm="test-flat-beam", max_blocks=cfg.max_blocks)
        assert result.plan is not None and len(result.attempts) == 1
        assert made[0].seed == 2 and made[0].start_ground == task.start_ground and made[0].max_blocks == 30
        assert replay_in_env("exp5.1", 2, result.plan)["event"] == "success"
    finally:
        del SEARCHES["test-flat-beam"]


def test_builtin_searches_are_registered_and_unknown_names_fail():
    from drystone.plan import SEARCHES

    assert list(SEARCHES)[:3] == ["portfolio", "beam", "mcts"]
    cfg = de.make_config("quick")
    task = cfg.layout.make(1)
    with pytest.raises(ValueError, match="unknown search 'nope'; registered: portfolio, beam, mcts"):
        plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=1, algorithm="nope")


def test_plan_cli_rejects_an_unknown_search(tmp_path, capsys):
    from drystone.cli import main

    out = str(tmp_path / "x.json")
    assert main(["plan", "--gap", "2", "--setup", "quick", "--algorithm", "nope", "-o", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown search" in err and "portfolio" in err


def test_plan_gap_is_what_the_cli_plans():
    from drystone.plan import plan_gap

    r = plan_gap("quick", 2, budget=30)
    assert r.found and r.episode is not None and r.best_dstar == 0.0
    assert r.episode.meta["title"] == f"quick, gap 2: {r.n_blocks} blocks"
    assert replay(r.episode).outcome.value == "success"
    with pytest.raises(ValueError, match="gaps must be in 1..2"):
        plan_gap("quick", 3)
    with pytest.raises(ValueError, match="unknown search"):
        plan_gap("quick", 1, algorithm="nope")
    miss = plan_gap("exp5.3", 19, budget=0.05)
    assert not miss.found and miss.episode is None and "closest approach" in miss.message


def test_a_rank_hook_orders_the_children() -> None:
    """With a rank hook the expander builds the candidates in the hook's order (highest first): a hook
    that prefers one candidate makes it the first child, whatever the heuristic thinks of it."""
    from drystone.envs.registration import make_config
    from drystone.plan.search import Expander

    cfg = make_config("exp5.3")
    task = cfg.layout.make(6)
    plain = Expander(cfg.block_shapes, "last", start_ground=task.start_ground)
    kids = plain.children(task.structure, 0, 6)
    assert len(kids) >= 3
    favourite = kids[-1].move  # the heuristic's sixth choice

    def rank(structure, robot, moves):
        return [1.0 if m == favourite else 0.0 for m in moves]

    ranked = Expander(cfg.block_shapes, "last", start_ground=task.start_ground, rank=rank)
    first = ranked.children(task.structure, 0, 2)
    assert first[0].move == favourite and len(first) == 2


def test_a_budget_of_lp_solves_gives_the_same_plan_on_a_slow_machine(monkeypatch):
    """``lp_budget``: the search ends by LP solves, not seconds, so a machine's speed cannot change its
    plan — a fake clock that makes every reading a second later ends a 30 s search at once, not this."""
    import math


    cfg = de.make_config("exp5.3")
    task = cfg.layout.make(12)
    args = (task.structure, cfg.block_shapes)
    kw = {"start_ground": task.start_ground, "seed": 0}
    free = plan(*args, budget=60, **kw)
    assert free.plan is not None
    need = free.lp_solves
    exact = plan(*args, budget=math.inf, lp_budget=need, **kw)
    assert exact.plan is not None and exact.plan.moves == free.plan.moves and exact.lp_solves == need
    short = plan(*args, budget=math.inf, lp_budget=need // 2, **kw)
    assert short.plan is None and short.lp_solves == need // 2  # never a solve more than the budget
    slow_clock(monkeypatch)
    assert plan(*args, budget=30, **kw).plan is None  # seconds: the slow machine finds nothing
    slow = plan(*args, budget=math.inf, lp_budget=need, **kw)
    assert slow.plan is not None and slow.plan.moves == free.plan.moves


def test_plan_cli_with_an_lp_budget_writes_the_same_plan_on_a_slow_machine(tmp_path, monkeypatch, capsys):
    """``drystone plan --lp-budget N``: no time limit unless ``--budget`` is given, the same episode
    on a clock that reads a second later at every call, and one-line errors for bad budgets."""
    from drystone.cli import main

    fast, slow = tmp_path / "fast.json", tmp_path / "slow.json"
    assert main(["plan", "--gap", "6", "--lp-budget", "3000", "-o", str(fast)]) == 0
    assert "LP solves" in capsys.readouterr().out
    slow_clock(monkeypatch)
    assert main(["plan", "--gap", "6", "--lp-budget", "3000", "-o", str(slow)]) == 0
    assert slow.read_bytes() == fast.read_bytes()
    # a time limit beside it binds on the slow machine, and the message names both budgets
    assert main(["plan", "--gap", "6", "--lp-budget", "3000", "--budget", "5", "-o", str(slow)]) == 1
    assert "no plan within 5 s or 3000 LP solves" in capsys.readouterr().err
    # --gaps and --closed-loop take it too
    assert main(["plan", "--gaps", "3-4", "--lp-budget", "3000", "-o", str(tmp_path / "many")]) == 0
    assert (tmp_path / "many" / "gap4.json").exists()
    assert main(["plan", "--gap", "4", "--closed-loop", "--lp-budget", "3000", "-o", str(tmp_path / "cl.json")]) == 0
    capsys.readouterr()
    for bad, word in (("0", "--lp-budget must be a positive number of LP solves"), ("-3", "--lp-budget must be")):
        assert main(["plan", "--gap", "6", "--lp-budget", bad, "-o", str(fast)]) == 2
        err = capsys.readouterr().err
        assert word in err and err.count("\n") == 1, err


def test_a_solve_limit_is_shared_by_the_solvers_that_hold_it():
    from drystone.sim import LPBudgetExhausted, SolveLimit, Structure, StaticsSolver

    s = Structure.empty(20, 15).add_ground([(10, 0, 1)])
    s = s.place_relative(0, 0, catalogue("hexagon"), 0, 0).structure
    limit = SolveLimit(3)
    a, b = StaticsSolver(limit=limit), StaticsSolver(warm=False, limit=limit)
    assert s.stability(solver=a).stable and s.stability(solver=b).stable and s.stability(solver=a).stable
    assert limit.remaining == 0
    with pytest.raises(LPBudgetExhausted):
        s.stability(solver=b)
    with pytest.raises(ValueError, match=">= 0"):
        SolveLimit(-1)
