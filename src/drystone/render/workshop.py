r"""From the lattice to the workshop: real-unit block outlines, kerf offsets, nesting on sheets, and the
step-by-step data of an assembly sheet (thesis appendix A.1: laser-cut wooden blocks, rebuilt by hand).

Everything here is geometry and arithmetic (numpy only); :mod:`drystone.render.workshop_files` draws
and writes it (SVG and PDF through matplotlib without pyplot, DXF through ezdxf).

Units and conventions
---------------------
* Lengths are **millimetres** (floats); :func:`parse_length` reads ``"40mm"``, ``"4cm"``, ``"0.04m"``,
  ``"1.5in"`` (a unit is required: a bare number is an error).  Masses are **kilograms**
  (:func:`parse_mass` reads ``"50g"``, ``"0.05kg"``).  Forces are **newtons**.
* A shape's cartesian geometry is the lattice's (:mod:`drystone.sim.lattice`, side length 1),
  multiplied by the real side length ``side`` (mm): lattice point ``P(x, y) = (x + y/2, y·√3/2)·side``.
* An outline is a tuple of closed loops ``[v, 2]`` (mm), each traversed with the material on its
  **left**: the outer loop counter-clockwise, holes (a ring of triangles) clockwise.  Collinear unit
  sides are merged, so a hexagon has 6 vertices and a link 4.
* **Kerf.**  A laser (or saw) removes a strip ``kerf`` wide centred on its path.  The cut path is the
  nominal outline offset **outwards by kerf/2** (away from the material, so a hole's path moves into
  the hole), with mitred corners: the cut piece then has the nominal size, every side exactly
  ``n × side`` long.  ``kerf = 0`` cuts on the nominal outline.
* **Pieces.**  A flat block may be turned over and rotated, so shapes that are congruent under
  rotations by 60° and reflections are the same piece (:func:`same_piece`): ``linkr``, ``linkl`` and
  ``linkh`` are one parallelogram turned, ``triangle_up`` and ``triangle_down`` one triangle.

Nesting (:func:`nest`) places each requested piece, rotated by a multiple of 15° to its smallest
bounding box that fits, in shelves (rows, tallest first) on as many sheets as needed.  Bounding boxes
of the cut paths are kept ``spacing`` apart and ``margin`` inside the sheet, so cut paths never
overlap and never leave the sheet.  It is not a no-fit-polygon nester: pieces do not interlock.

Assembly (:func:`assembly_plan`): a replayed episode (:func:`drystone.game.replay`) becomes one
:class:`AssemblyStep` per placement, in real units measured from the origin ``O`` (see
:func:`origin_of`), with the hands' holds, when each may let go, and the forces they apply converted
to newtons.  The simulator's unit of force is the weight of one triangle of density 1 (g = 1; a block
of ``n`` triangles weighs ``density · n`` units, docs/physics.md), so with a real block of mass ``m``
made of ``n`` triangles one unit is ``m · g / (density · n)`` newtons (:func:`newtons_per_unit`).
Robots apply their force at the held block's centroid and, by default, no torque (they hold without
twisting).

Example (a hexagon of side 40 mm cut with a 0.2 mm kerf: the cut path is 0.1 mm outside)::

    >>> from drystone.sim import catalogue
    >>> o = outline(catalogue("hexagon"), side=40.0, kerf=0.2)
    >>> [len(loop) for loop in o.nominal], round(o.area_mm2(), 1)
    ([6], 4156.9)
    >>> round(float(np.ptp(o.cut[0][:, 1])) - float(np.ptp(o.nominal[0][:, 1])), 3)
    0.2
    >>> parse_length("4cm"), parse_mass("50g")
    (40.0, 0.05)
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from drystone.game.replay import Frame, Outcome, Replay
from drystone.sim import lattice
from drystone.sim.episode import ActionKind
from drystone.sim.physics import StaticsSolver
from drystone.sim.shapes import Shape, ShapeError
from drystone.sim.structure import Structure, default_solver
from drystone.sim.types import FloatArray, IntArray

G = 9.80665
"""Standard gravity (m/s²): newtons per kilogram of weight."""

LENGTH_UNITS: dict[str, float] = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
"""Millimetres per length unit accepted by :func:`parse_length`."""

MASS_UNITS: dict[str, float] = {"mg": 1e-6, "g": 1e-3, "kg": 1.0}
"""Kilograms per mass unit accepted by :func:`parse_mass`."""

ROTATION_STEP = 15.0
"""Nesting tries every rotation by a multiple of this many degrees in [0°, 180°)."""

MAX_KERF_FRACTION = 0.2
"""The kerf must be smaller than this fraction of the side length (larger offsets distort corners)."""

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*([A-Za-z]*)\s*$")
_SHEET = re.compile(rf"^\s*({_NUMBER})\s*([A-Za-z]*)\s*[xX×]\s*({_NUMBER})\s*([A-Za-z]*)\s*$")


# ---------------------------------------------------------------------------------------- units


def _quantity(text: str, units: dict[str, float], what: str, example: str) -> float:
    m = _QUANTITY.match(text)
    names = ", ".join(units)
    if m is None:
        raise ValueError(f"{what} {text!r}: write a number and a unit ({names}), e.g. {example}")
    value, unit = float(m.group(1)), m.group(2).lower()
    if not unit:
        raise ValueError(f"{what} {text!r}: give a unit ({names}), e.g. {example}")
    if unit not in units:
        raise ValueError(f"{what} {text!r}: unknown unit {m.group(2)!r}; use {names}, e.g. {example}")
    if not math.isfinite(value):
        raise ValueError(f"{what} {text!r}: not a finite number")
    return value * units[unit]


def parse_length(text: str, what: str = "length", *, allow_zero: bool = False) -> float:
    """Millimetres in ``text``: a number and a unit of :data:`LENGTH_UNITS` (``"40mm"``, ``"1.5 in"``).

    Raises:
        ValueError: no unit, an unknown unit, not a number, negative, or zero (unless ``allow_zero``);
            the one-line message starts with ``what``.
    """
    mm = _quantity(text, LENGTH_UNITS, what, "40mm")
    if mm < 0 or (mm == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{what} {text!r}: must be {bound}")
    return mm


def parse_mass(text: str, what: str = "mass") -> float:
    """Kilograms in ``text``: a positive number and a unit of :data:`MASS_UNITS` (``"50g"``).

    Raises:
        ValueError: no unit, an unknown unit, not a number, or not positive.
    """
    kg = _quantity(text, MASS_UNITS, what, "50g")
    if kg <= 0:
        raise ValueError(f"{what} {text!r}: must be > 0")
    return kg


def parse_sheet(text: str, what: str = "sheet") -> tuple[float, float]:
    """``(width, height)`` in mm of ``"600x400mm"`` (one unit for both) or ``"60cm x 40cm"``.

    Raises:
        ValueError: not two lengths separated by ``x``, a missing or unknown unit, or not positive.
    """
    m = _SHEET.match(text)
    if m is None:
        raise ValueError(f"{what} {text!r}: write WIDTHxHEIGHT with a unit, e.g. 600x400mm")
    w, w_unit, h, h_unit = m.groups()
    if not h_unit:
        raise ValueError(f"{what} {text!r}: give a unit ({', '.join(LENGTH_UNITS)}), e.g. 600x400mm")
    return parse_length(w + (w_unit or h_unit), what), parse_length(h + h_unit, what)


def fmt_mm(v: float) -> str:
    """``v`` mm as short text: ``"40"``, ``"0.075"``, ``"612.5"`` (at most 3 decimals)."""
    text = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


# ---------------------------------------------------------------------------------------- outlines


def _lattice_loops(shape: Shape) -> list[list[tuple[int, int]]]:
    """Closed loops of integer lattice points along the shape's outer sides, material on the left,
    collinear sides merged (the first point is not repeated at the end)."""
    ends = lattice.side_lattice_endpoints(shape.sides)  # [m, 2, 2]
    normals = lattice.SIDE_NORMALS[shape.side_orientation]  # [m, 2]
    xy = lattice.lattice_to_xy(ends.reshape(-1, 2)).reshape(-1, 2, 2)
    d = xy[:, 1] - xy[:, 0]
    right = np.stack([d[:, 1], -d[:, 0]], axis=1)  # the outward normal lies to the right of travel
    flip = (right * normals).sum(axis=1) < 0
    nxt: dict[tuple[int, int], tuple[int, int]] = {}
    for (a, b), f in zip(ends.tolist(), flip.tolist()):
        start, end = ((b[0], b[1]), (a[0], a[1])) if f else ((a[0], a[1]), (b[0], b[1]))
        if start in nxt:
            raise ShapeError(
                f"shape {shape.name!r}: its triangles meet at a single corner at lattice point "
                f"{start}; a cut piece must not pinch there (split it into two blocks)"
            )
        nxt[start] = end
    loops: list[list[tuple[int, int]]] = []
    left = dict(nxt)
    while left:
        start = min(left)
        loop = [start]
        p = left.pop(start)
        while p != start:
            loop.append(p)
            p = left.pop(p)
        # merge collinear unit sides: keep only the corners
        n = len(loop)
        corners = []
        for i in range(n):
            a, b, c = loop[i - 1], loop[i], loop[(i + 1) % n]
            if (b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1]):
                corners.append(b)
        loops.append(corners)
    return loops


def _signed_area(loop: FloatArray) -> float:
    x, y = loop[:, 0], loop[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def offset_loop(loop: FloatArray, distance: float) -> FloatArray:
    """``loop`` ``[v, 2]`` (material on the left) offset by ``distance`` to its right (outwards from
    the material; negative: inwards), with mitred corners: each side moves parallel to itself.

    Every vertex moves by ``distance · (n₁ + n₂) / (1 + n₁·n₂)`` where ``n₁, n₂`` are the outward unit
    normals of its two sides (they are never opposite: consecutive sides are not collinear).
    """
    p = np.asarray(loop, dtype=np.float64)
    d_in = p - np.roll(p, 1, axis=0)  # side arriving at each vertex
    d_out = np.roll(p, -1, axis=0) - p
    d_in /= np.linalg.norm(d_in, axis=1, keepdims=True)
    d_out /= np.linalg.norm(d_out, axis=1, keepdims=True)
    n_in = np.stack([d_in[:, 1], -d_in[:, 0]], axis=1)
    n_out = np.stack([d_out[:, 1], -d_out[:, 0]], axis=1)
    denom = 1.0 + (n_in * n_out).sum(axis=1, keepdims=True)
    out: FloatArray = p + distance * (n_in + n_out) / denom
    return out


@dataclass(frozen=True)
class Outline:
    """A block's outline at real size.

    Attributes:
        name: the shape's name (a catalogue name or a custom one).
        shape: the lattice shape.
        side: side length (mm).
        kerf: kerf (mm); the cut path is ``kerf/2`` outside the nominal outline.
        nominal: the piece's outline: loops ``[v, 2]`` (mm, anchor lattice point at the origin,
            material on the left; the outer loop first).
        cut: the laser's path: ``nominal`` offset outwards by ``kerf/2`` (same loops, same vertices).
    """

    name: str
    shape: Shape = field(repr=False)
    side: float
    kerf: float
    nominal: tuple[FloatArray, ...] = field(repr=False)
    cut: tuple[FloatArray, ...] = field(repr=False)

    def area_mm2(self) -> float:
        """Area of the nominal piece (mm²): ``n_cells · √3/4 · side²``."""
        return sum(_signed_area(loop) for loop in self.nominal)

    def cell_centroids(self) -> FloatArray:
        """``[n_cells, 2]`` centroids (mm) of the shape's triangles, in the outline's frame."""
        out: FloatArray = lattice.cell_centroids(self.shape.cells) * self.side
        return out


def outline(shape: Shape, side: float, kerf: float = 0.0, name: str | None = None) -> Outline:
    """The real-size :class:`Outline` of ``shape`` with side length ``side`` mm and kerf ``kerf`` mm.

    Raises:
        ValueError: ``side <= 0``, ``kerf < 0`` or ``kerf >= MAX_KERF_FRACTION · side``.
        ShapeError: the shape is not edge-connected or its triangles pinch at a corner.
    """
    if not (math.isfinite(side) and side > 0):
        raise ValueError(f"the side length must be > 0 mm, got {side}")
    if not (math.isfinite(kerf) and 0 <= kerf < MAX_KERF_FRACTION * side):
        raise ValueError(
            f"the kerf must be >= 0 and below {MAX_KERF_FRACTION:g} x the side "
            f"({fmt_mm(MAX_KERF_FRACTION * side)} mm), got {fmt_mm(kerf)} mm"
        )
    if not shape.connected:
        raise ShapeError(f"shape {shape.name!r} is not edge-connected: it is not one piece")
    loops = [lattice.lattice_to_xy(np.array(loop, dtype=np.float64)) * side for loop in _lattice_loops(shape)]
    loops.sort(key=lambda lp: -_signed_area(lp))  # the outer loop (largest positive area) first
    nominal = tuple(loops)
    cut = tuple(offset_loop(lp, kerf / 2.0) if kerf > 0 else lp.copy() for lp in nominal)
    for a in (*nominal, *cut):
        a.setflags(write=False)
    return Outline(name or shape.name, shape, float(side), float(kerf), nominal, cut)


def _rotation(deg: float) -> FloatArray:
    t = math.radians(deg)
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s], [s, c]])


def same_piece(a: Shape, b: Shape) -> bool:
    """Whether ``a`` and ``b`` are the same flat piece: congruent under a rotation by a multiple of
    60° and possibly a reflection (a piece can be turned over), up to translation."""
    return piece_key(a) == piece_key(b)


def piece_key(shape: Shape) -> tuple[tuple[float, float], ...]:
    """A key equal for congruent shapes (:func:`same_piece`): the smallest, over the 12 rotations and
    reflections of the lattice, of the sorted translation-normalised cell centroids (rounded)."""
    c = lattice.cell_centroids(shape.cells)
    best: tuple[tuple[float, float], ...] | None = None
    for mirror in (False, True):
        pts = c * np.array([-1.0, 1.0]) if mirror else c
        for k in range(6):
            q = pts @ _rotation(60.0 * k).T
            q = q - q.min(axis=0)
            key = tuple(sorted((round(float(x), 6) + 0.0, round(float(y), 6) + 0.0) for x, y in q))
            if best is None or key < best:
                best = key
    assert best is not None
    return best


def piece_groups(shapes: Sequence[Shape]) -> list[list[str]]:
    """Names of ``shapes`` grouped by :func:`same_piece`, in first-seen order (e.g.
    ``[["hexagon"], ["linkr", "linkl", "linkh"]]``)."""
    groups: dict[tuple[tuple[float, float], ...], list[str]] = {}
    for s in shapes:
        names = groups.setdefault(piece_key(s), [])
        if s.name not in names:
            names.append(s.name)
    return list(groups.values())


# ---------------------------------------------------------------------------------------- nesting


@dataclass(frozen=True)
class Piece:
    """One piece placed on a sheet.

    Attributes:
        name: the shape's name; ``number`` its copy number (1-based, per shape); ``label`` both
            (``"hexagon 3"``), engraved at ``label_at``.
        sheet: index of its sheet (0-based).
        rotation: degrees counter-clockwise the outline was turned.
        cut: the cut path's loops ``[v, 2]`` (mm, sheet frame: origin at the sheet's lower-left corner).
        nominal: the piece's nominal outline, same frame.
        label_at: ``(x, y)`` mm, a point well inside the piece (the centroid of one of its triangles).
        label_width: the widest a label may be there (mm): 0.6 side, about one triangle's chord.
    """

    name: str
    number: int
    sheet: int
    rotation: float
    cut: tuple[FloatArray, ...] = field(repr=False)
    nominal: tuple[FloatArray, ...] = field(repr=False)
    label_at: tuple[float, float]
    label_width: float

    @property
    def label(self) -> str:
        """``"hexagon 3"``."""
        return f"{self.name} {self.number}"

    def box(self) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)`` mm: the bounding box of the cut path."""
        pts = np.concatenate(self.cut)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


