"""Learning from plans and planning with a learner: behaviour cloning, replay seeding, the policy guide,
and the experiment grids that run and summarise training."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torch_geometric")

import drystone.envs as de
from drystone.agents.bc import bc_loss, behaviour_clone
from drystone.agents.codecs import GridCodec, GridObservation
from drystone.agents.distributions import MaskedCategorical
from drystone.game.state import BuildState
from drystone.plan import MCTS, Plan, plan_actions
from drystone.train.config import ConfigError
from drystone.train.experiments import Trial, collect, curves, grid, parse_seeds, run_trial
from drystone.train.presets import get_preset
from drystone.train.records import read_csv
from drystone.train.tables import bucket_table
from drystone.train.trainer import Trainer

TINY = ["channels=4", "conv_layers=1", "fc_layers=1", "fc_width=8", "batch_size=8", "log_every=5",
        "eval_episodes=2", "threads=1"]


def tiny(*extra: str):
    return get_preset("quick-sac").with_overrides([*TINY, *extra])


# ------------------------------------------------------------------ behaviour cloning
def test_bc_loss_by_hand():
    logits = torch.tensor([[0.0, math.log(3.0), 5.0]])
    mask = torch.tensor([[True, True, False]])
    # π = (1/4, 3/4) over the two legal entries
    assert float(bc_loss(MaskedCategorical(logits, mask), torch.tensor([1]))) == pytest.approx(-math.log(0.75))
    assert float(bc_loss(MaskedCategorical(logits, mask), torch.tensor([0]))) == pytest.approx(-math.log(0.25))


def test_behaviour_cloning_fits_the_demonstrated_actions(tmp_path):
    cfg = tiny()
    trainer = Trainer(cfg, tmp_path, tensorboard=False)
    from drystone.plan.demos import demonstrations
    from drystone.train.environments import env_config

    pairs = [(GridObservation(t.obs, t.mask), GridCodec.position(t.mask, t.action))
             for t in demonstrations(env_config(cfg), [1, 2], budget=10)]
    assert len(pairs) >= 4
    learner = trainer.agents[0].learner
    stats = behaviour_clone(learner, trainer.observer.codec, pairs, 150, 8, np.random.default_rng(0), 2.0)
    trainer.close()
    assert stats.last_loss < stats.first_loss / 10
    assert stats.accuracy == 1.0


# ------------------------------------------------------------------ demonstrations in training
def test_demos_seed_the_buffer_and_clone_the_actor(tmp_path):
    cfg = tiny("demos=both", "bc_updates=100", "total_steps=20", "eval_every=0")
    trainer = Trainer(cfg, tmp_path / "run", tensorboard=False)
    assert trainer.demos_pending and trainer.agents[0].buffer.added == 0  # planned when the run starts
    phases: list[str] = []
    result = trainer.run(lambda t: phases.append(t.phase))
    assert phases[:3] == ["demos 1/2", "demos 2/2", "cloning"] and not trainer.demos_pending
    demos = read_csv(tmp_path / "run" / "demos.csv")
    n = sum(int(r["transitions"]) for r in demos)
    assert [int(r["gap"]) for r in demos] == [1, 2] and n > 0
    pre = read_csv(tmp_path / "run" / "pretrain.csv")[0]
    assert float(pre["accuracy"]) == 1.0 and int(pre["demonstrations"]) == n
    trainer.close()
    evals = read_csv(tmp_path / "run" / "eval.csv")
    first = [r for r in evals if r["episode"] == "0" and r["policy"] == "greedy" and r["gaps"] in ("1", "2")]
    # the cloned greedy policy builds both demonstrated bridges before any reinforcement learning
    assert [float(r["success_rate"]) for r in first] == [1.0, 1.0]
    assert trainer.agents[0].buffer.added == n + result.env_steps


def test_an_lp_budget_too_small_for_any_demonstration_names_it(tmp_path):
    """With ``demo_lp`` the planner gets that many LP solves per gap; when no gap is planned the error
    names the budget to raise."""
    from drystone.train.config import ConfigError

    trainer = Trainer(tiny("demos=buffer", "demo_lp=1", "total_steps=5", "eval_every=0"), tmp_path / "run",
                      tensorboard=False)
    with pytest.raises(ConfigError, match=r"within demo_lp=1 LP solves; raise demo_lp or set demos=none"):
        trainer.run()
    trainer.close()


def test_ctrl_c_while_planning_demos_leaves_a_resumable_checkpoint(tmp_path):
    cfg = tiny("demos=both", "bc_updates=10", "total_steps=10", "eval_every=0")
    trainer = Trainer(cfg, tmp_path / "run", tensorboard=False)
    result = trainer.run(lambda t: t.request_stop())  # Ctrl-C after the first planned gap
    trainer.close()
    assert result.status == "interrupted" and result.env_steps == 0
    assert (tmp_path / "run" / "checkpoint.pt").exists() and (tmp_path / "run" / "config.json").exists()
    again = Trainer.resume(tmp_path / "run", tensorboard=False)
    assert again.demos_pending
    done = again.run()
    again.close()
    assert done.status == "finished" and len(read_csv(tmp_path / "run" / "demos.csv")) == 2


def test_demo_buffer_only_leaves_the_actor_alone(tmp_path):
    a = Trainer(tiny("total_steps=10"), tmp_path / "a", tensorboard=False)
    b = Trainer(tiny("total_steps=10", "demos=buffer"), tmp_path / "b", tensorboard=False)
    assert b._use_demonstrations()  # what run() does first
    for pa, pb in zip(a.agents[0].learner.actor.parameters(), b.agents[0].learner.actor.parameters()):
        assert torch.equal(pa, pb)
    assert len(a.agents[0].buffer) == 0 < len(b.agents[0].buffer)
    assert not (tmp_path / "b" / "pretrain.csv").exists()
    a.close()
    b.close()


@pytest.mark.parametrize("extra,message", [
    (["demos=bc", "training=decentral"], "demos need a centralized learner"),
    (["demos=bc", "setup=quick", "encoder=graph"], "demos need a centralized learner"),
    (["demos=sometimes"], "demos must be one of"),
    (["demos=buffer", "demo_budget=0"], "demo_budget must be > 0"),
    (["demos=buffer", "demo_lp=-5"], "demo_lp must be >= 0"),
])
def test_bad_demo_settings_are_config_errors(extra, message):
    with pytest.raises(ConfigError, match=message):
        tiny(*extra)


# ------------------------------------------------------------------ the policy guide
@pytest.fixture(scope="module")
def cloned_checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp("guide") / "run"
    t = Trainer(tiny("demos=both", "bc_updates=150", "total_steps=1", "eval_every=0"), out, tensorboard=False)
    t.run()
    t.close()
    return out / "checkpoint.pt"


def test_env_observe_matches_the_environment(cloned_checkpoint):
    env = de.AssemblyEnv(de.make_config("quick"))
    obs, _ = env.reset(seed=3)
    obs, *_ = env.step(int(np.flatnonzero(obs["action_mask"])[0]))
    again = env.observe(env.state)
    assert np.array_equal(again["observation"], obs["observation"])
    assert np.array_equal(again["action_mask"], obs["action_mask"])


def test_guide_prior_and_value(cloned_checkpoint):
    from drystone.plan.search import Expander
    from drystone.train.guide import load_guide

    guide = load_guide(cloned_checkpoint, gap=2)
    task, shapes = guide.task, guide.policy.env.config.block_shapes
    ex = Expander(shapes, "last", start_ground=task.start_ground)
    kids = ex.children(task.structure, 0, 6)
    w = guide.prior(task.structure, kids)
    assert len(w) == len(kids) and all(x > 0 for x in w)
    assert sum(w) / len(w) == pytest.approx(1.0)
    v = guide.value(task.structure, 0)
    assert 0.0 <= v <= 1.0
    # the cloned policy's greedy first action is the demonstrated one
    env = de.AssemblyEnv(guide.policy.env.config)
    env.reset(options={"task": task})
    from drystone.plan import plan

    found = plan(task.structure, shapes, start_ground=task.start_ground, budget=10).plan
    assert guide.greedy_action(task.structure, 0) == plan_actions(found, env)[0]


@pytest.mark.parametrize("kw", [{"prior": True}, {"prior": True, "rollout_policy": True},
                                {"prior": True, "value": True}])
def test_guided_mcts_plans_replay_to_success(cloned_checkpoint, kw):
    from drystone.train.guide import load_guide

    guide = load_guide(cloned_checkpoint, gap=2)
    cfg = guide.policy.env.config
    task = guide.task
    args = {"prior": guide.prior, "value": guide.value if kw.get("value") else None,
            "rollout_policy": kw.get("rollout_policy", False)}
    found = MCTS(cfg.block_shapes, start_ground=task.start_ground, max_blocks=cfg.max_blocks, seed=0,
                 **args).search(task.structure, time_budget=20)
    assert isinstance(found, Plan)
    env = de.AssemblyEnv(cfg)
    env.reset(options={"task": task})
    info = {}
    for a in plan_actions(found, env):
        assert env.action_masks()[a]
        *_, info = env.step(a)
    assert info["event"] == "success"
    assert guide.prior_calls > 0


def test_plan_cli_with_a_guide(cloned_checkpoint, tmp_path, capsys):
    from drystone.cli import main
    from drystone.game.replay import replay
    from drystone.sim.episode_file import load_episode

    out = tmp_path / "guided.json"
    assert main(["plan", "--gap", "2", "--setup", "quick", "--budget", "20", "--guide", str(cloned_checkpoint),
                 "--guide-value", "-o", str(out)]) == 0
    assert replay(load_episode(out)).outcome.value == "success"
    capsys.readouterr()
    assert main(["plan", "--gap", "2", "--setup", "exp5.1", "--guide", str(cloned_checkpoint), "-o", str(out)]) == 2
    assert "was trained on setup quick" in capsys.readouterr().err
    assert main(["plan", "--gap", "2", "--setup", "quick", "--guide-value", "-o", str(out)]) == 2
    assert main(["plan", "--gap", "2", "--setup", "quick", "--guide", str(tmp_path / "none.pt"), "-o", str(out)]) == 2
    assert "--guide" in capsys.readouterr().err


def test_guide_rejects_a_decentralized_policy(tmp_path):
    from drystone.train.guide import load_guide

    t = Trainer(get_preset("quick-sac").with_overrides([*TINY, "training=decentral", "total_steps=1",
                                                        "eval_every=0"]), tmp_path / "d", tensorboard=False)
    t.run()
    t.close()
    with pytest.raises(ValueError, match="centralized policy"):
        load_guide(tmp_path / "d" / "checkpoint.pt", gap=1)


# ------------------------------------------------------------------ experiment grids
def test_parse_seeds():
    assert parse_seeds("0-2") == [0, 1, 2]
    assert parse_seeds("3,0-1,3") == [3, 0, 1]
    for bad in ("a", "2-1", "1-", ""):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)


def test_grid_checks_presets_and_is_seed_major():
    trials = grid(["quick-sac", "quick-a2c"], [0, 1])
    assert [t.name for t in trials] == ["quick-sac/seed0", "quick-a2c/seed0", "quick-sac/seed1", "quick-a2c/seed1"]
    with pytest.raises(ConfigError, match="unknown preset"):
        grid(["quick-sax"], [0])
    with pytest.raises(ConfigError, match="unknown key"):
        grid(["quick-sac"], [0], ["chanels=3"])
    with pytest.raises(ValueError, match="tag"):
        Trial("quick-sac", 0, tag="a b")


def test_run_trial_finishes_skips_and_summarises(tmp_path):
    extra = (*TINY, "total_steps=30")
    t0 = Trial("quick-sac", 0, extra)
    t1 = Trial("quick-sac", 1, extra, tag="variant")
    first = run_trial(t0, tmp_path)
    assert first.status == "finished" and first.out_dir == tmp_path / "quick-sac" / "seed0"
    assert json.loads((first.out_dir / "status.json").read_text())["status"] == "finished"
    assert run_trial(t0, tmp_path).status == "skipped"
    run_trial(t1, tmp_path)
    runs = collect(tmp_path)
    assert [(r.label, r.seed) for r in runs] == [("quick-sac", 0), ("quick-sac+variant", 1)]
    assert all(r.finished and "1-4" in r.greedy for r in runs)
    table = bucket_table(runs)
    assert "| quick-sac | 1 |" in table and "| quick-sac+variant | 1 |" in table and "—" in table
    c = curves(first.out_dir)
    assert list(c) == ["1-4"] and len(c["1-4"][0]) == first.episodes


def test_run_trial_resumes_an_interrupted_run(tmp_path):
    trial = Trial("quick-sac", 0, (*TINY, "total_steps=40", "checkpoint_every=1"))
    stops = iter([False, False, True])
    out = run_trial(trial, tmp_path, should_stop=lambda: next(stops, False))
    assert out.status == "interrupted" and out.episodes == 3
    again = run_trial(trial, tmp_path)
    assert again.status == "finished" and again.env_steps >= 40
    rows = read_csv(tmp_path / "quick-sac" / "seed0" / "episodes.csv")
    assert [int(r["episode"]) for r in rows] == list(range(1, again.episodes + 1))


def test_guided_state_observation_uses_the_robot_to_act():
    env = de.AssemblyEnv(de.make_config("quick"))
    env.reset(seed=0)
    st = env.state
    other = BuildState(st.structure, st.task, 1, st.steps)
    assert env.observe(other)["action_mask"].sum() > 0


def test_bc_regulariser_logs_and_resumes_like_an_uninterrupted_run(tmp_path):
    extra = ("demos=bc", "bc_updates=20", "bc_weight=0.5", "total_steps=40", "eval_every=0", "checkpoint_every=1")
    straight = run_trial(Trial("quick-sac", 0, (*TINY, *extra)), tmp_path / "a")
    stops = iter([False, False, False, False, True])
    cut = run_trial(Trial("quick-sac", 0, (*TINY, *extra)), tmp_path / "b", should_stop=lambda: next(stops, False))
    assert cut.status == "interrupted"
    again = run_trial(Trial("quick-sac", 0, (*TINY, *extra)), tmp_path / "b")
    assert again.status == "finished"
    a = read_csv(straight.out_dir / "train.csv")
    b = read_csv(again.out_dir / "train.csv")
    assert a and "bc_loss" in a[0] and a == b
    with pytest.raises(ConfigError, match="bc_weight needs demonstrations"):
        tiny("bc_weight=1")
