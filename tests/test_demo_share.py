"""Symmetric sampling of demonstrations and online data (``demo_share``): kept rows are never overwritten
and every batch draws its share from them."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from drystone.agents import GridCodec, GridObservation  # noqa: E402
from drystone.agents.replay import GridReplayBuffer  # noqa: E402
from drystone.train.config import ConfigError, TrainConfig  # noqa: E402


def _fill(buf: GridReplayBuffer, rewards) -> None:
    mask = np.zeros(16, np.int8)
    mask[[1, 4]] = 1
    o = GridObservation(np.zeros((2, 3, 3), np.float32), mask)
    for r in rewards:
        buf.add(o, 0, float(r), o, False)


def test_kept_transitions_survive_the_ring_and_fill_their_share_of_every_batch():
    buf = GridReplayBuffer(GridCodec((2, 3, 3), 16, np.ones(2)), capacity=10, seed=0)
    _fill(buf, [-1, -2, -3])  # the "demonstrations"
    buf.keep()
    _fill(buf, range(100, 130))  # 30 own transitions through 7 free rows
    rewards = sorted(buf.sample(10).reward.tolist())
    assert rewards[:3] == [-3.0, -2.0, -1.0] and rewards[3:] == [float(r) for r in range(123, 130)]
    for _ in range(20):
        r = buf.sample(6, kept_share=0.5).reward.tolist()
        assert sum(x < 0 for x in r) == 3 and len(set(r)) == 6
    assert buf.split(6, 0.5) == (3, 3) and buf.split(20, 0.5) == (3, 17)  # never more than are kept
    twin = GridReplayBuffer(GridCodec((2, 3, 3), 16, np.ones(2)), capacity=10, seed=5)
    twin.load_state_dict(buf.state_dict())
    assert twin.kept == 3
    _fill(twin, [999])
    _fill(buf, [999])
    assert torch.equal(twin.sample(8, 0.5).reward, buf.sample(8, 0.5).reward)
    full = GridReplayBuffer(GridCodec((2, 3, 3), 16, np.ones(2)), capacity=3, seed=0)
    _fill(full, [1, 2, 3])
    with pytest.raises(ValueError, match="nothing would be left"):
        full.keep()


def test_without_kept_rows_sampling_is_unchanged():
    a, b = (GridReplayBuffer(GridCodec((2, 3, 3), 16, np.ones(2)), capacity=10, seed=7) for _ in range(2))
    _fill(a, range(8))
    _fill(b, range(8))
    assert torch.equal(a.sample(5, kept_share=0.5).reward, b.sample(5).reward)


@pytest.mark.parametrize("items,message", [
    (["demo_share=0.5"], "use demos=buffer or both"),
    (["demos=bc", "demo_share=0.5"], "use demos=buffer or both"),
    (["demos=both", "demo_share=1"], r"demo_share must be in \[0, 1\)"),
])
def test_bad_demo_share_is_one_line(items, message):
    with pytest.raises(ConfigError, match=message):
        TrainConfig().with_overrides(items)


def test_a_run_with_symmetric_sampling_keeps_its_demonstrations(tmp_path):
    from drystone.train.presets import get_preset
    from drystone.train.trainer import Trainer

    cfg = get_preset("quick-sac").with_overrides(["demos=both", "demo_share=0.5", "episodes=12", "eval_every=0",
                                                  "eval_episodes=1", "channels=4", "batch_size=8",
                                                  "learning_starts=8", "bc_updates=5", "buffer_size=12"])
    tr = Trainer(cfg, tmp_path, tensorboard=False)
    sampled = []
    real = tr.agents[0].buffer.sample
    tr.agents[0].buffer.sample = lambda n, share=0.0: sampled.append((n, share)) or real(n, share)
    result = tr.run()
    tr.close()
    buf = tr.agents[0].buffer
    assert buf.kept > 0 and len(buf) == 12 and buf.added > 12  # the ring wrapped past the demonstrations
    assert result.updates > 0 and sampled and all(s == (8, 0.5) for s in sampled)
