"""Expert iteration: the apprentice's losses by hand, the planner's labels from mid-episode states, the
dataset, resume, bad values, and that it learns the quick task on every seed."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

pytest.importorskip("torch")

from conftest import slow_clock  # noqa: E402
from drystone.agents import ExItBatch, ExpertIteration, GridCodec, GridObservation, LearnerConfig  # noqa: E402
from drystone.agents.codecs import Observations  # noqa: E402
from drystone.envs import AssemblyEnv, AssemblyParallelEnv, make_config  # noqa: E402
from drystone.game import BuildState  # noqa: E402
from drystone.train.config import ConfigError  # noqa: E402
from drystone.train.environments import Observer  # noqa: E402
from drystone.train.exit import ExItTrainer, LabelledStates, PlannerLabels, state_key, target_position  # noqa: E402
from drystone.train.presets import get_preset  # noqa: E402
from drystone.train.records import read_csv  # noqa: E402
from drystone.train.runs import make_trainer, resume_trainer  # noqa: E402


class _Fixed(torch.nn.Module):
    """Logits (or values) given by hand, with one parameter so the optimiser has something to step."""

    def __init__(self, out: torch.Tensor) -> None:
        super().__init__()
        self.out = torch.nn.Parameter(out.clone())

    def forward(self, obs: Observations) -> torch.Tensor:
        return self.out


def test_losses_by_hand() -> None:
    # two states, two legal actions each; logits (0, ln 3): π = (1/4, 3/4)
    logits = torch.tensor([[0.0, math.log(3.0)], [0.0, math.log(3.0)]])
    value = torch.tensor([0.0, 0.0])  # σ = 1/2
    learner = ExpertIteration(_Fixed(logits), _Fixed(value), LearnerConfig(weight_decay=0.0), value_coef=0.5)
    obs = Observations(torch.zeros(2, 1), torch.ones(2, 2, dtype=torch.bool), None)
    # targets: action 0 for the first state, none for the second; values 1 and 0
    batch = ExItBatch(obs, torch.tensor([0, -1]), torch.tensor([1.0, 0.0]))
    lp, lv, m = learner.losses(batch)
    assert lp.item() == pytest.approx(math.log(4.0))  # −log(1/4), the second state has no target
    assert lv.item() == pytest.approx(math.log(2.0))  # BCE at σ = 1/2 for either target
    assert m["accuracy"] == 0.0  # the mode is action 1
    before = learner.actor.out.detach().clone()
    learner.update(batch)
    after = learner.actor.out.detach()
    assert after[0, 0] > before[0, 0] and after[0, 1] < before[0, 1]  # towards the target
    assert torch.equal(after[1], before[1])  # no policy target, no gradient


def test_weight_averaging_keeps_a_warmed_up_moving_average_that_acts_outside_acting_live() -> None:
    torch.manual_seed(0)
    actor, value = torch.nn.Linear(3, 4), torch.nn.Linear(3, 1)

    class Net(torch.nn.Module):
        def __init__(self, lin: torch.nn.Linear, squeeze: bool) -> None:
            super().__init__()
            self.lin, self.squeeze = lin, squeeze

        def forward(self, obs: Observations) -> torch.Tensor:
            out = self.lin(obs.inputs)
            return out.squeeze(-1) if self.squeeze else out

    learner = ExpertIteration(Net(actor, False), Net(value, True), LearnerConfig(weight_decay=0.0, lr=0.05),
                              average=0.9)
    obs = Observations(torch.randn(5, 3), torch.ones(5, 4, dtype=torch.bool), None)
    batch = ExItBatch(obs, torch.tensor([0, 1, 2, 3, 0]), torch.tensor([1.0, 0.0, 1.0, 1.0, 0.0]))
    expect = actor.weight.detach().clone()
    for t in range(30):  # θ̄ ← θ̄ + (1 − d_t)(θ − θ̄), d_t = min(0.9, (1 + t)/(10 + t))
        learner.update(batch)
        d = min(0.9, (1 + t) / (10 + t))
        expect = expect + (1 - d) * (actor.weight.detach() - expect)
    avg_actor = learner.averaged[0]
    assert torch.allclose(avg_actor.lin.weight, expect, atol=1e-6)
    assert not torch.allclose(avg_actor.lin.weight, actor.weight, atol=1e-3)  # it lags the trained weights
    assert learner.acting_actor is avg_actor
    averaged_p = learner.probabilities(obs)
    assert torch.allclose(averaged_p, torch.softmax(avg_actor(obs), -1))
    with learner.acting_live():
        assert learner.acting_actor is learner.actor
        assert torch.allclose(learner.probabilities(obs), torch.softmax(learner.actor(obs), -1))
    # the state (decay, steps, averaged networks) round-trips into a learner built without averaging
    other = ExpertIteration(Net(torch.nn.Linear(3, 4), False), Net(torch.nn.Linear(3, 1), True), LearnerConfig())
    other.load_state_dict(learner.state_dict())
    assert other.average == 0.9 and other.average_steps == 30
    assert torch.equal(other.probabilities(obs), averaged_p)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        learner.set_average(1.0)


def test_non_finite_loss_stops_with_a_clear_error() -> None:
    learner = ExpertIteration(_Fixed(torch.tensor([[float("nan"), 0.0]])), _Fixed(torch.zeros(1)), LearnerConfig())
    obs = Observations(torch.zeros(1, 1), torch.ones(1, 2, dtype=torch.bool), None)
    with pytest.raises(FloatingPointError, match="not finite"):
        learner.update(ExItBatch(obs, torch.tensor([0]), torch.tensor([1.0])))


def test_planner_labels_a_mid_episode_state_and_the_states_of_its_plan() -> None:
    env = AssemblyEnv(make_config("exp5.3"))
    env.reset(options={"gap": 5})
    assert env.state is not None
    labels = PlannerLabels(env, budget=20.0, algorithm="portfolio", seed=0)
    root = labels.label(env.state)
    assert root.action is not None and root.value == 1.0
    planned = labels.planned
    # follow the labels: every state on the plan is labelled already (no new planner call) and the
    # episode they make is a success
    for _ in range(20):
        assert env.state is not None
        lab = labels.label(env.state)
        assert lab.action is not None and env._mask[lab.action]
        _, _, term, _, info = env.step(lab.action)
        if term:
            break
    assert info["success"] and labels.planned == planned
    # a mid-episode state with a hold, off the plan: planned from there
    env.reset(options={"gap": 5})
    mask = env._mask
    other = next(int(a) for a in np.flatnonzero(mask) if a != root.action)
    _, _, term, _, _ = env.step(other)
    if not term:
        assert env.state is not None and any(h >= 0 for h in env.state.structure.holds)
        lab = labels.label(env.state)
        assert labels.planned == planned + 1
        assert lab.value in (0.0, 1.0)
        if lab.action is not None:
            assert env._mask[lab.action]


def test_labels_with_a_budget_of_lp_solves_do_not_depend_on_the_machines_speed(monkeypatch) -> None:
    """``exit_label_lp``: on a machine 1 000× slower (every clock reading a second later) a 2 s label
    finds no plan, a label of N LP solves the same plan as on this one."""

    env = AssemblyEnv(make_config("exp5.3"))
    env.reset(options={"gap": 6})
    assert env.state is not None
    fast = PlannerLabels(env, budget=2.0, algorithm="portfolio", seed=0, lp_budget=3000).label(env.state)
    assert fast.action is not None
    slow_clock(monkeypatch)
    assert PlannerLabels(env, budget=2.0, algorithm="portfolio", seed=0).label(env.state).action is None
    slow = PlannerLabels(env, budget=2.0, algorithm="portfolio", seed=0, lp_budget=3000)
    assert slow.label(env.state) == fast
    few = PlannerLabels(env, budget=2.0, algorithm="portfolio", seed=0, lp_budget=5)
    assert few.label(env.state).action is None and few.lp_solves == 5


def test_an_exit_preset_run_repeats_itself_on_a_machine_1000_times_slower(tmp_path, monkeypatch) -> None:
    """The expert-iteration presets label by LP solves (``exit_label_lp``): a run whose clock reads a
    second later at every call — a machine 1 000× slower — plans the same labels and trains the same
    networks as a run on this one. (With the seconds budget the slow run would find no plan at all.)"""

    cfg = get_preset("exp5.3-exit").with_overrides(["train_gaps=5,6", "exit_seed_plans=false", "episodes=4",
                                                    "eval_every=0", "exit_rollouts=2",
                                                    "exit_updates=5", "threads=1"])
    assert cfg.exit_label_lp > 0
    timing = ("wall_s", "iteration_s", "rollout_s", "label_s", "fit_s", "plan_s")

    def run(name: str) -> tuple[ExItTrainer, list[dict[str, str]]]:
        tr = make_trainer(cfg, tmp_path / name, tensorboard=False)
        assert tr.run().status == "finished"
        tr.close()
        rows = [{k: v for k, v in r.items() if k not in timing} for r in read_csv(tmp_path / name / "train.csv")]
        return tr, rows

    fast, fast_rows = run("fast")
    slow_clock(monkeypatch)
    slow, slow_rows = run("slow")
    assert fast.labels.solved > 0 and fast.labels.cache == slow.labels.cache
    assert fast.labels.lp_solves == slow.labels.lp_solves
    assert fast_rows == slow_rows and len(fast_rows) == 2
    for net in ("actor", "value"):
        a, b = getattr(fast.learner, net).state_dict(), getattr(slow.learner, net).state_dict()
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a), net


def test_a_seconds_budget_override_labels_by_seconds() -> None:
    """Overriding a seconds budget without an LP budget switches a preset's labels to seconds; with
    an LP budget beside it, the LP budgets stay."""
    base = get_preset("exp5.3-exit")
    assert base.exit_label_lp > 0 and base.exit_seed_lp > 0
    for item in ("exit_label_budget=10", "exit_seed_budget=300"):
        cfg = base.with_overrides([item])
        assert cfg.exit_label_lp == 0 and cfg.exit_seed_lp == 0, item
    cfg = base.with_overrides(["exit_label_budget=10", "exit_label_lp=100"])
    assert cfg.exit_label_lp == 100 and cfg.exit_seed_lp == base.exit_seed_lp
    assert base.with_overrides(["episodes=10"]).exit_label_lp == base.exit_label_lp
    # exit_label_lp=0 alone is seconds too (the empty tasks' LP budget goes with it)
    cfg = base.with_overrides(["exit_label_lp=0"])
    assert cfg.exit_label_lp == 0 and cfg.exit_seed_lp == 0


def test_dataset_keeps_unique_states_and_round_trips() -> None:
    codec = GridCodec((2, 3, 3), n_actions=10, channel_scale=np.array([1.0, 1.0]))
    data = LabelledStates(codec, capacity=2)
    mask = np.zeros(10, np.int8)
    mask[[2, 5, 7]] = 1
    obs = GridObservation(np.ones((2, 3, 3), np.float32), mask)
    data.add(("a",), obs, 1, 1.0)
    data.add(("a",), obs, 2, 0.0)  # the same state: kept once, first label wins
    data.add(("b",), obs, 2, 0.0)
    data.add(("c",), obs, 0, 1.0)  # over capacity: the oldest goes
    assert len(data) == 2 and ("a",) not in data and ("c",) in data
    b = data.batch(np.array([0, 1]))
    assert b.obs.actions is not None and b.obs.actions[0].tolist() == [2, 5, 7]
    copy = LabelledStates(codec, capacity=2)
    copy.load_state_dict(data.state_dict())
    assert copy.keys == data.keys and copy.target[:2].tolist() == data.target[:2].tolist()
    assert target_position(obs, 5) == 1 and target_position(obs, 3) == -1


def test_state_key_tells_gaps_and_holds_apart() -> None:
    cfg = make_config("exp5.3")
    a, b = cfg.layout.make(3), cfg.layout.make(4)
    ka = state_key(BuildState(a.structure, a, 0, 0), "last")
    kb = state_key(BuildState(b.structure, b, 0, 0), "last")
    assert ka != kb
    assert ka == state_key(BuildState(a.structure, cfg.layout.make(3), 0, 0), "last")
    assert ka != state_key(BuildState(a.structure, a, 1, 0), "last")


def test_bad_values_are_one_line_errors() -> None:
    base = get_preset("quick-exit")
    for item, word in [("exit_label_budget=0", "exit_label_budget"), ("exit_label_algo=nope", "exit_label_algo"),
                       ("demos=bc", "demos=none"),
                       ("exit_rollouts=0", "exit_rollouts"), ("seed=-1", "seed"), ("lr=nan", "lr"),
                       ("lr=inf", "lr"), ("exit_explore=1.5", "exit_explore"), ("exit_explore=nan", "exit_explore"),
                       ("exit_average=1", "exit_average"), ("exit_average=-0.1", "exit_average"),
                       ("exit_average=nan", "exit_average"), ("exit_label_lp=-1", "exit_label_lp"),
                       ("exit_seed_lp=-1", "exit_seed_lp")]:
        with pytest.raises(ConfigError, match=word):
            base.with_overrides([item])
    with pytest.raises(ConfigError, match="exit_seed_lp needs exit_label_lp"):
        base.with_overrides(["exit_label_lp=0", "exit_seed_lp=100"])


def test_exploration_replaces_the_apprentices_action_with_a_uniform_legal_one(tmp_path) -> None:
    """``exit_explore = ε``: the rollout's action is with probability ε a uniform draw among the legal
    positions; with ε = 0 it is the apprentice's and the episode generator is not touched."""
    mask = np.zeros(40, dtype=np.int8)
    mask[[3, 7, 11, 20, 33]] = 1
    for eps, expect in ((0.0, 0.0), (0.5, 0.5 * 4 / 5), (1.0, 4 / 5)):
        cfg = get_preset("quick-exit").with_overrides([f"exit_explore={eps}", "threads=1"])
        tr = make_trainer(cfg, tmp_path / f"e{eps}", tensorboard=False)
        before = tr.rng.bit_generator.state
        qs = [tr._explore(0, {"action_mask": mask}) for _ in range(4000)]
        tr.close()
        assert set(qs) <= set(range(5))
        assert abs(np.mean(np.array(qs) != 0) - expect) < 0.03, eps
        if eps == 0.0:
            assert tr.rng.bit_generator.state == before


