"""Training: configuration overrides, presets, resume = uninterrupted, the CLI commands, a learning test."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torch_geometric")

from conftest import assert_same_runs, crash_stop_resume

from drystone.commands.train import add_commands
from drystone.train.checkpoints import CHECKPOINT_NAME, load_checkpoint
from drystone.train.config import ConfigError, TrainConfig, known_keys, parse_value
from drystone.train.presets import PRESETS, get_preset
from drystone.train.records import read_csv
from drystone.train.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
TINY = ["channels=4", "conv_layers=1", "fc_layers=1", "fc_width=8", "batch_size=8", "log_every=5",
        "eval_episodes=2", "gnn_layers=2", "gnn_hidden=8", "gnn_in_channels=4"]


def tiny(preset: str = "quick-sac", *extra: str) -> TrainConfig:
    return get_preset(preset).with_overrides([*TINY, *extra])


# ------------------------------------------------------------------ configuration
def test_override_keys_are_unique_and_parse_by_type():
    keys = known_keys()
    assert keys["lr"] == "learner" and keys["channels"] == "net" and keys["episodes"] == ""
    cfg = TrainConfig().with_overrides(["lr=3e-4", "net.channels=16", "dueling=false", "gaps=1,4",
                                        "lower_bound_v=none", "total_steps=1e4", "encoder=od"])
    assert cfg.learner.lr == 3e-4 and cfg.net.channels == 16 and cfg.net.dueling is False
    assert cfg.gaps == (1, 4) and cfg.learner.lower_bound_v is None and cfg.total_steps == 10_000
    assert cfg.encoder == "od"
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    assert parse_value("0.5", float) == 0.5


@pytest.mark.parametrize("item,message", [
    ("chanels=3", "unknown key 'chanels'; did you mean 'channels'?"),
    ("learner.channels=3", "unknown key 'learner.channels'"),
    ("foo.lr=1", "unknown section 'foo'"),
    ("lr", "is not key=value"),
    ("batch_size=1.5", "batch_size must be an integer"),
    ("encoder=cnn", "encoder must be one of od, oi, graph"),
    ("dueling=maybe", "dueling must be true or false"),
    ("gamma=2", "gamma must be in [0, 1]"),
    ("gaps=1", "gaps needs 2 comma-separated values"),
])
def test_bad_overrides_are_one_line_errors(item, message):
    with pytest.raises(ConfigError) as err:
        TrainConfig().with_overrides([item])
    assert message in str(err.value) and "\n" not in str(err.value)


def test_presets_are_the_thesis_tables():
    names = ["exp5.1-od", "exp5.1-oi", "exp5.1-gnn", "exp5.2-central", "exp5.2-decentral", "exp5.3-sac", "exp5.3-a2c"]
    for name in names:
        assert name in PRESETS and f"{name}-cpu" in PRESETS
        cpu_doc = PRESETS[f"{name}-cpu"].__doc__
        assert "measured" in cpu_doc and "min" in cpu_doc, name
    od, gnn, sac, a2c = (get_preset(n) for n in ("exp5.1-od", "exp5.1-gnn", "exp5.3-sac", "exp5.3-a2c"))
    assert (od.setup, od.encoder, od.episodes, od.buffer_size) == ("exp5.1", "od", 10_000, 5_000)
    assert (od.net.channels, od.net.conv_layers, od.net.fc_layers, od.net.fc_width, od.net.dueling) == (64, 4, 3, 64, True)
    lc = od.learner
    assert (lc.gamma, lc.batch_size, lc.lr, lc.target_entropy, lc.tau, lc.weight_decay) == (0.9, 512, 1e-4, 1.8, 5e-4, 1e-4)
    assert (lc.init_alpha, lc.lr_alpha, lc.lower_bound_v) == (1.0, 1e-3, -2.0)
    assert (gnn.encoder, gnn.net.gnn_layers, gnn.net.gnn_hidden, gnn.learner.init_alpha, gnn.learner.lr_alpha) == \
        ("graph", 5, 64, 0.01, 1e-4)
    assert (sac.setup, sac.encoder, sac.net.conv_layers, sac.net.fc_width, sac.learner.batch_size, sac.episodes) == \
        ("exp5.3", "oi", 6, 128, 256, 70_000)
    assert (a2c.algo, a2c.learner.epsilon, a2c.episodes) == ("a2c", 0.03, 100_000)
    c, d = get_preset("exp5.2-central"), get_preset("exp5.2-decentral")
    assert (c.setup, c.encoder, c.episodes, c.buffer_size, c.training) == ("exp5.2", "od", 40_000, 500, "central")
    assert (d.training, d.reward_sharing) == ("decentral", "shared")
    for name in PRESETS:
        assert get_preset(name).preset == name


# ------------------------------------------------------------------ resume = uninterrupted
def rows(out: Path, name: str) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_csv(out / name)]


def run_straight(cfg: TrainConfig, out: Path) -> None:
    tr = Trainer(cfg, out, tensorboard=False)
    tr.run()
    tr.close()


@pytest.mark.parametrize("preset,extra", [
    ("quick-sac", ()),
    ("quick-a2c", ()),
    ("quick-sac", ("encoder=graph",)),
    ("exp5.2-decentral-cpu", ("max_blocks=4", "gaps=1,2")),
])
def test_a_killed_and_resumed_run_gives_the_same_metrics(tmp_path, preset, extra):
    cfg = tiny(preset, "episodes=14", "checkpoint_every=4", "eval_every=6", "buffer_size=30", *extra)
    run_straight(cfg, tmp_path / "a")

    # crash (no cleanup, no final checkpoint) after episode 7: the last checkpoint is at episode 4 and
    # the logs already hold rows of episodes 5-7 (truncated on resume); a graceful stop after 10
    after_crash, after_stop, result = crash_stop_resume(cfg, tmp_path / "b")
    assert (after_crash, after_stop) == (4, 10)
    assert result.status == "finished" and result.episodes == 14
    assert_same_runs(tmp_path / "a", tmp_path / "b")


def test_checkpoint_holds_optimiser_buffer_and_generators(tmp_path):
    run_straight(tiny("quick-sac", "episodes=6"), tmp_path)
    ck = load_checkpoint(tmp_path / CHECKPOINT_NAME)
    assert set(ck["rng"]) == {"python", "numpy", "torch", "episodes", "act", "env", "envs", "bc"}
    agent = ck["agents"][0]
    assert {"opt_actor", "opt_critics", "opt_alpha", "modules"} <= set(agent["learner"])
    assert agent["buffer"]["size"] == ck["counters"]["env_steps"]
    assert not list(tmp_path.glob(".checkpoint.pt.tmp*"))
    assert json.loads((tmp_path / "config.json").read_text())["preset"] == "quick-sac"


def test_replay_memory_bound_is_checked(tmp_path):
    with pytest.raises(ConfigError, match="lower buffer_size or raise buffer_mib"):
        Trainer(tiny("quick-sac", "buffer_size=100000", "buffer_mib=1"), tmp_path, tensorboard=False)


# ------------------------------------------------------------------ reward weights
@pytest.mark.parametrize("item,message", [
    ("reward.sucess=10", "unknown reward weight 'sucess' in 'reward.sucess'; known: success, failure, closer"),
    ("success=10", "write reward.success=10"),
    ("reward.place=abc", "reward.place must be a number"),
    ("reward.place=inf", "reward.place must be a finite number"),
])
def test_a_bad_reward_weight_is_a_one_line_error(item, message):
    with pytest.raises(ConfigError) as err:
        TrainConfig().with_overrides([item])
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_set_reward_weight_changes_the_environments_reward():
    from drystone.train.environments import make_env

    default, changed = tiny(), tiny("quick-sac", "reward.place=-0.1", "reward.failure=-7")
    assert (changed.reward.place, changed.reward.failure, changed.reward.success) == (-0.1, -7.0, 5.0)
    assert "reward.success" in [f"{s}.{k}" for k, s in known_keys().items() if s]
    steps = []
    for cfg in (default, changed):
        env = make_env(cfg)
        obs, _ = env.reset(seed=0, options={"gap": 2})
        legal = int(obs["action_mask"].argmax())
        _, r_place, _, _, info = env.step(legal)
        env.reset(seed=0, options={"gap": 2})
        illegal = int((obs["action_mask"] == 0).argmax())
        _, r_fail, term, _, _ = env.step(illegal)
        steps.append((info["event"], r_place, term, r_fail))
    (event, place0, _, fail0), (_, place1, term, fail1) = steps
    assert event == "placed" and place1 - place0 == pytest.approx(0.1)  # the same placement, place cost -0.1
    assert term and (fail0, fail1) == (-2.0, -7.0)  # an illegal action scores the failure weight alone


def test_reward_weights_are_saved_and_restored_on_resume(tmp_path):
    cfg = tiny("quick-sac", "reward.success=10", "episodes=2", "eval_every=0")
    run_straight(cfg, tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["reward"]["success"] == 10.0
    assert load_checkpoint(tmp_path / CHECKPOINT_NAME)["config"]["reward"]["success"] == 10.0
    tr = Trainer.resume(tmp_path, ["episodes=3"], tensorboard=False)
    assert tr.cfg.reward == cfg.reward and tr.env.config.reward == cfg.reward
    tr.close()
    old = {k: v for k, v in cfg.to_dict().items() if k != "reward"}  # a config.json from before the weights
    assert TrainConfig.from_dict(old).reward == TrainConfig().reward


@pytest.mark.parametrize("override, key", [("encoder=oi-tip", "encoder"), ("channels=8", "net.channels"),
                                           ("algo=a2c", "algo"), ("setup=exp5.3", "setup")])
def test_resume_refuses_what_would_change_the_networks_and_leaves_the_run_untouched(tmp_path, override, key):
    run_straight(tiny("quick-sac", "episodes=2", "eval_every=0"), tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    with pytest.raises(ConfigError, match=rf"keeps its {key} .*checkpoint.*asked for.*drop that --set") as err:
        Trainer.resume(tmp_path, [override, "episodes=3"], tensorboard=False)
    assert "\n" not in str(err.value)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
    Trainer.resume(tmp_path, ["episodes=3", "lr=0.001"], tensorboard=False).close()  # the rest may change


def test_a_checkpoint_whose_config_no_longer_fits_its_networks_is_a_one_line_error(tmp_path):
    from drystone.train.checkpoints import load_policy, save_checkpoint

    run_straight(tiny("quick-sac", "episodes=1", "eval_every=0"), tmp_path)
    load_policy(tmp_path)  # as saved: loads
    payload = load_checkpoint(tmp_path)
    payload["config"]["net"]["channels"] = 6  # a hand-edited checkpoint
    save_checkpoint(tmp_path / "edited.pt", payload)
    with pytest.raises(ConfigError, match=r"edited\.pt: the saved networks do not fit .*size mismatch") as err:
        load_policy(tmp_path / "edited.pt")
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------ encoders
class Occupancy:
    """A tiny grid encoder: 1 where a cell (r = 0, r = 1) holds a ground or a block."""

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        return (2, width + 1, height + 1)

    def __call__(self, state):
        import numpy as np

        s = state.structure
        out = np.zeros((2, s.width + 1, s.height + 1), dtype=np.float32)
        out[:, : s.width, : s.height] = (s.occupancy() >= 0).transpose(2, 0, 1)
        return out


@pytest.fixture
def occupancy():
    from drystone.encoders import register_encoder, unregister_encoder

    register_encoder("occupancy", lambda max_blocks, n_robots, n_regions, obstacles: Occupancy())
    yield "occupancy"
    unregister_encoder("occupancy")


def test_a_registered_encoder_builds_observations_and_configs(occupancy):
    from drystone.encoders import ENCODERS, grid_encoder, register_encoder
    from drystone.train.environments import make_env

    assert list(ENCODERS)[:2] == ["od", "oi"] and occupancy in ENCODERS
    env = make_env(tiny())
    env.reset(seed=0, options={"gap": 2})
    x = grid_encoder(occupancy, 30, 2, 2)(env.state)
    w, h = env.config.layout.width, env.config.layout.height
    assert x.shape == (2, w + 1, h + 1) and x.sum() == (env.state.structure.occupancy() >= 0).sum() > 0
    assert tiny("quick-sac", f"encoder={occupancy}").encoder == occupancy  # --set encoder=occupancy
    with pytest.raises(ConfigError, match=r"encoder must be one of od, oi, graph, (.*, )?occupancy"):
        tiny("quick-sac", "encoder=occupanzy")
    with pytest.raises(ValueError, match="registered already"):
        register_encoder(occupancy, lambda *a: Occupancy())
    with pytest.raises(ValueError, match="reserved"):
        register_encoder("graph", lambda *a: Occupancy())
    with pytest.raises(ValueError, match=r"unknown grid encoder 'nope'; registered: od, oi, (.*, )?occupancy"):
        grid_encoder("nope", 30, 2, 2)


def test_a_registered_encoder_trains(occupancy, tmp_path):
    from drystone.envs.registration import make_config

    try:
        make_config("quick").with_(encoder=occupancy)
    except ValueError:
        pytest.skip("EnvConfig's validation does not take registered encoders yet (drystone.envs.core)")
    cfg = tiny("quick-sac", f"encoder={occupancy}", "episodes=2", "eval_every=0")
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    w, h = tr.env.config.layout.width, tr.env.config.layout.height
    assert tr.observer.codec.obs_shape == (2, w + 1, h + 1)
    assert tr.run().status == "finished"
    tr.close()


# ------------------------------------------------------------------ the CLI
def cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="drystone")
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)
    args = parser.parse_args(list(argv))
    return int(args.func(args))


def test_every_cli_command_smoke_runs(tmp_path, capsys):
    out = tmp_path / "run"
    sets = [a for kv in TINY for a in ("--set", kv)]
    assert cli("train", "--preset", "quick-sac", *sets, "--set", "episodes=3", "--out", str(out), "--no-progress") == 0
    assert "status=finished episodes=3" in capsys.readouterr().out
    assert {"config.json", "checkpoint.pt", "episodes.csv", "eval.csv"} <= {p.name for p in out.iterdir()}
    assert (out / "tb").is_dir()
    assert cli("train", "--out", str(out), "--resume", "--set", "episodes=5") == 0     # with the progress bar
    assert "episodes=5" in capsys.readouterr().out
    assert cli("eval", str(out / CHECKPOINT_NAME), "--episodes", "2") == 0
    text = capsys.readouterr().out
    assert "greedy" in text and "stochastic" in text and "1-4" in text
    assert cli("eval", str(out), "--episodes", "1", "--json") == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["greedy"]["success_rate"]) == {"1", "2"} and report["episode"] == 5
    assert cli("train", "--list-presets") == 0
    assert "exp5.3-a2c-cpu" in capsys.readouterr().out
    assert cli("train", "--list-keys") == 0
    assert "learner.lr = 0.0001" in capsys.readouterr().out


def test_cli_errors_are_one_line_with_status_2(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli("train", "--preset", "quick-sac", "--set", "chanels=4", "--out", str(out)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "did you mean 'channels'" in err
    assert cli("train", "--preset", "nope") == 2
    assert cli("train") == 2
    assert cli("train", "--out", str(tmp_path / "none"), "--resume") == 2
    assert cli("eval", str(tmp_path / "none.pt")) == 2
    assert cli("train", "--preset", "quick-sac", *[a for kv in TINY for a in ("--set", kv)], "--set", "episodes=1",
               "--out", str(out), "--no-progress", "--no-tensorboard") == 0
    capsys.readouterr()
    assert cli("train", "--preset", "quick-sac", "--out", str(out)) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert cli("train", "--preset", "quick-a2c", "--out", str(out), "--resume") == 2


def test_ctrl_c_writes_a_checkpoint_and_resume_continues(tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    sets = [a for kv in TINY for a in ("--set", kv)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "drystone", "train", "--preset", "quick-sac", *sets, "--set", "episodes=100000",
         "--set", "eval_every=0", "--out", str(out), "--no-progress", "--no-tensorboard"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "episodes.csv").exists():
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "status=interrupted" in stdout and "writing a checkpoint" in stderr
    ck = load_checkpoint(out / CHECKPOINT_NAME)
    assert ck["counters"]["episode"] == len(read_csv(out / "episodes.csv")) > 0


# ------------------------------------------------------------------ learning
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sac_learns_the_quick_task(tmp_path, seed):
    """SAC reaches ≥ 80 % greedy success on gaps 1–2 of ``quick`` on every one of three seeds (about a
    minute each on the 2-core machine).  Measured: greedy 1.0 at episode 500 on 10 of 10 seeds (seeds
    0–9, docs/results.md "Quick tasks"), so a single seed's luck cannot decide this test."""
    cfg = get_preset("quick-sac").with_overrides(["episodes=500", "eval_every=100", f"seed={seed}"])
    t0 = time.perf_counter()
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    result = tr.run()
    tr.close()
    greedy = result.last_eval["greedy"]
    rate = sum(greedy.values()) / len(greedy)
    assert rate >= 0.8, (seed, greedy, time.perf_counter() - t0)


