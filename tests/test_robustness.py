"""Robustness evaluation (issue 15): every perturbation is a flag and a Python argument, and does what it
says — a forced prefix is really taken, at ε = 1 every action is random, a weaker robot changes the
verdict of a known structure — the closed-loop planner replans, and recorded episodes replay to what
was recorded."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import slow_clock
from drystone.envs import AssemblyEnv, make_config
from drystone.game import replay
from drystone.game.perturb import Perturbation, feasible_mask, recorded_episode
from drystone.plan.closed_loop import closed_loop
from drystone.sim import Structure, catalogue
from drystone.sim.physics import Physics


def test_bad_perturbations_are_errors() -> None:
    for kw, word in (({"forced": -1}, "forced"), ({"noise": 1.5}, "noise"), ({"robot_force": 0.0}, "robot_force"),
                     ({"robot_torque": -1.0}, "robot_torque"), ({"friction": float("nan")}, "friction"),
                     ({"prefix": (-3,)}, "prefix")):
        with pytest.raises(ValueError, match=word):
            Perturbation(**kw)  # type: ignore[arg-type]


def test_the_choices_depend_on_seed_and_episode_only() -> None:
    p = Perturbation(forced=2, noise=0.5, seed=3)
    mask = np.ones(50, dtype=np.int8)

    def draws(index: int) -> list[int | None]:
        rng = p.generator(index)
        return [p.override(t, lambda: mask, rng) for t in range(20)]

    assert draws(7) == draws(7)
    assert draws(7) != draws(8)
    assert all(a is not None for a in draws(7)[:2])  # the forced start
    assert Perturbation.from_meta(p.to_meta()) == p


def test_noise_one_replaces_every_action_and_noise_zero_none() -> None:
    mask = np.zeros(30, dtype=np.int8)
    mask[[3, 7, 11]] = 1
    rng = np.random.default_rng(0)
    always = Perturbation(noise=1.0)
    assert all(always.override(t, lambda: mask, rng) in (3, 7, 11) for t in range(200))
    never = Perturbation(noise=0.0, forced=0)
    assert all(never.override(t, lambda: mask, rng) is None for t in range(200))


def test_a_weaker_robot_changes_the_verdict_of_a_known_structure() -> None:
    """The 3-hexagon arch across gap 3 needs a robot force of (2.05, 8.90) (README): it stands with the
    setups' robots and falls with robots bounded by 5."""
    hexagon = catalogue("hexagon")

    def arch(physics: Physics) -> Structure:
        s = Structure.empty(20, 15, physics).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
        s = s.place_relative(1, 0, hexagon, 0, 0).structure
        s = s.place_relative(2, 0, hexagon, 0, 5).structure
        return s.place_relative(3, 0, hexagon, 0, 1, held_by=0).structure

    assert arch(Physics()).is_stable()
    weak = Perturbation(robot_force=5.0).physics(Physics())
    assert weak.robot_max_force == (5.0, 5.0)
    assert not arch(weak).is_stable()
    assert arch(Perturbation(robot_force=9.0).physics(Physics())).is_stable()


def test_the_perturbed_layout_carries_the_physics() -> None:
    cfg = make_config("exp5.3")
    layout = Perturbation(robot_force=7.0, friction=0.4, robot_torque=2.0).layout(cfg.layout)
    s = layout.make(5).structure  # type: ignore[attr-defined]
    assert s.physics.robot_max_force == (7.0, 7.0) and s.physics.friction == 0.4
    assert s.physics.robot_max_torque == 2.0
    assert Perturbation(noise=0.3).layout(cfg.layout) is cfg.layout


def test_random_replacements_are_feasible_placements() -> None:
    env = AssemblyEnv(make_config("exp5.3"))
    env.reset(options={"gap": 5})
    assert env.state is not None
    feasible = feasible_mask(env.action_set, env.state, env.state.robot)
    raw = env.action_set.mask(env.state.structure, env.state.robot, env.state.task.start_ground, False)
    assert feasible.sum() > 0 and np.all(feasible <= raw) and feasible.sum() < raw.sum()


