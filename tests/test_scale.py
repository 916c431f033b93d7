"""drystone.scale: sweeps on Ray Tune, parallel evaluation and planning, the RLlib adapter.

The tests that need Ray skip when it is not installed (the core venv); ``make test-ray`` runs them in
a venv with ``.[ray]``.  One local Ray (2 CPUs) serves the whole module; its temporary folder and Tune's
result folders are inside pytest's temporary directories.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from drystone.cli import main
from drystone.scale import plan_gaps
from drystone.train.experiments import Trial

TINY = ["total_steps=40", "eval_every=0", "eval_episodes=2", "checkpoint_every=5", "buffer_size=100"]


# ------------------------------------------------------------------------------- without Ray as well
def test_importing_drystone_scale_does_not_import_ray_or_torch():
    code = ("import sys, drystone.scale, drystone.cli; drystone.cli.build_parser(); "
            "print('ray' in sys.modules, 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


@pytest.mark.parametrize("argv, message", [
    (["--presets", "quick-sac", "--seeds", "4-2"], "--seeds"),
    (["--presets", "quick-sac", "--seeds", "a"], "--seeds"),
    (["--presets", "no-such-preset", "--seeds", "0"], "unknown preset"),
    (["--presets", "quick-sac", "--set", "no_such_key=1"], "no_such_key"),
    (["--presets", "quick-sac", "--cpus-per-trial", "0"], "--cpus-per-trial"),
])
def test_sweep_rejects_bad_input_before_starting_ray(argv, message, tmp_path, capsys):
    assert main(["sweep", *argv, "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_serial_plan_over_gaps_writes_one_episode_per_gap(tmp_path):
    results = plan_gaps("quick", [2, 1, 2], budget=30, out_dir=tmp_path)
    assert [r.gap for r in results] == [1, 2] and all(r.found for r in results)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gap1.json", "gap2.json"]
    with pytest.raises(ValueError, match="gaps must be in 1..2"):
        plan_gaps("quick", [1, 5])


def test_ray_commands_without_ray_say_how_to_install_it(tmp_path, capsys):
    try:
        import ray  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("Ray is installed")
    assert main(["plan", "--gaps", "1-2", "--setup", "quick", "-o", str(tmp_path), "--ray"]) == 2
    assert "pip install 'drystone[ray]'" in capsys.readouterr().err
    assert main(["sweep", "--presets", "quick-sac", "--seeds", "0", "--root", str(tmp_path)]) == 2
    assert "pip install 'drystone[ray]'" in capsys.readouterr().err


def test_sweep_summary_without_ray_has_the_bucket_tables(tmp_path):
    pytest.importorskip("torch")
    from drystone.scale import sweep_report
    from drystone.train.experiments import run_trial

    trials = [Trial("quick-sac", s, (*TINY, "channels=4", "conv_layers=1", "fc_layers=1", "fc_width=8",
                                     "batch_size=8", "total_steps=12")) for s in (0, 1)]
    for t in trials:
        run_trial(t, tmp_path, tensorboard=False)
    result = sweep_report(trials, tmp_path, set_threads=False)
    md = result.summary_md.read_text()
    assert "| quick-sac | 2 |" in md and "greedy 1–4" in md and "stoch. 1–4" in md  # one row over both seeds
    assert "| quick-sac/seed0 | finished |" in md


class _FirstLegal:
    """A stand-in for an RLlib module: logits that prefer the lowest legal action."""

    def forward_inference(self, batch):
        import torch

        mask = batch["obs"]["action_mask"].float()
        order = -torch.arange(mask.shape[1], dtype=torch.float32)
        return {"logits": torch.where(mask > 0, order, torch.full_like(order, -1e9))}


class _Algo:
    def get_module(self, name=None):
        return _FirstLegal()


@pytest.mark.parametrize("multi_agent", [False, True])
def test_rllib_evaluation_is_the_one_evaluation(monkeypatch, multi_agent):
    """evaluate_algorithm runs the modules through drystone.train.evaluation.evaluate_policy (no Ray needed
    with a stand-in module): the greedy numbers are those of a hand-written episode loop."""
    pytest.importorskip("torch")
    import types

    from drystone.envs.central import AssemblyEnv
    from drystone.envs.parallel import AssemblyParallelEnv
    from drystone.envs.registration import make_config
    from drystone.scale import rllib

    monkeypatch.setattr(rllib, "Columns", types.SimpleNamespace(OBS="obs", ACTION_DIST_INPUTS="logits"),
                        raising=False)
    got = rllib.evaluate_algorithm(_Algo(), "quick", multi_agent=multi_agent, episodes=2, seed=1)
    assert list(got) == ["greedy", "stochastic"] and list(got["greedy"]) == [1, 2]
    assert all(0.0 <= r <= 1.0 for rates in got.values() for r in rates.values())
    env = AssemblyParallelEnv(make_config("quick")) if multi_agent else AssemblyEnv(make_config("quick"))
    for gap, rate in got["greedy"].items():
        obs, info = env.reset(seed=0, options={"gap": gap})
        while True:
            if multi_agent:
                obs, _, terms, truncs, infos = env.step(
                    {a: int(obs[a]["action_mask"].argmax()) for a in env.possible_agents})
                if any(terms.values()) or any(truncs.values()):
                    success = infos[env.possible_agents[0]]["success"]
                    break
            else:
                obs, _, term, trunc, info = env.step(int(obs["action_mask"].argmax()))
                if term or trunc:
                    success = info["success"]
                    break
        assert rate == float(success), gap


def test_ray_temp_dir_too_long_is_a_clear_error(tmp_path):
    ray = pytest.importorskip("ray")
    from drystone.scale import ray_session

    assert not ray.is_initialized()  # runs before the module's Ray session starts
    with pytest.raises(ValueError, match="unix sockets"), ray_session(temp_dir=Path("/tmp") / ("x" * 80)):
        pass


# ----------------------------------------------------------------------------------------- with Ray
@pytest.fixture(scope="module")
def local_ray(tmp_path_factory):
    """One local Ray for the module, its temporary folder in pytest's (short: Ray's socket paths)."""
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.tune")
    temp = tmp_path_factory.mktemp("ray")
    ray.init(num_cpus=2, _temp_dir=str(temp), include_dashboard=False, configure_logging=False)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def swept(local_ray, tmp_path_factory):
    """A 2-trial sweep of tiny quick-sac runs through the command line."""
    root = tmp_path_factory.mktemp("sweep")
    argv = ["sweep", "--presets", "quick-sac", "--seeds", "0-1", "--root", str(root), "--verbose", "0",
            "--ray-results", str(root.parent / "tune")]
    for o in TINY:
        argv += ["--set", o]
    return root, argv, main(argv)


def test_two_trial_sweep_tabulates_both_trials_and_a_rerun_skips_them(swept, capsys):
    root, argv, status = swept
    assert status == 0
    data = json.loads((root / "summary.json").read_text())
    assert [(t["preset"], t["seed"], t["status"]) for t in data["trials"]] == [
        ("quick-sac", 0, "finished"), ("quick-sac", 1, "finished")]
    assert sorted(r["seed"] for r in data["runs"]) == [0, 1]
    md = (root / "summary.md").read_text()
    assert "| quick-sac | 2 |" in md  # the bucket tables: one row over both seeds
    assert "| quick-sac/seed0 | finished |" in md and "| quick-sac/seed1 | finished |" in md
    assert (root.parent / "tune").is_dir()  # Tune's records went where they were told
    assert (root / "figures" / "success.png").stat().st_size > 0  # the bars and curves of results.md
    assert "](figures/curves-success.png)" in md
    capsys.readouterr()
    assert main(argv) == 0  # rerun: nothing left to train
    assert capsys.readouterr().out.count(": skipped") == 2


def test_a_trial_that_raises_is_reported_failed_with_its_error(local_ray, tmp_path):
    from drystone.scale import sweep

    ok, bad = Trial("quick-sac", 0, tuple(TINY)), Trial("quick-sac", 1, (*TINY, "device=cuda:99"))
    result = sweep([ok, bad], tmp_path / "root", storage_path=tmp_path / "tune")
    by_seed = {r.trial.seed: r for r in result.reports}
    assert by_seed[0].status == "finished" and by_seed[0].error is None
    assert by_seed[1].status == "failed" and by_seed[1].error and "Error" in by_seed[1].error
    assert [r.trial.seed for r in result.failed] == [1]
    md = result.summary_md.read_text()
    assert "| quick-sac/seed1 | failed |" in md and by_seed[1].error.split(":")[0] in md
    assert (by_seed[1].out_dir / "error.json").exists()


def test_parallel_evaluation_equals_serial(swept):
    from drystone.scale import evaluate_checkpoint

    root = swept[0]
    ckpt = root / "quick-sac" / "seed0"
    serial = evaluate_checkpoint(ckpt, episodes=3, seed=5)
    parallel = evaluate_checkpoint(ckpt, episodes=3, seed=5, use_ray=True)
    assert serial == parallel and set(serial) == {"greedy", "stochastic"} and list(serial["greedy"]) == [1, 2]


def test_eval_cli_with_ray_prints_the_serial_numbers(swept, capsys):
    ckpt = str(swept[0] / "quick-sac" / "seed1")
    assert main(["eval", ckpt, "--episodes", "2", "--json"]) == 0
    serial = json.loads(capsys.readouterr().out)
    assert main(["eval", ckpt, "--episodes", "2", "--json", "--ray"]) == 0
    assert json.loads(capsys.readouterr().out) == serial


def test_parallel_planning_equals_serial(local_ray, tmp_path):
    serial = plan_gaps("quick", [1, 2], budget=30)
    parallel = plan_gaps("quick", [1, 2], budget=30, use_ray=True, out_dir=tmp_path)
    assert [r.key() for r in serial] == [r.key() for r in parallel]
    assert all(r.found for r in parallel) and (tmp_path / "gap2.json").exists()


@pytest.mark.parametrize("multi_agent", [False, True], ids=["ppo-central", "mappo-parallel"])
def test_rllib_trains_one_iteration(local_ray, multi_agent):
    pytest.importorskip("ray.rllib")
    from drystone.scale.rllib import PPOSettings, train_ppo

    s = PPOSettings(train_batch=64, minibatch=32, epochs=1, hidden=16, channels=4, conv_layers=1)
    run = train_ppo("quick", 1, multi_agent=multi_agent, settings=s, eval_episodes=1)
    assert len(run.log) == 1 and run.log[0].env_steps >= 64
    assert set(run.success) == {"greedy", "stochastic"} and list(run.success["greedy"]) == [1, 2]


def test_masked_module_never_prefers_an_illegal_action(local_ray):
    pytest.importorskip("ray.rllib")
    import gymnasium as gym
    import numpy as np
    import torch

    from drystone.scale.rllib import MaskedActorCritic

    space = gym.spaces.Dict({"observation": gym.spaces.Box(-1.0, 1.0, (3, 4, 4), np.float32),
                             "action_mask": gym.spaces.MultiBinary(5)})
    m = MaskedActorCritic(observation_space=space, action_space=gym.spaces.Discrete(5),
                          model_config={"trunk": "mlp", "hidden": 8})
    mask = torch.tensor([[0, 1, 0, 0, 1], [1, 0, 0, 0, 0]], dtype=torch.int8)
    batch = {"obs": {"observation": torch.randn(2, 3, 4, 4), "action_mask": mask}}
    logits = m.forward_inference(batch)["action_dist_inputs"]
    probs = torch.softmax(logits, -1)
    assert torch.all(probs[mask == 0] == 0) and torch.isfinite(logits).all()
    assert m.compute_values(batch).shape == (2,)


def test_rllib_cli_rejects_an_unknown_setup(local_ray, capsys):
    pytest.importorskip("ray.rllib")
    from drystone.scale.rllib import main as rllib_main

    assert rllib_main(["ppo", "--setup", "nope", "--iterations", "1"]) == 2
    assert "unknown setup" in capsys.readouterr().err