def test_train_gaps_restrict_the_episodes_not_the_evaluation(tmp_path):
    cfg = get_preset("quick-sac").with_overrides(["train_gaps=2,2", "episodes=6", "eval_every=0", "eval_episodes=1",
                                                  "channels=4", "batch_size=4"])
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    result = tr.run()
    tr.close()
    assert {r["gap"] for r in read_csv(tmp_path / "episodes.csv")} == {"2"}
    assert set(result.last_eval["greedy"]) == {1, 2}


def test_critic_warmup_keeps_the_cloned_actor_while_the_critics_learn(tmp_path):
    import torch

    cfg = get_preset("quick-sac").with_overrides(["demos=bc", "bc_updates=20", "critic_warmup=1000", "total_steps=40",
                                                  "eval_every=0", "channels=4", "batch_size=8", "learning_starts=8"])
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    assert tr._use_demonstrations()
    actor0 = [p.detach().clone() for p in tr.agents[0].learner.actor.parameters()]
    critic0 = [p.detach().clone() for p in tr.agents[0].learner.critics[0].parameters()]
    tr.run()
    tr.close()
    assert tr.updates > 0
    assert all(torch.equal(a, b) for a, b in zip(actor0, tr.agents[0].learner.actor.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(critic0, tr.agents[0].learner.critics[0].parameters()))
    with pytest.raises(ConfigError, match="critic_warmup"):
        get_preset("quick-a2c").with_overrides(["critic_warmup=10"])


def test_the_cloning_columns_are_in_train_csv_from_the_warm_up_on(tmp_path):
    """The critics' warm-up rows (no cloning term) come before the rows with one: the log keeps one
    header (bc_loss empty/NaN while warming up, then the term's own mean), where it used to crash."""
    cfg = get_preset("quick-sac").with_overrides(["demos=bc", "bc_updates=5", "critic_warmup=10", "bc_weight=1",
                                                  "total_steps=60", "eval_every=0", "channels=4", "batch_size=8",
                                                  "learning_starts=8", "log_every=5"])
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    tr.run()
    tr.close()
    rows = read_csv(tmp_path / "train.csv")
    assert int(rows[-1]["updates"]) > 20
    warm = [r for r in rows if int(r["updates"]) <= 10]
    later = [r for r in rows if int(r["updates"]) > 15]
    assert warm and later
    assert all(r["bc_loss"] in ("", "nan") for r in warm)
    assert all(float(r["bc_loss"]) > 0 and 0 < float(r["bc_weight"]) <= 1 for r in later)
    assert "_bc_count" not in rows[0]


def test_a_run_leaves_subnormal_floats_alone(tmp_path):
    """Training flushes denormals for speed, and restores the processor's default when it returns
    (other code in the process — e.g. hypothesis's float strategies — needs subnormals)."""
    import numpy as np

    tiny = np.array([5e-324])
    cfg = get_preset("quick-sac").with_overrides(["episodes=2", "eval_every=0", "eval_episodes=0", "channels=4",
                                                  "batch_size=4"])
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    tr.run()
    tr.close()
    assert (tiny * 1.0)[0] > 0.0
