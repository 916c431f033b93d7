"""Structure state and the operators of thesis §3.2.2: collision, leave, connection, d*, closer.

A :class:`Structure` is immutable: placing a block, releasing or grabbing one returns a new structure
that shares every unchanged array with its parent (the LP lives in append-only flat arrays, the
occupancy grid is one small copy), so planners can branch on states cheaply.  The HiGHS instance is
not part of the state: it lives in a :class:`~drystone.sim.physics.StaticsSolver` that callers pass in
(one default solver per thread is used otherwise).  :meth:`Structure.place_all` (and
:meth:`Structure.build`, used for structure files) adds many blocks in one pass with the same result
as placing them one by one.

Elements are numbered grounds first (``0 .. G−1``, the ground's index is its *region* id) and blocks
after them (element ``G + b`` is block ``b``, blocks in placement order).

Connection (facts §3): two elements touch when they share a side *or only a vertex*.  ``connected``
is true when all grounds lie in one connected component of the touch graph.  The free-air distance
``d*`` between regions follows the thesis: every ground opens a region; a new block joins the lowest
region among the elements it shares a side with (or, failing that, touches at a vertex); ``d*[c, i]``
is lowered to the corner distance between the new block and region ``i`` and then relaxed through
every region (exact shortest free-air distance, also for more than two regions).  A placement is
*closer* when it lowers some ``d*`` by more than ``1e−5``.
"""

from __future__ import annotations

import enum
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple, Protocol

import numpy as np

from drystone.sim import lattice
from drystone.sim.physics import (
    FailurePoint,
    Physics,
    StaticsModel,
    StaticsResult,
    StaticsSolver,
    column_coefficients,
    contact_geometry,
)
from drystone.sim.shapes import Shape, ShapeError, make_shape, relative_offset
from drystone.sim.types import BoolArray, FloatArray, Int32Array, IntArray

CLOSER_TOLERANCE = 1.0e-5
"""A ``d*`` decrease must exceed this to count as "closer" (facts §3)."""

CONNECTED_TOLERANCE = 1.0e-5
"""Distances below this count as contact."""

_EMPTY = -1  # occupancy of an empty cell
_OBSTACLE = -2  # occupancy of an obstacle cell (no element: no contact, no region)
_GUARD = 2  # padding of the occupancy grid: neighbour and vertex lookups never leave the array

# Cells incident to a lattice point (a, b): up (a,b), (a−1,b), (a,b−1); down (a,b), (a−1,b), (a−1,b+1).
_INCIDENT = np.array(
    [[0, 0, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [-1, 0, 1], [-1, 1, 1]], dtype=np.int64
)


class PlacementStatus(str, enum.Enum):
    """Whether a set of cells can be added to a structure."""

    OK = "ok"
    OUT_OF_BOUNDS = "out_of_bounds"
    COLLISION = "collision"


class PlacementError(ValueError):
    """A placement that is out of bounds or collides; ``status`` says which."""

    def __init__(self, status: PlacementStatus, message: str) -> None:
        super().__init__(message)
        self.status = status


class Element:
    """A ground or a block placed in a structure (immutable; compared by identity).

    Attributes:
        shape: its shape (anchored); ``offset`` the ``(dx, dy)`` translation of the anchor.
        cells: ``[n, 3]`` absolute cells (read-only; computed when first read unless given).
        friction: μ of the interfaces this element owns (``None``: the structure default).
        is_ground: grounds absorb any force and own no interfaces.
    """

    __slots__ = ("__weakref__", "_cells", "friction", "is_ground", "offset", "shape")

    shape: Shape
    offset: tuple[int, int]
    friction: float | None
    is_ground: bool
    _cells: IntArray | None

    def __init__(
        self, shape: Shape, offset: tuple[int, int], cells: IntArray | None = None,
        friction: float | None = None, is_ground: bool = False,
    ) -> None:
        """``cells``: ``[n, 3]`` the absolute cells (``shape.cells`` translated by ``offset``), or
        None to compute them when first read."""
        setattr_ = object.__setattr__
        setattr_(self, "shape", shape)
        setattr_(self, "offset", offset)
        setattr_(self, "_cells", cells)
        setattr_(self, "friction", friction)
        setattr_(self, "is_ground", is_ground)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Element is immutable: cannot set {name!r}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"Element is immutable: cannot delete {name!r}")

    def __reduce__(self) -> tuple[type[Element], tuple[object, ...]]:
        return (Element, (self.shape, self.offset, self._cells, self.friction, self.is_ground))

    def __repr__(self) -> str:
        return (
            f"Element(shape={self.shape!r}, offset={self.offset!r}, friction={self.friction!r}, "
            f"is_ground={self.is_ground!r})"
        )

    @property
    def cells(self) -> IntArray:
        """``[n, 3]`` absolute cells (read-only)."""
        c = self._cells
        if c is None:
            c = np.add(self.shape.cells, (self.offset[0], self.offset[1], 0))
            c.setflags(write=False)
            object.__setattr__(self, "_cells", c)
        return c

    @staticmethod
    def at(shape: Shape, offset: tuple[int, int], friction: float | None = None, is_ground: bool = False) -> Element:
        """The element of ``shape`` translated by ``offset`` (its cells computed when first read)."""
        return Element(shape, (int(offset[0]), int(offset[1])), None, friction, is_ground)

    @property
    def sides(self) -> IntArray:
        """``[m, 4]`` absolute outer sides in the shape's enumeration order."""
        return self.shape.sides + np.array([self.offset[0], self.offset[1], 0, 0], dtype=np.int64)

    @property
    def boundary_vertices(self) -> IntArray:
        """``[v, 2]`` absolute lattice points on the outer sides."""
        return self.shape.boundary_vertices + np.array(self.offset, dtype=np.int64)

    @property
    def centroid(self) -> FloatArray:
        """``[2]`` cartesian centre of area."""
        shift: FloatArray = lattice.lattice_to_xy(np.array([self.offset]))[0]
        return self.shape.centroid + shift