@dataclass(frozen=True)
class Nesting:
    """Pieces nested on sheets.

    Attributes:
        sheet: ``(width, height)`` of one sheet (mm).
        margin: least distance (mm) from a cut path to the sheet's edge.
        spacing: least distance (mm) between the bounding boxes of two cut paths.
        pieces: every piece, in the order they were placed.
        n_sheets: number of sheets used.
        outlines: the outline of each requested shape, by name.
    """

    sheet: tuple[float, float]
    margin: float
    spacing: float
    pieces: tuple[Piece, ...]
    n_sheets: int
    outlines: dict[str, Outline] = field(repr=False)

    def counts(self) -> dict[str, int]:
        """Pieces per shape name, in request order."""
        return dict(Counter(p.name for p in self.pieces))

    def on_sheet(self, sheet: int) -> tuple[Piece, ...]:
        """The pieces of sheet ``sheet`` (0-based)."""
        return tuple(p for p in self.pieces if p.sheet == sheet)


def _turned(o: Outline, deg: float) -> tuple[tuple[FloatArray, ...], tuple[FloatArray, ...], FloatArray]:
    rot = _rotation(deg).T
    return (
        tuple(lp @ rot for lp in o.cut),
        tuple(lp @ rot for lp in o.nominal),
        o.cell_centroids() @ rot,
    )


