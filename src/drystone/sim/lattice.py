"""The triangle lattice (DESIGN.md §2, identical to the thesis code).

A cell is ``(x, y, r)``: ``r = 0`` an up-pointing, ``r = 1`` a down-pointing triangle of side 1.
Lattice point ``P(x, y) = (x + y/2, y·√3/2)``.  Up cell: vertices ``P, P+(1,0), P+(½, √3/2)``;
down cell: vertices ``P, P+(1,0), P+(½, −√3/2)`` (it hangs below line ``y`` and shares its top edge
with the up cell ``(x, y, 0)``).

A side is ``(x, y, r, s)`` with ``s ∈ {0, 1, 2}``; its orientation is ``o = 3r + s``.  Sides of
orientation ``o`` touch sides of orientation ``(o + 3) mod 6``.

====  =========  ===========================  ==================
 o    cell, s    segment A → B                outward normal
====  =========  ===========================  ==================
 0    up, 0      P → P+(1,0)                  (0, −1)
 1    up, 1      P+(1,0) → P+(½,√3/2)         (√3/2, ½)
 2    up, 2      P+(½,√3/2) → P               (−√3/2, ½)
 3    down, 0    P → P+(1,0)                  (0, 1)
 4    down, 1    P → P+(½,−√3/2)              (−√3/2, −½)
 5    down, 2    P+(1,0) → P+(½,−√3/2)        (√3/2, −½)
====  =========  ===========================  ==================

Every vertex of the lattice is a lattice point with integer ``(x, y)``; the functions returning
"lattice vertices" give those integer pairs, which makes corner contact an exact test.
All functions are vectorised: arrays of cells are ``[n, 3]`` int64, sides ``[n, 4]`` int64.
"""

from __future__ import annotations

import math

import numpy as np

from drystone.sim.types import FloatArray, IntArray

SQRT3_2 = math.sqrt(3.0) / 2.0
"""Height of a triangle of side 1 (√3/2)."""

N_ORIENTATIONS = 6
"""Number of side orientations ``o = 3 r + s``."""

SIDE_NORMALS: FloatArray = np.array(
    [
        [0.0, -1.0],
        [SQRT3_2, 0.5],
        [-SQRT3_2, 0.5],
        [0.0, 1.0],
        [-SQRT3_2, -0.5],
        [SQRT3_2, -0.5],
    ]
)
"""``[6, 2]`` outward unit normal of a side of each orientation (away from its own cell)."""

# Endpoints A, B of a side of orientation o, as integer lattice offsets from (x, y) (§1.2 table).
_SIDE_ENDS: IntArray = np.array(
    [
        [[0, 0], [1, 0]],
        [[1, 0], [0, 1]],
        [[0, 1], [0, 0]],
        [[0, 0], [1, 0]],
        [[0, 0], [1, -1]],
        [[1, 0], [1, -1]],
    ],
    dtype=np.int64,
)

