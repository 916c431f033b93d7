"""Replay buffers: preallocated, bounded in memory, storing compact encodings (never simulator states).

A transition is ``(s, m, a, r, s′, m′, terminal)`` (thesis §4.4).  ``terminal`` is True when the
episode *terminated* at ``s′`` (success or failure; its mask is all zero); a truncated episode (the
step limit) stores ``terminal=False`` and the real ``s′``, so that the learner bootstraps from it.

* :class:`GridReplayBuffer` — every array is allocated once, ``capacity`` rows: grids as small integers
  (:class:`~drystone.agents.codecs.GridCodec`, 1 byte per cell and channel for OD/OI), masks bit-packed
  (``ceil(n/8)`` bytes), actions ``int32``, rewards ``float32``, terminal flags ``bool``.  Its size is
  :attr:`~GridReplayBuffer.nbytes`, known before the first transition.
* :class:`GraphReplayBuffer` — graphs vary in size, so transitions are packed into ``int32`` words
  (:class:`~drystone.agents.codecs.GraphCodec`) in one preallocated arena of ``max_bytes``; the oldest
  transitions are dropped when either the arena or ``capacity`` is full (first in, first out).

Both sample a mini-batch uniformly **without replacement** from what they hold, with their own
``numpy`` generator (saved in :meth:`state_dict`), and return a :class:`TransitionBatch`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from drystone.agents.codecs import GraphArrays, GraphCodec, GridCodec, GridObservation, Observations


@dataclass
class TransitionBatch:
    """A mini-batch of ``B`` transitions.

    Attributes:
        obs: observations ``s`` with their masks ``m``.
        action: ``[B]`` long, the learner action: a position in ``obs``'s list of legal actions.
        reward: ``[B]`` float32.
        next_obs: observations ``s′`` with their masks ``m′`` (all False where terminal).
        terminal: ``[B]`` bool, the episode terminated at ``s′``.
    """

    obs: Observations
    action: Tensor
    reward: Tensor
    next_obs: Observations
    terminal: Tensor

    def __len__(self) -> int:
        return int(self.action.shape[0])

    def to(self, device: torch.device | str) -> TransitionBatch:
        """The same batch on ``device``."""
        return TransitionBatch(self.obs.to(device), self.action.to(device), self.reward.to(device),
                               self.next_obs.to(device), self.terminal.to(device))


def _sample_indices(rng: np.random.Generator, size: int, batch_size: int) -> np.ndarray:
    if batch_size > size:
        raise ValueError(f"cannot sample {batch_size} transitions without replacement from {size}")
    return np.sort(rng.choice(size, batch_size, replace=False))


class GridReplayBuffer:
    """Ring buffer of grid transitions (module docstring).

    Args:
        codec: how observations are stored.
        capacity: transitions held (the oldest is overwritten).
        seed: seed of the sampling generator.
    """

    def __init__(self, codec: GridCodec, capacity: int, seed: int = 0) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.codec = codec
        self.capacity = capacity
        shape = (capacity, *codec.obs_shape)
        self.obs = np.zeros(shape, dtype=codec.store_dtype)
        self.next_obs = np.zeros(shape, dtype=codec.store_dtype)
        self.mask = np.zeros((capacity, codec.mask_bytes), dtype=np.uint8)
        self.next_mask = np.zeros((capacity, codec.mask_bytes), dtype=np.uint8)
        self.action = np.zeros(capacity, dtype=np.int32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.terminal = np.zeros(capacity, dtype=bool)
        self.size = 0
        self.pos = 0
        self.added = 0
        self.kept = 0  # the first `kept` rows are never overwritten (keep())
        self.rng = np.random.default_rng(seed)

    def keep(self) -> None:
        """Keep the transitions held now for the rest of the run (e.g. planner demonstrations): they are
        never overwritten, and :meth:`sample` with a ``kept_share`` draws that share of a batch from
        them and the rest from the others.

        Raises:
            ValueError: the buffer is full (nothing would be left for new transitions).
        """
        if self.size >= self.capacity:
            raise ValueError(f"cannot keep {self.size} transitions in a buffer of {self.capacity}: "
                             "nothing would be left for new ones; raise buffer_size")
        self.kept = self.size

    def split(self, batch_size: int, kept_share: float) -> tuple[int, int]:
        """``(k, m)``: how many of a batch :meth:`sample` draws from the kept transitions and from the
        others."""
        k = min(self.kept, round(kept_share * batch_size)) if self.kept else 0
        return k, batch_size - k

    @property
    def nbytes(self) -> int:
        """Bytes held by the preallocated arrays (does not grow)."""
        return sum(a.nbytes for a in self._arrays().values())

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"obs": self.obs, "next_obs": self.next_obs, "mask": self.mask, "next_mask": self.next_mask,
                "action": self.action, "reward": self.reward, "terminal": self.terminal}

    def __len__(self) -> int:
        return self.size

    def add(self, obs: GridObservation, action: int, reward: float, next_obs: GridObservation,
            terminal: bool) -> None:
        """Store one transition (``action``: the position of the chosen action among ``obs``'s legal
        ones, :meth:`GridCodec.position`)."""
        i = self.pos
        self.obs[i] = self.codec.compress(obs.x)
        self.next_obs[i] = self.codec.compress(next_obs.x)
        self.mask[i] = self.codec.pack_mask(obs.mask)
        self.next_mask[i] = self.codec.pack_mask(next_obs.mask)
        self.action[i] = action
        self.reward[i] = reward
        self.terminal[i] = terminal
        self.pos = (i + 1) % self.capacity
        self.pos = max(self.pos, self.kept)  # the ring wraps past the kept rows
        self.size = min(self.size + 1, self.capacity)
        self.added += 1

    def sample(self, batch_size: int, kept_share: float = 0.0) -> TransitionBatch:
        """``batch_size`` distinct transitions, uniformly; with ``kept_share > 0`` (and kept transitions,
        :meth:`keep`) that share of them uniformly from the kept ones and the rest uniformly from the
        others ("symmetric sampling" of demonstrations and online data at 0.5).

        Raises:
            ValueError: fewer transitions than asked for (of either kind).
        """
        if kept_share > 0 and self.kept:
            k, m = self.split(batch_size, kept_share)
            idx = np.concatenate([_sample_indices(self.rng, self.kept, k),
                                  self.kept + _sample_indices(self.rng, self.size - self.kept, m)])
        else:
            idx = _sample_indices(self.rng, self.size, batch_size)
        c = self.codec
        acts, mask = c.candidates_packed(self.mask[idx])
        next_acts, next_mask = c.candidates_packed(self.next_mask[idx])
        return TransitionBatch(
            Observations(c.decompress(self.obs[idx]), mask, acts),
            torch.from_numpy(self.action[idx].astype(np.int64)),
            torch.from_numpy(self.reward[idx]),
            Observations(c.decompress(self.next_obs[idx]), next_mask, next_acts),
            torch.from_numpy(self.terminal[idx]),
        )

    def state_dict(self) -> dict[str, Any]:
        """The filled rows, the ring position and the generator state."""
        n = self.size
        return {"arrays": {k: a[:n].copy() for k, a in self._arrays().items()}, "size": n, "pos": self.pos,
                "added": self.added, "kept": self.kept, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (same codec and capacity)."""
        n = int(state["size"])
        if n > self.capacity:
            raise ValueError(f"the saved buffer holds {n} transitions, more than the capacity {self.capacity}")
        for k, a in self._arrays().items():
            a[:n] = state["arrays"][k]
        self.size, self.pos, self.added = n, int(state["pos"]), int(state["added"])
        self.kept = int(state.get("kept", 0))
        self.rng.bit_generator.state = state["rng"]