def _bbox(loops: tuple[FloatArray, ...]) -> tuple[FloatArray, FloatArray]:
    pts = np.concatenate(loops)
    return pts.min(axis=0), pts.max(axis=0)


def _inside(loops: Sequence[FloatArray], p: FloatArray) -> bool:
    """Even-odd test: is ``p`` inside the region bounded by ``loops``?"""
    inside = False
    for lp in loops:
        a, b = lp, np.roll(lp, -1, axis=0)
        crosses = (a[:, 1] > p[1]) != (b[:, 1] > p[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x = a[:, 0] + (p[1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        inside ^= bool(np.count_nonzero(crosses & (x > p[0])) % 2)
    return inside


def _clearance(loops: Sequence[FloatArray], p: FloatArray) -> float:
    """Distance from ``p`` to the nearest side of ``loops``."""
    best = math.inf
    for lp in loops:
        a, b = lp, np.roll(lp, -1, axis=0)
        ab = b - a
        t = np.clip(((p - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + t[:, None] * ab - p).T).min()))
    return best


def _label_point(nominal: tuple[FloatArray, ...], cents: FloatArray, side: float) -> FloatArray:
    """A point well inside the piece for its label: the centre of area when it lies at least a
    quarter side inside (a hexagon's centre), else the triangle centroid nearest to it."""
    middle: FloatArray = cents.mean(axis=0)  # every triangle has the same area
    if _inside(nominal, middle) and _clearance(nominal, middle) >= 0.25 * side:
        return middle
    nearest: FloatArray = cents[int(np.argmin(((cents - middle) ** 2).sum(axis=1)))]
    return nearest


def best_rotation(o: Outline, room: tuple[float, float]) -> float | None:
    """Rotation (degrees, a multiple of :data:`ROTATION_STEP` in [0, 180)) whose cut bounding box fits
    in ``room = (width, height)`` mm with the least area (ties: the least height); ``None`` when no
    rotation fits."""
    best: tuple[float, float, float] | None = None
    for k in range(round(180.0 / ROTATION_STEP)):
        deg = k * ROTATION_STEP
        lo, hi = _bbox(_turned(o, deg)[0])
        w, h = hi - lo
        if w > room[0] + 1e-9 or h > room[1] + 1e-9:
            continue
        cand = (round(float(w * h), 6), round(float(h), 6), deg)
        if best is None or cand < best:
            best = cand
    return None if best is None else best[2]


def nest(
    requests: Sequence[tuple[Outline, int]],
    sheet: tuple[float, float],
    margin: float = 5.0,
    spacing: float = 2.0,
) -> Nesting:
    """Nest ``count`` copies of each outline on sheets of ``sheet = (width, height)`` mm.

    Each outline is turned to :func:`best_rotation`; pieces go in shelves (rows filled left to
    right, the tallest pieces first), a new sheet when a row does not fit.  Cut bounding boxes stay
    ``spacing`` mm apart and ``margin`` mm inside the sheet, so cut paths never overlap.

    Raises:
        ValueError: a count below 1, a negative margin or spacing, no request, or a sheet too small
            for one piece (the message names the piece and the room it needs).
    """
    w_sheet, h_sheet = sheet
    if not requests:
        raise ValueError("nothing to nest: give at least one shape")
    if not (math.isfinite(margin) and margin >= 0 and math.isfinite(spacing) and spacing >= 0):
        raise ValueError(f"margin and spacing must be >= 0 mm, got {margin} and {spacing}")
    room = (w_sheet - 2 * margin, h_sheet - 2 * margin)
    items: list[tuple[float, float, int, Outline, float, int]] = []  # (-h, w, order, outline, deg, number)
    for order, (o, count) in enumerate(requests):
        if count < 1:
            raise ValueError(f"{o.name}: the count must be >= 1, got {count}")
        deg = best_rotation(o, room) if room[0] > 0 and room[1] > 0 else None
        if deg is None:
            lo, hi = _bbox(o.cut)
            w, h = sorted(float(v) for v in hi - lo)
            raise ValueError(
                f"a {fmt_mm(w_sheet)}x{fmt_mm(h_sheet)} mm sheet with {fmt_mm(margin)} mm margins cannot hold "
                f"one {o.name} of side {fmt_mm(o.side)} mm (it needs about {fmt_mm(w + 2 * margin)}x"
                f"{fmt_mm(h + 2 * margin)} mm); use a larger --sheet or a smaller --side"
            )
        lo, hi = _bbox(_turned(o, deg)[0])
        w, h = (float(v) for v in hi - lo)
        for number in range(1, count + 1):
            items.append((-h, w, order, o, deg, number))
    items.sort(key=lambda it: (round(it[0], 9), it[2], it[5]))
    pieces: list[Piece] = []
    sheet_i, x, row_y, row_h = 0, margin, margin, 0.0
    for neg_h, w, _, o, deg, number in items:
        h = -neg_h
        if x > margin and x + w > w_sheet - margin + 1e-9:  # next row
            x, row_y, row_h = margin, row_y + row_h + spacing, 0.0
        if row_y + h > h_sheet - margin + 1e-9:  # next sheet
            sheet_i, x, row_y, row_h = sheet_i + 1, margin, margin, 0.0
        cut, nominal, cents = _turned(o, deg)
        lo, _ = _bbox(cut)
        shift = np.array([x, row_y]) - lo
        cut = tuple(lp + shift for lp in cut)
        nominal = tuple(lp + shift for lp in nominal)
        cents = cents + shift
        at = _label_point(nominal, cents, o.side)
        for a in (*cut, *nominal):
            a.setflags(write=False)
        pieces.append(
            Piece(o.name, number, sheet_i, deg, cut, nominal, (float(at[0]), float(at[1])), 0.6 * o.side)
        )
        x += w + spacing
        row_h = max(row_h, h)
    outlines = {o.name: o for o, _ in requests}
    return Nesting((float(w_sheet), float(h_sheet)), float(margin), float(spacing), tuple(pieces), sheet_i + 1, outlines)


# ---------------------------------------------------------------------------------------- the key


@dataclass(frozen=True)
class SideMark:
    """One outer side of a shape, as marked on the key.

    Attributes:
        orientation: ``o = 3 r + s`` (0 faces down, 1 up-right, 2 up-left, 3 up, 4 down-left,
            5 down-right: :data:`drystone.sim.lattice.SIDE_NORMALS`).
        side_id: the side's id among the shape's sides of that orientation (as placements name it).
        middle: ``(x, y)`` mm, the side's midpoint, in the outline's frame.
        normal: ``(nx, ny)``, its outward unit normal.
    """

    orientation: int
    side_id: int
    middle: tuple[float, float]
    normal: tuple[float, float]

    @property
    def text(self) -> str:
        """``"o3:1"``: orientation 3, side id 1."""
        return f"{self.orientation}:{self.side_id}"


ORIENTATION_WORDS = ("down", "up-right", "up-left", "up", "down-left", "down-right")
"""Which way a side of each orientation ``o`` faces (its outward normal)."""


def side_marks(shape: Shape, side: float) -> tuple[SideMark, ...]:
    """Every outer side of ``shape`` (unit sides, in the shape's enumeration order) as a
    :class:`SideMark` at real size (``side`` mm)."""
    ends = lattice.side_endpoints(shape.sides) * side  # [m, 2, 2]
    mids = ends.mean(axis=1)
    out = []
    for i in range(len(shape.sides)):
        o = int(shape.side_orientation[i])
        n = lattice.SIDE_NORMALS[o]
        out.append(SideMark(o, int(shape.side_id[i]), (float(mids[i, 0]), float(mids[i, 1])), (float(n[0]), float(n[1]))))
    return tuple(out)


# ---------------------------------------------------------------------------------------- assembly


def newtons_per_unit(cell_mass: float, density: float = 1.0) -> float:
    """Newtons per simulator force unit when one triangle of the real blocks weighs ``cell_mass`` kg
    and the simulator's density is ``density`` (a block of n triangles weighs ``density · n`` units):
    ``cell_mass · g / density``."""
    if not (cell_mass > 0 and density > 0):
        raise ValueError(f"cell mass and density must be > 0, got {cell_mass} and {density}")
    return cell_mass * G / density


def origin_of(structure: Structure) -> tuple[float, float]:
    """The origin ``O`` (side lengths, cartesian) of an assembly sheet: the top corner of ground 0 on
    the side of ground 1 (with a gap layout: the edge of the gap); with one ground, its top-left
    corner; with none, the lattice origin.  ``x`` points right, ``y`` up."""
    if structure.n_grounds == 0:
        return 0.0, 0.0
    v0 = lattice.cell_vertices(structure.grounds[0].cells).reshape(-1, 2)
    top = v0[np.isclose(v0[:, 1], v0[:, 1].max())]
    toward_right = False
    if structure.n_grounds > 1:
        c1 = lattice.cell_vertices(structure.grounds[1].cells).reshape(-1, 2)[:, 0].mean()
        toward_right = bool(c1 > v0[:, 0].mean())
    x = top[:, 0].max() if toward_right else top[:, 0].min()
    return float(x), float(top[0, 1])


@dataclass(frozen=True)
class HandForce:
    """The force one hand applies at one step, at the centroid of the block it holds.

    Attributes:
        hand: robot index.
        block: the held block (0-based placement order; shown 1-based as ``B1``, ``B2``, ...).
        units: ``(Fx, Fy)`` in simulator units (weights of one triangle at density 1); ``Fy > 0`` holds
            the block up, ``Fx > 0`` pushes it to the right.
        torque_units: torque (units × side lengths, counter-clockwise positive; 0 unless the robots
            may twist).
        newtons: ``(Fx, Fy)`` in N, when a mass was given; ``None`` otherwise.
        torque_nm: torque in N·m, when a mass was given.
        block_weights: ``(Fx, Fy)`` as multiples of the held block's own weight.
    """

    hand: int
    block: int
    units: tuple[float, float]
    torque_units: float
    newtons: tuple[float, float] | None
    torque_nm: float | None
    block_weights: tuple[float, float]


@dataclass(frozen=True)
class Hold:
    """A hand holding a block after a step.

    Attributes:
        hand: robot index; block: held block (0-based).
        until: the panel (1-based) whose instructions say to let go of it: the hand lets go *before*
            that panel's placement (for its next placement, or a ``release`` step); at the panel
            that completes the structure, every hand lets go right *after* it; a number beyond the
            last panel: a ``release`` step after the last placement; ``None``: still held when an
            incomplete episode ends.
        may_let_go: the structure of this step stands without this hand (it could let go already).
    """

    hand: int
    block: int
    until: int | None
    may_let_go: bool


@dataclass(frozen=True)
class AssemblyStep:
    """One placement of an assembly sheet (a panel).

    Attributes:
        panel: panel number (1-based; one per placement).
        step: the episode's step number (1-based; ``stay`` and ``release`` steps have no panel).
        hand: the robot placing the block.
        block: the block's index (0-based placement order; ``B{block + 1}`` on the sheet).
        shape: the shape's name.
        cells: ``[n, 3]`` the block's lattice cells.
        outline: ``[v, 2]`` mm, the block's nominal outline relative to the origin ``O``.
        corner: ``(x, y)`` mm from ``O`` of the block's reference corner: its lowest vertex (the
            leftmost of the lowest).
        centre: ``(x, y)`` mm from ``O`` of the block's centroid (where a hand holds it).
        held: whether the placing hand keeps holding the block.
        released_before: ``(hand, block)`` pairs let go of since the previous panel (before this
            placement), including ``release`` steps.
        holds: the hands holding a block after this placement (before a final let-go).
        forces: the forces of the holding hands in this state (the simulator's least-total-force
            equilibrium, one of many); empty when it does not stand.
        stands: the structure stands with these holds.
        success: after this placement every hand lets go and the structure stands on its own.
    """

    panel: int
    step: int
    hand: int
    block: int
    shape: str
    cells: IntArray = field(repr=False)
    outline: FloatArray = field(repr=False)
    corner: tuple[float, float]
    centre: tuple[float, float]
    held: bool
    released_before: tuple[tuple[int, int], ...]
    holds: tuple[Hold, ...]
    forces: tuple[HandForce, ...]
    stands: bool
    success: bool


@dataclass(frozen=True)
class AssemblyPlan:
    """Everything an assembly sheet shows, in real units.

    Attributes:
        title: the episode's title.
        side: side length (mm).
        cell_mass: mass of one triangle (kg), or ``None`` (forces in block weights only).
        newtons_per_unit: N per simulator force unit (``None`` without a mass).
        origin: ``O`` in lattice cartesian coordinates (side lengths), :func:`origin_of`.
        grounds: each ground's outline loops ``[v, 2]`` (mm from ``O``).
        ground_cells: each ground's cells.
        steps: one :class:`AssemblyStep` per placement.
        bill: blocks per shape name, in first-use order.
        outcome: the replay's outcome (``"success"``, ``"incomplete"``).
        final_releases: ``(hand, block)`` pairs let go of by ``release`` steps after the last
            placement.
        friction: the friction coefficient the plan was computed with (the blocks' μ must be at least
            this); kernel: the safety kernel.
        robots: number of hands.
        density: the simulator's density.
    """

    title: str
    side: float
    cell_mass: float | None
    newtons_per_unit: float | None
    origin: tuple[float, float]
    grounds: tuple[tuple[FloatArray, ...], ...] = field(repr=False)
    ground_cells: tuple[FloatArray, ...] = field(repr=False)
    steps: tuple[AssemblyStep, ...]
    bill: dict[str, int]
    outcome: str
    final_releases: tuple[tuple[int, int], ...]
    friction: float
    kernel: float
    robots: int
    density: float

    def extent(self) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)`` mm from ``O`` of every block and of the grounds within two side
        lengths of a block."""
        pts = [s.outline for s in self.steps]
        if not pts:
            pts = [lp for g in self.grounds for lp in g]
        blocks = np.concatenate(pts)
        lo, hi = blocks.min(axis=0), blocks.max(axis=0)
        near = []
        for g in self.grounds:
            for lp in g:
                keep = lp[(lp[:, 0] > lo[0] - 2 * self.side) & (lp[:, 0] < hi[0] + 2 * self.side)]
                if len(keep):
                    near.append(keep)
        allp = np.concatenate([blocks, *near])
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _ground_loops(cells: FloatArray, side: float, origin: FloatArray) -> tuple[FloatArray, ...]:
    # grounds need not be edge-connected (the wide ground is a saw-tooth): one triangle per cell
    v = lattice.cell_vertices(np.asarray(cells, dtype=np.int64))
    return tuple((tri - origin) * side for tri in v)


def _block_mm(cells: IntArray, shape: Shape, side: float, origin: FloatArray) -> FloatArray:
    offset = lattice.as_cells(cells)[0, :2] - shape.cells[0, :2]
    loops = _lattice_loops(shape)
    pts = lattice.lattice_to_xy(np.array(loops[0], dtype=np.float64) + offset)
    out: FloatArray = (pts - origin) * side
    return out


def _corner(outline_mm: FloatArray) -> tuple[float, float]:
    low = outline_mm[np.isclose(outline_mm[:, 1], outline_mm[:, 1].min(), atol=1e-9)]
    c = low[int(np.argmin(low[:, 0]))]
    return float(c[0]), float(c[1])


@dataclass(frozen=True)
class _Panel:
    frame: Frame
    holds: tuple[int, ...]
    released: tuple[tuple[int, int], ...]
    success: bool


def assembly_plan(
    rep: Replay,
    side: float,
    *,
    block_mass: float | None = None,
    cell_mass: float | None = None,
    solver: StaticsSolver | None = None,
) -> AssemblyPlan:
    """The assembly sheet's data of a replayed episode (``rep = drystone.game.replay(episode)``).

    Args:
        rep: the replay; it must not have failed.
        side: the real side length (mm).
        block_mass: mass (kg) of one block; every block of the episode must then have the same number
            of triangles (hexagons and links have 6).  Exclusive with ``cell_mass``.
        cell_mass: mass (kg) of one triangle (a block of n triangles weighs n times as much).
        solver: the LP solver for the let-go checks and the final holds (default: the shared one).

    Returns:
        The :class:`AssemblyPlan`: forces in newtons when a mass was given.

    Raises:
        ValueError: a failed replay, both masses given, a non-positive mass or side, or ``block_mass``
            with blocks of different sizes.
    """
    if rep.outcome.value == "failure":
        raise ValueError(f"the episode fails ({rep.message}); an assembly sheet needs one that does not")
    if not (math.isfinite(side) and side > 0):
        raise ValueError(f"the side length must be > 0 mm, got {side}")
    if block_mass is not None and cell_mass is not None:
        raise ValueError("give a block mass or a cell mass, not both")
    solver = solver or default_solver()
    first = rep.frames[0].structure
    physics = first.physics
    placements = [f for f in rep.frames[1:] if f.action is not None and f.action.kind is ActionKind.PLACE]
    sizes = sorted({f.action.placement.shape.n_cells for f in placements if f.action and f.action.placement})
    if block_mass is not None:
        if not block_mass > 0:
            raise ValueError(f"the block mass must be > 0 kg, got {block_mass}")
        if len(sizes) > 1:
            raise ValueError(
                f"the episode's blocks have {', '.join(map(str, sizes))} triangles: give the mass of one "
                "triangle (--cell-mass) instead of one block's"
            )
        cell_mass = block_mass / (sizes[0] if sizes else 1)
    if cell_mass is not None and not cell_mass > 0:
        raise ValueError(f"the cell mass must be > 0 kg, got {cell_mass}")
    npu = newtons_per_unit(cell_mass, physics.density) if cell_mass is not None else None
    o = np.array(origin_of(first))
    grounds = tuple(_ground_loops(np.asarray(g.cells, dtype=np.float64), side, o) for g in first.grounds)
    ground_cells = tuple(np.asarray(g.cells, dtype=np.float64) for g in first.grounds)

    # walk the frames: holds before/after each step, let-go times
    panels: list[_Panel] = []
    pending_release: list[tuple[int, int]] = []
    holds: list[int] = [-1] * len(first.holds)
    until: dict[tuple[int, int], int | None] = {}
    for f in rep.frames[1:]:
        a = f.action
        assert a is not None
        if a.kind is ActionKind.STAY:
            continue
        r = a.robot
        if holds[r] >= 0:
            pending_release.append((r, holds[r]))
            until[(r, holds[r])] = len(panels) + 1  # listed before the next panel
            holds[r] = -1
        if a.kind is ActionKind.RELEASE:
            continue
        block = f.structure.n_blocks - 1
        if a.hold:
            holds[r] = block
        panels.append(_Panel(f, tuple(holds), tuple(pending_release), f.outcome is Outcome.SUCCESS))
        pending_release = []
        if f.outcome is Outcome.SUCCESS:
            for h, b in enumerate(holds):
                if b >= 0:
                    until[(h, b)] = len(panels)
            holds = [-1] * len(holds)

    steps: list[AssemblyStep] = []
    for i, p in enumerate(panels, start=1):
        f, hs = p.frame, p.holds
        assert f.action is not None and f.action.placement is not None
        held_state = f.structure.with_holds(hs) if f.structure.holds != hs else f.structure
        res = f.result if held_state is f.structure else held_state.stability(solver, forces=True)
        if res.status.value == "error":
            raise RuntimeError(f"the LP solver failed: {res.message}")
        block = f.structure.n_blocks - 1
        pl = f.action.placement
        mm = _block_mm(pl.cells, pl.shape, side, o)
        centre = (lattice.cell_centroids(pl.cells).mean(axis=0) - o) * side
        hold_list: list[Hold] = []
        forces: list[HandForce] = []
        for h, b in enumerate(hs):
            if b < 0:
                continue
            may = res.stable and held_state.release(h).is_stable(solver)
            hold_list.append(Hold(h, b, until.get((h, b)), may))
            if res.stable:
                fx, fy = res.robot_force(h)
                m = res.robot_torque(h)
                w = physics.density * held_state.block(b).shape.n_cells
                forces.append(
                    HandForce(
                        h, b, (fx, fy), m,
                        (fx * npu, fy * npu) if npu is not None else None,
                        m * npu * side / 1000.0 if npu is not None else None,
                        (fx / w, fy / w),
                    )
                )
        steps.append(
            AssemblyStep(
                panel=i, step=f.index, hand=f.action.robot, block=block, shape=pl.shape.name,
                cells=np.asarray(pl.cells, dtype=np.int64), outline=mm, corner=_corner(mm),
                centre=(float(centre[0]), float(centre[1])), held=f.action.hold,
                released_before=p.released, holds=tuple(hold_list), forces=tuple(forces),
                stands=res.stable, success=p.success,
            )
        )
    bill = dict(Counter(s.shape for s in steps))
    return AssemblyPlan(
        title=str(rep.spec.meta.get("title", "")) or "episode",
        side=float(side),
        cell_mass=cell_mass,
        newtons_per_unit=npu,
        origin=(float(o[0]), float(o[1])),
        grounds=grounds,
        ground_cells=ground_cells,
        steps=tuple(steps),
        bill=bill,
        outcome=rep.outcome.value,
        final_releases=tuple(pending_release),
        friction=physics.friction,
        kernel=physics.kernel,
        robots=physics.robots,
        density=physics.density,
    )


def hand_name(hand: int) -> str:
    """``"hand A"`` for robot 0, ``"hand B"`` for robot 1, ... (``"hand 27"`` beyond Z)."""
    return f"hand {chr(ord('A') + hand)}" if hand < 26 else f"hand {hand + 1}"


__all__ = [
    "LENGTH_UNITS",
    "MASS_UNITS",
    "ORIENTATION_WORDS",
    "AssemblyPlan",
    "AssemblyStep",
    "G",
    "HandForce",
    "Hold",
    "Nesting",
    "Outline",
    "Piece",
    "SideMark",
    "assembly_plan",
    "best_rotation",
    "fmt_mm",
    "hand_name",
    "nest",
    "newtons_per_unit",
    "offset_loop",
    "origin_of",
    "outline",
    "parse_length",
    "parse_mass",
    "parse_sheet",
    "piece_groups",
    "piece_key",
    "same_piece",
    "side_marks",
]