@pytest.mark.parametrize("training, extra", [("central", ()), ("decentral", ()), ("central", ("exit_average=0.9",))])
def test_resume_continues_like_an_uninterrupted_run(tmp_path, training, extra) -> None:
    cfg = get_preset("quick-exit").with_overrides(["episodes=24", "eval_every=8", "exit_rollouts=4",
                                                   "exit_updates=10", "checkpoint_every=4", "threads=1",
                                                   f"training={training}", *extra])
    whole = make_trainer(cfg, tmp_path / "whole", tensorboard=False)
    whole.run()
    whole.close()
    part = make_trainer(cfg, tmp_path / "part", tensorboard=False)

    def stop_after_three_iterations(tr: ExItTrainer) -> None:  # Ctrl-C, between two iterations
        if tr.phase == "fit" and tr.iteration == 2:
            tr.request_stop()

    assert part.run(stop_after_three_iterations).status == "interrupted"
    part.close()
    again = resume_trainer(tmp_path / "part", tensorboard=False)
    assert isinstance(again, ExItTrainer) and again.labels.planned == part.labels.planned
    assert len(again.learners) == (2 if training == "decentral" else 1)
    again.run()
    again.close()
    for name in ("episodes.csv", "eval.csv"):
        drop = ("wall_s",)
        rows = [{k: v for k, v in r.items() if k not in drop} for r in read_csv(tmp_path / "whole" / name)]
        rows2 = [{k: v for k, v in r.items() if k not in drop} for r in read_csv(tmp_path / "part" / name)]
        assert rows == rows2, name


