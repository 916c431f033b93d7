"""Several environments collecting at once (``num_envs``): the lockstep loop plays what single episodes
play, runs are reproducible, and a resumed run writes what an uninterrupted one does."""

from __future__ import annotations

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from conftest import assert_same_runs, crash_stop_resume  # noqa: E402
from drystone.train.config import ConfigError, TrainConfig  # noqa: E402
from drystone.train.presets import get_preset  # noqa: E402
from drystone.train.records import read_csv  # noqa: E402
from drystone.train.rollout import learner_act, learner_act_batch, play_episode, play_episodes  # noqa: E402
from drystone.train.trainer import Trainer  # noqa: E402

TINY = ["channels=4", "conv_layers=1", "fc_layers=1", "fc_width=8", "batch_size=8", "log_every=5",
        "eval_episodes=2", "gnn_layers=2", "gnn_hidden=8", "gnn_in_channels=4"]


def tiny(preset: str, *extra: str) -> TrainConfig:
    return get_preset(preset).with_overrides([*TINY, *extra])


def rows(out: Path, name: str) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_csv(out / name)]


@pytest.mark.parametrize("preset,extra", [
    ("quick-sac", ()),
    ("quick-sac", ("encoder=graph",)),
    ("exp5.2-decentral-cpu", ("max_blocks=4", "gaps=1,3")),
])
def test_the_lockstep_loop_plays_each_episode_as_alone(preset, extra):
    """With a deterministic (greedy) policy, K episodes in lockstep are the K single episodes of the same
    seeds: the same transitions in every environment and the same results."""
    from drystone.agents import build_learner
    from drystone.train.environments import Observer, make_env

    cfg = tiny(preset, *extra)
    envs = [make_env(cfg) for _ in range(3)]
    observer = Observer.for_env(envs[0], cfg.encoder)
    n_agents = 1 if cfg.training == "central" else 2
    torch.manual_seed(0)
    learners = [build_learner(cfg.algo, observer.codec, cfg.net, cfg.learner) for _ in range(n_agents)]
    starts = [(11, None), (12, {"gap": 1}), (13, None)]
    seen: list[list[tuple]] = [[] for _ in starts]
    alone = []
    for k, (seed, options) in enumerate(starts):
        alone.append(play_episode(envs[0], learner_act(observer, learners), "greedy", None, observer=observer,
                                  seed=seed, options=options,
                                  on_transition=lambda i, o, q, r, o2, t, k=k: seen[k].append((i, q, r, t))))
    together: list[tuple] = []
    ended: list[int] = []
    results = play_episodes(envs, learner_act_batch(observer, learners), "greedy", None, observer=observer,
                            starts=starts, on_transition=lambda i, o, q, r, o2, t: together.append((i, q, r, t)),
                            on_end=lambda k, r: ended.append(k))
    assert results == alone
    assert sorted(ended) == [0, 1, 2]
    assert sorted(together) == sorted(x for s in seen for x in s) and len(together) == sum(map(len, seen))


@pytest.mark.parametrize("preset,extra", [
    ("quick-sac", ()),
    ("quick-a2c", ()),
    ("exp5.2-decentral-cpu", ("max_blocks=4", "gaps=1,2")),
])
def test_a_killed_and_resumed_run_with_several_environments_gives_the_same_metrics(tmp_path, preset, extra):
    cfg = tiny(preset, "num_envs=3", "episodes=14", "checkpoint_every=4", "eval_every=5", "buffer_size=30", *extra)
    tr = Trainer(cfg, tmp_path / "a", tensorboard=False)
    assert len(tr.envs) == 3
    result = tr.run()
    tr.close()
    assert result.episodes == 14
    episodes = read_csv(tmp_path / "a" / "episodes.csv")
    assert [int(r["episode"]) for r in episodes] == list(range(1, 15))
    assert sum(int(r["length"]) for r in episodes) == result.env_steps
    assert {int(r["episode"]) for r in read_csv(tmp_path / "a" / "eval.csv")} == {6, 12, 14}  # waves end at 3, 6, ...

    after_crash, after_stop, result = crash_stop_resume(cfg, tmp_path / "b")
    # the checkpoint after the crash at 7 is that of the wave that passed 4 (episode 6); the stop at 10
    # waits for the wave in flight (10-12)
    assert (after_crash, after_stop) == (6, 12)
    assert result.status == "finished" and result.episodes == 14
    assert_same_runs(tmp_path / "a", tmp_path / "b")


def test_several_environments_change_the_collection_not_the_update_ratio(tmp_path):
    cfg = tiny("quick-sac", "episodes=12", "eval_every=0", "eval_episodes=1", "learning_starts=8")
    out = {}
    for k in (1, 4):
        tr = Trainer(cfg.with_overrides([f"num_envs={k}"]), tmp_path / str(k), tensorboard=False)
        out[k] = tr.run()
        tr.close()
    for k, r in out.items():
        # one update per stored transition once the buffer holds learning_starts of them
        assert r.updates == r.env_steps - 8 + 1, k
    a, b = (rows(tmp_path / str(k), "episodes.csv") for k in (1, 4))
    assert [r["gap"] for r in a] != [] and len(a) == len(b) == 12


@pytest.mark.parametrize("item,message", [
    ("num_envs=0", "num_envs must be >= 1"),
])
def test_bad_num_envs_is_one_line(item, message):
    with pytest.raises(ConfigError, match=message):
        TrainConfig().with_overrides([item])
    with pytest.raises(ConfigError, match="num_envs is for algo=sac and algo=a2c"):
        get_preset("quick-exit").with_overrides(["num_envs=2"])
