r"""Statics: the equilibrium linear program of thesis §2.2 (DESIGN.md §3, facts §4).

Units and signs
---------------
Side length 1; a block's mass is ``density × number of triangles``; gravity ``g = 1`` points down, so a
block of mass ``m`` with centroid ``c`` carries the load ``(0, −m)`` at ``c``.  Moments are taken about
the origin, counter-clockwise positive: the moment of a force ``F`` applied at ``p`` is
``p_x F_y − p_y F_x``.

Variables (all ≥ 0)
-------------------
* Per robot ``n`` (the first ``6 N`` columns): ``Fx+, Fx−, Fy+, Fy−, M+, M−``, applied at the
  centroid of the block the robot holds.  Bounds ``Fx± ≤ Fx_max``, ``Fy± ≤ Fy_max``, ``M± ≤ M_max``;
  a robot that holds nothing has all six bounds at 0 and no matrix entries.
* Per *interface* (a side of a block facing a side of an older block or of a ground; it is owned by
  the newer block), two contact points ``p1, p2`` on the side, each moved ``kernel/2`` of the side
  length from its end towards the middle (safety kernel), and at each point three variables
  ``N, F+, F−``.  The force the support exerts on the owner at that point is
  ``N n̂ + (F+ − F−) t̂``, with ``n̂`` the support side's outward normal and ``t̂`` its tangent
  (facts §4.3: for a support side on a down cell ``s = 0: n̂ = (0, 1), t̂ = (1, 0)``;
  ``s = 1: n̂ = (−√3/2, −½), t̂ = (½, −√3/2)``; ``s = 2: n̂ = (√3/2, −½), t̂ = (½, √3/2)``; both are
  negated for a side on an up cell).

Constraints
-----------
For every block ``b`` three equalities (rows ``3`` per block, in placement order):

    Σ_{interfaces owned by b} F  −  Σ_{interfaces whose support is b} F  +  F_robot  =  (0, m_b)
    Σ_{owned} p × F  −  Σ_{supported} p × F  +  p_c × F_robot + M_robot          =  m_b · c_b,x

(Newton's third law: the support receives the opposite force; grounds have no rows and absorb
anything.)  Per contact point one friction row ``F+ + F− − μ N ≤ 0`` with ``μ`` the friction of the
interface's owner (the newer block).  Objective: minimise the sum of all variables.  The structure
is **stable exactly when the LP is feasible**; any solver outcome other than optimal or infeasible
is reported as :attr:`Status.ERROR`, never as stable.

Soft LP (thesis §2.2.8)
-----------------------
Every variable gets a mirrored "glue" copy with the opposite equality coefficients, no inequality
entries, no upper bound and cost ``β = 10⁶``.  The soft LP is always feasible; glue values above
``1e−3`` are the failure points: tension (a normal force that would need mortar), friction (more
tangential force than ``μ N``), robot force beyond the limit, robot torque.  So that the soft LP is
feasible even for a block that touches nothing, every block also gets a force and torque at its
centroid from nowhere at cost ``10⁷`` (reported as "unsupported").  It never decides stability.

Layout in memory
----------------
:class:`StaticsModel` stores the contact columns in compressed-column form in flat append-only arrays
(:mod:`drystone.sim._buffers`): adding a block appends its rows and columns and never rewrites older
entries, so branching structures share their arrays (:meth:`StaticsModel.add_blocks_columns` appends
many blocks in one pass, with the same arrays).  The robot columns are small and are generated
from the holds at solve time.  :class:`StaticsSolver` keeps one HiGHS instance in step with the last
model it solved: when the next model extends it, only the new rows and columns are added and the
simplex restarts from the previous basis (warm start); releasing or moving a robot only changes
bounds and the robot's coefficients.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass, field
from typing import Any, cast

import highspy
import numpy as np
import numpy.typing as npt

from drystone.sim import lattice
from drystone.sim._buffers import Flat, _Store
from drystone.sim.types import FloatArray, Int32Array, IntArray

MAX_ROBOTS = 64
"""Most robots a structure may have."""

GLUE_COST = 1.0e6
"""Cost β of a glue variable in the soft LP (thesis §2.2.8)."""

UNSUPPORTED_COST = 1.0e7
"""Cost of a force or torque at a block's centroid from nowhere (soft LP only): a block that
nothing can hold, not even with glue, is reported as ``"unsupported"``."""

GLUE_THRESHOLD = 1.0e-3
"""A glue value above this is reported as a failure point."""

ROBOT_COLS = 6
"""Columns per robot: ``Fx+, Fx−, Fy+, Fy−, M+, M−``."""

COLS_PER_INTERFACE = 6
"""Columns per interface: ``N, F+, F−`` at each of the two contact points."""

EQ_ROWS_PER_BLOCK = 3
"""Equality rows per block: Σ Fx, Σ Fy, Σ M."""

_INF = highspy.kHighsInf

# Normal and tangent of a support side on a *down* cell, per s (facts §4.3); negate for up cells.
_DOWN_NORMAL = np.array([[0.0, 1.0], [-lattice.SQRT3_2, -0.5], [lattice.SQRT3_2, -0.5]])
_DOWN_TANGENT = np.array([[1.0, 0.0], [0.5, -lattice.SQRT3_2], [0.5, lattice.SQRT3_2]])

_ARANGE3 = np.arange(3)
_CORNER_OF_COLUMN = np.array([0, 0, 0, 1, 1, 1])  # contact point (p1, p2) of an interface's 6 columns
# A robot's (or an "unsupported" force's) 10 entries, sorted by column Fx+, Fx−, Fy+, Fy−, M+, M−:
# the row (relative to the block's first row) and the column (0..5) of each, and each column's start.
_ROBOT_ROW_OFFSET = np.array([0, 2, 0, 2, 1, 2, 1, 2, 2, 2], dtype=np.int64)
_ROBOT_ENTRY_COLUMN = np.array([0, 0, 1, 1, 2, 2, 3, 3, 4, 5], dtype=np.int32)
_ROBOT_COLUMN_START = np.array([0, 2, 4, 6, 8, 9], dtype=np.int32)
_ROBOT_COLUMN_START_LIST = _ROBOT_COLUMN_START.tolist()
_ROBOT_ROW_OFFSET_32 = _ROBOT_ROW_OFFSET.astype(np.int32)
_ROBOT_ENTRIES = 10
_ARANGE3_32 = np.arange(3, dtype=np.int32)
_IFACE_WIDTH = 11  # an interface's row in StaticsModel._iface: n̂, t̂, p1, p2, owner, support element, support block
_TEMPLATE_COLUMNS = 6 * 64  # templates below cover blocks with up to 64 interfaces (grown on demand)


def _make_owner_rows(n_col: int) -> Int32Array:
    k = np.arange(n_col, dtype=np.int32)
    out = np.empty((n_col, 4), dtype=np.int32)
    out[:, 0:3] = _ARANGE3_32
    out[:, 3] = EQ_ROWS_PER_BLOCK + k // 3
    out.setflags(write=False)
    return out


_OWNER_ROWS = _make_owner_rows(_TEMPLATE_COLUMNS)
_STEPS = {n: np.arange(_TEMPLATE_COLUMNS, dtype=np.int64) * n for n in (4, 7)}
_BOUNDS = np.zeros((EQ_ROWS_PER_BLOCK + _TEMPLATE_COLUMNS // 3, 2))
_BOUNDS[EQ_ROWS_PER_BLOCK:, 0] = -_INF
_BOUNDS.setflags(write=False)
for _steps in _STEPS.values():
    _steps.setflags(write=False)


def _new_flat(rows: npt.NDArray[np.generic]) -> Flat:
    """A :class:`Flat` of a new lineage whose buffer is ``rows`` itself (a fresh array the caller
    gives up; appending moves the rows to a larger buffer of the same lineage, so the next solve is
    still warm)."""
    n = len(rows)
    return Flat(_Store(rows, n), n)


def _owner_rows(n_col: int) -> Int32Array:
    """``[n_col, 4]`` rows of a block's columns relative to its first row: its 3 equality rows and
    the friction row of each column (columns ``N, F+, F−`` of contact point ``k // 3``)."""
    return _OWNER_ROWS[:n_col] if n_col <= _TEMPLATE_COLUMNS else _make_owner_rows(n_col)


def _column_steps(n_col: int, per: int) -> IntArray:
    """``[n_col]`` start of each column relative to the first when every column has ``per`` entries."""
    return _STEPS[per][:n_col] if n_col <= _TEMPLATE_COLUMNS else np.arange(n_col, dtype=np.int64) * per


def _row_bounds(q: int) -> FloatArray:
    """``[3 + 2 q, 2]`` (lower, upper) bounds of a block's rows, a fresh array: equalities 0 (fill in
    rows 1 and 2: the mass and its moment), friction rows ``(−inf, 0]``."""
    n = EQ_ROWS_PER_BLOCK + 2 * q
    if n <= len(_BOUNDS):
        return _BOUNDS[:n].copy()
    out = np.zeros((n, 2))
    out[EQ_ROWS_PER_BLOCK:, 0] = -_INF
    return out


@dataclass(frozen=True)
class Physics:
    """Physical parameters of a structure (DESIGN.md §3).

    Attributes:
        friction: default friction coefficient μ of a block (a block may carry its own).
        kernel: safety kernel: each contact point is moved ``kernel/2`` side lengths inwards.
        density: mass per triangle (mass = density × triangles; g = 1).
        robots: number of robots N.
        robot_max_force: ``(Fx_max, Fy_max)``: bounds on ``|Fx|`` and ``|Fy|`` of each robot.
        robot_max_torque: bound on ``|M|`` of each robot (0: robots cannot apply a torque).
    """

    friction: float = 0.5
    kernel: float = 0.2
    density: float = 1.0
    robots: int = 2
    robot_max_force: tuple[float, float] = (1000.0, 1000.0)
    robot_max_torque: float = 0.0

    def __post_init__(self) -> None:
        force = self.robot_max_force
        if isinstance(force, (int, float)):  # one number bounds |Fx| and |Fy| (as in structure files)
            object.__setattr__(self, "robot_max_force", (float(force), float(force)))
        elif not (isinstance(force, tuple) and len(force) == 2):
            raise ValueError(f"robot_max_force must be a number or a pair (Fx_max, Fy_max), got {force!r}")
        if isinstance(self.robots, bool) or not isinstance(self.robots, int) or not 0 <= self.robots <= MAX_ROBOTS:
            raise ValueError(f"robots must be an integer in 0..{MAX_ROBOTS}, got {self.robots!r}")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"friction must be a finite number >= 0, got {self.friction}")
        if not (0.0 <= self.kernel < 1.0):
            raise ValueError(f"kernel must be in [0, 1), got {self.kernel}")
        if not (math.isfinite(self.density) and self.density > 0):
            raise ValueError(f"density must be a finite number > 0, got {self.density}")
        fx, fy = self.robot_max_force
        for name, v in (("robot_max_force", fx), ("robot_max_force", fy), ("robot_max_torque", self.robot_max_torque)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")


class Status(str, enum.Enum):
    """Outcome of a stability check."""

    STABLE = "stable"
    UNSTABLE = "unstable"
    ERROR = "error"


class ColumnKind(enum.IntEnum):
    """What a contact column is."""

    NORMAL = 0
    FRICTION_PLUS = 1
    FRICTION_MINUS = 2


def contact_geometry(support_sides: IntArray, kernel: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Contact frames of interfaces given by their support sides ``[q, 4]``.

    Returns:
        normals ``[q, 2]`` (from the support into the owner), tangents ``[q, 2]`` and contact
        points ``[q, 2, 2]`` (``p1, p2``: the side's ends, in its up-cell representation, moved
        ``kernel/2`` towards the middle).
    """
    sides = np.asarray(support_sides, dtype=np.int64).reshape(-1, 4)
    sign = np.where(sides[:, 2] == 1, 1.0, -1.0)[:, None]
    normals = _DOWN_NORMAL[sides[:, 3]] * sign
    tangents = _DOWN_TANGENT[sides[:, 3]] * sign
    up = np.where((sides[:, 2] == 0)[:, None], sides, lattice.side_neighbour(sides))
    ends = lattice.side_endpoints(up)
    a, b = ends[:, 0], ends[:, 1]
    h = 0.5 * kernel
    points = np.stack([a + h * (b - a), b - h * (b - a)], axis=1)
    return normals, tangents, points


def column_coefficients(normals: FloatArray, tangents: FloatArray, points: FloatArray) -> FloatArray:
    """Coefficients ``[6 q, 3]`` (Fx, Fy, M rows of the owner) of the columns of ``q`` interfaces.

    Column order per interface: ``N, F+, F−`` at ``p1``, then at ``p2``; directions ``n̂, t̂, −t̂``;
    the moment of a unit force ``d`` at ``p`` is ``p_x d_y − p_y d_x``.
    """
    q = len(normals)
    dirs = np.stack([normals, tangents, -tangents], axis=1)  # [q, 3 kinds, 2]
    dirs = np.broadcast_to(dirs[:, None], (q, 2, 3, 2))  # [q, corner, kind, 2]
    pts = np.broadcast_to(points[:, :, None, :], (q, 2, 3, 2))
    moment = pts[..., 0] * dirs[..., 1] - pts[..., 1] * dirs[..., 0]
    return cast(FloatArray, np.stack([dirs[..., 0], dirs[..., 1], moment], axis=-1).reshape(q * 6, 3))


class StaticsModel:
    """The contact part of a structure's LP, in flat append-only arrays (immutable; cheap to branch).

    Columns are the interface variables in creation order (6 per interface); rows are, per block in
    placement order, its 3 equalities followed by the 2 friction rows of each interface it owns.
    Use :meth:`add_block` to get the model of the structure with one more block.
    """

    __slots__ = (
        "_blocks",
        "_iface",
        "_rows",
        "col_start",
        "n_blocks",
        "n_cols",
        "n_interfaces",
        "n_rows",
        "nnz",
        "row_index",
        "value",
    )

    def __init__(self) -> None:
        self.n_blocks = 0
        self.n_interfaces = 0
        self.n_cols = 0
        self.n_rows = 0
        self.nnz = 0
        self.col_start = Flat.empty(np.int32)
        self.row_index = Flat.empty(np.int32, capacity=512)
        self.value = Flat.empty(np.float64, capacity=512)
        self._rows = Flat.empty(np.float64, (2,), capacity=256)  # row lower, upper bound
        self._blocks = Flat.empty(np.float64, (4,))  # first row, mass, centroid x, y
        # n̂, t̂, p1, p2, then owner block, support element, support block (small integers, exact)
        self._iface = Flat.empty(np.float64, (_IFACE_WIDTH,))

    def _copy(self) -> StaticsModel:
        new = StaticsModel.__new__(StaticsModel)
        new._blocks, new._iface, new._rows = self._blocks, self._iface, self._rows
        new.col_start, new.n_blocks, new.n_cols, new.n_interfaces = (
            self.col_start, self.n_blocks, self.n_cols, self.n_interfaces
        )
        new.n_rows, new.nnz, new.row_index, new.value = self.n_rows, self.nnz, self.row_index, self.value
        return new

    # Views of the flat arrays (read-only; never write into them).
    @property
    def row_lower(self) -> FloatArray:
        """``[n_rows]`` lower bounds of the rows (equalities: the right-hand side; friction: −inf)."""
        return cast(FloatArray, self._rows.array[:, 0])

    @property
    def row_upper(self) -> FloatArray:
        """``[n_rows]`` upper bounds of the rows (friction rows: 0)."""
        return cast(FloatArray, self._rows.array[:, 1])

    @property
    def block_row(self) -> IntArray:
        """``[n_blocks]`` index of each block's first equality row."""
        return self._blocks.array[:, 0].astype(np.int64)

    @property
    def block_mass(self) -> FloatArray:
        """``[n_blocks]`` mass (= weight) of each block."""
        return cast(FloatArray, self._blocks.array[:, 1])

    @property
    def block_centroid(self) -> FloatArray:
        """``[n_blocks, 2]`` centroid of each block."""
        return cast(FloatArray, self._blocks.array[:, 2:4])

    @property
    def iface_block(self) -> IntArray:
        """``[n_interfaces]`` owner (newer) block of each interface."""
        return self._iface.array[:, 8].astype(np.int64)

    @property
    def iface_support(self) -> IntArray:
        """``[n_interfaces]`` element id of each interface's support."""
        return self._iface.array[:, 9].astype(np.int64)

    @property
    def iface_support_block(self) -> IntArray:
        """``[n_interfaces]`` block index of the support, -1 for a ground."""
        return self._iface.array[:, 10].astype(np.int64)

    @property
    def iface_normal(self) -> FloatArray:
        """``[n_interfaces, 2]`` normal ``n̂`` (from the support into the owner)."""
        return cast(FloatArray, self._iface.array[:, 0:2])

    @property
    def iface_tangent(self) -> FloatArray:
        """``[n_interfaces, 2]`` tangent ``t̂``."""
        return cast(FloatArray, self._iface.array[:, 2:4])

    @property
    def iface_points(self) -> FloatArray:
        """``[n_interfaces, 2, 2]`` contact points ``p1, p2``."""
        return cast(FloatArray, self._iface.array[:, 4:8].reshape(-1, 2, 2))

    def lineage(self) -> tuple[int, ...]:
        """Identities of the underlying buffers; equal lineages mean one model extends the other."""
        return (
            self.col_start.store_id, self.row_index.store_id, self.value.store_id,
            self._rows.store_id, self._blocks.store_id,
        )

    def add_block(
        self,
        mass: float,
        centroid: FloatArray,
        friction: float,
        support_sides: IntArray,
        support_elements: IntArray,
        support_blocks: IntArray,
        kernel: float,
    ) -> StaticsModel:
        """The model with one more block (this model is unchanged).

        Args:
            mass: the block's mass (weight, g = 1).
            centroid: ``[2]`` its centre of mass.
            friction: μ of its interfaces.
            support_sides: ``[q, 4]`` the support-side of each interface the block owns.
            support_elements: ``[q]`` element id of each support (grounds first, then blocks).
            support_blocks: ``[q]`` block index of each support, ``-1`` for a ground.
            kernel: safety kernel.
        """
        normals, tangents, points = contact_geometry(support_sides, kernel)
        own = column_coefficients(normals, tangents, points)
        return self.add_block_columns(
            mass, centroid, friction, own, normals, tangents, points, support_elements, support_blocks
        )

    def add_block_columns(
        self,
        mass: float,
        centroid: FloatArray,
        friction: float,
        own: FloatArray,
        normals: FloatArray,
        tangents: FloatArray,
        points: FloatArray,
        support_elements: IntArray,
        support_blocks: IntArray,
    ) -> StaticsModel:
        """:meth:`add_block` with the contact frames already computed.

        Args:
            own: ``[6 q, 3]`` coefficients of every new column in the owner's rows (Fx, Fy, M), as
                returned by :func:`column_coefficients`.
            normals, tangents: ``[q, 2]``; points: ``[q, 2, 2]`` (see :func:`contact_geometry`).
        """
        q = len(normals)
        frames = np.empty((q, 8))
        frames[:, 0:2] = normals
        frames[:, 2:4] = tangents
        frames[:, 4:8] = np.asarray(points).reshape(q, 4)
        return self._add_one(
            float(mass), float(centroid[0]), float(centroid[1]), float(friction), own, frames,
            np.asarray(support_elements, dtype=np.int64).tolist(),
            np.asarray(support_blocks, dtype=np.int64).tolist(),
        )

    def _add_one(
        self,
        mass: float,
        cx: float,
        cy: float,
        friction: float,
        own: FloatArray,
        frames: FloatArray,
        support_elements: list[int],
        support_blocks: list[int],
    ) -> StaticsModel:
        """:meth:`add_block_columns` of one block, lean (the hot path of ``Structure.place``).

        Args:
            mass, cx, cy, friction: the block's mass, centroid and μ.
            own: ``[6 q, 3]`` (or ``[q, 6, 3]``) owner-row coefficients of its columns.
            frames: ``[q, 8]`` ``n̂, t̂, p1, p2`` of each interface.
            support_elements, support_blocks: ``q`` element ids and block indices (-1: ground).
        """
        q = len(support_blocks)
        n_col = 6 * q
        r0 = self.n_rows
        nnz = self.nnz
        n_sup = len([v for v in support_blocks if v >= 0])
        new = self._copy()
        # Every column has 7 entry slots: 3 in the support's equality rows (only when the support is
        # a block), 3 in the owner's equality rows, 1 in its friction row.  When all supports are
        # blocks (or none is) every column has the same entries: written straight into the buffers.
        if n_sup == q or n_sup == 0:
            per = 7 if n_sup else 4
            o = per - 4  # first owner slot
            new.row_index, ri = self.row_index.reserve(per * n_col)
            new.value, va = self.value.reserve(per * n_col)
            new.col_start, cs = self.col_start.reserve(n_col)
            if q:
                rows = ri.reshape(n_col, per)
                vals = va.reshape(n_col, per)
                own6 = own.reshape(q, 6, 3)  # (a view: own may be a [q, 6, 3] view of a wider array)
                np.add(_owner_rows(n_col), r0, out=rows[:, o:])
                vals.reshape(q, 6, per)[:, :, o : o + 3] = own6
                vals[:, o + 3] = 1.0
                vals[::3, o + 3] = -friction
                if n_sup:
                    first = cast(FloatArray, self._blocks.array[:, 0].take(support_blocks))
                    rows.reshape(q, 6, 7)[:, :, 0:3] = first[:, None, None] + _ARANGE3
                    np.negative(own6, out=vals.reshape(q, 6, 7)[:, :, 0:3])
                np.add(_column_steps(n_col, per), nnz, out=cs)
            n_entries = per * n_col
        else:
            rows = np.empty((n_col, 7), dtype=np.int32)
            block_rows = self._blocks.array
            first_l = [int(block_rows[v, 0]) if v >= 0 else 0 for v in support_blocks]
            np.add(np.repeat(np.array(first_l, dtype=np.int32), 6)[:, None], _ARANGE3_32, out=rows[:, 0:3])
            np.add(_owner_rows(n_col), r0, out=rows[:, 3:7])
            vals = np.empty((n_col, 7), dtype=np.float64)
            own = own.reshape(n_col, 3)
            np.negative(own, out=vals[:, 0:3])
            vals[:, 3:6] = own
            vals[:, 6] = 1.0
            vals[::3, 6] = -friction
            has_sup = np.repeat(np.array(support_blocks) >= 0, 6)
            keep = np.ones((n_col, 7), dtype=bool)
            keep[:, 0:3] = has_sup[:, None]
            idx = rows[keep]
            counts = np.where(has_sup, 7, 4)
            new.col_start = self.col_start.extend(nnz + np.cumsum(counts) - counts)
            new.row_index = self.row_index.extend(idx)
            new.value = self.value.extend(vals[keep])
            n_entries = len(idx)
        n_row = EQ_ROWS_PER_BLOCK + 2 * q
        new._rows, bounds = self._rows.reserve(n_row)
        if n_row <= len(_BOUNDS):
            bounds[...] = _BOUNDS[:n_row]
        else:
            bounds[...] = _row_bounds(q)
        bounds[1] = mass
        bounds[2] = mass * cx
        new._blocks, blk = self._blocks.reserve(1)
        blk[0] = (r0, mass, cx, cy)
        b = self.n_blocks
        new._iface, ifc = self._iface.reserve(q)
        if q:
            ifc[:, 0:8] = frames
            ifc[:, 8] = b
            ifc[:, 9] = support_elements
            ifc[:, 10] = support_blocks
        new.n_blocks = b + 1
        new.n_interfaces = self.n_interfaces + q
        new.n_cols = self.n_cols + n_col
        new.n_rows = r0 + n_row
        new.nnz = nnz + n_entries
        return new

    def add_blocks_columns(
        self,
        mass: FloatArray,
        centroid: FloatArray,
        friction: FloatArray,
        n_interfaces: IntArray,
        own: FloatArray,
        normals: FloatArray,
        tangents: FloatArray,
        points: FloatArray,
        support_elements: IntArray,
        support_blocks: IntArray,
    ) -> StaticsModel:
        """The model with ``B`` more blocks, in one pass; equal, array for array, to ``B`` calls of
        :meth:`add_block_columns` (this model is unchanged).

        Args:
            mass: ``[B]`` weight of each new block (g = 1); ``centroid``: ``[B, 2]``; ``friction``:
                ``[B]`` μ of each block's interfaces.
            n_interfaces: ``[B]`` number ``q_b`` of interfaces each new block owns (``Q = Σ q_b``);
                the interface arrays below list block 0's interfaces first, then block 1's, ...
            own: ``[6 Q, 3]`` coefficients of every new column in its owner's rows (Fx, Fy, M).
            normals, tangents: ``[Q, 2]``; points: ``[Q, 2, 2]`` (see :func:`contact_geometry`).
            support_elements: ``[Q]`` element id of each support.
            support_blocks: ``[Q]`` block index of each support (``-1``: a ground); a support may
                be one of the new blocks placed before the owner.
        """
        q = np.asarray(n_interfaces, dtype=np.int64)
        n_new = len(q)
        n_if = len(normals)
        n_col = 6 * n_if
        b0 = self.n_blocks
        rows_per = EQ_ROWS_PER_BLOCK + 2 * q
        first = self.n_rows + np.cumsum(rows_per) - rows_per  # [B] first row of each new block
        owner = np.repeat(np.arange(n_new), q)  # [Q] local index of each interface's owner
        local = np.arange(n_if) - np.repeat(np.cumsum(q) - q, q)  # [Q] rank among the owner's
        # Every column has 7 entry slots: 3 in the support's equality rows (only when the support is
        # a block), 3 in the owner's equality rows, 1 in its friction row.
        sup_block = np.asarray(support_blocks, dtype=np.int64)
        has_sup = np.repeat(sup_block >= 0, 6)
        if b0:
            all_first = np.concatenate([self._blocks.array[:, 0].astype(np.int64), first])
        else:
            all_first = first
        sup_first = np.where(sup_block >= 0, all_first[sup_block], 0)
        own_first = first[owner]
        rows = np.empty((n_col, 7), dtype=np.int32)
        vals = np.empty((n_col, 7), dtype=np.float64)
        rows[:, 0:3] = np.repeat(sup_first, 6)[:, None] + _ARANGE3
        vals[:, 0:3] = -own
        rows[:, 3:6] = np.repeat(own_first, 6)[:, None] + _ARANGE3
        vals[:, 3:6] = own
        fric_row = (own_first + EQ_ROWS_PER_BLOCK + 2 * local)[:, None] + _CORNER_OF_COLUMN
        rows[:, 6] = fric_row.reshape(-1)
        fric = np.ones((n_if, 6))
        fric[:, ::3] = -np.asarray(friction, dtype=np.float64)[owner][:, None]
        vals[:, 6] = fric.reshape(-1)
        keep = np.ones((n_col, 7), dtype=bool)
        keep[:, 0:3] = has_sup[:, None]
        counts = np.where(has_sup, 7, 4)
        starts = self.nnz + np.cumsum(counts) - counts
        idx = rows[keep]
        val = vals[keep]
        new = self._copy()
        mass = np.asarray(mass, dtype=np.float64)
        centroid = np.asarray(centroid, dtype=np.float64).reshape(n_new, 2)
        bounds = np.empty((int(rows_per.sum()), 2))
        bounds[:, 0] = -_INF
        bounds[:, 1] = 0.0
        eq = first - self.n_rows  # local first row of each block: its equalities Σ Fx, Σ Fy, Σ M
        bounds[eq] = 0.0
        bounds[eq + 1] = mass[:, None]
        bounds[eq + 2] = (mass * centroid[:, 0])[:, None]
        block_f = np.empty((n_new, 4))
        block_f[:, 0] = first
        block_f[:, 1] = mass
        block_f[:, 2:4] = centroid
        iface = np.empty((n_if, _IFACE_WIDTH))
        iface[:, 0:2] = normals
        iface[:, 2:4] = tangents
        iface[:, 4:8] = np.asarray(points).reshape(n_if, 4)
        iface[:, 8] = owner + b0
        iface[:, 9] = support_elements
        iface[:, 10] = sup_block
        parts = (
            ("_rows", bounds), ("col_start", starts.astype(np.int32)), ("row_index", idx), ("value", val),
            ("_blocks", block_f), ("_iface", iface),
        )
        for name, arr in parts:
            if b0:
                setattr(new, name, getattr(self, name).extend(arr))
            else:  # a model without blocks may be shared (a cached grounds-only structure): new buffers
                setattr(new, name, _new_flat(arr))
        new.n_blocks = b0 + n_new
        new.n_interfaces = self.n_interfaces + n_if
        new.n_cols = self.n_cols + n_col
        new.n_rows = self.n_rows + len(bounds)
        new.nnz = self.nnz + len(idx)
        return new

    def soft_lp(self, holds: tuple[int, ...], physics: Physics) -> tuple[Any, ...]:
        """The arguments of HiGHS ``passModel`` for the soft LP of thesis §2.2.8 with ``holds``.

        Columns: the LP's own (robots first, then the contact variables; cost 1), a glue copy of each
        (the same column negated, without its friction-row entries; cost ``GLUE_COST``), and six
        "unsupported" columns per block at its centroid (``Fx±, Fy±, M±``; cost ``UNSUPPORTED_COST``)
        so that the soft LP stays feasible when a block touches nothing that could be glued.
        """
        start, index, value = self.full_matrix(holds)
        n = len(start)
        nnz = len(index)
        n_free = ROBOT_COLS * self.n_blocks
        counts = np.diff(np.append(start, nnz))
        owner = np.repeat(np.arange(n), counts)
        rows_lo = self.row_lower
        is_eq = np.isfinite(rows_lo)[index]
        g_index = index[is_eq]
        g_value = -value[is_eq]
        g_owner = owner[is_eq]
        g_counts = np.bincount(g_owner, minlength=n)
        g_start = nnz + np.concatenate([[0], np.cumsum(g_counts)[:-1]])
        # the blocks' "unsupported" columns: a robot's 10 entries at every block's centroid, block
        # after block (so already in column order)
        blocks = cast(FloatArray, self._blocks.array)
        first, cx, cy = blocks[:, 0:1], blocks[:, 2:3], blocks[:, 3:4]
        one = np.ones_like(cx)
        f_index = (first.astype(np.int64) + _ROBOT_ROW_OFFSET).reshape(-1)
        f_value = np.hstack([one, -cy, -one, cy, one, cx, -one, -cx, one, -one]).reshape(-1)
        f_start = (nnz + len(g_index)) + (
            _ROBOT_ENTRIES * np.arange(self.n_blocks)[:, None] + _ROBOT_COLUMN_START
        ).reshape(-1)
        all_start = np.concatenate([start, g_start, f_start]).astype(np.int32)
        all_index = np.concatenate([index, g_index, f_index]).astype(np.int32)
        all_value = np.concatenate([value, g_value, f_value])
        total = 2 * n + n_free
        cost = np.concatenate([np.ones(n), np.full(n, GLUE_COST), np.full(n_free, UNSUPPORTED_COST)])
        ub = np.concatenate([robot_bounds(holds, physics), np.full(self.n_cols, _INF)])
        upper = np.full(total, _INF)
        upper[:n] = ub
        return (
            total, self.n_rows, len(all_index), 1, 1, 0.0, cost, np.zeros(total), upper,
            np.ascontiguousarray(rows_lo), np.ascontiguousarray(self.row_upper),
            all_start, all_index, all_value, np.zeros(total, dtype=np.int32),
        )

    def robot_entries(self, block: int) -> tuple[Int32Array, FloatArray, Int32Array]:
        """Matrix entries of a robot holding ``block``: rows ``[10]``, values ``[10]``, and the
        local column (0..5) of each entry, for ``Fx+, Fx−, Fy+, Fy−, M+, M−`` at its centroid."""
        rows, vals = self._robot_rows_values(block)
        return rows, vals, _ROBOT_ENTRY_COLUMN.copy()

    def _robot_rows_values(self, block: int) -> tuple[Int32Array, FloatArray]:
        r, _, cx, cy = self._blocks.array[block].tolist()
        return _ROBOT_ROW_OFFSET_32 + int(r), np.array([1.0, -cy, -1.0, cy, 1.0, cx, -1.0, -cx, 1.0, -1.0])

    def full_matrix(self, holds: tuple[int, ...]) -> tuple[Int32Array, Int32Array, FloatArray]:
        """CSC arrays ``(start [n_cols_total], index, value)`` of the whole LP: robots first."""
        idx: list[Int32Array] = []
        val: list[FloatArray] = []
        starts: list[int] = []
        nnz = 0
        for block in holds:
            if block < 0:  # a robot holding nothing: six empty columns
                starts.extend((nnz,) * ROBOT_COLS)
                continue
            rows, vals = self._robot_rows_values(block)
            idx.append(rows)
            val.append(vals)
            starts.extend([nnz + c for c in _ROBOT_COLUMN_START_LIST])
            nnz += _ROBOT_ENTRIES
        col = self.col_start.array
        k = len(starts)
        start = np.empty(k + len(col), dtype=np.int32)
        start[:k] = starts
        np.add(col, nnz, out=start[k:], casting="unsafe")
        index = np.concatenate([*idx, self.row_index.array]).astype(np.int32, copy=False)
        value = cast(FloatArray, np.concatenate([*val, self.value.array]))
        return start, index, value


def robot_bounds(holds: tuple[int, ...], physics: Physics) -> FloatArray:
    """Upper bounds ``[6 N]`` of the robot columns (0 for a robot that holds nothing); read-only."""
    fx, fy = physics.robot_max_force
    return _robot_bounds(tuple(b >= 0 for b in holds), float(fx), float(fy), float(physics.robot_max_torque))


@functools.lru_cache(maxsize=256)
def _robot_bounds(holding: tuple[bool, ...], fx: float, fy: float, torque: float) -> FloatArray:
    per = np.array([fx, fx, fy, fy, torque, torque])
    ub = np.zeros((len(holding), ROBOT_COLS))
    for n, held in enumerate(holding):
        if held:
            ub[n] = per
    out = ub.reshape(-1)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ContactForces:
    """Forces at every contact point of a solved structure (``c = 2 × interfaces`` points).

    Attributes:
        block: ``[c]`` owner block (the newer one) of the interface of each point.
        support: ``[c]`` element id of the support (grounds first, then blocks).
        interface: ``[c]`` interface index.
        point: ``[c, 2]`` application point.
        normal: ``[c]`` normal force ``N ≥ 0`` (compression).
        friction: ``[c]`` signed friction ``F+ − F−`` along the tangent.
        direction_normal, direction_tangent: ``[c, 2]`` unit vectors ``n̂`` and ``t̂``.
        force: ``[c, 2]`` force exerted by the support on the owner, ``N n̂ + (F+ − F−) t̂``.
    """

    block: IntArray
    support: IntArray
    interface: IntArray
    point: FloatArray
    normal: FloatArray
    friction: FloatArray
    direction_normal: FloatArray
    direction_tangent: FloatArray
    force: FloatArray


@dataclass(frozen=True)
class FailurePoint:
    """A failure point named by the soft LP.

    Attributes:
        block: block index where the failure acts (the interface's owner, or the held block).
        point: ``(x, y)`` where it acts (contact point, or the held block's centroid).
        kind: ``"tension"`` (needs glue: the contact would have to pull), ``"friction"`` (more
            tangential force than ``μ N``), ``"robot_force"`` (more than the robot's force limit),
            ``"robot_torque"`` (a torque the robot cannot apply), or ``"unsupported"`` (the block
            touches nothing that glue could hold it by).
        amount: size of the missing force (or torque).
        support: element id of the support for contact failures, ``-1`` otherwise.
        robot: robot index for robot failures, ``-1`` otherwise.
    """

    block: int
    point: tuple[float, float]
    kind: str
    amount: float
    support: int = -1
    robot: int = -1


@dataclass(frozen=True)
class StaticsResult:
    """The verdict of a stability check, with the forces when the LP was solved.

    Attributes:
        status: :class:`Status`; ``STABLE`` exactly when the LP is feasible.
        message: solver status text (explains an ``ERROR``).
        holds: block held by each robot (``-1``: none) in this check.
        robot_values: ``[N, 6]`` robot variables ``Fx+, Fx−, Fy+, Fy−, M+, M−`` (None unless solved
            with forces requested and stable).
        contact_values: ``[6 × interfaces]`` contact variables (same condition).
        objective: LP objective (sum of all variables) when stable.
    """

    status: Status
    message: str
    holds: tuple[int, ...]
    model: StaticsModel = field(repr=False)
    robot_values: FloatArray | None = field(default=None, repr=False)
    contact_values: FloatArray | None = field(default=None, repr=False)
    objective: float | None = None

    @property
    def stable(self) -> bool:
        """True exactly when the LP was feasible."""
        return self.status is Status.STABLE

    def _need(self) -> tuple[FloatArray, FloatArray]:
        if self.robot_values is None or self.contact_values is None:
            raise ValueError("no forces in this result: it is not stable or forces were not requested")
        return self.robot_values, self.contact_values

    def robot_force(self, robot: int) -> tuple[float, float]:
        """``(Fx, Fy)`` the robot applies to the block it holds."""
        rv, _ = self._need()
        v = rv[robot]
        return float(v[0] - v[1]), float(v[2] - v[3])

    def robot_torque(self, robot: int) -> float:
        """Torque ``M`` the robot applies (counter-clockwise positive)."""
        rv, _ = self._need()
        return float(rv[robot, 4] - rv[robot, 5])

    def contact_forces(self) -> ContactForces:
        """Every contact point's normal and friction force (see :class:`ContactForces`)."""
        _, cv = self._need()
        m = self.model
        v = cv.reshape(-1, 2, 3)  # [interfaces, corner, (N, F+, F−)]
        normal = v[..., 0].reshape(-1)
        friction = (v[..., 1] - v[..., 2]).reshape(-1)
        n_hat = np.repeat(m.iface_normal, 2, axis=0)
        t_hat = np.repeat(m.iface_tangent, 2, axis=0)
        return ContactForces(
            block=np.repeat(m.iface_block, 2).astype(np.int64),
            support=np.repeat(m.iface_support, 2).astype(np.int64),
            interface=np.repeat(np.arange(m.n_interfaces), 2),
            point=cast(FloatArray, m.iface_points.reshape(-1, 2).copy()),
            normal=normal,
            friction=friction,
            direction_normal=n_hat,
            direction_tangent=t_hat,
            force=normal[:, None] * n_hat + friction[:, None] * t_hat,
        )


_HighsCore: Any
try:  # the raw binding: no banner on stdout, no callback machinery
    from highspy._core import _Highs as _HighsCore
except ImportError:  # pragma: no cover - other highspy layouts
    _HighsCore = highspy.Highs


def _new_highs() -> Any:
    h = _HighsCore()
    h.setOptionValue("output_flag", False)
    # Presolve discards the previous basis (no warm start) and costs more than it saves on these
    # small LPs: measured 1.0 ms instead of 3.0 ms for a warm 30-block check (docs/performance.md).
    h.setOptionValue("presolve", "off")
    return h


_MODEL_STATUS = highspy.HighsModelStatus

_FALLBACK_OPTIONS: tuple[dict[str, object], ...] = (
    {"presolve": "on"},
    {"presolve": "on", "solver": "ipm"},
)
"""Solver options tried, each on a fresh HiGHS instance, when a solve ends in an error status."""


def _read_only(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    a.setflags(write=False)
    return a


_ONE_COLUMNS = _read_only(np.ones(4096))
_ZERO_COLUMNS = _read_only(np.zeros(4096))
_INF_COLUMNS = _read_only(np.full(4096, _INF))
_CONTINUOUS = _read_only(np.zeros(4096, dtype=np.int32))


def _constant(buffer: npt.NDArray[Any], n: int) -> npt.NDArray[Any]:
    """The first ``n`` entries of a read-only constant column array (costs, bounds, integrality), a
    fresh array of the same constant when ``n`` is larger (HiGHS copies what it is passed)."""
    return buffer[:n] if n <= len(buffer) else np.full(n, buffer[0], dtype=buffer.dtype)


WARM_MIN_BLOCKS = 9
"""Smallest model (in blocks) that :class:`StaticsSolver` loads incrementally.  Below it a load from
scratch and a cold solve are faster than adding the new rows and columns, changing the robots'
coefficients and solving warm (on this project's machine: 0.18 against 0.22 ms at 2–4 blocks, even
at 8–10, 0.44 against 0.37 ms at 15 and 2.5 against 1.5 ms at 39 blocks)."""


class LPBudgetExhausted(RuntimeError):
    """Raised by a :class:`StaticsSolver` asked for an LP solve when its :class:`SolveLimit` is spent
    (a search with a budget of LP solves rather than seconds ends there)."""


@dataclass
class SolveLimit:
    """A budget of LP solves, shared by every :class:`StaticsSolver` that holds it (e.g. the solvers of
    the searches of one portfolio): each solve takes one; a solve asked for when none is left raises
    :class:`LPBudgetExhausted` instead.  A search cut by solves rather than seconds does the same work
    on any machine, however fast or loaded.

    Attributes:
        remaining: solves left (``>= 0``).
    """

    remaining: int

    def __post_init__(self) -> None:
        if self.remaining < 0:
            raise ValueError(f"an LP-solve budget must be >= 0, got {self.remaining}")


class StaticsSolver:
    """Solves structure LPs with HiGHS, warm-starting from the previous solve when it can.

    One solver keeps one HiGHS instance; it is not thread-safe (use one per thread).  The solver holds
    no state that matters for correctness: any model can be solved at any time; a model of at least
    ``warm_min_blocks`` blocks that extends the previously solved one (same lineage, more blocks) only
    costs the added rows and columns.
    """

    def __init__(self, warm: bool = True, warm_min_blocks: int = WARM_MIN_BLOCKS,
                 limit: SolveLimit | None = None) -> None:
        self.limit = limit
        """The budget of LP solves this solver draws on (``None``: unlimited; :class:`SolveLimit`)."""
        self.warm = warm
        """Warm-start from the last solved model when the new one extends it (False: every model is
        loaded from scratch, so the forces of a degenerate LP do not depend on what was solved before)."""
        self.warm_min_blocks = warm_min_blocks
        """Models with fewer blocks are always loaded from scratch (see :data:`WARM_MIN_BLOCKS`)."""
        self._h = _new_highs()
        self._model: StaticsModel | None = None
        self._lineage: tuple[int, ...] = ()
        self._holds: tuple[int, ...] = ()
        self._bounds: FloatArray | None = None
        self.cold_loads = 0
        """Number of full model loads (diagnostics)."""
        self.solves = 0
        """Number of LP solves (diagnostics)."""
        self.retries = 0
        """Warm solves that ended in an error status and were repeated from scratch."""

    def _load_cold(self, model: StaticsModel, holds: tuple[int, ...], ub: FloatArray) -> None:
        start, index, value = model.full_matrix(holds)
        n_cols = len(start)
        upper = np.concatenate([ub, _constant(_INF_COLUMNS, model.n_cols)])
        st = self._h.passModel(
            n_cols, model.n_rows, len(index), 1, 1, 0.0,
            _constant(_ONE_COLUMNS, n_cols), _constant(_ZERO_COLUMNS, n_cols), upper,
            np.ascontiguousarray(model.row_lower), np.ascontiguousarray(model.row_upper),
            start, index, value, _constant(_CONTINUOUS, n_cols),
        )
        if st == highspy.HighsStatus.kError:
            raise RuntimeError("HiGHS rejected the structure LP (internal error)")
        self.cold_loads += 1

    def _extend(self, old: StaticsModel, model: StaticsModel) -> None:
        h = self._h
        n_new_rows = model.n_rows - old.n_rows
        if n_new_rows:
            h.addRows(
                n_new_rows,
                np.ascontiguousarray(model.row_lower[old.n_rows :]),
                np.ascontiguousarray(model.row_upper[old.n_rows :]),
                0, np.empty(0, dtype=np.int32), np.empty(0, dtype=np.int32), np.empty(0),
            )
        n_new_cols = model.n_cols - old.n_cols
        if n_new_cols:
            base = old.nnz
            start = model.col_start.array[old.n_cols :] - base
            h.addCols(
                n_new_cols, np.ones(n_new_cols), np.zeros(n_new_cols), np.full(n_new_cols, _INF),
                model.nnz - base, start.astype(np.int32),
                np.ascontiguousarray(model.row_index.array[base:]),
                np.ascontiguousarray(model.value.array[base:]),
            )

    def _set_robot(self, model: StaticsModel, robot: int, old_block: int, new_block: int) -> None:
        h = self._h
        base = robot * ROBOT_COLS
        if old_block >= 0:
            rows, _, cols = model.robot_entries(old_block)
            for r, c in zip(rows.tolist(), cols.tolist()):
                h.changeCoeff(r, base + c, 0.0)
        if new_block >= 0:
            rows, vals, cols = model.robot_entries(new_block)
            for r, v, c in zip(rows.tolist(), vals.tolist(), cols.tolist()):
                h.changeCoeff(r, base + c, v)

    def solve(
        self, model: StaticsModel, holds: tuple[int, ...], physics: Physics, forces: bool = False
    ) -> StaticsResult:
        """Check the stability of ``model`` with robot ``n`` holding block ``holds[n]`` (-1: none).

        Args:
            forces: also return every variable's value (needed for forces, costs a copy).
        """
        if model.n_rows == 0:
            n = len(holds)
            return StaticsResult(
                Status.STABLE, "no blocks", holds, model,
                np.zeros((n, ROBOT_COLS)) if forces else None,
                np.zeros(0) if forces else None, 0.0,
            )
        warm = self.load(model, holds, physics)
        result = self._run(model, holds, forces)
        if result.status is Status.ERROR and warm:
            # A warm start can leave HiGHS in a state it does not recover from ("Unknown"); the
            # same LP from scratch is the honest second opinion before reporting an error.
            self.retries += 1
            self.load(model, holds, physics)
            result = self._run(model, holds, forces)
        if result.status is Status.ERROR:
            # Numerically hard LPs (e.g. friction 1e-5) can defeat the dual simplex without
            # presolve; HiGHS's presolve and its interior-point solver are the fallbacks.
            main = self._h
            try:
                for options in _FALLBACK_OPTIONS:
                    self.retries += 1
                    self._h = _new_highs()
                    for key, value in options.items():
                        self._h.setOptionValue(key, value)
                    self._load_cold(model, holds, robot_bounds(holds, physics))
                    result = self._run(model, holds, forces)
                    if result.status is not Status.ERROR:
                        break
            finally:
                self._h = main
                self._model = None
                self._lineage = ()
        return result

    def load(self, model: StaticsModel, holds: tuple[int, ...], physics: Physics) -> bool:
        """Bring the HiGHS instance to the LP of ``model`` with ``holds`` without solving it:
        incrementally when ``model`` extends the last loaded model, else from scratch.

        Returns:
            True when the load was incremental (the next solve is warm-started).
        """
        ub = robot_bounds(holds, physics)
        old = self._model
        same_robots = old is not None and len(self._holds) == len(holds)
        if (
            self.warm
            and same_robots
            and old is not None
            and model.n_blocks >= self.warm_min_blocks
            and old.n_blocks <= model.n_blocks
            and self._lineage == model.lineage()
        ):
            self._extend(old, model)
            for n, (was, now) in enumerate(zip(self._holds, holds)):
                if was != now:
                    self._set_robot(model, n, was, now)
            assert self._bounds is not None
            if not np.array_equal(self._bounds, ub):
                cols = np.arange(len(ub), dtype=np.int32)
                self._h.changeColsBounds(len(ub), cols, np.zeros(len(ub)), ub)
            warm = True
        else:
            self._load_cold(model, holds, ub)
            warm = False
        self._model = model
        self._lineage = model.lineage()
        self._holds = holds
        self._bounds = ub
        return warm

    def run_loaded(self) -> None:
        """Solve the loaded LP (the bare HiGHS call; benchmarks time it)."""
        self._h.run()

    def _run(self, model: StaticsModel, holds: tuple[int, ...], forces: bool) -> StaticsResult:
        h = self._h
        limit = self.limit
        if limit is not None:
            if limit.remaining <= 0:
                raise LPBudgetExhausted("the budget of LP solves is spent")
            limit.remaining -= 1
        h.run()
        self.solves += 1
        status = h.getModelStatus()
        if status == _MODEL_STATUS.kOptimal:
            if not forces:
                return StaticsResult(Status.STABLE, "optimal", holds, model)
            x = np.asarray(h.getSolution().col_value)
            nr = len(holds) * ROBOT_COLS
            return StaticsResult(
                Status.STABLE, "optimal", holds, model,
                x[:nr].reshape(len(holds), ROBOT_COLS), x[nr:], float(x.sum()),
            )
        if status in (_MODEL_STATUS.kInfeasible, _MODEL_STATUS.kUnboundedOrInfeasible):
            # The objective is a sum of non-negative variables, so the LP cannot be unbounded:
            # "unbounded or infeasible" from presolve means infeasible.
            return StaticsResult(Status.UNSTABLE, h.modelStatusToString(status), holds, model)
        # Anything else (time/iteration limit, numerical trouble): an explicit error, and the next
        # solve starts cold.
        self._model = None
        self._lineage = ()
        return StaticsResult(Status.ERROR, h.modelStatusToString(status), holds, model)

    def failure_points(
        self, model: StaticsModel, holds: tuple[int, ...], physics: Physics
    ) -> list[FailurePoint]:
        """Failure points of the soft LP (thesis §2.2.8); empty for a stable structure.

        Raises:
            RuntimeError: if HiGHS does not solve the soft LP (it is always feasible).
        """
        if model.n_rows == 0:
            return []
        n = len(holds) * ROBOT_COLS + model.n_cols
        h = getattr(self, "_soft_highs", None)
        if h is None:  # one HiGHS instance for the soft LPs (passModel starts each from scratch)
            h = self._soft_highs = _new_highs()
        args = model.soft_lp(holds, physics)
        h.passModel(*args)
        h.run()
        if h.getModelStatus() != _MODEL_STATUS.kOptimal:  # the same LP on a fresh instance
            h = self._soft_highs = _new_highs()
            h.passModel(*args)
            h.run()
        if h.getModelStatus() != _MODEL_STATUS.kOptimal:
            raise RuntimeError(
                f"the soft LP was not solved ({h.modelStatusToString(h.getModelStatus())})"
            )
        sol = np.asarray(h.getSolution().col_value)
        y = sol[n : 2 * n]
        free = sol[2 * n :].reshape(model.n_blocks, ROBOT_COLS)
        out: list[FailurePoint] = []
        nr = len(holds) * ROBOT_COLS
        for c in np.flatnonzero(y > GLUE_THRESHOLD).tolist():
            amount = float(y[c])
            if c < nr:
                robot, local = divmod(c, ROBOT_COLS)
                block = holds[robot]
                cx, cy = (float(v) for v in model.block_centroid[block])
                kind = "robot_torque" if local >= 4 else "robot_force"
                out.append(FailurePoint(block, (cx, cy), kind, amount, robot=robot))
            else:
                j = c - nr
                iface, rest = divmod(j, COLS_PER_INTERFACE)
                corner, kind_i = divmod(rest, 3)
                px, py = (float(v) for v in model.iface_points[iface, corner])
                kind = "tension" if kind_i == ColumnKind.NORMAL else "friction"
                out.append(
                    FailurePoint(
                        int(model.iface_block[iface]), (px, py), kind, amount,
                        support=int(model.iface_support[iface]),
                    )
                )
        for b in np.flatnonzero(free.max(axis=1) > GLUE_THRESHOLD).tolist():
            f = free[b]
            amount = float(np.hypot(f[0] - f[1], f[2] - f[3]) + abs(f[4] - f[5]))
            cx, cy = (float(v) for v in model.block_centroid[b])
            out.append(FailurePoint(int(b), (cx, cy), "unsupported", amount))
        return out