def test_weight_averaging_leaves_training_as_it_was_and_is_what_is_evaluated_and_saved(tmp_path, capsys) -> None:
    from drystone.train.checkpoints import load_policy
    from drystone.train.exit import LIVE_POLICY

    runs = {}
    for avg in (0.0, 0.9):
        cfg = get_preset("quick-exit").with_overrides(["episodes=8", "exit_rollouts=4", "exit_updates=10",
                                                       "eval_every=4", "threads=1", f"exit_average={avg}"])
        tr = make_trainer(cfg, tmp_path / f"a{avg}", tensorboard=False)
        tr.run()
        tr.close()
        runs[avg] = tmp_path / f"a{avg}"
    timing = ("wall_s", "iteration_s", "rollout_s", "label_s", "fit_s", "plan_s")
    for name in ("episodes.csv", "train.csv"):  # the same rollouts, labels and fits
        plain, averaged = ([{k: v for k, v in r.items() if k not in timing} for r in read_csv(runs[a] / name)]
                           for a in (0.0, 0.9))
        assert plain == averaged, name
    evals = {a: read_csv(runs[a] / "eval.csv") for a in runs}
    assert {r["policy"] for r in evals[0.0]} == {"greedy", "stochastic"}
    assert {r["policy"] for r in evals[0.9]} == {"greedy", "stochastic", LIVE_POLICY}
    # the live networks' greedy evaluation is the plain run's greedy one
    key = ("episode", "gaps", "success_rate", "mean_length")
    live = [tuple(r[k] for k in key) for r in evals[0.9] if r["policy"] == LIVE_POLICY]
    assert live == [tuple(r[k] for k in key) for r in evals[0.0] if r["policy"] == "greedy"]
    # drystone eval's policy is the average
    pol = load_policy(runs[0.9])
    learner = pol.learners[0]
    assert learner.averaged is not None and learner.acting_actor is learner.averaged[0]
    obs, _ = pol.env.reset(seed=0, options={"gap": 2})
    batch = pol.observer.codec.collate([pol.observer.observe(obs, pol.env.state)])
    with torch.no_grad():
        learner.averaged[0].eval()
        p = torch.softmax(learner.averaged[0](batch).masked_fill(~batch.mask, -torch.inf), -1)
    assert torch.allclose(learner.probabilities(batch), p * batch.mask, atol=1e-6)
    assert not torch.allclose(learner.probabilities(batch), load_policy(runs[0.0]).learners[0].probabilities(batch))
    # a resumed run may turn averaging off: the saved average is dropped
    again = resume_trainer(runs[0.9], ["exit_average=0", "episodes=12"], tensorboard=False)
    assert again.learner.averaged is None
    again.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exit_learns_the_quick_task(tmp_path, seed) -> None:
    """Expert iteration reaches ≥ 80 % greedy success on both gaps of ``quick`` on every seed."""
    cfg = get_preset("quick-exit").with_overrides([f"seed={seed}", "threads=1"])
    tr = make_trainer(cfg, tmp_path, tensorboard=False)
    result = tr.run()
    tr.close()
    greedy = result.last_eval["greedy"]
    assert sum(greedy.values()) / len(greedy) >= 0.8, (seed, greedy)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_decentralized_exit_learns_the_quick_task(tmp_path, seed) -> None:
    """Two apprentices, one per robot, each acting on its own observation at the same time as the
    other (the PettingZoo game), reach ≥ 80 % greedy success on both gaps of ``quick`` on every seed."""
    cfg = get_preset("quick-exit").with_overrides([f"seed={seed}", "threads=1", "training=decentral"])
    tr = make_trainer(cfg, tmp_path, tensorboard=False)
    assert isinstance(tr.env, AssemblyParallelEnv) and len(tr.learners) == 2
    result = tr.run()
    tr.close()
    greedy = result.last_eval["greedy"]
    assert sum(greedy.values()) / len(greedy) >= 0.8, (seed, greedy)


