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

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from drystone.sim.actions import combined_table
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure
from drystone.sim.types import IntArray

Mode = Literal["last", "any"]

_EMPTY = -1  # Structure.occupancy() of an empty cell
_NO_CELLS = np.zeros((0, 1), dtype=np.int64)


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
    def _stay_array(self) -> IntArray:
        return np.array([self.stay_index], dtype=np.int64)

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

    def legal(self, structure: Structure, robot: int, start_ground: int, remove_colliding: bool) -> IntArray:
        """``[m]`` int64 flat indices of the actions robot ``robot`` may take, sorted ascending (the
        non-zeros of :meth:`mask`; facts §2.6).  Read-only.

        Costs what the legal set costs: each support element's candidates (and, with collision
        removal, the cells they cover) are computed once per support type, offset and grid and kept;
        a call gathers them and checks every candidate's cells in one occupancy lookup.
        """
        idx_parts: list[IntArray] = []
        cell_parts: list[IntArray] = []
        for e in self.supports(structure, start_ground):
            local, cells = self._element_candidates(structure, e, remove_colliding)
            if len(local):
                idx_parts.append(self._base(structure, robot, e) + local)
                cell_parts.append(cells)
        if not idx_parts:
            out = np.zeros(0, dtype=np.int64)
        else:
            # supports come in slot order and each element's candidates are sorted: already ascending
            out = idx_parts[0] if len(idx_parts) == 1 else np.concatenate(idx_parts)
            if remove_colliding:
                cells = cell_parts[0] if len(cell_parts) == 1 else np.concatenate(cell_parts)
                free = structure.occupancy().reshape(-1)[cells] == _EMPTY
                out = out[free.all(axis=1)]
            if self.mode == "any" and structure.n_grounds > self.n_regions:
                out = np.unique(out)  # more grounds than ground slots: slots overlap (as they always did)
        if self.per_robot:
            at = int(np.searchsorted(out, self.stay_index))
            out = np.concatenate((out[:at], self._stay_array, out[at:]))
        out.setflags(write=False)
        return out

    def mask_of(self, legal: IntArray) -> np.ndarray:
        """The ``[n]`` int8 mask whose non-zeros are ``legal`` (a fresh array)."""
        out = np.zeros(self.n, dtype=np.int8)
        out[legal] = 1
        return out

    def mask(
        self, structure: Structure, robot: int, start_ground: int, remove_colliding: bool
    ) -> np.ndarray:
        """``[n]`` int8 mask of the actions robot ``robot`` may take (facts §2.6; a fresh array)."""
        return self.mask_of(self.legal(structure, robot, start_ground, remove_colliding))

    def _base(self, structure: Structure, robot: int, element: int) -> int:
        inner = self._inner_size
        if self.mode == "any":
            base = self.slot(structure, element) * inner
            if not self.per_robot:
                base += robot * (self.max_blocks + self.n_regions) * inner
            return base
        return 0 if self.per_robot else robot * inner

    def __getstate__(self) -> dict[str, object]:
        # the candidate cache refills itself
        state = dict(self.__dict__)
        state.pop("_placed_candidates", None)
        return state

    @cached_property
    def _placed_candidates(self) -> dict[tuple[int, int, int, int, int], tuple[IntArray, IntArray]]:
        return {}

    def _element_candidates(self, structure: Structure, element: int, in_grid: bool) -> tuple[IntArray, IntArray]:
        """Element ``element`` as a support: the ``[C]`` sorted local indices (within the inner five
        dimensions) of its candidate placements and, for each, the ``[C, w]`` flat indices into
        ``structure.occupancy()`` of the cells it covers.  With ``in_grid`` only the candidates that
        lie inside the grid (a static property of the element: the collision operator's bounds test).

        They depend on the element's support type and offset only: computed once per (type, offset,
        grid) and kept, so every element at a position seen before costs a lookup."""
        u = self.support_type(structure, element)
        h = structure.height
        if not in_grid:
            return _support_table(self, u, h).local, _NO_CELLS
        dx, dy = structure.elements[element].offset
        w = structure.width
        key = (u, dx, dy, w, h)
        placed = self._placed_candidates
        got = placed.get(key)
        if got is None:
            t = _support_table(self, u, h)
            inside = (t.x_min + dx >= 0) & (t.x_max + dx < w) & (t.y_min + dy >= 0) & (t.y_max + dy < h)
            local, flat = t.local[inside], t.flat[inside] + 2 * (dx * h + dy)
            local.setflags(write=False)
            flat.setflags(write=False)
            got = (local, flat)
            if len(placed) >= _PLACED_CANDIDATES:
                placed.clear()
            placed[key] = got
        return got

    def decode(self, structure: Structure, action: int, start_ground: int, robot: int | None = None) -> Decoded:
        """The meaning of flat index ``action`` in ``structure`` (no validity check).

        Args:
            robot: the acting robot for the per-robot set (which has no robot dimension).
        """
        rest = int(action)
        if not 0 <= rest < self.n:
            raise ValueError(f"index {rest} is out of bounds for an action set of size {self.n}")
        parts = []
        for size in reversed(self.dims):  # np.unravel_index, without its per-call overhead
            rest, v = divmod(rest, size)
            parts.append(v)
        parts.reverse()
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


_PLACED_CANDIDATES = 1 << 15
"""Most (support type, offset, grid) entries :meth:`ActionSet._element_candidates` keeps (then it
starts again)."""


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


@dataclass(frozen=True)
class _SupportTable:
    """Support type ``u``'s candidates sorted by local index, for a grid of height ``h``: ``local``
    ``[C]``; ``flat`` ``[C, w]`` the covered cells as flat indices into a ``[W, H, 2]`` occupancy for a
    support at offset (0, 0) (add ``2 (dx h + dy)`` for offset ``(dx, dy)``); the covered cells' extent
    ``x_min``, ``x_max``, ``y_min``, ``y_max`` ``[C]`` relative to the support's offset."""

    local: IntArray
    flat: IntArray
    x_min: IntArray
    x_max: IntArray
    y_min: IntArray
    y_max: IntArray


def _support_table(aset: ActionSet, u: int, height: int) -> _SupportTable:
    cache = aset.__dict__.setdefault("_support_tables", {})
    key = (u, height)
    if key not in cache:
        local, _, cells = _local_table(aset, u)
        order = np.argsort(local, kind="stable")
        c = cells[order]
        x, y, r = c[..., 0], c[..., 1], c[..., 2]
        table = _SupportTable(local[order], (x * height + y) * 2 + r, x.min(axis=-1), x.max(axis=-1),
                              y.min(axis=-1), y.max(axis=-1))
        for f in dataclasses.fields(table):
            getattr(table, f.name).setflags(write=False)
        cache[key] = table
    return cache[key]  # type: ignore[no-any-return]