# Vertices of a cell of type r as integer lattice offsets from (x, y).
_CELL_VERTS: IntArray = np.array(
    [[[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [1, -1]]], dtype=np.int64
)


def as_cells(cells: object) -> IntArray:
    """Return ``cells`` as a ``[n, 3]`` int64 array (no validation of ``r``)."""
    arr = np.asarray(cells, dtype=np.int64)
    return arr.reshape(-1, 3)


def lattice_to_xy(points: IntArray | FloatArray) -> FloatArray:
    """Cartesian coordinates ``[n, 2]`` of lattice points ``[n, 2]``: ``(x + y/2, y·√3/2)``."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.empty_like(p)
    out[:, 0] = p[:, 0] + 0.5 * p[:, 1]
    out[:, 1] = SQRT3_2 * p[:, 1]
    return out


def cell_lattice_vertices(cells: IntArray) -> IntArray:
    """Integer lattice vertices ``[n, 3, 2]`` of cells ``[n, 3]`` (counter-clockwise for up cells)."""
    c = as_cells(cells)
    return c[:, None, :2] + _CELL_VERTS[c[:, 2]]


def cell_vertices(cells: IntArray) -> FloatArray:
    """Cartesian vertices ``[n, 3, 2]`` of cells ``[n, 3]`` in side lengths."""
    v = cell_lattice_vertices(cells)
    return lattice_to_xy(v.reshape(-1, 2)).reshape(-1, 3, 2)


def cell_centroids(cells: IntArray) -> FloatArray:
    """Cartesian centroids ``[n, 2]``: ``P + (½, ±√3/6)`` (+ for up, − for down cells)."""
    c = as_cells(cells)
    xy = lattice_to_xy(c[:, :2])
    xy[:, 0] += 0.5
    xy[:, 1] += np.where(c[:, 2] == 0, SQRT3_2 / 3.0, -SQRT3_2 / 3.0)
    return xy


def orientation(sides: IntArray) -> IntArray:
    """Orientation codes ``o = 3 r + s`` ``[n]`` of sides ``[n, 4]``."""
    s = np.asarray(sides, dtype=np.int64).reshape(-1, 4)
    return 3 * s[:, 2] + s[:, 3]


def side_neighbour(sides: IntArray) -> IntArray:
    """The same physical segments ``[n, 4]`` seen from the triangle on the other side.

    ``(x,y,r,0)↔(x,y,1−r,0)``, ``(x,y,r,1)↔(x,y+1−2r,1−r,1)``, ``(x,y,r,2)↔(x−1+2r,y+1−2r,1−r,2)``.
    """
    s = np.asarray(sides, dtype=np.int64).reshape(-1, 4)
    x, y, r, k = s[:, 0], s[:, 1], s[:, 2], s[:, 3]
    out = np.empty_like(s)
    flip = 1 - 2 * r
    out[:, 0] = x + np.where(k == 2, -flip, 0)
    out[:, 1] = y + np.where(k == 0, 0, flip)
    out[:, 2] = 1 - r
    out[:, 3] = k
    return out


def side_lattice_endpoints(sides: IntArray) -> IntArray:
    """Integer lattice endpoints ``[n, 2, 2]`` (A, B as in the module table) of sides ``[n, 4]``."""
    s = np.asarray(sides, dtype=np.int64).reshape(-1, 4)
    ends: IntArray = _SIDE_ENDS[3 * s[:, 2] + s[:, 3]]
    return s[:, None, :2] + ends


def side_endpoints(sides: IntArray) -> FloatArray:
    """Cartesian endpoints ``[n, 2, 2]`` (A, B) of sides ``[n, 4]``."""
    e = side_lattice_endpoints(sides)
    return lattice_to_xy(e.reshape(-1, 2)).reshape(-1, 2, 2)


def all_cell_sides(cells: IntArray) -> IntArray:
    """The three sides of every cell, s-major: ``[3 n, 4]`` (all s = 0 sides, then s = 1, then s = 2)."""
    c = as_cells(cells)
    n = len(c)
    out = np.empty((3 * n, 4), dtype=np.int64)
    for s in range(3):
        out[s * n : (s + 1) * n, :3] = c
        out[s * n : (s + 1) * n, 3] = s
    return out


def in_bounds(cells: IntArray, width: int, height: int) -> bool:
    """True when every cell ``(x, y, r)`` satisfies ``0 ≤ x < width`` and ``0 ≤ y < height``."""
    c = as_cells(cells)
    if len(c) == 0:
        return True
    return bool(
        c[:, 0].min() >= 0 and c[:, 1].min() >= 0 and c[:, 0].max() < width and c[:, 1].max() < height
    )


def mirror_cells(cells: IntArray, axis: int = 0) -> IntArray:
    """Mirror cells left-right: ``(x, y, r) → (axis − x − y − 1, y, r)``.

    In cartesian coordinates this maps ``X → axis' − X`` (a reflection about a vertical line), so a
    structure and its mirror image are physically equivalent; up cells stay up, down cells stay down.
    """
    c = as_cells(cells).copy()
    c[:, 0] = axis - c[:, 0] - c[:, 1] - 1
    return c