def test_decentralized_labels_give_the_move_to_the_robot_whose_turn_it_is(tmp_path) -> None:
    """In the simultaneous game the robot to act (next_robot) is taught the plan's move and every
    other robot *stay*; both robots' datasets hold the same states with the same value."""
    cfg = get_preset("quick-exit").with_overrides(["training=decentral", "episodes=4", "exit_rollouts=4",
                                                   "exit_updates=1", "eval_every=0", "threads=1"])
    tr = make_trainer(cfg, tmp_path, tensorboard=False)
    assert isinstance(tr, ExItTrainer)
    tr.run()
    tr.close()
    env = tr.env
    assert isinstance(env, AssemblyParallelEnv)
    stay = env.action_set.stay_index
    d0, d1 = tr.datasets
    assert len(d0) == len(d1) > 0 and d0.keys == d1.keys
    assert np.array_equal(d0.value[: len(d0)], d1.value[: len(d1)])
    checked = 0
    n = env.action_set.n
    for i, key in enumerate(d0.keys):
        robot = key[4]  # state_key: (grounds, start, blocks, holds, robot, last)
        label = tr.labels.cache[key]
        if label.action is None:
            assert d0.target[i] == d1.target[i] == -1
            continue
        for r, data in enumerate((d0, d1)):
            legal = np.flatnonzero(np.unpackbits(data.obs[i][1], count=n))
            taught = int(legal[data.target[i]])
            assert taught == (label.action if r == robot else stay), (i, r, robot)
        checked += 1
    assert checked > 0