def test_the_closed_loop_planner_takes_a_forced_prefix_and_replans() -> None:
    """A first action that is not the plan's is taken; the planner plans again from there and finishes
    the bridge (for some such first action), and the executed episode replays to a success."""
    from drystone.plan import plan
    from drystone.plan.planner import plan_actions

    env = AssemblyEnv(make_config("exp5.3"))
    task = env.config.layout.make(4)
    env.reset(options={"task": task})
    assert env.state is not None
    found = plan(task.structure, env.config.block_shapes, "last", task.start_ground, 10.0, 0).plan
    assert found is not None
    planned_first = plan_actions(found, env)[0]
    env.reset(options={"task": task})
    others = [int(a) for a in np.flatnonzero(feasible_mask(env.action_set, env.state, 0)) if a != planned_first]
    recovered = None
    for first in others[:12]:
        p = Perturbation(prefix=(first,))
        r = closed_loop(env, task, p, budget=10.0)
        assert r.steps[0][2] == first and r.steps[0][4] is True and r.replaced == 1
        if r.success:
            recovered = (first, p, r)
            break
    assert recovered is not None, "no recovery from 12 different first actions"
    first, p, r = recovered
    assert r.plans == 2  # the first plan was abandoned for a new one
    episode = recorded_episode(env.action_set, r.steps, p, 0, "success", "planner")
    assert replay(episode).outcome.value == "success"
    assert episode.meta["replaced_steps"] == [1]
    assert episode.actions[0].placement is not None


def test_the_closed_loop_planner_without_perturbation_builds_the_bridge() -> None:
    env = AssemblyEnv(make_config("exp5.3"))
    r = closed_loop(env, env.config.layout.make(6), None, budget=20.0)
    assert r.success and r.plans == 1 and r.replaced == 0


# ---------------------------------------------------------------------------- learners and the CLI
torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from drystone.train.presets import get_preset
    from drystone.train.runs import make_trainer

    where = tmp_path_factory.mktemp("robust") / "run"
    cfg = get_preset("quick-exit").with_overrides(["episodes=16", "exit_rollouts=8", "exit_updates=40",
                                                   "eval_every=0", "threads=1"])
    tr = make_trainer(cfg, where, tensorboard=False)
    tr.run()
    tr.close()
    return where


def test_a_forced_prefix_is_really_taken_by_a_learner(run_dir: Path) -> None:
    from drystone.train.checkpoints import load_policy
    from drystone.train.evaluation import evaluate_learners

    pol = load_policy(run_dir / "checkpoint.pt")
    env = pol.env
    env.reset(options={"gap": 2})
    legal = np.flatnonzero(feasible_mask(env.action_set, env.state, 0))
    prefix = (int(legal[0]),)
    seen: list[tuple[int, bool]] = []
    evaluate_learners(env, pol.observer, pol.learners, [2], {"greedy": 3}, 0, perturbation=Perturbation(prefix=prefix),
                      on_episode=lambda p, g, i, r, steps: seen.extend((s[2], s[4]) for s in steps[:2]))
    firsts = seen[0::2]
    assert all(a == prefix[0] and was for a, was in firsts)
    assert all(not was for _, was in seen[1::2])  # after the prefix the learner acts


def test_at_noise_one_every_action_of_a_learner_is_random(run_dir: Path) -> None:
    from drystone.train.robustness import evaluate_checkpoint

    steps_seen: list[bool] = []
    from drystone.train.checkpoints import load_policy
    from drystone.train.evaluation import evaluate_learners

    pol = load_policy(run_dir)  # the run directory names its checkpoint
    assert pol.episode == load_policy(run_dir / "checkpoint.pt").episode
    evaluate_learners(pol.env, pol.observer, pol.learners, [1, 2], {"greedy": 4}, 0,
                      perturbation=Perturbation(noise=1.0), on_episode=lambda p, g, i, r, s: steps_seen.extend(x[4] for x in s))
    assert steps_seen and all(steps_seen)
    clean = evaluate_checkpoint(pol, Perturbation(), [1, 2], 2)
    assert set(clean.success) == {1, 2}


def test_recorded_failures_replay_to_failures(run_dir: Path, tmp_path: Path) -> None:
    from drystone.sim.episode_file import load_episode
    from drystone.train.robustness import evaluate_checkpoint

    cell = evaluate_checkpoint(run_dir, Perturbation(noise=1.0, robot_force=3.0), [1, 2], 4, record="all",
                               record_dir=tmp_path)
    assert len(cell.recorded) == 8
    for path in cell.recorded:
        ep = load_episode(path)
        assert ep.physics.robot_max_force == (3.0, 3.0)
        assert ep.meta["perturbation"] == {"noise": 1.0, "robot_force": 3.0}
        outcome = replay(ep, strict=False).outcome.value
        assert outcome == ep.meta["outcome"] or (ep.meta["outcome"] == "failure" and outcome != "success"), path