class GraphReplayBuffer:
    """FIFO buffer of graph transitions in a preallocated arena (module docstring).

    Args:
        codec: the graph codec of the action set.
        capacity: most transitions held.
        max_bytes: size of the arena (the memory bound of the stored graphs).
        seed: seed of the sampling generator.
    """

    def __init__(self, codec: GraphCodec, capacity: int, max_bytes: int = 256 * 2**20, seed: int = 0) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.codec = codec
        self.capacity = capacity
        self.arena = np.zeros(max(int(max_bytes) // 4, 1), dtype=np.int32)
        self.offset = np.zeros(capacity, dtype=np.int64)  # per slot: start word of the record
        self.length = np.zeros(capacity, dtype=np.int64)
        self.split = np.zeros(capacity, dtype=np.int64)  # word where s′ begins
        self.action = np.zeros(capacity, dtype=np.int32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.terminal = np.zeros(capacity, dtype=bool)
        self.head = 0  # sequence number of the next transition
        self.tail = 0  # sequence number of the oldest one held
        self.write = 0  # next free word of the arena
        self.added = 0
        self.rng = np.random.default_rng(seed)

    @property
    def nbytes(self) -> int:
        """Bytes held by the preallocated arrays (does not grow)."""
        return int(sum(a.nbytes for a in (self.arena, self.offset, self.length, self.split, self.action,
                                          self.reward, self.terminal)))

    def __len__(self) -> int:
        return self.head - self.tail

    def _drop_oldest(self) -> None:
        self.tail += 1

    def add(self, obs: GraphArrays, action: int, reward: float, next_obs: GraphArrays, terminal: bool) -> None:
        """Store one transition (``action`` is the position of the chosen action node in ``obs``).

        Raises:
            ValueError: one transition is larger than the arena.
        """
        first = self.codec.pack(obs)
        record = np.concatenate([first, self.codec.pack(next_obs)])
        n = record.shape[0]
        size = self.arena.shape[0]
        if n > size:
            raise ValueError(f"a graph transition of {4 * n} bytes does not fit the arena of {4 * size} bytes")
        if len(self) == self.capacity:
            self._drop_oldest()
        start = self.write
        if start + n > size:
            # wrap: the records after `start` are the oldest ones; drop them first (FIFO)
            while len(self) and self.offset[self.tail % self.capacity] >= start:
                self._drop_oldest()
            start = 0
        end = start + n
        while len(self):
            t = self.tail % self.capacity
            lo, hi = self.offset[t], self.offset[t] + self.length[t]
            if lo < end and start < hi:
                self._drop_oldest()
            else:
                break
        self.arena[start:end] = record
        slot = self.head % self.capacity
        self.offset[slot], self.length[slot], self.split[slot] = start, n, start + first.shape[0]
        self.action[slot], self.reward[slot], self.terminal[slot] = action, reward, terminal
        self.head += 1
        self.write = end
        self.added += 1

    def sample(self, batch_size: int) -> TransitionBatch:
        """``batch_size`` distinct transitions, uniformly."""
        idx = _sample_indices(self.rng, len(self), batch_size)
        slots = (self.tail + idx) % self.capacity
        obs, nxt = [], []
        for s in slots.tolist():
            g, _ = self.codec.unpack(self.arena, int(self.offset[s]))
            h, _ = self.codec.unpack(self.arena, int(self.split[s]))
            obs.append(g)
            nxt.append(h)
        return TransitionBatch(
            self.codec.collate(obs),
            torch.from_numpy(self.action[slots].astype(np.int64)),
            torch.from_numpy(self.reward[slots]),
            self.codec.collate(nxt),
            torch.from_numpy(self.terminal[slots]),
        )

    def state_dict(self) -> dict[str, Any]:
        """The held records where they lie in the arena, their scalars and the generator state (so
        that a restored buffer drops the same transitions later)."""
        slots = (self.tail + np.arange(len(self))) % self.capacity
        records = [self.arena[self.offset[s]:self.offset[s] + self.length[s]].copy() for s in slots.tolist()]
        return {"records": records, "offset": self.offset[slots].copy(),
                "split": (self.split[slots] - self.offset[slots]).copy(),
                "action": self.action[slots].copy(), "reward": self.reward[slots].copy(),
                "terminal": self.terminal[slots].copy(), "write": self.write, "added": self.added,
                "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (same codec; capacity and arena at least as large)."""
        n = len(state["records"])
        if n > self.capacity or int(state["write"]) > self.arena.shape[0]:
            raise ValueError("the saved graph buffer does not fit this buffer's capacity or arena")
        self.tail, self.head = 0, n
        for q, rec in enumerate(state["records"]):
            start = int(state["offset"][q])
            if start + rec.shape[0] > self.arena.shape[0]:
                raise ValueError("the saved graph buffer does not fit this buffer's arena")
            self.arena[start:start + rec.shape[0]] = rec
            self.offset[q], self.length[q] = start, rec.shape[0]
            self.split[q] = start + int(state["split"][q])
        self.action[:n], self.reward[:n], self.terminal[:n] = state["action"], state["reward"], state["terminal"]
        self.write = int(state["write"])
        self.added = int(state["added"])
        self.rng.bit_generator.state = state["rng"]


ReplayBuffer = GridReplayBuffer | GraphReplayBuffer

__all__ = ["GraphReplayBuffer", "GridReplayBuffer", "ReplayBuffer", "TransitionBatch"]
