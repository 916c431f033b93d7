"""Structure state and the operators of thesis §3.2.2: collision, leave, connection, d*, closer.

A :class:`Structure` is immutable: placing a block, releasing or grabbing one returns a new structure
that shares every unchanged array with its parent (the LP lives in append-only flat arrays, the
occupancy grid is one small copy), so planners can branch on states cheaply.  The HiGHS instance is
not part of the state: it lives in a :class:`~drystone.sim.physics.StaticsSolver` that callers pass in
(one default solver per thread is used otherwise).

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
import threading
from dataclasses import dataclass
from functools import lru_cache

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


@dataclass(frozen=True, eq=False)
class Element:
    """A ground or a block placed in a structure.

    Attributes:
        shape: its shape (anchored); ``offset`` the ``(dx, dy)`` translation of the anchor.
        cells: ``[n, 3]`` absolute cells.
        friction: μ of the interfaces this element owns (``None``: the structure default).
        is_ground: grounds absorb any force and own no interfaces.
    """

    shape: Shape
    offset: tuple[int, int]
    cells: IntArray
    friction: float | None = None
    is_ground: bool = False

    @staticmethod
    def at(shape: Shape, offset: tuple[int, int], friction: float | None = None, is_ground: bool = False) -> Element:
        """The element of ``shape`` translated by ``offset``."""
        cells = shape.cells + np.array([offset[0], offset[1], 0], dtype=np.int64)
        cells.setflags(write=False)
        return Element(shape, (int(offset[0]), int(offset[1])), cells, friction, is_ground)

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
    """Per-shape constants of :meth:`Structure.place`, relative to the anchor (cached per kernel)."""

    across: IntArray  # [m, 4] the cell side facing each outer side (a support's side)
    own: FloatArray  # [m, 6, 3] owner-row coefficients of the 6 columns of an interface on each side
    dirs: FloatArray  # [m, 6, 2] direction of each of those columns (for the moment of a shift)
    normals: FloatArray  # [m, 2]
    tangents: FloatArray  # [m, 2]
    points: FloatArray  # [m, 2, 2]
    vertex_cells: IntArray  # [6 v, 3] cells incident to the boundary vertices
    vertex_xy: FloatArray  # [v, 2] cartesian boundary vertices
    centroid: FloatArray  # [2]


@lru_cache(maxsize=1024)
def _shape_tables(shape: Shape, kernel: float) -> _ShapeTables:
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
    return _ShapeTables(
        across, own, dirs, normals, tangents, points, vc, lattice.lattice_to_xy(v), shape.centroid
    )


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


@dataclass(frozen=True)
class _Analysis:
    element: Element
    tables: _ShapeTables
    contact: IntArray
    supports: IntArray
    shift_xy: FloatArray
    points: FloatArray
    preview: Preview


_local = threading.local()


def default_solver() -> StaticsSolver:
    """The calling thread's shared :class:`StaticsSolver`."""
    solver = getattr(_local, "solver", None)
    if solver is None:
        solver = StaticsSolver()
        _local.solver = solver
    return solver


def _min_distance(a: FloatArray, b: FloatArray) -> float:
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    d = a[:, None, :] - b[None, :, :]
    return float(np.sqrt((d * d).sum(axis=-1).min()))


def _relax(dstar: FloatArray) -> FloatArray:
    for k in range(len(dstar)):
        dstar = np.minimum(dstar, dstar[:, k, None] + dstar[None, k, :])
    return dstar