@dataclass(frozen=True)
class Placed:
    """Outcome of adding a block.

    Attributes:
        structure: the new structure.
        block: index of the new block.
        n_sides: ``[6]`` number of interfaces of the new block per orientation of its own side.
        closer: the block lowered the free-air distance ``d*`` between two regions by > 1e−5.
        region: region the block joined (-1: it touches nothing).
        touching: element ids it touches (by side or vertex).
    """

    structure: Structure
    block: int
    n_sides: IntArray
    closer: bool
    region: int
    touching: tuple[int, ...]


@dataclass(frozen=True)
class _ShapeTables:
    """Per-shape constants of :meth:`Structure.place`, relative to the anchor (cached per kernel and
    occupancy stride).

    The ``*_flat`` arrays index the flattened padded occupancy grid (``[W + 4, H + 4, 2]``, C order):
    cell ``(x, y, r)`` of the shape translated by ``(dx, dy)`` is entry
    ``rel + (dx + _GUARD) · stride + (dy + _GUARD) · 2`` with ``stride = 2 (H + 4)``.
    """

    across: IntArray  # [m, 4] the cell side facing each outer side (a support's side)
    own: FloatArray  # [m, 6, 3] owner-row coefficients of the 6 columns of an interface on each side
    dirs: FloatArray  # [m, 6, 2] direction of each of those columns (for the moment of a shift)
    moment_x: FloatArray  # [m, 6] dirs[..., 1]: moment of a column per unit shift along x
    moment_y: FloatArray  # [m, 6] dirs[..., 0]: moment per unit shift along y (subtracted)
    normals: FloatArray  # [m, 2]
    tangents: FloatArray  # [m, 2]
    points: FloatArray  # [m, 2, 2]
    vertex_cells: IntArray  # [6 v, 3] cells incident to the boundary vertices
    vertex_xy: FloatArray  # [v, 2] cartesian boundary vertices
    centroid: FloatArray  # [2]
    orientation: IntArray  # [m] orientation of each outer side
    bbox: tuple[int, int, int, int]  # x_min, x_max, y_min, y_max of the cells
    cell_flat: IntArray  # [n] flat occupancy index of each cell (relative)
    across_flat: IntArray  # [m] flat occupancy index of the cell across each outer side
    vertex_flat: IntArray  # [6 v] flat occupancy index of each vertex cell
    frames: FloatArray  # [m, 8] n̂, t̂, p1, p2 of an interface on each side (StaticsModel layout)
    lookup: IntArray  # [n + m + 6 v] cell_flat, across_flat, vertex_flat in one array
    lookup_kind: IntArray  # [n + m + 6 v] 0 for a cell, 1 for an outer side, 2 for a vertex cell
    columns: FloatArray  # [m, 38] own (18), moment_x (6), moment_y (6), frames (8) side by side
    orientation_list: tuple[int, ...]  # orientation, as Python ints
    centroid_xy: tuple[float, float]  # centroid, as Python floats
    probe: IntArray  # [n + m + u] cell_flat, across_flat, then the u distinct vertex cells not in the shape
    at: dict[tuple[int, int], _Translated] = field(default_factory=dict, compare=False, repr=False)
    """The shape's tables translated to each offset used so far (:func:`_translated`)."""


class _Translated(NamedTuple):
    """A shape's tables translated by an offset ``(dx, dy)`` (all read-only; see :func:`_translated`)."""

    shift_x: float  # cartesian translation of the anchor: dx + dy / 2
    shift_y: float  # √3/2 · dy
    shift: FloatArray  # [2] (shift_x, shift_y)
    probe: IntArray  # [n + m + u] _ShapeTables.probe at the offset (flat occupancy indices)
    cells: IntArray  # [n] flat occupancy indices of the cells
    lookup: IntArray  # [n + m + 6 v] _ShapeTables.lookup at the offset
    columns: FloatArray  # [m, 38] _ShapeTables.columns with the moments and contact points translated
    points: FloatArray  # [v, 2] cartesian boundary vertices


_TRANSLATED_PER_SHAPE = 8192
"""Most offsets kept per shape table (a grid of W × H has W · H; beyond, the cache starts again)."""


def _translated(tab: _ShapeTables, dx: int, dy: int, stride: int) -> _Translated:
    """``tab`` translated by ``(dx, dy)``, computed once per offset and kept in ``tab.at``.

    The columns are translated as a placement needs them: a moment ``p × d`` gains ``shift × d``
    (the same float operations as translating the gathered rows of a placement's interfaces)."""
    got = tab.at.get((dx, dy))
    if got is not None:
        return got
    sx = dx + 0.5 * dy
    sy = lattice.SQRT3_2 * dy
    shift = np.array((sx, sy))
    base = (dx + _GUARD) * stride + (dy + _GUARD) * 2
    columns = tab.columns.copy()
    columns[:, 0:18].reshape(-1, 6, 3)[..., 2] += sx * columns[:, 18:24] - sy * columns[:, 24:30]
    columns[:, 34:38].reshape(-1, 2, 2)[...] += shift
    out = _Translated(
        sx, sy, shift, tab.probe + base, tab.cell_flat + base, tab.lookup + base, columns, tab.vertex_xy + shift
    )
    for arr in (shift, out.probe, out.cells, out.lookup, columns, out.points):
        arr.setflags(write=False)
    if len(tab.at) >= _TRANSLATED_PER_SHAPE:
        tab.at.clear()
    tab.at[(dx, dy)] = out
    return out


def _flat_index(cells: IntArray, stride: int) -> IntArray:
    """Flat occupancy indices ``[n]`` of cells ``[n, 3]`` relative to the anchor (see _ShapeTables)."""
    return np.asarray(cells[:, 0] * stride + cells[:, 1] * 2 + cells[:, 2], dtype=np.int64)