def test_next_robot_follows_the_turns_of_a_plan() -> None:
    from drystone.game import apply, next_robot
    from drystone.plan import plan
    from drystone.sim.episode import Action

    cfg = make_config("exp5.3")
    task = cfg.layout.make(6)
    found = plan(task.structure, cfg.block_shapes, "last", task.start_ground, 30.0, 0).plan
    assert found is not None and len(found.moves) >= 4
    s = task.structure
    for step, move in enumerate(found.moves):
        assert next_robot(s) == step % 2 == move.robot
        s = apply(s, Action.place(move.robot, cfg.block_shapes[move.shape], move.offset), lambda _: True).structure


def test_observer_is_shared_with_the_other_learners() -> None:
    env = AssemblyEnv(make_config("quick"))
    obs = Observer.for_env(env, "oi")
    assert isinstance(obs.codec, GridCodec)


def test_a_run_trained_on_some_gaps_is_evaluated_on_all(tmp_path, capsys) -> None:
    from drystone.cli import main

    cfg = get_preset("quick-exit").with_overrides(["train_gaps=1,1", "episodes=8", "eval_every=0",
                                                   "exit_updates=5", "exit_rollouts=4"])
    tr = make_trainer(cfg, tmp_path, tensorboard=False)
    assert isinstance(tr, ExItTrainer) and tr.train_gaps == [1] and tr.gaps == [1, 2]
    result = tr.run()
    tr.close()
    assert set(result.last_eval["greedy"]) == {1, 2}  # evaluated on the gap it never saw too
    assert {r["gap"] for r in read_csv(tmp_path / "episodes.csv")} == {"1"}
    assert main(["eval", str(tmp_path), "--gaps", "2", "--episodes", "1", "--json"]) == 0
    assert '"success_rate": {"2":' in capsys.readouterr().out
    with pytest.raises(ConfigError, match="train_gaps"):
        make_trainer(cfg.with_overrides(["train_gaps=5,6"]), tmp_path / "other", tensorboard=False)