class Structure:
    """An immutable structure: grid, grounds, blocks in placement order, robot holds.

    Build one with :meth:`empty` and :meth:`add_ground`, then add blocks with :meth:`place` or
    :meth:`place_relative`; every operation returns a new structure.
    """

    __slots__ = (
        "_component",
        "_contacts",
        "_occ",
        "_region",
        "_region_points",
        "dstar",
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
    _occ: Int32Array
    model: StaticsModel
    _region: IntArray
    _region_points: tuple[FloatArray, ...]
    dstar: FloatArray
    _component: IntArray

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
        s._occ = np.full((width + 2 * _GUARD, height + 2 * _GUARD, 2), -1, dtype=np.int32)
        s._occ.setflags(write=False)
        s.model = StaticsModel()
        s._region = np.zeros(0, dtype=np.int64)
        s._region_points = ()
        s.dstar = np.zeros((0, 0))
        s._component = np.zeros(0, dtype=np.int64)
        s.obstacles = np.zeros((0, 3), dtype=np.int64)
        s._contacts = ()
        return s

    def _copy(self) -> Structure:
        s = Structure.__new__(Structure)
        for name in Structure.__slots__:
            setattr(s, name, getattr(self, name))
        return s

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
        return bool((comp == comp[0]).all())

    @property
    def region(self) -> IntArray:
        """``[n_elements]`` region of each element (grounds: their own index; -1: none)."""
        return self._region.copy()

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
        rel = tuple((int(x) - int(first[0]), int(y) - int(first[1]), int(r)) for x, y, r in arr)
        try:
            shape = _ground_shape(rel)
        except ShapeError as exc:
            raise ValueError(f"ground {self.n_grounds}: {exc}") from None
        element = Element.at(shape, (int(first[0]), int(first[1])), friction, is_ground=True)
        status = self.check_cells(element.cells)
        if status is not PlacementStatus.OK:
            raise ValueError(f"ground {self.n_grounds} is {status.value.replace('_', ' ')}")
        s = self._copy()
        eid = len(self.elements)
        s.elements = (*self.elements, element)
        s.n_grounds = self.n_grounds + 1
        s._occ = self._write_occ(element.cells, eid)
        pts = lattice.lattice_to_xy(element.boundary_vertices)
        r = self.n_grounds
        dstar = np.zeros((r + 1, r + 1))
        dstar[:r, :r] = self.dstar
        for i, other in enumerate(self._region_points):
            dstar[i, r] = dstar[r, i] = _min_distance(pts, other)
        s.dstar = _relax(dstar)
        s.dstar.setflags(write=False)
        s._region = np.append(self._region, r)
        s._region_points = (*self._region_points, pts)
        s._component = np.append(self._component, eid)
        touching = self._touching(element)
        if touching:
            s._component = self._merged_component(s._component, eid, touching)
            s._contacts = (*self._contacts, *((e, eid) for e in touching))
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
        s._occ = self._write_occ(c, _OBSTACLE)
        s.obstacles = np.concatenate([self.obstacles, c])
        return s

    def _write_occ(self, cells: IntArray, eid: int) -> Int32Array:
        occ = self._occ.copy()
        occ[cells[:, 0] + _GUARD, cells[:, 1] + _GUARD, cells[:, 2]] = eid
        occ.setflags(write=False)
        return occ

    def _touching(self, element: Element) -> tuple[int, ...]:
        v = element.boundary_vertices
        cells = (v[:, None, :] + _INCIDENT[None, :, :2]).reshape(-1, 2)
        rs = np.tile(_INCIDENT[:, 2], len(v))
        ids = self._occ[cells[:, 0] + _GUARD, cells[:, 1] + _GUARD, rs]
        return tuple(int(e) for e in np.unique(ids[ids >= 0]))

    @staticmethod
    def _merged_component(comp: IntArray, eid: int, touching: tuple[int, ...]) -> IntArray:
        """Components after element ``eid`` joins everything it touches (the lowest label wins)."""
        labels = {int(comp[e]) for e in touching}
        labels.add(int(comp[eid]))
        low = min(labels)
        out = comp.copy()
        for label in labels:
            out[comp == label] = low
        return out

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
        an = self._analyse(shape, offset, friction)
        element, tab, contact, shift_xy = an.element, an.tables, an.contact, an.shift_xy
        eid = len(self.elements)
        b = eid - self.n_grounds
        sup_elem = an.supports
        sup_block = np.where(sup_elem >= self.n_grounds, sup_elem - self.n_grounds, -1)
        mu = self.physics.friction if friction is None else friction
        mass = self.physics.density * shape.n_cells
        # translate the precomputed columns: a moment p × d gains shift × d
        dirs = tab.dirs[contact]
        own = tab.own[contact].copy()
        own[..., 2] += shift_xy[0] * dirs[..., 1] - shift_xy[1] * dirs[..., 0]
        s = self._copy()
        s.model = self.model.add_block_columns(
            mass, tab.centroid + shift_xy, mu, own.reshape(-1, 3), tab.normals[contact],
            tab.tangents[contact], tab.points[contact] + shift_xy, sup_elem, sup_block,
        )
        s.elements = (*self.elements, element)
        s._occ = self._write_occ(element.cells, eid)
        touching = an.preview.touching
        comp = np.append(self._component, eid)
        if touching:
            comp = self._merged_component(comp, eid, touching)
            s._contacts = (*self._contacts, *((e, eid) for e in touching))
        s._component = comp
        region = an.preview.region
        s._region = np.append(self._region, region)
        if region >= 0:
            s.dstar = an.preview.dstar
            rp = list(self._region_points)
            rp[region] = np.concatenate([rp[region], an.points])
            s._region_points = tuple(rp)
        if held_by is not None:
            holds = list(self.holds)
            holds[held_by] = b
            s.holds = tuple(holds)
        p = an.preview
        return Placed(s, b, p.n_sides, p.closer, region, touching)

    def preview(self, shape: Shape, offset: tuple[int, int]) -> Preview:
        """What placing ``shape`` at ``offset`` would do, without building the new structure (no LP,
        no copy): contact sides, closer, region, touched elements, the new ``d*``, connection, height.

        Raises:
            PlacementError: out of bounds or collision.
        """
        return self._analyse(shape, offset, None).preview

    def _analyse(self, shape: Shape, offset: tuple[int, int], friction: float | None) -> _Analysis:
        element = Element.at(shape, offset, friction)
        status = self.check_cells(element.cells)
        if status is not PlacementStatus.OK:
            raise PlacementError(status, f"the block is {status.value.replace('_', ' ')}")
        tab = _shape_tables(shape, self.physics.kernel)
        dx, dy = element.offset
        shift_xy = lattice.lattice_to_xy(np.array([[dx, dy]]))[0]
        g = _GUARD
        across = tab.across
        touched = self._occ[across[:, 0] + (dx + g), across[:, 1] + (dy + g), across[:, 2]]
        contact = np.flatnonzero(touched >= 0)
        sup_elem = touched[contact].astype(np.int64)
        n_sides = np.bincount(shape.side_orientation[contact], minlength=6).astype(np.int64)
        vc = tab.vertex_cells
        ids = self._occ[vc[:, 0] + (dx + g), vc[:, 1] + (dy + g), vc[:, 2]]
        touching = tuple(int(e) for e in np.unique(ids[ids >= 0]))
        # connection after the placement: the touched components merge with the new block
        ground_comp = self._component[: self.n_grounds]
        merged = {int(self._component[e]) for e in touching}
        joined = np.array([c in merged for c in ground_comp.tolist()], dtype=bool)
        connected = self.n_grounds > 0 and (
            bool(joined.all()) or (not joined.any() and bool((ground_comp == ground_comp[0]).all()))
        )
        # regions and d*
        side_regions = [int(self._region[e]) for e in sup_elem.tolist() if self._region[e] >= 0]
        vert_regions = [int(self._region[e]) for e in touching if self._region[e] >= 0]
        region = min(side_regions) if side_regions else (min(vert_regions) if vert_regions else -1)
        closer = False
        pts = tab.vertex_xy + shift_xy
        dstar = self.dstar
        if region >= 0:
            dstar = self.dstar.copy()
            for i, other in enumerate(self._region_points):
                if i == region:
                    continue
                d = _min_distance(pts, other)
                if d < dstar[region, i] - CLOSER_TOLERANCE:
                    closer = True
                    dstar[region, i] = dstar[i, region] = d
            if closer:
                dstar = _relax(dstar)
            dstar.setflags(write=False)
        centroid = tab.centroid + shift_xy
        pv = Preview(n_sides, closer, region, touching, dstar, connected, centroid)
        return _Analysis(element, tab, contact, sup_elem, shift_xy, pts, pv)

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
