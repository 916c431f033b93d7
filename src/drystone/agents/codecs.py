"""Observations as the learners see them, compact forms for the replay buffers, and batching.

Two kinds of observation:

* :class:`GridObservation` — a grid encoding ``float32 [C, W+1, H+1]`` (OD or OI, facts §7.1–7.2) and
  the ``int8 [n]`` mask over the base action set.  :class:`GridCodec` stores the grid exactly as small
  integers (every channel is an integer divided by a per-channel scale: ``max_blocks``, ``n_robots``,
  ``n_regions`` or 1) and batches observations into an ``[B, C, W+1, H+1]`` float tensor plus the
  legal actions of each observation as ``[B, K]`` candidate indices (``K`` = most legal actions in the
  batch; the networks evaluate their output layer only there).
* :class:`GraphArrays` — the heterogeneous graph of thesis §4.1.1 as plain numpy arrays (node features
  per node type, forward edges per relation).  Its ``new_block`` nodes are the legal actions, so an
  action is a node position ``q`` (``action_index[q]`` is the flat environment action).
  :class:`GraphCodec` packs it into ``int32`` words for the replay buffer and collates a list of graphs
  into one ``torch_geometric`` ``HeteroData`` batch — the same tensors as
  ``Batch.from_data_list`` of the encoder's undirected graphs (node features, ``batch`` and ``ptr``
  vectors per node type, offset edge indices, reverse relations ``rev_*``), built with a few vectorised
  concatenations instead of per-graph Python objects (about 30× faster at 256 graphs).

Both codecs produce :class:`Observations`: the network input and a ``[B, K]`` bool mask of legal
entries, ``K`` the largest number of legal actions in the batch (padding is illegal), so one masked
categorical distribution serves both.  **A learner's action is a position** ``k < K`` in that list:
for grids the ``k``-th legal base action in increasing order (``actions[b, k]``), for graphs the
``k``-th action node.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from drystone.encoders.graph import EDGE_TYPES, NODE_TYPES
from drystone.encoders.grid import SPAN_KINDS, OrderDependentGrid, OrderIndependentGrid, TipCentredGrid
from drystone.game.actions import ActionSet

EdgeType = tuple[str, str, str]


@dataclass
class Observations:
    """A batch of observations ready for a network.

    Attributes:
        inputs: ``float32 [B, C, W+1, H+1]`` tensor (grids) or a ``HeteroData`` batch (graphs).
        mask: ``bool [B, K]`` legal entries of the network's output.
        actions: grids: ``long [B, K]`` the base action of each entry (the legal ones in increasing
            order, then padding 0); graphs: ``None``.
    """

    inputs: Any
    mask: Tensor
    actions: Tensor | None = None

    def __len__(self) -> int:
        return int(self.mask.shape[0])

    def to(self, device: torch.device | str) -> Observations:
        """The same observations on ``device``."""
        actions = self.actions.to(device) if self.actions is not None else None
        return Observations(self.inputs.to(device), self.mask.to(device), actions)


# ---------------------------------------------------------------------------------------------- grids
@dataclass(frozen=True)
class GridObservation:
    """One grid observation.

    Attributes:
        x: ``float32 [C, W+1, H+1]`` grid encoding.
        mask: ``int8 [n]`` legal actions of the base action set.
    """

    x: np.ndarray
    mask: np.ndarray


def grid_channel_scale(encoder: object) -> np.ndarray | None:
    """``[C]`` the integer each channel of ``encoder``'s output is divided by, or ``None`` if unknown.

    OD (facts §7.1): ``max_blocks`` ×2, ``n_robots`` ×2, ``n_regions`` ×2; OI (facts §7.2): 1 ×10,
    ``n_robots`` ×2, ``n_regions`` ×2; obstacle channels: 1 ×2.  A tip-centred window: its base's, 1
    for the inside-grid channel and, with ``span``, the steps of its three channels (``SPAN_KINDS``).
    """
    if isinstance(encoder, TipCentredGrid):
        base = grid_channel_scale(encoder.base)
        if base is None:
            return None
        return np.concatenate([base, [1.0], SPAN_KINDS[encoder.span][1] if encoder.span is not None else []])
    if isinstance(encoder, OrderDependentGrid):
        scale = [encoder.max_blocks] * 2 + [encoder.n_robots] * 2 + [encoder.n_regions] * 2
    elif isinstance(encoder, OrderIndependentGrid):
        scale = [1] * 10 + [encoder.n_robots] * 2 + [encoder.n_regions] * 2
    else:
        return None
    if encoder.obstacles:
        scale += [1, 1]
    return np.maximum(np.asarray(scale, dtype=np.float64), 1.0)


@dataclass(frozen=True, eq=False)
class GridCodec:
    """Compact storage and batching of :class:`GridObservation` (see the module docstring).

    Args:
        obs_shape: ``(C, W+1, H+1)``.
        n_actions: size ``n`` of the base action set.
        channel_scale: ``[C]`` per-channel divisor (:func:`grid_channel_scale`); ``None`` stores
            float32.
    """

    obs_shape: tuple[int, int, int]
    n_actions: int
    channel_scale: np.ndarray | None = None

    @property
    def store_dtype(self) -> np.dtype[Any]:
        """``int8`` when every stored integer fits (scale ≤ 127), else ``int16``; float32 without scales."""
        if self.channel_scale is None:
            return np.dtype(np.float32)
        return np.dtype(np.int8) if float(self.channel_scale.max()) <= 127 else np.dtype(np.int16)

    @property
    def mask_bytes(self) -> int:
        """Bytes of one bit-packed mask."""
        return (self.n_actions + 7) // 8

    def compress(self, x: np.ndarray) -> np.ndarray:
        """``x`` (``float32 [C, W+1, H+1]``) in :attr:`store_dtype`.

        Raises:
            ValueError: ``x`` is not an integer multiple of ``1/scale`` in every channel (the encoder
                does not match the scales).
        """
        if x.shape != self.obs_shape:
            raise ValueError(f"observation of shape {x.shape}, expected {self.obs_shape}")
        if self.channel_scale is None:
            return np.asarray(x, dtype=np.float32)
        scaled = x.astype(np.float64) * self.channel_scale[:, None, None]
        q = np.rint(scaled)
        if np.abs(scaled - q).max(initial=0.0) > 1e-3:
            raise ValueError("the grid observation is not exactly representable with the channel scales; "
                             "pass channel_scale=None to store float32")
        out: np.ndarray = q.astype(self.store_dtype)
        return out

    def decompress(self, stored: np.ndarray) -> Tensor:
        """``float32 [B, C, W+1, H+1]`` tensor from stored ``[B, C, W+1, H+1]`` arrays."""
        t = torch.from_numpy(np.ascontiguousarray(stored)).to(torch.float32)
        if self.channel_scale is None:
            return t
        return t / torch.as_tensor(self.channel_scale, dtype=torch.float32)[:, None, None]

    def pack_mask(self, mask: np.ndarray) -> np.ndarray:
        """``uint8 [ceil(n/8)]`` bit-packed mask."""
        return np.packbits(np.asarray(mask, dtype=bool))

    def unpack_masks(self, packed: np.ndarray) -> np.ndarray:
        """``bool [B, n]`` from ``uint8 [B, ceil(n/8)]``."""
        out: np.ndarray = np.unpackbits(packed, axis=1, count=self.n_actions).astype(bool)
        return out

    @staticmethod
    def candidates(masks: np.ndarray) -> tuple[Tensor, Tensor]:
        """``(actions long [B, K], mask bool [B, K])``: the legal entries of ``masks`` (``[B, n]``) in
        increasing order, padded with 0 / False to the longest row (``K ≥ 1``)."""
        masks = np.asarray(masks, dtype=bool)
        rows, cols = np.nonzero(masks)  # row-major: the columns of each row in increasing order
        return GridCodec._pad(rows, cols, masks.shape[0])

    def candidates_packed(self, packed: np.ndarray) -> tuple[Tensor, Tensor]:
        """:meth:`candidates` of bit-packed masks (``uint8 [B, ceil(n/8)]``), unpacking only their
        non-zero bytes."""
        rows, cols = np.nonzero(packed)
        bits = np.unpackbits(packed[rows, cols][:, None], axis=1).astype(bool)  # [m, 8], most significant first
        r, b = np.nonzero(bits)
        return self._pad(rows[r], cols[r] * 8 + b, packed.shape[0])

    @staticmethod
    def _pad(rows: np.ndarray, cols: np.ndarray, batch: int) -> tuple[Tensor, Tensor]:
        counts = np.bincount(rows, minlength=batch)
        width = max(int(counts.max(initial=0)), 1)
        starts = np.zeros(batch, dtype=np.int64)
        np.cumsum(counts[:-1], out=starts[1:])
        pos = np.arange(len(cols)) - np.repeat(starts, counts)
        actions = np.zeros((batch, width), dtype=np.int64)
        actions[rows, pos] = cols
        mask = np.arange(width)[None, :] < counts[:, None]
        return torch.from_numpy(actions), torch.from_numpy(mask)

    @staticmethod
    def position(mask: np.ndarray, action: int) -> int:
        """The learner action (position among the legal actions) of base action ``action``."""
        m = np.asarray(mask, dtype=bool)
        if not m[action]:
            raise ValueError(f"action {action} is not legal")
        return int(m[:action].sum())

    @staticmethod
    def base_action(mask: np.ndarray, position: int) -> int:
        """The base action at ``position`` among the legal actions of ``mask``."""
        return int(np.flatnonzero(mask)[position])

    def collate(self, observations: Sequence[GridObservation]) -> Observations:
        """Batch observations for acting (no compression)."""
        x = torch.from_numpy(np.stack([o.x for o in observations]).astype(np.float32, copy=False))
        actions, mask = self.candidates(np.stack([np.asarray(o.mask, dtype=bool) for o in observations]))
        return Observations(x, mask, actions)


# --------------------------------------------------------------------------------------------- graphs
@dataclass(frozen=True)
class GraphArrays:
    """One heterogeneous graph as numpy arrays (forward relations only).

    Attributes:
        x: per node type of :data:`drystone.encoders.graph.NODE_TYPES`, ``float32 [n_t, F_t]``.
        edges: per relation of :data:`drystone.encoders.graph.EDGE_TYPES`, ``int32 [2, e_r]`` (for a
            relation between nodes of one type, already symmetric).
        action_index: ``int64 [n_new_block]`` flat environment action of each action node (not stored
            in the replay buffer).
    """

    x: tuple[np.ndarray, ...]
    edges: tuple[np.ndarray, ...]
    action_index: np.ndarray

    @property
    def n_actions(self) -> int:
        """Number of action (``new_block``) nodes."""
        return int(self.x[NODE_TYPES.index("new_block")].shape[0])


def _reverse_types(forward: Sequence[EdgeType]) -> list[EdgeType]:
    return [(d, f"rev_{r}", s) for s, r, d in forward if s != d]


@dataclass(frozen=True, eq=False)
class GraphCodec:
    """Compact storage and batching of :class:`GraphArrays` for one action set.

    Args:
        action_set: the environment's action set (fixes the feature widths).
    """

    action_set: ActionSet

    @property
    def node_types(self) -> tuple[str, ...]:
        """Node types, in storage order."""
        return NODE_TYPES

    @property
    def edge_types(self) -> tuple[EdgeType, ...]:
        """Forward relations, in storage order."""
        return EDGE_TYPES

    @property
    def feature_dims(self) -> dict[str, int]:
        """Feature width of every node type (module docstring of :mod:`drystone.encoders.graph`)."""
        tg, tb = len(self.action_set.ground_shapes), len(self.action_set.block_shapes)
        stay = 1 if self.action_set.per_robot else 0
        return {"ground": tg + 2, "block": tb + 2, "robot": 6, "side_sup": 7, "new_block": tb + stay + 1}

    @property
    def metadata(self) -> tuple[list[str], list[EdgeType]]:
        """``(node types, relations)`` of the batched (undirected) graphs."""
        return list(NODE_TYPES), list(EDGE_TYPES) + _reverse_types(EDGE_TYPES)

    def from_hetero(self, data: Any) -> GraphArrays:
        """:class:`GraphArrays` from a :class:`~drystone.encoders.graph.GraphEncoder` graph built with
        ``undirected=False``."""
        x = tuple(np.ascontiguousarray(data[t].x.numpy(), dtype=np.float32) for t in NODE_TYPES)
        edges = []
        for et in EDGE_TYPES:
            ei = data[et].edge_index.numpy().astype(np.int32)
            if et[0] == et[2] and ei.shape[1]:
                ei = np.unique(np.concatenate([ei, ei[::-1]], axis=1), axis=1)  # ToUndirected's coalesce
            edges.append(np.ascontiguousarray(ei))
        return GraphArrays(x, tuple(edges), data.action_index.numpy().astype(np.int64))

    # ------------------------------------------------------------------ storage as int32 words
    def pack(self, g: GraphArrays) -> np.ndarray:
        """``int32 [words]``: node counts, edge counts, features (float32 bits), edges."""
        header = [a.shape[0] for a in g.x] + [e.shape[1] for e in g.edges]
        parts = [np.asarray(header, dtype=np.int32)]
        parts += [np.ascontiguousarray(a, dtype=np.float32).reshape(-1).view(np.int32) for a in g.x]
        parts += [np.asarray(e, dtype=np.int32).reshape(-1) for e in g.edges]
        return np.concatenate(parts)

    def unpack(self, words: np.ndarray, start: int = 0) -> tuple[GraphArrays, int]:
        """The graph packed at ``words[start:]`` and the position after it."""
        n_nodes, n_edges = len(NODE_TYPES), len(EDGE_TYPES)
        header = words[start:start + n_nodes + n_edges]
        pos = start + n_nodes + n_edges
        dims = self.feature_dims
        xs = []
        for t, n in zip(NODE_TYPES, header[:n_nodes].tolist()):
            size = n * dims[t]
            xs.append(words[pos:pos + size].view(np.float32).reshape(n, dims[t]))
            pos += size
        es = []
        for e in header[n_nodes:].tolist():
            es.append(words[pos:pos + 2 * e].reshape(2, e))
            pos += 2 * e
        return GraphArrays(tuple(xs), tuple(es), np.zeros(0, dtype=np.int64)), pos

    # ------------------------------------------------------------------ batching
    def collate(self, graphs: Sequence[GraphArrays]) -> Observations:
        """One ``HeteroData`` batch of ``graphs`` and the ``[B, A_max]`` mask of their action nodes.

        The batch holds, per node type, ``x`` ``[Σ n_t, F_t]``, ``batch`` ``[Σ n_t]`` and ``ptr``
        ``[B + 1]``; per relation (reverse ones included) ``edge_index`` offset into the batch; and
        ``num_graphs``.
        """
        from torch_geometric.data import HeteroData

        b = len(graphs)
        data = HeteroData()
        ptrs: dict[str, np.ndarray] = {}
        for i, t in enumerate(NODE_TYPES):
            counts = np.fromiter((g.x[i].shape[0] for g in graphs), dtype=np.int64, count=b)
            ptr = np.zeros(b + 1, dtype=np.int64)
            np.cumsum(counts, out=ptr[1:])
            ptrs[t] = ptr
            width = self.feature_dims[t]
            x = np.concatenate([g.x[i] for g in graphs]) if b else np.zeros((0, width), np.float32)
            data[t].x = torch.from_numpy(x.reshape(-1, width))
            data[t].batch = torch.from_numpy(np.repeat(np.arange(b, dtype=np.int64), counts))
            data[t].ptr = torch.from_numpy(ptr)
        for j, (s, r, d) in enumerate(EDGE_TYPES):
            counts = np.fromiter((g.edges[j].shape[1] for g in graphs), dtype=np.int64, count=b)
            if counts.sum():
                ei = np.concatenate([g.edges[j] for g in graphs], axis=1).astype(np.int64)
                ei[0] += np.repeat(ptrs[s][:-1], counts)
                ei[1] += np.repeat(ptrs[d][:-1], counts)
            else:
                ei = np.zeros((2, 0), dtype=np.int64)
            edge_index = torch.from_numpy(ei)
            data[s, r, d].edge_index = edge_index
            if s != d:
                data[d, f"rev_{r}", s].edge_index = edge_index.flip(0)
        data.num_graphs = b
        counts = np.diff(ptrs["new_block"])
        width = max(int(counts.max(initial=0)), 1)
        mask = torch.from_numpy(np.arange(width)[None, :] < counts[:, None])
        return Observations(data, mask)


__all__ = [
    "GraphArrays", "GraphCodec", "GridCodec", "GridObservation", "Observations", "grid_channel_scale",
]