@lru_cache(maxsize=4096)
def _shape_tables(shape: Shape, kernel: float, stride: int) -> _ShapeTables:
    across = lattice.side_neighbour(shape.sides)
    normals, tangents, points = contact_geometry(across, kernel)
    own = column_coefficients(normals, tangents, points).reshape(-1, 6, 3)
    m = len(across)
    dirs = np.stack([normals, tangents, -tangents], axis=1)
    dirs = np.broadcast_to(dirs[:, None], (m, 2, 3, 2)).reshape(m, 6, 2).copy()
    v = shape.boundary_vertices
    vc = np.empty((len(v) * len(_INCIDENT), 3), dtype=np.int64)
    vc[:, :2] = (v[:, None, :] + _INCIDENT[None, :, :2]).reshape(-1, 2)
    vc[:, 2] = np.tile(_INCIDENT[:, 2], len(v))
    c = shape.cells
    bbox = (int(c[:, 0].min()), int(c[:, 0].max()), int(c[:, 1].min()), int(c[:, 1].max()))
    out = _ShapeTables(
        across, own, dirs, np.ascontiguousarray(dirs[..., 1]), np.ascontiguousarray(dirs[..., 0]),
        normals, tangents, points, vc, lattice.lattice_to_xy(v), shape.centroid,
        np.asarray(shape.side_orientation, dtype=np.int64), bbox,
        _flat_index(c, stride), _flat_index(across, stride), _flat_index(vc, stride),
        np.concatenate([normals, tangents, points.reshape(m, 4)], axis=1),
        np.concatenate([_flat_index(c, stride), _flat_index(across, stride), _flat_index(vc, stride)]),
        np.repeat(np.array([0, 1, 2]), [len(c), m, len(vc)]),
        np.concatenate(
            [own.reshape(m, 18), dirs[..., 1], dirs[..., 0], normals, tangents, points.reshape(m, 4)], axis=1
        ),
        tuple(int(k) for k in shape.side_orientation),
        (float(shape.centroid[0]), float(shape.centroid[1])),
        np.concatenate([
            _flat_index(c, stride), _flat_index(across, stride),
            np.setdiff1d(_flat_index(vc, stride), _flat_index(c, stride)),
        ]),
    )
    for arr in (out.across, out.own, out.dirs, out.moment_x, out.moment_y, out.normals, out.tangents,
                out.points, out.vertex_cells, out.vertex_xy, out.cell_flat, out.across_flat, out.vertex_flat,
                out.frames, out.lookup, out.lookup_kind, out.columns, out.probe):
        arr.setflags(write=False)
    return out


class BlockLike(Protocol):
    """What :meth:`Structure.place_all` needs of a block: the arguments of :meth:`Structure.place`
    (``BlockPlacement`` and ``drystone.sim.fileio.BlockSpec`` have them)."""

    @property
    def shape(self) -> Shape: ...

    @property
    def offset(self) -> tuple[int, int]: ...

    @property
    def held_by(self) -> int | None: ...

    @property
    def friction(self) -> float | None: ...


class BlockPlacement(NamedTuple):
    """A block for :meth:`Structure.place_all`: ``place(shape, offset, held_by, friction)``."""

    shape: Shape
    offset: tuple[int, int]
    held_by: int | None = None
    friction: float | None = None


@lru_cache(maxsize=4096)
def _ground_shape(cells: tuple[tuple[int, int, int], ...]) -> Shape:
    """The (cached) ground shape of cells given relative to their first cell."""
    return make_shape(list(cells), name="ground", require_connected=False)


@dataclass(frozen=True)
class Preview:
    """What a placement would do (see :meth:`Structure.preview`).

    Attributes:
        n_sides: ``[6]`` contact sides of the new block per orientation of its own side.
        closer: it would lower ``d*`` between two regions by more than 1e−5.
        region: the region it would join (-1: none).
        touching: element ids it would touch (side or vertex).
        dstar: ``[G, G]`` the free-air distances after the placement.
        connected: every ground would be connected after it.
        centroid: ``[2]`` the new block's centroid.
    """

    n_sides: IntArray
    closer: bool
    region: int
    touching: tuple[int, ...]
    dstar: FloatArray
    connected: bool
    centroid: FloatArray


class _Analysis(NamedTuple):
    """What :meth:`Structure._analyse` finds out about a placement (internal)."""

    element: Element
    tables: _ShapeTables
    at: _Translated  # the tables at the placement's offset (its shift, boundary vertices, ...)
    contact: list[int]  # [q] indices of the outer sides that face an element (the interfaces)
    supports: list[int]  # [q] element id across each interface
    n_sides: IntArray
    closer: bool
    region: int
    touching: tuple[int, ...]
    dstar: FloatArray
    connected: bool


class _RegionPoints:
    """The cartesian vertices of a region's elements, ``[2, k]`` (x row, y row), kept as the chunks
    the elements added and joined into one read-only array when first read (:meth:`xy`).

    A structure that adds a block to the region gets a new object (the chunks so far and the
    block's); the others share it, so each joined array is built once."""

    __slots__ = ("_chunks",)

    def __init__(self, chunks: list[FloatArray]) -> None:
        self._chunks = chunks

    def with_points(self, points: FloatArray) -> _RegionPoints:
        """These points and ``points`` ``[v, 2]`` of one more element."""
        return _RegionPoints([*self._chunks, points.T])

    def xy(self) -> FloatArray:
        """``[2, k]`` all the points (read-only)."""
        chunks = self._chunks
        if len(chunks) > 1:
            joined = np.concatenate(chunks, axis=1)
            joined.setflags(write=False)
            self._chunks = [joined]
            return joined
        return chunks[0]  # (the first chunk, a ground's, is read-only)


class _PendingRegions(NamedTuple):
    """What :meth:`Structure.place_all` leaves for the regions and ``d*`` (computed when first read):
    the parent's region of every element, region points and ``d*``, then per new block its shape
    tables, ``[B, 2]`` cartesian shifts, side supports and vertex touches."""

    region: tuple[int, ...]
    region_points: tuple[_RegionPoints, ...]
    dstar: FloatArray
    translated: tuple[_Translated, ...]
    supports: tuple[list[int], ...]
    touching: tuple[tuple[int, ...], ...]


_local = threading.local()


def default_solver() -> StaticsSolver:
    """The calling thread's shared :class:`StaticsSolver`."""
    solver = getattr(_local, "solver", None)
    if solver is None:
        solver = StaticsSolver()
        _local.solver = solver
    return solver


