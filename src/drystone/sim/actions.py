"""Feasible relative placements: every (support, new shape, k, support side, new side) and whether
it fits (facts §2.5–2.6; the "any support" mask of exp 5.2 and the action list of the planners).

For a support of shape ``S`` and a new shape ``T``, relative placement translates ``T`` by
``support_offset + δ(S, T, k, j, i)``; the ``δ`` table does not depend on where the support is, so it
is computed once per pair of shapes and cached.  Checking every candidate then costs one vectorised
occupancy lookup per new shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from drystone.sim import lattice
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure
from drystone.sim.types import BoolArray, IntArray


@dataclass(frozen=True)
class PlacementTable:
    """All relative placements of ``new`` against ``support``: ``c`` candidates.

    Attributes:
        k: ``[c]`` orientation of the new block's contact side.
        support_side: ``[c]`` id ``j`` among the support's sides of orientation ``(k+3) mod 6``.
        new_side: ``[c]`` id ``i`` among the new block's sides of orientation ``k``.
        delta: ``[c, 2]`` offset of the new block relative to the support's offset.
    """

    k: IntArray
    support_side: IntArray
    new_side: IntArray
    delta: IntArray


@lru_cache(maxsize=4096)
def placement_table(support: Shape, new: Shape) -> PlacementTable:
    """The (cached) :class:`PlacementTable` of ``new`` against ``support``, ordered by k, j, i."""
    ks, js, is_, deltas = [], [], [], []
    for k in range(lattice.N_ORIENTATIONS):
        sup_sides = support.sides_by_orientation[(k + 3) % 6]
        new_sides = new.sides_by_orientation[k]
        if len(sup_sides) == 0 or len(new_sides) == 0:
            continue
        target = lattice.side_neighbour(sup_sides)[:, :2]
        for j in range(len(sup_sides)):
            for i in range(len(new_sides)):
                ks.append(k)
                js.append(j)
                is_.append(i)
                deltas.append(target[j] - new_sides[i, :2])
    arr = np.asarray(deltas, dtype=np.int64).reshape(-1, 2)
    return PlacementTable(
        np.asarray(ks, dtype=np.int64), np.asarray(js, dtype=np.int64),
        np.asarray(is_, dtype=np.int64), arr,
    )


@dataclass(frozen=True)
class FeasiblePlacements:
    """Candidate placements (``n`` of them), grouped by new shape, then support, then k, j, i.

    Attributes:
        support: ``[n]`` element id of the support (grounds first, then blocks).
        shape: ``[n]`` index of the new shape in the ``shapes`` argument.
        k, support_side, new_side: ``[n]`` the relative-placement parameters.
        offset: ``[n, 2]`` translation of the new shape.
        fits: ``[n]`` True when the block would be inside the grid and collide with nothing.
    """

    support: IntArray
    shape: IntArray
    k: IntArray
    support_side: IntArray
    new_side: IntArray
    offset: IntArray
    fits: BoolArray

    def __len__(self) -> int:
        return len(self.support)


def feasible_placements(
    structure: Structure,
    shapes: Sequence[Shape],
    supports: Sequence[int] | None = None,
    remove_colliding: bool = True,
) -> FeasiblePlacements:
    """Every relative placement of each of ``shapes`` against each support element.

    Args:
        structure: the current structure.
        shapes: the block types that may be placed.
        supports: element ids allowed as support (default: every ground and block, "any support").
        remove_colliding: keep only placements that fit (inside the grid, no overlap).
    """
    if supports is None:
        supports = range(len(structure.elements))
    groups: dict[int, tuple[Shape, list[int]]] = {}
    for e in supports:
        el = structure.elements[e]
        groups.setdefault(id(el.shape), (el.shape, []))[1].append(e)
    cols: dict[str, list[IntArray]] = {n: [] for n in ("support", "shape", "k", "j", "i", "offset", "fits")}
    for t, new in enumerate(shapes):
        offs, metas = [], []
        for sup_shape, elems in groups.values():
            table = placement_table(sup_shape, new)
            c = len(table.k)
            if c == 0:
                continue
            base = np.array([structure.elements[e].offset for e in elems], dtype=np.int64)
            offs.append((base[:, None, :] + table.delta[None, :, :]).reshape(-1, 2))
            m = len(elems)
            metas.append(
                (
                    np.repeat(np.asarray(elems, dtype=np.int64), c),
                    np.tile(table.k, m), np.tile(table.support_side, m), np.tile(table.new_side, m),
                )
            )
        if not offs:
            continue
        off = np.concatenate(offs)
        cells = new.cells[None, :, :] + np.concatenate([off, np.zeros((len(off), 1), np.int64)], axis=1)[:, None, :]
        fits = structure.cells_fit(cells)
        keep = fits if remove_colliding else np.ones(len(off), dtype=bool)
        cols["support"].append(np.concatenate([mt[0] for mt in metas])[keep])
        cols["k"].append(np.concatenate([mt[1] for mt in metas])[keep])
        cols["j"].append(np.concatenate([mt[2] for mt in metas])[keep])
        cols["i"].append(np.concatenate([mt[3] for mt in metas])[keep])
        cols["shape"].append(np.full(int(keep.sum()), t, dtype=np.int64))
        cols["offset"].append(off[keep])
        cols["fits"].append(fits[keep])

    def cat(name: str, shape: tuple[int, ...] = (0,), dtype: type = np.int64) -> np.ndarray:
        return np.concatenate(cols[name]) if cols[name] else np.zeros(shape, dtype=dtype)

    return FeasiblePlacements(
        cat("support"), cat("shape"), cat("k"), cat("j"), cat("i"),
        cat("offset", (0, 2)), cat("fits", (0,), bool),
    )
