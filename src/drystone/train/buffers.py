"""Replay buffers of a run, sized against its memory bound (``buffer_size`` transitions, ``buffer_mib``).

A grid buffer stores each transition's two grids in the codec's compact dtype, two bit-packed masks, the
action, the reward and the terminal flag; it is refused up front when ``buffer_size`` of them would not
fit in ``buffer_mib``.  A graph buffer keeps its graphs in an arena of ``buffer_mib`` and drops the
oldest transitions when it is full.
"""

from __future__ import annotations

import numpy as np

from drystone.agents.codecs import GraphCodec, GridCodec
from drystone.agents.replay import GraphReplayBuffer, GridReplayBuffer, ReplayBuffer
from drystone.train.config import ConfigError, TrainConfig

TRANSITION_OVERHEAD = 9
"""Bytes of a grid transition besides grids and masks: the action (int32), the reward (float32) and
the terminal flag (bool)."""


def grid_transition_bytes(codec: GridCodec) -> int:
    """Bytes one transition takes in a :class:`~drystone.agents.replay.GridReplayBuffer` of ``codec``."""
    return 2 * int(np.prod(codec.obs_shape)) * codec.store_dtype.itemsize + 2 * codec.mask_bytes + TRANSITION_OVERHEAD


def make_replay_buffer(cfg: TrainConfig, codec: GridCodec | GraphCodec, seed: int) -> ReplayBuffer:
    """One agent's replay buffer: ``cfg.buffer_size`` transitions within ``cfg.buffer_mib`` MiB.

    Args:
        cfg: the run's configuration.
        codec: the observer's codec (grid or graph).
        seed: the buffer's sampling seed.

    Raises:
        ConfigError: a grid buffer of ``buffer_size`` transitions would need more than ``buffer_mib``.
    """
    limit = int(cfg.buffer_mib * 2**20)
    if isinstance(codec, GraphCodec):
        return GraphReplayBuffer(codec, cfg.buffer_size, max_bytes=limit, seed=seed)
    need = grid_transition_bytes(codec) * cfg.buffer_size
    if need > limit:
        raise ConfigError(
            f"a replay buffer of {cfg.buffer_size} transitions needs {need / 2**20:.1f} MiB, more than "
            f"buffer_mib={cfg.buffer_mib:g}; lower buffer_size or raise buffer_mib"
        )
    return GridReplayBuffer(codec, cfg.buffer_size, seed=seed)


__all__ = ["TRANSITION_OVERHEAD", "grid_transition_bytes", "make_replay_buffer"]