def _min_distance(a: FloatArray, b: FloatArray) -> float:
    """Smallest distance between points ``a`` ``[n, 2]`` and points ``b`` given as ``[2, k]`` (x row,
    y row; inf when one is empty)."""
    if len(a) == 0 or b.shape[1] == 0:
        return float("inf")
    dx = a[:, 0, None] - b[0]
    dy = a[:, 1, None] - b[1]
    dx *= dx
    dy *= dy
    dx += dy
    return math.sqrt(float(dx.min()))


def _relax(dstar: FloatArray) -> FloatArray:
    for k in range(len(dstar)):
        dstar = np.minimum(dstar, dstar[:, k, None] + dstar[None, k, :])
    return dstar


def _merged(comp: list[int], eid: int, touching: tuple[int, ...]) -> None:
    """Element ``eid`` (the newest, alone in its component, already in ``comp``) joins everything it
    touches: every component it touches takes the lowest label (which is the lowest element id of
    the merged component); in place."""
    labels = {comp[e] for e in touching}
    low = min(labels)
    comp[eid] = low
    if len(labels) > 1:
        for i, c in enumerate(comp):
            if c in labels:
                comp[i] = low


def _dstar_after(
    dstar: FloatArray, region: int, points: FloatArray, region_points: Sequence[_RegionPoints]
) -> tuple[FloatArray, bool]:
    """``d*`` ``[G, G]`` after a block with boundary vertices ``points`` ``[v, 2]`` joins ``region``
    (read-only: ``dstar`` itself when nothing changed), and whether that lowered a distance by more
    than CLOSER_TOLERANCE.  A region's points are read only when it can get closer."""
    out = dstar
    row = dstar[region].tolist()
    for i, other in enumerate(region_points):
        limit = row[i] - CLOSER_TOLERANCE
        if i == region or limit <= 0.0:  # a distance is never below 0: nothing can get closer
            continue
        d = _min_distance(points, other.xy())
        if d < limit:
            if out is dstar:
                out = dstar.copy()
            out[region, i] = out[i, region] = d
    if out is dstar:
        return dstar, False
    if len(out) > 2:  # with two regions the shortest-path relaxation changes nothing (zero diagonal)
        out = _relax(out)
    out.setflags(write=False)
    return out, True


def _region_of(region: Sequence[int], supports: list[int], touching: tuple[int, ...]) -> int:
    """The region a new block joins: the lowest among the elements it shares a side with, else among
    those it touches at a vertex, else -1."""
    side = [region[e] for e in supports if region[e] >= 0]
    if side:
        return min(side)
    vert = [region[e] for e in touching if region[e] >= 0]
    return min(vert) if vert else -1


