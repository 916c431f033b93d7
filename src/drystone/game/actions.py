"""The thesis's augmented base action sets (facts §2.5) and their masks (facts §2.6).

A flat action index is the row-major (C-order) index of a tuple:

==========================  ==========================================================
set                         dimensions (outer → inner)
==========================  ==========================================================
centralized, last block     ``(N, Tg+Tb, Tb, Smax_sup, Smax_new, 6)``
centralized, any support    ``(N, M+R, Tg+Tb, Tb, Smax_sup, Smax_new, 6)``
per robot (decentralized)   ``([M+R,] Tg+Tb, Tb+1, Smax_sup, Smax_new, 6)``
==========================  ==========================================================

meaning ``(robot, [support slot], support type, new type, support side j, new side i, k)``.  ``Tg``
ground types and ``Tb`` block types; the support-type dimension gives each support type its own actions
(thesis Fig. 24).  A support slot ``e < R`` is ground region ``e``, ``e ≥ R`` is block ``e − R``.  In
the per-robot set, new type ``Tb`` is *stay* (only ``(0, 0, Tb, 0, 0, 0)`` is used).  Side ``j`` is
an id among the support's sides of orientation ``(k + 3) mod 6``, side ``i`` among the new block's sides
of orientation ``k``.  Support types index ground types first (the thesis code indexed block type 0 as
the last support type, facts §11.8; fixed here).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from drystone.sim.actions import combined_table
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure
from drystone.sim.types import IntArray

Mode = Literal["last", "any"]


@dataclass(frozen=True)
class Decoded:
    """A decoded action: which robot places what against which element (or stays)."""

    robot: int
    stay: bool
    support: int = -1  # element id
    support_type: int = -1
    shape: int = -1  # index into the block types
    support_side: int = -1
    new_side: int = -1
    k: int = -1


@dataclass(frozen=True, eq=False)
class ActionSet:
    """One of the base action sets above.

    Attributes:
        block_shapes: the ``Tb`` block types.
        ground_shapes: the ``Tg`` ground types (from the layout).
        n_robots: ``N``.
        mode: ``"last"`` (support = last block, or the start ground) or ``"any"`` (any element).
        max_blocks: ``M``, blocks that can be supports in ``"any"`` mode.
        n_regions: ``R``, the number of grounds in every task.
        per_robot: the decentralized per-robot set (no robot dimension, a stay action).
    """

    block_shapes: tuple[Shape, ...]
    ground_shapes: tuple[Shape, ...]
    n_robots: int = 2
    mode: Mode = "last"
    max_blocks: int = 30
    n_regions: int = 2
    per_robot: bool = False

    def __post_init__(self) -> None:
        if self.mode not in ("last", "any"):
            raise ValueError(f"mode must be 'last' or 'any', got {self.mode!r}")
        if not self.block_shapes:
            raise ValueError("at least one block type is needed")

    @cached_property
    def support_shapes(self) -> tuple[Shape, ...]:
        """Support types: ground types, then block types."""
        return self.ground_shapes + self.block_shapes

    @cached_property
    def smax_sup(self) -> int:
        """Most support sides of one orientation over all support types."""
        return int(max(s.n_sides.max() for s in self.support_shapes))

    @cached_property
    def smax_new(self) -> int:
        """Most new-block sides of one orientation over all block types."""
        return int(max(s.n_sides.max() for s in self.block_shapes))

    @cached_property
    def dims(self) -> tuple[int, ...]:
        """The shape of the base action set (see the module docstring)."""
        n_new = len(self.block_shapes) + (1 if self.per_robot else 0)
        inner = (len(self.support_shapes), n_new, self.smax_sup, self.smax_new, 6)
        slots = (self.max_blocks + self.n_regions,) if self.mode == "any" else ()
        robot = () if self.per_robot else (self.n_robots,)
        return robot + slots + inner

    @cached_property
    def n(self) -> int:
        """Size of the base action set."""
        return int(np.prod(self.dims))

    @cached_property
    def _inner_size(self) -> int:
        return int(np.prod(self.dims[-5:]))

    @cached_property
    def stay_index(self) -> int:
        """Flat index of *stay* in the per-robot set."""
        if not self.per_robot:
            raise ValueError("only the per-robot (decentralized) action set has a stay action")
        return int(np.ravel_multi_index((0,) * (len(self.dims) - 4) + (len(self.block_shapes), 0, 0, 0), self.dims))

    @cached_property
    def _ground_key(self) -> dict[frozenset[tuple[int, int, int]], int]:
        return {g.key: u for u, g in enumerate(self.ground_shapes)}

    def support_type(self, structure: Structure, element: int) -> int:
        """Support-type index of an element (its ground type, or ``Tg`` + its block type).

        Raises:
            ValueError: the element's shape is not one of the action set's types.
        """
        e = structure.elements[element]
        if e.is_ground:
            u = self._ground_key.get(e.shape.key)
            if u is None:
                raise ValueError(f"ground {element} has a shape that is not one of the {len(self.ground_shapes)} ground types")
            return u
        for t, shape in enumerate(self.block_shapes):
            if shape is e.shape or shape.key == e.shape.key:
                return len(self.ground_shapes) + t
        raise ValueError(f"block {element - structure.n_grounds} is not one of the block types")

    def _table(self, u: int) -> tuple[IntArray, IntArray, IntArray]:
        """For support type ``u``: local flat index (within the inner 5 dims), offset delta, cells."""
        return _local_table(self, u)

    def slot(self, structure: Structure, element: int) -> int:
        """Support slot of an element in ``"any"`` mode."""
        return element if element < structure.n_grounds else self.n_regions + element - structure.n_grounds

    def supports(self, structure: Structure, start_ground: int) -> list[int]:
        """Elements usable as support now: the last block (or the start ground), or every element
        that has a slot (``"any"``)."""
        if self.mode == "last":
            return [len(structure.elements) - 1] if structure.n_blocks else [start_ground]
        n = min(len(structure.elements), structure.n_grounds + self.max_blocks)
        return list(range(n))

    def mask(
        self, structure: Structure, robot: int, start_ground: int, remove_colliding: bool
    ) -> np.ndarray:
        """``[n]`` int8 mask of the actions robot ``robot`` may take (facts §2.6)."""
        out = np.zeros(self.n, dtype=np.int8)
        for e in self.supports(structure, start_ground):
            idx = self._entries(structure, robot, e, remove_colliding)
            out[idx] = 1
        if self.per_robot:
            out[self.stay_index] = 1
        return out

    def _base(self, structure: Structure, robot: int, element: int) -> int:
        inner = self._inner_size
        if self.mode == "any":
            base = self.slot(structure, element) * inner
            if not self.per_robot:
                base += robot * (self.max_blocks + self.n_regions) * inner
            return base
        return 0 if self.per_robot else robot * inner

    def _entries(self, structure: Structure, robot: int, element: int, remove_colliding: bool) -> IntArray:
        u = self.support_type(structure, element)
        local, delta, cells = self._table(u)
        idx = self._base(structure, robot, element) + local
        if not remove_colliding or len(local) == 0:
            return idx
        off = structure.elements[element].offset
        shift = np.array([off[0], off[1], 0], dtype=np.int64)
        fits = structure.cells_fit(cells + shift)
        return idx[fits]

    def decode(self, structure: Structure, action: int, start_ground: int, robot: int | None = None) -> Decoded:
        """The meaning of flat index ``action`` in ``structure`` (no validity check).

        Args:
            robot: the acting robot for the per-robot set (which has no robot dimension).
        """
        parts = [int(v) for v in np.unravel_index(int(action), self.dims)]
        r = robot if self.per_robot else parts.pop(0)
        if r is None:
            raise ValueError("decode of a per-robot action needs the robot")
        if self.mode == "any":
            slot = parts.pop(0)
            element = slot if slot < self.n_regions else structure.n_grounds + slot - self.n_regions
        else:
            element = self.supports(structure, start_ground)[0]
        u, t, j, i, k = parts
        if self.per_robot and t == len(self.block_shapes):
            return Decoded(r, True)
        return Decoded(r, False, element, u, t, j, i, k)

    def encode(self, structure: Structure, d: Decoded) -> int:
        """The flat index of a decoded action (inverse of :meth:`decode`)."""
        if d.stay:
            return self.stay_index
        parts: list[int] = [] if self.per_robot else [d.robot]
        if self.mode == "any":
            parts.append(self.slot(structure, d.support))
        parts += [d.support_type, d.shape, d.support_side, d.new_side, d.k]
        return int(np.ravel_multi_index(tuple(parts), self.dims))


def _local_table(aset: ActionSet, u: int) -> tuple[IntArray, IntArray, IntArray]:
    cache = aset.__dict__.setdefault("_tables", {})
    if u not in cache:
        table = combined_table(aset.support_shapes[u], aset.block_shapes)
        inner = aset.dims[-5:]
        local = np.ravel_multi_index(
            (np.full(len(table.k), u), table.shape, table.support_side, table.new_side, table.k), inner
        ).astype(np.int64)
        cache[u] = (local, table.delta, table.cells)
    return cache[u]  # type: ignore[no-any-return]
