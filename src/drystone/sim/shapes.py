"""Block shapes: polyiamonds on the triangle lattice, the thesis catalogue, relative placement.

A :class:`Shape` is an ordered list of cells; the first cell is the *anchor* and the stored cells are
translated so that the anchor sits at ``(0, 0)`` (the thesis's ``move([0, 0])``).  Its outer sides
are enumerated s-major (all ``s = 0`` sides in cell order, then ``s = 1``, then ``s = 2``), dropping
every side shared by two cells of the shape; a side's *id* is its rank among the shape's outer sides
of the same orientation ``o = 3 r + s``.  Ids therefore depend on the cell order, which is why the
catalogue keeps the exact cell lists of the thesis code (facts §2.2).

Relative placement (facts §2.3): "new block side ``i`` of orientation ``k`` against support side
``j`` of orientation ``(k + 3) mod 6``" translates the new block (never rotates it) so that the two
sides coincide; ``k = 0`` puts the new block on top of the support.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, cached_property, lru_cache

import numpy as np

from drystone.sim import lattice
from drystone.sim.types import Cell, FloatArray, IntArray


class ShapeError(ValueError):
    """A cell list that is not a valid shape (empty, duplicate cells, bad ``r``, not edge-connected)."""


def _canonical_key(cells: IntArray) -> frozenset[Cell]:
    return frozenset((int(x), int(y), int(r)) for x, y, r in cells)


@dataclass(frozen=True, eq=False)
class Shape:
    """A block or ground shape, anchored at ``(0, 0)``.

    Attributes:
        name: catalogue name, or ``"custom"``.
        cells: ``[n, 3]`` int64 cells, anchor first, anchor at ``x = y = 0``.
        sides: ``[m, 4]`` int64 outer sides in enumeration order (s-major, then cell order).
        side_orientation: ``[m]`` orientation ``o`` of each outer side.
        side_id: ``[m]`` rank of each outer side among the sides of the same orientation.
        sides_by_orientation: for each ``o`` in 0..5, the ``[n_o, 4]`` sides of that orientation in id
            order (``sides_by_orientation[o][i]`` is side id ``i``).
        n_sides: ``[6]`` number of outer sides per orientation.
        boundary_vertices: ``[v, 2]`` int64 unique lattice points on outer sides (corner distances).
        centroid: ``[2]`` cartesian centre of area (mean of the cell centroids), relative to the anchor.
        connected: whether the cells are edge-connected (always true for block shapes).
    """

    name: str
    cells: IntArray
    sides: IntArray = field(repr=False)
    side_orientation: IntArray = field(repr=False)
    side_id: IntArray = field(repr=False)
    sides_by_orientation: tuple[IntArray, ...] = field(repr=False)
    n_sides: IntArray = field(repr=False)
    boundary_vertices: IntArray = field(repr=False)
    centroid: FloatArray = field(repr=False)
    connected: bool = True

    @property
    def n_cells(self) -> int:
        """Number of triangles (the mass at density 1)."""
        return len(self.cells)

    @cached_property
    def key(self) -> frozenset[Cell]:
        """Translation-normalised cell set (anchor at the origin), for comparing shapes."""
        return _canonical_key(self.cells)

    def side(self, orientation: int, side_id: int) -> IntArray:
        """The ``[4]`` side of the given orientation and id, relative to the anchor.

        Raises:
            IndexError: when the shape has no side ``side_id`` of that orientation.
        """
        sides = self.sides_by_orientation[orientation]
        if not 0 <= side_id < len(sides):
            raise IndexError(
                f"shape {self.name!r} has {len(sides)} side(s) of orientation {orientation}, "
                f"not id {side_id}"
            )
        side: IntArray = sides[side_id]
        return side

    def __repr__(self) -> str:
        return f"Shape({self.name!r}, {self.n_cells} cells)"


def make_shape(cells: object, name: str = "custom", require_connected: bool = True) -> Shape:
    """Build a :class:`Shape` from a cell list (anchor first).

    Args:
        cells: sequence of ``(x, y, r)`` triples, ``r`` in {0, 1}; the first is the anchor.
        name: name stored in the shape.
        require_connected: reject cell sets that are not edge-connected (blocks must be; grounds,
            such as the thesis's saw-tooth wide ground, need not be).

    Raises:
        ShapeError: empty list, wrong arity, ``r`` not 0/1, duplicate cells, or not edge-connected.
    """
    try:
        arr = np.asarray(cells, dtype=np.int64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ShapeError(f"cells must be a list of [x, y, r] integer triples ({exc})") from None
    if arr.size == 0:
        raise ShapeError("a shape needs at least one cell")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ShapeError("cells must be a list of [x, y, r] integer triples")
    if not np.isin(arr[:, 2], (0, 1)).all():
        raise ShapeError("a cell's r must be 0 (up triangle) or 1 (down triangle)")
    key = _canonical_key(arr)
    if len(key) != len(arr):
        raise ShapeError("a shape lists the same cell twice")
    arr = arr - np.array([arr[0, 0], arr[0, 1], 0], dtype=np.int64)

    cands = lattice.all_cell_sides(arr)
    across = lattice.side_neighbour(cands)
    cellset = _canonical_key(arr)
    inner = np.array([(int(a), int(b), int(c)) in cellset for a, b, c, _ in across], dtype=bool)
    sides = cands[~inner]
    connected = _edge_connected(arr, cands, across, inner)
    if require_connected and not connected:
        raise ShapeError(
            "a block's cells must be edge-connected (every triangle shares a side with the rest); "
            "split it into several blocks"
        )
    orient = lattice.orientation(sides)
    side_id = np.zeros(len(sides), dtype=np.int64)
    by_o: list[IntArray] = []
    for o in range(lattice.N_ORIENTATIONS):
        idx = np.flatnonzero(orient == o)
        side_id[idx] = np.arange(len(idx))
        by_o.append(sides[idx])
    ends = lattice.side_lattice_endpoints(sides).reshape(-1, 2)
    verts = np.unique(ends, axis=0)
    cent = lattice.cell_centroids(arr).mean(axis=0)
    for a in (arr, sides, orient, side_id, verts, cent, *by_o):
        a.setflags(write=False)
    return Shape(
        name=name,
        cells=arr,
        sides=sides,
        side_orientation=orient,
        side_id=side_id,
        sides_by_orientation=tuple(by_o),
        n_sides=np.array([len(b) for b in by_o], dtype=np.int64),
        boundary_vertices=verts,
        centroid=cent,
        connected=connected,
    )


def _edge_connected(cells: IntArray, cands: IntArray, across: IntArray, inner: IntArray) -> bool:
    n = len(cells)
    index = {(int(x), int(y), int(r)): i for i, (x, y, r) in enumerate(cells)}
    adj: list[list[int]] = [[] for _ in range(n)]
    for c in np.flatnonzero(inner):
        a = index[(int(cands[c, 0]), int(cands[c, 1]), int(cands[c, 2]))]
        b = index[(int(across[c, 0]), int(across[c, 1]), int(across[c, 2]))]
        adj[a].append(b)
    seen = {0}
    stack = [0]
    while stack:
        for nb in adj[stack.pop()]:
            if nb not in seen:
                seen.add(nb)
                stack.append(nb)
    return len(seen) == n


# Cell lists exactly as in the thesis code (facts §2.2).
_CATALOGUE_CELLS: dict[str, list[Cell]] = {
    "hexagon": [(1, 0, 0), (1, 1, 1), (1, 1, 0), (0, 2, 1), (0, 1, 0), (0, 1, 1)],
    "linkr": [(0, 0, 0), (0, 1, 1), (1, 0, 0), (1, 0, 1), (1, 1, 1), (0, 1, 0)],
    "linkl": [(0, 0, 0), (0, 1, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 1, 1)],
    "linkh": [(0, 0, 0), (0, 1, 1), (1, 0, 0), (-1, 2, 1), (0, 1, 0), (0, 2, 1)],
    "triangle_up": [(0, 0, 0)],
    "triangle_down": [(0, 0, 1)],
    "ground_triangle": [(0, 0, 1)],
}

BLOCK_NAMES: tuple[str, ...] = ("hexagon", "linkr", "linkl", "linkh", "triangle_up", "triangle_down")
"""Catalogue names usable as blocks."""

WIDE_GROUND_PREFIX = "wide_ground_"
"""``wide_ground_<w>`` names the thesis's flat ground of width ``w``: down cells ``(i, 0, 1)``."""


def wide_ground_cells(width: int) -> list[Cell]:
    """Cells of the thesis's wide ground of width ``w``: the saw-tooth ``(i, 0, 1)``, ``i < w``."""
    if width < 1:
        raise ShapeError(f"a wide ground needs width >= 1, got {width}")
    return [(i, 0, 1) for i in range(width)]


@cache
def catalogue(name: str) -> Shape:
    """The catalogue shape called ``name`` (``hexagon``, ``linkr``, ``linkl``, ``linkh``,
    ``triangle_up``, ``triangle_down``, ``ground_triangle``, ``wide_ground_<w>``).

    Raises:
        ShapeError: unknown name (the message lists the known ones).
    """
    if name in _CATALOGUE_CELLS:
        return make_shape(_CATALOGUE_CELLS[name], name=name)
    if name.startswith(WIDE_GROUND_PREFIX):
        suffix = name[len(WIDE_GROUND_PREFIX) :]
        if suffix.isdigit():
            return make_shape(wide_ground_cells(int(suffix)), name=name, require_connected=False)
    known = ", ".join([*_CATALOGUE_CELLS, WIDE_GROUND_PREFIX + "<w>"])
    raise ShapeError(f"unknown shape {name!r}; known shapes: {known}")


def match_translation(shape: Shape, cells: object) -> tuple[int, int] | None:
    """Offset ``(dx, dy)`` such that ``shape`` translated by it has exactly ``cells`` (any order).

    Returns ``None`` when ``cells`` is not a translate of the shape.
    """
    arr = lattice.as_cells(cells)
    if len(arr) != shape.n_cells:
        return None
    target = _canonical_key(arr)
    if len(target) != len(arr):
        return None
    ax, ay, ar = (int(v) for v in shape.cells[0])
    for x, y, r in arr:
        if int(r) != ar:
            continue
        dx, dy = int(x) - ax, int(y) - ay
        moved = shape.cells + np.array([dx, dy, 0], dtype=np.int64)
        if _canonical_key(moved) == target:
            return dx, dy
    return None


def relative_offset(
    support: Shape, support_offset: tuple[int, int], support_side: int,
    new: Shape, new_side: int, k: int,
) -> tuple[int, int]:
    """Offset of the new block in relative placement (facts §2.3).

    Args:
        support: the support's shape; ``support_offset`` its ``(dx, dy)`` translation.
        support_side: id ``j`` among the support's sides of orientation ``(k + 3) mod 6``.
        new: the new block's shape; ``new_side`` id ``i`` among its sides of orientation ``k``.
        k: orientation of the new block's contact side (0 = the new block sits on top).

    Returns:
        ``(dx, dy)``: translate ``new`` by it so that the two sides coincide.

    Raises:
        IndexError: when a side id does not exist for that orientation.
    """
    dx, dy = _relative_shift(support, support_side, new, new_side, k)
    return int(support_offset[0]) + dx, int(support_offset[1]) + dy


@lru_cache(maxsize=1 << 16)
def _relative_shift(support: Shape, support_side: int, new: Shape, new_side: int, k: int) -> tuple[int, int]:
    """:func:`relative_offset` for a support at offset ``(0, 0)`` (the lattice is translation
    invariant: a support moved by ``(dx, dy)`` moves the new block by the same).  Cached per shapes,
    side ids and orientation; a bad side id raises every time (exceptions are not cached)."""
    if not 0 <= k < lattice.N_ORIENTATIONS:
        raise IndexError(f"orientation k must be in 0..5, got {k}")
    sup = support.side((k + 3) % 6, support_side)
    target = lattice.side_neighbour(sup)[0]
    mine = new.side(k, new_side)
    return int(target[0] - mine[0]), int(target[1] - mine[1])


def mirrored_name(name: str) -> str:
    """Catalogue name of the left-right mirror image of a catalogue shape, found geometrically.

    ``hexagon → hexagon``, ``linkr ↔ linkl``, ``linkh → linkh``, triangles and grounds map onto
    themselves.
    """
    shape = catalogue(name)
    mirrored = lattice.mirror_cells(shape.cells)
    candidates = [name] + [n for n in _CATALOGUE_CELLS if n not in (name, "ground_triangle")]
    for other in candidates:
        if match_translation(catalogue(other), mirrored) is not None:
            return other
    raise ShapeError(f"no catalogue shape is the mirror image of {name!r}")  # pragma: no cover