class Structure:
    """An immutable structure: grid, grounds, blocks in placement order, robot holds.

    Build one with :meth:`empty` and :meth:`add_ground`, then add blocks with :meth:`place` or
    :meth:`place_relative` (or all at once with :meth:`place_all` / :meth:`build`); every operation
    returns a new structure.
    """

    __slots__ = (
        "_component",
        "_contacts",
        "_dstar",
        "_flat",
        "_memo",
        "_occ",
        "_pending",
        "_region",
        "_region_points",
        "elements",
        "height",
        "holds",
        "model",
        "n_grounds",
        "obstacles",
        "physics",
        "width",
    )

    width: int
    height: int
    obstacles: IntArray
    _contacts: tuple[tuple[int, int], ...]
    physics: Physics
    elements: tuple[Element, ...]
    n_grounds: int
    holds: tuple[int, ...]
    _occ: Int32Array  # [W + 4, H + 4, 2] element id of every cell, padded by _GUARD (read-only)
    _flat: Int32Array  # the same, flattened (a read-only view)
    model: StaticsModel
    _region: tuple[int, ...]  # region of every element (-1: none)
    _region_points: tuple[_RegionPoints, ...]  # cartesian vertices of region i's elements
    _dstar: FloatArray  # [G, G] (see dstar)
    _pending: _PendingRegions | None  # regions and d* not computed yet (place_all)
    _memo: dict[tuple[int, int, int], tuple[Shape, _Analysis]] | None  # previews, for place()
    _component: tuple[int, ...]  # lowest element id of each element's touch component

    @classmethod
    def empty(cls, width: int, height: int, physics: Physics | None = None) -> Structure:
        """A structure on a ``width × height`` grid with no grounds, blocks or holds."""
        if width < 1 or height < 1:
            raise ValueError(f"the grid must be at least 1×1, got {width}×{height}")
        s = cls.__new__(cls)
        s.width, s.height = int(width), int(height)
        s.physics = physics or Physics()
        s.elements = ()
        s.n_grounds = 0
        s.holds = (-1,) * s.physics.robots
        s._set_occ(np.full((width + 2 * _GUARD, height + 2 * _GUARD, 2), -1, dtype=np.int32))
        s.model = StaticsModel()
        s._region = ()
        s._region_points = ()
        s._dstar = np.zeros((0, 0))
        s._dstar.setflags(write=False)
        s._pending = None
        s._memo = None
        s._component = ()
        s.obstacles = np.zeros((0, 3), dtype=np.int64)
        s._contacts = ()
        return s

    @classmethod
    def build(
        cls,
        width: int,
        height: int,
        physics: Physics | None = None,
        grounds: Sequence[object] = (),
        blocks: Sequence[BlockLike] = (),
        ground_friction: Sequence[float | None] | None = None,
    ) -> Structure:
        """A structure in one pass: equal in every observable way to :meth:`empty`, then
        :meth:`add_ground` of each of ``grounds`` (``[n_i, 3]`` cells, with ``ground_friction[i]``),
        then :meth:`place` of each block in order (:meth:`place_all`).

        Raises:
            ValueError, PlacementError: as those methods do.
        """
        s = cls.empty(width, height, physics)
        for i, cells in enumerate(grounds):
            s = s.add_ground(cells, friction=None if ground_friction is None else ground_friction[i])
        return s.place_all(blocks)

    def _copy(self) -> Structure:
        s = Structure.__new__(Structure)
        s._component, s._contacts, s._flat, s._occ = self._component, self._contacts, self._flat, self._occ
        s._region, s._region_points, s._dstar, s.elements = self._region, self._region_points, self._dstar, self.elements
        s._pending = self._pending
        s._memo = None
        s.height, s.holds, s.model, s.n_grounds = self.height, self.holds, self.model, self.n_grounds
        s.obstacles, s.physics, s.width = self.obstacles, self.physics, self.width
        return s

    def _set_occ(self, occ: Int32Array) -> None:
        occ.setflags(write=False)
        self._occ = occ
        self._flat = occ.reshape(-1)

    def _tables(self, shape: Shape) -> _ShapeTables:
        return _shape_tables(shape, self.physics.kernel, self._occ.shape[1] * 2)

    # ------------------------------------------------------------------ queries
    @property
    def n_blocks(self) -> int:
        """Number of blocks."""
        return len(self.elements) - self.n_grounds

    @property
    def grounds(self) -> tuple[Element, ...]:
        """The grounds, in region order."""
        return self.elements[: self.n_grounds]

    @property
    def blocks(self) -> tuple[Element, ...]:
        """The blocks, in placement order."""
        return self.elements[self.n_grounds :]

    def block(self, index: int) -> Element:
        """Block ``index`` (placement order)."""
        return self.elements[self.n_grounds + index]

    @property
    def contacts(self) -> tuple[tuple[int, int], ...]:
        """Pairs ``(older, newer)`` of element ids that touch (by side or only a vertex)."""
        return self._contacts

    def element_of_cell(self, x: int, y: int, r: int) -> int:
        """Element id occupying cell ``(x, y, r)``; -1 when empty or outside, -2 for an obstacle."""
        if not (0 <= x < self.width and 0 <= y < self.height):
            return -1
        return int(self._occ[x + _GUARD, y + _GUARD, r])

    def occupancy(self) -> IntArray:
        """``[W, H, 2]`` element id of every cell (-1 empty, -2 obstacle), indexed ``[x, y, r]``."""
        g = _GUARD
        return self._occ[g : g + self.width, g : g + self.height].astype(np.int64)

    def occupancy_view(self, extra: int = 0) -> Int32Array:
        """``[W + extra, H + extra, 2]`` read-only int32 view of the occupancy (as :meth:`occupancy`,
        no copy): the ``extra`` columns ``x >= W`` and rows ``y >= H`` beyond the grid read -1 (empty).

        Raises:
            ValueError: ``extra`` is not in 0..2.
        """
        if not 0 <= extra <= _GUARD:
            raise ValueError(f"extra must be in 0..{_GUARD}, got {extra}")
        g = _GUARD
        return self._occ[g : g + self.width + extra, g : g + self.height + extra]

    def check_cells(self, cells: IntArray) -> PlacementStatus:
        """Whether ``cells`` ``[n, 3]`` fit: inside the grid and on empty cells (collision operator)."""
        c = lattice.as_cells(cells)
        if not lattice.in_bounds(c, self.width, self.height):
            return PlacementStatus.OUT_OF_BOUNDS
        if (self._occ[c[:, 0] + _GUARD, c[:, 1] + _GUARD, c[:, 2]] != _EMPTY).any():
            return PlacementStatus.COLLISION
        return PlacementStatus.OK

    def cells_fit(self, cells: IntArray) -> BoolArray:
        """Vectorised collision operator: ``cells`` ``[..., n, 3]`` → ``[...]`` True where all ``n``
        cells are inside the grid and empty."""
        c = np.asarray(cells, dtype=np.int64)
        x, y = c[..., 0], c[..., 1]
        inside = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
        shape = self._occ.shape
        xi = np.clip(x + _GUARD, 0, shape[0] - 1)
        yi = np.clip(y + _GUARD, 0, shape[1] - 1)
        free = self._occ[xi, yi, c[..., 2]] == _EMPTY
        return np.asarray((inside & free).all(axis=-1))

    @property
    def connected(self) -> bool:
        """Connection operator Con(s): all grounds in one touch component (vertex contact counts)."""
        if self.n_grounds == 0:
            return False
        comp = self._component[: self.n_grounds]
        return all(c == comp[0] for c in comp)

    @property
    def region(self) -> IntArray:
        """``[n_elements]`` region of each element (grounds: their own index; -1: none)."""
        return np.array(self._regions()[0], dtype=np.int64)

    @property
    def dstar(self) -> FloatArray:
        """``[G, G]`` free-air distance ``d*`` between the regions (read-only; module docstring)."""
        return self._regions()[2]

    def _regions(self) -> tuple[tuple[int, ...], tuple[_RegionPoints, ...], FloatArray]:
        """``(region of every element, region points, d*)``, computing what :meth:`place_all` left."""
        p = self._pending
        if p is not None:
            region = list(p.region)
            points = list(p.region_points)
            dstar = p.dstar
            for i, at in enumerate(p.translated):
                r = _region_of(region, p.supports[i], p.touching[i])
                region.append(r)
                if r >= 0:
                    pts = at.points
                    dstar, _ = _dstar_after(dstar, r, pts, points)
                    points[r] = points[r].with_points(pts)
            self._region, self._region_points, self._dstar = tuple(region), tuple(points), dstar
            self._pending = None
        return self._region, self._region_points, self._dstar

    def held_by(self, block: int) -> int:
        """Robot holding ``block``, or -1."""
        for n, b in enumerate(self.holds):
            if b == block:
                return n
        return -1

    # ------------------------------------------------------------------ building
    def add_ground(self, cells: object, friction: float | None = None) -> Structure:
        """A structure with one more ground (a new region) made of ``cells`` (need not be connected).

        Raises:
            ValueError: blocks were already placed, or the cells are invalid, outside or occupied.
        """
        if self.n_blocks:
            raise ValueError("grounds must be added before any block")
        arr = lattice.as_cells(cells)
        first = arr[0] if len(arr) else np.zeros(3, dtype=np.int64)
        fx, fy = int(first[0]), int(first[1])
        rel = tuple((x - fx, y - fy, r) for x, y, r in arr.tolist())
        try:
            shape = _ground_shape(rel)
        except ShapeError as exc:
            raise ValueError(f"ground {self.n_grounds}: {exc}") from None
        element = Element.at(shape, (fx, fy), friction, is_ground=True)
        status = self.check_cells(element.cells)
        if status is not PlacementStatus.OK:
            raise ValueError(f"ground {self.n_grounds} is {status.value.replace('_', ' ')}")
        s = self._copy()
        eid = len(self.elements)
        s.elements = (*self.elements, element)
        s.n_grounds = self.n_grounds + 1
        s._set_occ(self._write_occ(element.cells, eid))
        pts = lattice.lattice_to_xy(element.boundary_vertices)
        pts.setflags(write=False)
        r = self.n_grounds
        dstar = np.zeros((r + 1, r + 1))
        dstar[:r, :r] = self._dstar
        for i, other in enumerate(self._region_points):
            dstar[i, r] = dstar[r, i] = _min_distance(pts, other.xy())
        s._dstar = _relax(dstar)
        s._dstar.setflags(write=False)
        s._region = (*self._region, r)
        pts_t = np.ascontiguousarray(pts.T)
        pts_t.setflags(write=False)
        s._region_points = (*self._region_points, _RegionPoints([pts_t]))
        touching = self._touching(element)
        comp = [*self._component, eid]
        if touching:
            _merged(comp, eid, touching)
            s._contacts = (*self._contacts, *((e, eid) for e in touching))
        s._component = tuple(comp)
        return s

    def add_obstacle(self, cells: object) -> Structure:
        """A structure in which ``cells`` are obstacles: no block may occupy them; they carry nothing
        and touch nothing (they are not elements).

        Raises:
            ValueError: blocks were already placed, or the cells are outside the grid or occupied.
        """
        if self.n_blocks:
            raise ValueError("obstacles must be added before any block")
        c = lattice.as_cells(cells)
        if len(c) and not np.isin(c[:, 2], (0, 1)).all():
            raise ValueError("an obstacle cell's r must be 0 or 1")
        status = self.check_cells(c)
        if status is not PlacementStatus.OK:
            raise ValueError(f"the obstacle is {status.value.replace('_', ' ')}")
        s = self._copy()
        s._set_occ(self._write_occ(c, _OBSTACLE))
        s.obstacles = np.concatenate([self.obstacles, c])
        return s

    def _write_occ(self, cells: IntArray, eid: int) -> Int32Array:
        occ = self._occ.copy()
        occ[cells[:, 0] + _GUARD, cells[:, 1] + _GUARD, cells[:, 2]] = eid
        return occ

    def _touching(self, element: Element) -> tuple[int, ...]:
        v = element.boundary_vertices
        cells = (v[:, None, :] + _INCIDENT[None, :, :2]).reshape(-1, 2)
        rs = np.tile(_INCIDENT[:, 2], len(v))
        ids = self._occ[cells[:, 0] + _GUARD, cells[:, 1] + _GUARD, rs]
        return tuple(sorted(set(ids[ids >= 0].tolist())))

    def place(
        self,
        shape: Shape,
        offset: tuple[int, int],
        held_by: int | None = None,
        friction: float | None = None,
    ) -> Placed:
        """Add a block of ``shape`` translated by ``offset``; optionally robot ``held_by`` holds it.

        A robot that already holds a block lets it go first (without a stability check: use
        :meth:`leave` for that).

        Raises:
            PlacementError: out of bounds or collision (``.status`` says which).
            ValueError: ``held_by`` is not a robot index.
        """
        if held_by is not None and not 0 <= held_by < len(self.holds):
            raise ValueError(f"robot {held_by} does not exist (the structure has {len(self.holds)} robots)")
        an = None
        if friction is None and self._memo is not None:  # previewed: the analysis is already made
            got = self._memo.get((id(shape), int(offset[0]), int(offset[1])))
            if got is not None and got[0] is shape:
                an = got[1]
        if an is None:
            an = self._analyse(shape, offset, friction)
        element, tab, contact = an.element, an.tables, an.contact
        eid = len(self.elements)
        ng = self.n_grounds
        b = eid - ng
        sup = an.supports
        mu = self.physics.friction if friction is None else friction
        mass = self.physics.density * shape.n_cells
        sx, sy = an.at.shift_x, an.at.shift_y
        geo = an.at.columns.take(contact, axis=0)  # [q, 38] (translated: a moment p × d gained shift × d)
        own = geo[:, 0:18].reshape(-1, 6, 3)
        frames = geo[:, 30:38]
        cx, cy = tab.centroid_xy
        s = self._copy()
        s.model = self.model._add_one(
            mass, cx + sx, cy + sy, mu, own, frames,
            sup, [e - ng if e >= ng else -1 for e in sup],
        )
        s.elements = (*self.elements, element)
        occ = self._occ.copy()
        occ.reshape(-1)[an.at.cells] = eid
        s._set_occ(occ)
        touching = an.touching
        if touching:
            comp = [*self._component, eid]
            _merged(comp, eid, touching)
            s._component = tuple(comp)
            s._contacts = (*self._contacts, *[(e, eid) for e in touching])
        else:
            s._component = (*self._component, eid)
        region = an.region
        s._region = (*self._region, region)
        if region >= 0:
            s._dstar = an.dstar
            rp = list(self._region_points)
            rp[region] = rp[region].with_points(an.at.points)
            s._region_points = tuple(rp)
        if held_by is not None:
            holds = list(self.holds)
            holds[held_by] = b
            s.holds = tuple(holds)
        return Placed(s, b, an.n_sides, an.closer, region, touching)

    def place_all(self, blocks: Sequence[BlockLike]) -> Structure:
        """The structure after :meth:`place` of every block in order (``place(b.shape, b.offset,
        b.held_by, b.friction)``), computed in one pass: the occupancy written once, the contacts
        of all blocks looked up together, the LP columns of all blocks assembled in one
        :meth:`StaticsModel.add_blocks_columns`, the regions and ``d*`` only when first asked for.
        The result is equal in every observable way to the block-by-block one (elements, occupancy,
        contacts, components, regions, ``d*``, the model's arrays, holds).

        Raises:
            PlacementError, ValueError: as the first :meth:`place` that would fail raises.
        """
        items = list(blocks)
        if not items:
            return self
        n_robots = len(self.holds)
        w, h = self.width, self.height
        stride = self._occ.shape[1] * 2
        kernel = self.physics.kernel
        offsets: list[tuple[int, int]] = []
        tabs: list[_ShapeTables] = []
        fits = True
        for it in items:
            held = it.held_by
            if held is not None and not 0 <= held < n_robots:
                fits = False
            dx, dy = int(it.offset[0]), int(it.offset[1])
            tab = _shape_tables(it.shape, kernel, stride)
            x0, x1, y0, y1 = tab.bbox
            if x0 + dx < 0 or x1 + dx >= w or y0 + dy < 0 or y1 + dy >= h:
                fits = False
            offsets.append((dx, dy))
            tabs.append(tab)
        if not fits:  # the first placement that fails raises, exactly as block by block
            return self._place_each(items)
        ats = [_translated(t, dx, dy, stride) for t, (dx, dy) in zip(tabs, offsets)]
        n_new = len(items)
        ng = self.n_grounds
        e0 = len(self.elements)
        n_cell = [len(t.cell_flat) for t in tabs]
        n_side = [len(t.across_flat) for t in tabs]
        n_vert = [len(t.vertex_flat) for t in tabs]
        lens = [a + b + c for a, b, c in zip(n_cell, n_side, n_vert)]
        index = np.concatenate([at.lookup for at in ats])
        kind = np.concatenate([t.lookup_kind for t in tabs])
        owner_eid = np.repeat(np.arange(e0, e0 + n_new), lens)
        is_cell = kind == 0
        cell_idx = index[is_cell]
        cell_eid = owner_eid[is_cell]
        occ = self._occ.copy()
        flat = occ.reshape(-1)
        if (flat[cell_idx] != _EMPTY).any():
            return self._place_each(items)
        flat[cell_idx] = cell_eid
        if not (flat[cell_idx] == cell_eid).all():  # two new blocks share a cell
            return self._place_each(items)
        # interfaces: outer sides facing an older element; vertex touches of older elements
        found = flat[index].astype(np.int64)
        older = (found >= 0) & (found < owner_eid)
        sel = np.flatnonzero(older & (kind == 1))  # positions of the interfaces in `index`
        side_owner = owner_eid[sel] - e0
        sup_elem = found[sel]
        q = np.bincount(side_owner, minlength=n_new)
        # geometry of every interface: its shape's precomputed columns, translated
        shifts = [(at.shift_x, at.shift_y) for at in ats]
        # row of each interface in the blocks' stacked side tables: its position in `index`, minus
        # where its block starts there and the block's cells, plus where the block's sides start
        adj_list, side_at, index_at = [], 0, 0
        for ns, ln, nc in zip(n_side, lens, n_cell):
            adj_list.append(side_at - index_at - nc)
            side_at += ns
            index_at += ln
        adj = np.array(adj_list, dtype=np.int64)
        geo = np.concatenate([at.columns for at in ats])[sel + adj[side_owner]]  # [Q, 38]
        own = geo[:, 0:18]
        frames = geo[:, 30:38]
        phys = self.physics
        mass = np.array([phys.density * it.shape.n_cells for it in items], dtype=np.float64)
        mu = np.array([phys.friction if it.friction is None else it.friction for it in items], dtype=np.float64)
        centroid = np.array(
            [(t.centroid_xy[0] + sx, t.centroid_xy[1] + sy) for t, (sx, sy) in zip(tabs, shifts)]
        ).reshape(n_new, 2)
        sup_block = np.where(sup_elem >= ng, sup_elem - ng, -1)
        model = self.model.add_blocks_columns(
            mass, centroid, mu, q, own.reshape(-1, 3), frames[:, 0:2], frames[:, 2:4],
            frames[:, 4:8].reshape(-1, 2, 2), sup_elem, sup_block,
        )
        elements = [*self.elements, *[Element(it.shape, o, None, it.friction) for it, o in zip(items, offsets)]]
        # touches, components, contacts and holds, block by block (they depend on the order)
        vmask = older & (kind == 2)
        v_owner = (owner_eid[vmask] - e0).tolist()
        v_elem = found[vmask].tolist()
        touch_sets: list[set[int]] = [set() for _ in range(n_new)]
        for i, e in zip(v_owner, v_elem):
            touch_sets[i].add(e)
        sup_list = sup_elem.tolist()
        if_end = np.cumsum(q).tolist()
        comp = list(self._component)
        contacts = list(self._contacts)
        holds = list(self.holds)
        supports: list[list[int]] = []
        touchings: list[tuple[int, ...]] = []
        for i, it in enumerate(items):
            eid = e0 + i
            touching = tuple(sorted(touch_sets[i]))
            comp.append(eid)
            if touching:
                _merged(comp, eid, touching)
                contacts.extend([(e, eid) for e in touching])
            touchings.append(touching)
            supports.append(sup_list[if_end[i] - int(q[i]) : if_end[i]])
            if it.held_by is not None:
                holds[it.held_by] = eid - ng
        region, region_points, dstar = self._regions()
        s = self._copy()
        s.model = model
        s.elements = tuple(elements)
        s._set_occ(occ)
        s._component = tuple(comp)
        s._contacts = tuple(contacts)
        s.holds = tuple(holds)
        s._pending = _PendingRegions(region, region_points, dstar, tuple(ats), tuple(supports), tuple(touchings))
        return s

    def _place_each(self, items: Sequence[BlockLike]) -> Structure:
        """:meth:`place` of every block in order (for :meth:`place_all` on blocks that do not fit:
        the first one that fails raises as block by block)."""
        s = self
        for it in items:
            s = s.place(it.shape, it.offset, held_by=it.held_by, friction=it.friction).structure
        return s

    def preview(self, shape: Shape, offset: tuple[int, int]) -> Preview:
        """What placing ``shape`` at ``offset`` would do, without building the new structure (no LP,
        no copy): contact sides, closer, region, touched elements, the new ``d*``, connection, height.

        Raises:
            PlacementError: out of bounds or collision.
        """
        an = self._analyse(shape, offset, None)
        if self._memo is None:
            self._memo = {}
        # kept for a place() of the same block on this structure (a planner previews, then builds the
        # best candidates); the analysis depends only on this structure, which never changes
        self._memo[(id(shape), int(offset[0]), int(offset[1]))] = (shape, an)
        centroid = an.tables.centroid + an.at.shift
        return Preview(an.n_sides, an.closer, an.region, an.touching, an.dstar, an.connected, centroid)

    def _analyse(self, shape: Shape, offset: tuple[int, int], friction: float | None) -> _Analysis:
        dx, dy = int(offset[0]), int(offset[1])
        tab = self._tables(shape)
        x0, x1, y0, y1 = tab.bbox
        if x0 + dx < 0 or x1 + dx >= self.width or y0 + dy < 0 or y1 + dy >= self.height:
            raise PlacementError(PlacementStatus.OUT_OF_BOUNDS, "the block is out of bounds")
        # a few dozen entries: Python lists are faster than numpy here
        # (the block's own cells are empty once it fits: its vertex cells among them touch nothing)
        at = _translated(tab, dx, dy, self._occ.shape[1] * 2)
        found: list[int] = self._flat[at.probe].tolist()
        n_cells, n_sides_all = len(tab.cell_flat), len(tab.across_flat)
        if found[:n_cells].count(_EMPTY) != n_cells:
            raise PlacementError(PlacementStatus.COLLISION, "the block is collision")
        element = Element(shape, (dx, dy), None, friction)
        touched = found[n_cells : n_cells + n_sides_all]
        contact = [i for i, e in enumerate(touched) if e >= 0]
        sup_elem = [touched[i] for i in contact]
        counts = [0] * 6
        orientation = tab.orientation_list
        for i in contact:
            counts[orientation[i]] += 1
        n_sides = np.array(counts, dtype=np.intp)
        near = set(found[n_cells + n_sides_all :])
        near.discard(_EMPTY)
        near.discard(_OBSTACLE)
        touching = tuple(sorted(near))
        # connection after the placement: the touched components merge with the new block
        comp = self._component
        ng = self.n_grounds
        merged = {comp[e] for e in touching}
        joined = [comp[g] in merged for g in range(ng)]
        connected = ng > 0 and (all(joined) or (not any(joined) and all(c == comp[0] for c in comp[:ng])))
        # regions and d*
        regions, region_points, dstar = self._regions()
        region = _region_of(regions, sup_elem, touching)
        closer = False
        if region >= 0:
            dstar, closer = _dstar_after(dstar, region, at.points, region_points)
        return _Analysis(element, tab, at, contact, sup_elem, n_sides, closer, region, touching, dstar, connected)

    def relative_offset(self, support: int, support_side: int, shape: Shape, new_side: int, k: int) -> tuple[int, int]:
        """Offset placing ``shape``'s side ``new_side`` (orientation ``k``) against side
        ``support_side`` (orientation ``(k+3) mod 6``) of element ``support`` (facts §2.3).

        Raises:
            IndexError: no such element or side id.
        """
        if not 0 <= support < len(self.elements):
            raise IndexError(f"element {support} does not exist")
        e = self.elements[support]
        return relative_offset(e.shape, e.offset, support_side, shape, new_side, k)

    def place_relative(
        self, support: int, support_side: int, shape: Shape, new_side: int, k: int,
        held_by: int | None = None, friction: float | None = None,
    ) -> Placed:
        """:meth:`place` at :meth:`relative_offset`."""
        offset = self.relative_offset(support, support_side, shape, new_side, k)
        return self.place(shape, offset, held_by=held_by, friction=friction)

    def with_holds(self, holds: tuple[int, ...]) -> Structure:
        """The same structure with robot ``n`` holding block ``holds[n]`` (-1: nothing).

        Raises:
            ValueError: wrong number of robots, unknown block, or one block held twice.
        """
        holds = tuple(int(h) for h in holds)
        if len(holds) != len(self.holds):
            raise ValueError(f"expected {len(self.holds)} holds, got {len(holds)}")
        held = [h for h in holds if h >= 0]
        if any(h >= self.n_blocks for h in held):
            raise ValueError(f"holds {holds} name a block that does not exist ({self.n_blocks} blocks)")
        if len(set(held)) != len(held):
            raise ValueError(f"holds {holds}: one block is held by two robots")
        s = self._copy()
        s.holds = holds
        return s

    def release(self, robot: int) -> Structure:
        """The structure after robot ``robot`` lets go of its block (no stability check)."""
        holds = list(self.holds)
        holds[robot] = -1
        return self.with_holds(tuple(holds))

    def release_all(self) -> Structure:
        """The structure with no robot holding anything."""
        return self.with_holds((-1,) * len(self.holds))

    # ------------------------------------------------------------------ statics
    def stability(self, solver: StaticsSolver | None = None, forces: bool = False) -> StaticsResult:
        """Solve the equilibrium LP with the current holds (see :mod:`drystone.sim.physics`)."""
        solver = solver or default_solver()
        return solver.solve(self.model, self.holds, self.physics, forces=forces)

    def is_stable(self, solver: StaticsSolver | None = None) -> bool:
        """True when the LP with the current holds is feasible.

        Raises:
            RuntimeError: the solver returned neither optimal nor infeasible.
        """
        res = self.stability(solver)
        if res.status.value == "error":
            raise RuntimeError(f"the LP solver failed: {res.message}")
        return res.stable

    def leave(self, robot: int, solver: StaticsSolver | None = None) -> bool:
        """Leave operator L(s, n): is the structure still stable if robot ``robot`` lets go?

        True when the robot holds nothing (thesis footnote 4).
        """
        if self.holds[robot] < 0:
            return True
        return self.release(robot).is_stable(solver)

    def failure_points(self, solver: StaticsSolver | None = None) -> list[FailurePoint]:
        """Failure points named by the soft LP with the current holds (empty when stable)."""
        solver = solver or default_solver()
        return solver.failure_points(self.model, self.holds, self.physics)

    def __repr__(self) -> str:
        return (
            f"Structure({self.width}x{self.height}, grounds={self.n_grounds}, "
            f"blocks={self.n_blocks}, holds={self.holds})"
        )