def test_eval_cli_with_perturbations(run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from drystone.cli import main

    assert main(["eval", str(run_dir), "--episodes", "3", "--forced", "1", "--record", str(tmp_path / "rec"),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["perturbation"] == {"forced": 1} and report["greedy"]["episodes_per_gap"] == 3
    assert all(Path(p).is_file() for p in report["recorded"])
    for argv, word in ((["--noise", "2"], "--noise"), (["--robot-force", "-1"], "--robot-force"),
                       (["--prefix", "a,b"], "--prefix"), (["--record-all"], "--record")):
        assert main(["eval", str(run_dir), *argv]) == 2
        err = capsys.readouterr().err
        assert word in err and len(err.strip().splitlines()) == 1


def test_robustness_sweep_writes_and_resumes(run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from drystone.cli import main

    argv = ["robustness", "--agent", f"exit={run_dir}", "--planner", "--setup", "quick", "--kind", "forced",
            "--levels", "0,1", "--episodes", "2", "--planner-budget", "2", "--out", str(tmp_path / "r")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "| exit | 1 |" in out and "| planner (closed loop) | 0 |" in out
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert len(doc["cells"]) == 4
    assert (tmp_path / "r" / "robustness.png").stat().st_size > 0
    before = (tmp_path / "r" / "results.json").read_text()
    assert main(argv) == 0  # everything done: nothing is evaluated again
    capsys.readouterr()
    assert json.loads((tmp_path / "r" / "results.json").read_text())["cells"] == json.loads(before)["cells"]
    other = [a if a != "2" or argv[i - 1] != "--episodes" else "3" for i, a in enumerate(argv)]
    assert main(other) == 2  # other settings into the same folder: refused, nothing overwritten
    assert "holds a sweep" in capsys.readouterr().err
    assert json.loads((tmp_path / "r" / "results.json").read_text())["cells"] == json.loads(before)["cells"]
    assert main(["robustness", "--planner", "--setup", "quick", "--kind", "wobble", "--out", str(tmp_path / "x")]) == 2
    assert "--kind wobble" in capsys.readouterr().err
    budgets = [a if a != "2" or argv[i - 1] != "--planner-budget" else "3" for i, a in enumerate(argv)]
    assert main(budgets) == 2  # the planner's cells were made with 2 s a call: refused, nothing overwritten
    assert "holds planner cells made with a budget of 2.0 s" in capsys.readouterr().err
    assert json.loads((tmp_path / "r" / "results.json").read_text())["cells"] == json.loads(before)["cells"]


def test_a_planner_sweep_with_an_lp_budget_is_the_same_on_a_slow_machine(tmp_path: Path, monkeypatch,
                                                                          capsys: pytest.CaptureFixture[str]) -> None:
    """``--planner-lp N``: every planner call stops after N LP solves and has no time limit, so on a
    clock that reads a second later at every call the cells (and recorded episodes) are this machine's."""
    from drystone.cli import main

    def argv(out: Path) -> list[str]:
        return ["robustness", "--planner", "--setup", "exp5.3", "--gaps", "5,6", "--kind", "noise", "--levels",
                "0.3", "--episodes", "2", "--planner-lp", "3000", "--record", "all", "--out", str(out)]

    assert main(argv(tmp_path / "fast")) == 0
    capsys.readouterr()
    slow_clock(monkeypatch)
    assert main(argv(tmp_path / "slow")) == 0
    capsys.readouterr()
    fast, slow = (json.loads((tmp_path / d / "results.json").read_text()) for d in ("fast", "slow"))
    assert fast["planner_lp"] == 3000 and fast["planner_budget"] is None
    assert [c["success"] for c in fast["cells"]] == [c["success"] for c in slow["cells"]]
    assert sum(fast["cells"][0]["success"].values()) > 0
    names = sorted(p.name for p in (tmp_path / "fast" / "episodes").rglob("*.json"))
    assert names and names == sorted(p.name for p in (tmp_path / "slow" / "episodes").rglob("*.json"))
    for name in names:
        a = json.loads(next((tmp_path / "fast" / "episodes").rglob(name)).read_text())
        b = json.loads(next((tmp_path / "slow" / "episodes").rglob(name)).read_text())
        assert a["actions"] == b["actions"], name
    assert main(argv(tmp_path / "bad")[:-4] + ["--planner-lp", "0", "--out", str(tmp_path / "bad")]) == 2
    assert "--planner-lp must be a positive number of LP solves" in capsys.readouterr().err


def test_plan_closed_loop_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from drystone.cli import main

    code = main(["plan", "--gap", "2", "--setup", "quick", "--closed-loop", "--forced", "1", "-o", str(tmp_path / "e.json")])
    out = capsys.readouterr()
    assert code in (0, 1) and "closed loop, forced=1" in out.out + out.err
    if code == 0:
        ep = json.loads((tmp_path / "e.json").read_text())
        assert ep["meta"]["replaced_steps"] == [1]
    assert main(["plan", "--gap", "2", "--setup", "quick", "--noise", "0.1", "-o", str(tmp_path / "f.json")]) == 2
    assert "--closed-loop" in capsys.readouterr().err
