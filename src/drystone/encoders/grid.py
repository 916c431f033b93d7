"""Grid encoders of the thesis (facts §7.1–7.2), in lattice index space.

Arrays are ``float32 [C, W+1, H+1]`` indexed ``[channel, x, y]``; up and down cells of the same
``(x, y)`` are separate channels (``r = 0`` first).  The extra column ``x = W`` and row ``y = H`` are the
thesis code's guard (always "empty").

Order-dependent (OD), 6 channels: ``occupancy / max_blocks`` (−1 empty, 0 ground, ``b + 1`` for block
``b``), ``holder / n_robots`` (−1 not held), ``region / n_regions`` (−1 none), each for r = 0, 1.

Order-independent (OI), 14 channels: the six outer-side flags ``(r, s) = (0,0), (0,1), (0,2), (1,0),
(1,1), (1,2)`` (1 where the cell owns an outer side of its block or ground; interior sides of a block
are absent, interface sides appear on both cells), "is last block" ×2 (the ground cells while no block
exists), "is ground" ×2, holder ×2, region ×2 (as OD).

With ``obstacles=True`` both encoders append two channels (r = 0, 1) that are 1 on obstacle cells.

Both are registered in :data:`drystone.encoders.registry.ENCODERS` as ``"od"`` and ``"oi"``;
:func:`grid_encoder` builds any registered encoder by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from drystone.encoders.registry import GridEncoderLike, build_encoder, register_encoder
from drystone.sim.structure import Structure


class EncoderInput(Protocol):
    """What the encoders read from a state (``drystone.game.state.BuildState`` is one)."""

    @property
    def structure(self) -> Structure: ...


BuildState = EncoderInput


def _base_arrays(state: BuildState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = state.structure
    w, h = s.width, s.height
    occ = np.full((w + 1, h + 1, 2), -1, dtype=np.int64)
    occ[:w, :h] = s.occupancy()
    obstacle = occ == -2
    occ[obstacle] = -1
    elem = occ.copy()
    g = s.n_grounds
    block = occ - g + 1  # 1-based block id
    occ = np.where(occ < 0, -1, np.where(occ < g, 0, block))
    region_of = s.region
    holder_of = np.full(len(s.elements), -1)
    for n, b in enumerate(s.holds):
        if b >= 0:
            holder_of[g + b] = n
    safe = np.maximum(elem, 0)
    region = np.where(elem >= 0, region_of[safe] if len(region_of) else -1, -1)
    holder = np.where(elem >= 0, holder_of[safe] if len(holder_of) else -1, -1)
    return np.stack([occ, holder, region]), elem, obstacle


@dataclass(frozen=True)
class OrderDependentGrid:
    """OD encoder (facts §7.1): block id, robot id, region id per cell."""

    max_blocks: int = 30
    n_robots: int = 2
    n_regions: int = 2
    obstacles: bool = False

    def channels(self) -> int:
        """Number of channels."""
        return 6 + (2 if self.obstacles else 0)

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        """Output shape ``(C, W+1, H+1)``."""
        return (self.channels(), width + 1, height + 1)

    def __call__(self, state: BuildState) -> np.ndarray:
        """Encode ``state``."""
        (occ, holder, region), _, obstacle = _base_arrays(state)
        scale = (self.max_blocks, self.n_robots, self.n_regions)
        parts = [a.transpose(2, 0, 1) / float(max(sc, 1)) for a, sc in zip((occ, holder, region), scale)]
        if self.obstacles:
            parts.append(obstacle.transpose(2, 0, 1).astype(np.float64))
        return np.concatenate(parts).astype(np.float32)


@dataclass(frozen=True)
class OrderIndependentGrid:
    """OI encoder (facts §7.2): outer sides, last block, ground, robot, region per cell."""

    n_robots: int = 2
    n_regions: int = 2
    obstacles: bool = False

    def channels(self) -> int:
        """Number of channels."""
        return 14 + (2 if self.obstacles else 0)

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        """Output shape ``(C, W+1, H+1)``."""
        return (self.channels(), width + 1, height + 1)

    def __call__(self, state: BuildState) -> np.ndarray:
        """Encode ``state``."""
        s = state.structure
        w, h = s.width, s.height
        (occ, holder, region), elem, obstacle = _base_arrays(state)
        out = np.zeros((self.channels(), w + 1, h + 1), dtype=np.float32)
        for e in s.elements:
            sides = e.sides
            ch = 3 * sides[:, 2] + sides[:, 3]  # (r, s) order = orientation order
            out[ch, sides[:, 0], sides[:, 1]] = 1.0
        last = s.n_grounds + s.n_blocks - 1 if s.n_blocks else -1
        is_last = (elem == last) if last >= 0 else (occ == 0)
        out[6:8] = is_last.transpose(2, 0, 1)
        out[8:10] = (occ == 0).transpose(2, 0, 1)
        out[10:12] = holder.transpose(2, 0, 1) / float(max(self.n_robots, 1))
        out[12:14] = region.transpose(2, 0, 1) / float(max(self.n_regions, 1))
        if self.obstacles:
            out[14:16] = obstacle.transpose(2, 0, 1)
        return out


def grid_encoder(name: str, max_blocks: int, n_robots: int, n_regions: int, obstacles: bool = False) -> GridEncoderLike:
    """The grid encoder registered as ``name`` (``"od"``, ``"oi"`` or one added with
    :func:`~drystone.encoders.registry.register_encoder`) for a game with these sizes.

    Args:
        max_blocks: the step limit (blocks; blocks × robots in the decentralized game).
        n_robots: robots.
        n_regions: ground regions of the layout.
        obstacles: the layout has obstacle cells (two more channels).

    Raises:
        ValueError: ``name`` is not registered.
    """
    return build_encoder(name, max_blocks, n_robots, n_regions, obstacles)


def _od(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> OrderDependentGrid:
    return OrderDependentGrid(max_blocks, n_robots, n_regions, obstacles)


def _oi(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> OrderIndependentGrid:
    return OrderIndependentGrid(n_robots, n_regions, obstacles)


register_encoder("od", _od, replace=True)
register_encoder("oi", _oi, replace=True)

__all__ = ["EncoderInput", "OrderDependentGrid", "OrderIndependentGrid", "grid_encoder"]
