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
class CombinedTable:
    """Placements of every shape of a tuple against one support shape, with the cells they cover
    (``C`` candidates, ordered by new shape, then k, j, i)."""

    shape: IntArray  # [C] index into the shapes tuple
    k: IntArray
    support_side: IntArray
    new_side: IntArray
    delta: IntArray  # [C, 2]
    cells: IntArray  # [C, max_cells, 3] covered cells relative to the support offset (padded)


@lru_cache(maxsize=1024)
def combined_table(support: Shape, shapes: tuple[Shape, ...]) -> CombinedTable:
    """The (cached) :class:`CombinedTable` of ``shapes`` against ``support``."""
    width = max(s.n_cells for s in shapes)
    parts = []
    for t, new in enumerate(shapes):
        table = placement_table(support, new)
        c = len(table.k)
        if c == 0:
            continue
        padded = np.concatenate([new.cells, np.repeat(new.cells[:1], width - new.n_cells, axis=0)])
        cells = padded[None, :, :] + np.concatenate([table.delta, np.zeros((c, 1), np.int64)], axis=1)[:, None, :]
        parts.append((np.full(c, t), table.k, table.support_side, table.new_side, table.delta, cells))
    if not parts:
        z = np.zeros(0, dtype=np.int64)
        return CombinedTable(z, z, z, z, np.zeros((0, 2), np.int64), np.zeros((0, width, 3), np.int64))
    return CombinedTable(*(np.concatenate([p[i] for p in parts]) for i in range(6)))


@dataclass(frozen=True)
class FeasiblePlacements:
    """Candidate placements (``n`` of them), ordered by support element, then new shape, k, j, i.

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
    shapes = tuple(shapes)
    elements = structure.elements
    if supports is None:
        supports = range(len(elements))
    groups: dict[int, tuple[Shape, list[int]]] = {}
    for e in supports:
        el = elements[e]
        groups.setdefault(id(el.shape), (el.shape, []))[1].append(e)
    out: list[tuple[IntArray, IntArray, IntArray, IntArray, IntArray, IntArray, BoolArray]] = []
    for sup_shape, elems in groups.values():
        table = combined_table(sup_shape, shapes)
        c = len(table.k)
        if c == 0:
            continue
        base = np.array([elements[e].offset for e in elems], dtype=np.int64)  # [m, 2]
        m = len(elems)
        shift = np.zeros((m, 1, 1, 3), dtype=np.int64)
        shift[:, 0, 0, :2] = base
        fits = structure.cells_fit(table.cells[None] + shift).reshape(-1)  # [m * c]
        idx = np.flatnonzero(fits) if remove_colliding else np.arange(m * c)
        row, col = np.divmod(idx, c)
        out.append(
            (
                np.asarray(elems, dtype=np.int64)[row], table.shape[col], table.k[col],
                table.support_side[col], table.new_side[col], base[row] + table.delta[col], fits[idx],
            )
        )
    if not out:
        z = np.zeros(0, dtype=np.int64)
        return FeasiblePlacements(z, z, z, z, z, np.zeros((0, 2), np.int64), np.zeros(0, dtype=bool))
    cols = [np.concatenate([o[i] for o in out]) for i in range(7)]
    if len(out) > 1:
        order = np.argsort(cols[0], kind="stable")
        cols = [c[order] for c in cols]
    # (already int64 and bool: astype without a copy states the dtypes for the type checker)
    *ints, ok = cols
    sup, shp, kk, sside, nside, off = (c.astype(np.int64, copy=False) for c in ints)
    return FeasiblePlacements(sup, shp, kk, sside, nside, off, ok.astype(bool, copy=False))