def test_an_exit_checkpoint_guides_the_planner(tmp_path, capsys) -> None:
    """An apprentice is the planner's prior and leaf value (its value head is a probability already)."""
    from drystone.cli import main
    from drystone.plan.search import Expander
    from drystone.train.guide import load_guide

    cfg = get_preset("quick-exit").with_overrides(["episodes=8", "exit_rollouts=4", "exit_updates=20",
                                                   "eval_every=0", "threads=1"])
    tr = make_trainer(cfg, tmp_path / "run", tensorboard=False)
    tr.run()
    tr.close()
    guide = load_guide(tmp_path / "run" / "checkpoint.pt", gap=2)
    task = guide.task
    kids = Expander(guide.policy.env.config.block_shapes, "last", start_ground=task.start_ground).children(
        task.structure, 0, 6)
    w = guide.prior(task.structure, kids)
    assert len(w) == len(kids) and sum(w) / len(w) == pytest.approx(1.0)
    v = guide.value(task.structure, 0)
    assert 0.0 <= v <= 1.0
    assert guide.greedy_action(task.structure, 0) is not None
    assert main(["plan", "--gap", "2", "--setup", "quick", "--guide", str(tmp_path / "run"), "--guide-value",
                 "-o", str(tmp_path / "p.json")]) == 0, capsys.readouterr().err
    assert main(["plan", "--gap", "2", "--setup", "quick", "--guide", str(tmp_path / "run"), "--guide-value",
                 "--guide-rank", "-o", str(tmp_path / "q.json")]) == 0, capsys.readouterr().err
    # the rank hook itself:
    moves = [c.move for c in kids]
    scores = guide.rank(task.structure, 0, moves)
    assert len(scores) == len(moves) and all(0.0 <= x <= 1.0 for x in scores)


def test_labels_planned_in_worker_processes_are_the_same(tmp_path) -> None:
    """exit_jobs=2 plans the labels in two worker processes: the label cache, the dataset and the logs
    equal those of a run that plans in the training process."""
    runs = {}
    for jobs in (1, 2):
        cfg = get_preset("quick-exit").with_overrides(["episodes=8", "eval_every=0", "exit_rollouts=4",
                                                       "exit_updates=10", "threads=1", f"exit_jobs={jobs}"])
        tr = make_trainer(cfg, tmp_path / f"j{jobs}", tensorboard=False)
        assert tr.run().status == "finished"
        tr.close()
        runs[jobs] = tr
    a, b = runs[1], runs[2]
    assert b.labels._pool is None and b.labels.prefetched > 0  # the workers planned; closed with the trainer
    assert a.labels.cache == b.labels.cache and a.labels.planned == b.labels.planned
    assert a.labels.lp_solves == b.labels.lp_solves
    assert len(a.data) == len(b.data) and np.array_equal(a.data.target, b.data.target)
    timing = ("wall_s", "iteration_s", "rollout_s", "label_s", "fit_s", "plan_s")
    for name in ("episodes.csv", "train.csv"):
        ra = [{k: v for k, v in r.items() if k not in timing} for r in read_csv(tmp_path / "j1" / name)]
        rb = [{k: v for k, v in r.items() if k not in timing} for r in read_csv(tmp_path / "j2" / name)]
        assert ra == rb, name
