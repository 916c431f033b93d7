"""Grid encoders of the thesis (facts §7.1–7.2), in lattice index space.

Arrays are ``float32 [C, W+1, H+1]`` indexed ``[channel, x, y]``; up and down cells of the same
``(x, y)`` are separate channels (``r = 0`` first).  The extra column ``x = W`` and row ``y = H`` are the
thesis code's guard (always "empty").

Order-dependent (OD), 6 channels: ``occupancy / max_blocks`` (−1 empty, 0 ground, ``b + 1`` for block
``b``), ``holder / n_robots`` (−1 not held), ``region / n_regions`` (−1 none), each for r = 0, 1.

Order-independent (OI), 14 channels: the six outer-side flags ``(r, s) = (0,0), (0,1), (0,2), (1,0),
(1,1), (1,2)`` (1 where the cell owns an outer side of its block or ground; interior sides of a block
are absent, interface sides appear on both cells), "is last block" ×2 (the ground cells while no block
exists), "is ground" ×2, holder ×2, region ×2 (as OD).

With ``obstacles=True`` both encoders append two channels (r = 0, 1) that are 1 on obstacle cells.

A call costs a few array operations whatever the number of blocks: every shape's outer sides are
indexed once (an element's are its shape's moved by its offset), and the per-cell channels are one
lookup of a small per-element value table (one entry per element, plus obstacle and empty) at the
occupancy grid.

Both are registered in :data:`drystone.encoders.registry.ENCODERS` as ``"od"`` and ``"oi"``;
:func:`grid_encoder` builds any registered encoder by name.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from drystone.encoders.registry import GridEncoderLike, build_encoder, register_encoder
from drystone.sim.shapes import Shape
from drystone.sim.structure import Element, Structure


class EncoderInput(Protocol):
    """What the encoders read from a state (``drystone.game.state.BuildState`` is one)."""

    @property
    def structure(self) -> Structure: ...


BuildState = EncoderInput


_OBSTACLE = -2  # occupancy of an obstacle cell


def _gather(out: np.ndarray, table: np.ndarray, s: Structure) -> np.ndarray:
    """Write the float32 value table ``table`` ``[m, n_elements + 2]`` (one column per element, then
    the obstacle and empty columns, which occupancy -2 and -1 index from the end) looked up at every
    cell into ``out`` ``[2m, W+1, H+1]``, channel ``2c + r`` holding row ``c`` for cells with
    orientation ``r`` (the guard column and row read empty).  Returns the ``[2, W+1, H+1]`` occupancy
    view it read (indexed ``[r, x, y]``)."""
    assert out.flags.c_contiguous  # (so that the reshape below is a view written in place)
    occ = s.occupancy_view(1).transpose(2, 0, 1)
    np.take(table, occ, axis=1, out=out.reshape(len(table), *occ.shape), mode="wrap")
    return occ


def _holder_region(s: Structure) -> tuple[np.ndarray, np.ndarray]:
    """``[n_elements]`` holding robot (-1: none) and region (-1: none) of every element."""
    g = s.n_grounds
    holder = np.full(len(s.elements), -1, dtype=np.int64)
    for n, b in enumerate(s.holds):
        if b >= 0:
            holder[g + b] = n
    return holder, s.region


_SHAPE_FLATS: weakref.WeakKeyDictionary[Shape, tuple[tuple[int, int], np.ndarray]] = weakref.WeakKeyDictionary()
"""Per shape: the grid it was indexed for and its outer sides' flat indices at offset (0, 0)."""


def _element_sides(e: Element, grid: tuple[int, int]) -> np.ndarray:
    """Element ``e``'s outer sides' flat indices for a ``grid``: its shape's at offset (0, 0) (kept
    while the shape lives), moved by the offset (a translation by ``(dx, dy)`` adds ``dx (H+1) + dy``)."""
    w, h = grid
    hit = _SHAPE_FLATS.get(e.shape)
    if hit is None or hit[0] != grid:
        sides = e.shape.sides
        flat = (3 * sides[:, 2] + sides[:, 3]) * ((w + 1) * (h + 1)) + sides[:, 0] * (h + 1) + sides[:, 1]
        hit = (grid, flat.astype(np.int64))
        _SHAPE_FLATS[e.shape] = hit
    dx, dy = e.offset
    moved: np.ndarray = hit[1] + (dx * (h + 1) + dy)
    return moved


_LAST_SIDES: tuple[tuple[Element, ...], tuple[int, int], np.ndarray] | None = None
"""The elements, grid and result of the last :func:`_sides_index` (one tuple, replaced whole: a
structure with one more element than the last one encoded, its child in an episode, costs one lookup)."""


def _sides_index(s: Structure) -> np.ndarray:
    """Flat indices, into a ``[C, W+1, H+1]`` array, of the outer-side channels ``3r + s`` at every
    element's outer sides (read-only): each element's are its shape's moved by its offset, and a
    structure that extends the last one encoded by one element extends that one's indices."""
    global _LAST_SIDES
    grid = (s.width, s.height)
    elements = s.elements
    last = _LAST_SIDES
    if last is not None and last[1] == grid:
        if last[0] is elements:
            return last[2]
        n = len(last[0])
        if len(elements) == n + 1 and elements[:n] == last[0]:
            flat = np.concatenate([last[2], _element_sides(elements[n], grid)])
            flat.setflags(write=False)
            _LAST_SIDES = (elements, grid, flat)
            return flat
    parts = [_element_sides(e, grid) for e in elements]
    flat = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    flat.setflags(write=False)
    _LAST_SIDES = (elements, grid, flat)
    return flat


@dataclass(frozen=True)
class OrderDependentGrid:
    """OD encoder (facts §7.1): block id, robot id, region id per cell."""

    max_blocks: int = 30
    n_robots: int = 2
    n_regions: int = 2
    obstacles: bool = False

    def channels(self) -> int:
        """Number of channels."""
        return 6 + (2 if self.obstacles else 0)

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        """Output shape ``(C, W+1, H+1)``."""
        return (self.channels(), width + 1, height + 1)

    def __call__(self, state: BuildState) -> np.ndarray:
        """Encode ``state``."""
        s = state.structure
        g = s.n_grounds
        holder, region = _holder_region(s)
        n = len(s.elements)
        scale = np.array([max(sc, 1) for sc in (self.max_blocks, self.n_robots, self.n_regions)], dtype=np.float64)
        # value table [3, n + 2], rows (block id, holder, region) scaled, -1 on obstacle and empty
        table = np.empty((3, n + 2), dtype=np.float32)
        table[0, :g] = 0.0
        table[0, g:n] = np.arange(1, s.n_blocks + 1) / scale[0]
        table[1, :n] = holder / scale[1]
        table[2, :n] = region / scale[2]
        table[:, n:] = (-1.0 / scale)[:, None]
        out = np.empty(self.shape(s.width, s.height), dtype=np.float32)
        occ = _gather(out[:6], table, s)
        if self.obstacles:
            out[6:8] = occ == _OBSTACLE
        return out


@dataclass(frozen=True)
class OrderIndependentGrid:
    """OI encoder (facts §7.2): outer sides, last block, ground, robot, region per cell."""

    n_robots: int = 2
    n_regions: int = 2
    obstacles: bool = False

    def channels(self) -> int:
        """Number of channels."""
        return 14 + (2 if self.obstacles else 0)

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        """Output shape ``(C, W+1, H+1)``."""
        return (self.channels(), width + 1, height + 1)

    def __call__(self, state: BuildState) -> np.ndarray:
        """Encode ``state``."""
        s = state.structure
        g = s.n_grounds
        n = len(s.elements)
        out = np.zeros(self.shape(s.width, s.height), dtype=np.float32)
        out.reshape(-1)[_sides_index(s)] = 1.0
        # value table [4, n + 2], rows (is last, is ground, holder, region), one column per element and
        # then the obstacle and empty columns (occupancy -2 and -1 index them from the end)
        table = np.empty((4, n + 2), dtype=np.float32)
        table[0:2] = 0.0
        if s.n_blocks:
            table[0, n - 1] = 1.0
        else:
            table[0, :g] = 1.0  # the ground cells while no block exists
        table[1, :g] = 1.0
        table[2] = -1.0 / max(self.n_robots, 1)  # (the holders written into the row directly)
        for r, b in enumerate(s.holds):
            if b >= 0:
                table[2, g + b] = r / max(self.n_robots, 1)
        table[3, :n] = s.region / float(max(self.n_regions, 1))
        table[3, n:] = -1.0 / max(self.n_regions, 1)
        occ = _gather(out[6:14], table, s)
        if self.obstacles:
            out[14:16] = occ == _OBSTACLE
        return out


def _far_side(state: BuildState) -> int:
    """``-1`` when the grounds other than the start ground lie left of it (smaller ``x``), else ``+1``."""
    task = state.task  # type: ignore[attr-defined]
    s = state.structure
    start = task.start_ground
    xs = [float(g.cells[:, 0].mean()) for i, g in enumerate(s.grounds) if i != start]
    here = float(s.grounds[start].cells[:, 0].mean())
    return -1 if xs and float(np.mean(xs)) < here else 1


@dataclass(frozen=True)
class TipCentredGrid:
    """A grid encoder's output re-centred horizontally on the last block ("oi-tip", "od-tip").

    The base encoding ``[C, W+1, H+1]`` is written into a window ``[C+1, 2W+1, H+1]`` at column offset
    ``W − x_tip``, where ``x_tip`` is the smallest ``x`` of the last placed block's cells (of the start
    ground before any block: ``state.last_element``), so the last block always sits in column ``W`` of
    the window; channel ``C`` is 1 on the grid's own cells (0 outside the grid and on the guard
    column/row).  A horizontal shift by whole cells is a translation of the lattice, so the window of a
    translated state is the same array up to that channel: a network sees the world from the block it
    builds on, which is what a last-block policy's actions are relative to.  Vertical positions stay
    absolute (the grounds are at ``y = 0``, gravity points down).

    With ``half_width = k`` the window keeps only the ``2k + 1`` columns ``W − k .. W + k`` (the cells
    at most ``k`` columns from ``x_tip``; "oi-local": k = 8): ``[C+1, 2k+1, H+1]``.  A far ground more
    than ``k`` columns away is then out of view, so the first blocks of a wide gap look like those of
    any other gap whose far ground is out of view (a policy sees what is near the block it builds on).

    With ``ahead = a`` the window keeps its width but shows only ``a`` columns on the far side of the
    last block (the side of the grounds other than the start ground; "oi-horizon": a = 8): the
    columns beyond are zero, as outside the grid.  The structure behind the last block stays in view.

    With ``span="distances"`` ("oi-local-span") three more channels follow, each constant on the
    grid's cells in view (0 elsewhere): the span still to bridge, the span already bridged and the far
    ground's height, measured from the last block (:func:`span_features`).  A local window cannot see
    how far the landing is; these numbers say it in a form whose meaning does not depend on where in
    the window a ground appears, so a wider gap is a larger value of the same inputs.  With
    ``span="fractions"`` ("oi-local-progress") the three channels are scale-free instead
    (:func:`progress_features`): the share of the span bridged, the far ground's height over the
    span, and the height itself, so a state halfway across a wide gap has the numbers of a state
    halfway across a narrow one.
    """

    base: OrderIndependentGrid | OrderDependentGrid
    half_width: int | None = None
    ahead: int | None = None
    span: str | None = None

    def __post_init__(self) -> None:
        if self.span is not None and self.span not in SPAN_KINDS:
            raise ValueError(f"span must be one of {', '.join(SPAN_KINDS)} or None, got {self.span!r}")
        if self.half_width is not None and self.half_width < 1:
            raise ValueError(f"half_width must be >= 1 (or None for the whole window), got {self.half_width}")
        if self.ahead is not None and self.ahead < 1:
            raise ValueError(f"ahead must be >= 1 (or None for the whole window), got {self.ahead}")
        if self.half_width is not None and self.ahead is not None:
            raise ValueError("give half_width or ahead, not both")

    @property
    def obstacles(self) -> bool:
        """Whether the base encoder has obstacle channels."""
        return self.base.obstacles

    def channels(self) -> int:
        """Number of channels (the base's, the inside-grid channel and, with ``span``, three more)."""
        return self.base.channels() + 1 + (SPAN_CHANNELS if self.span is not None else 0)

    def shape(self, width: int, height: int) -> tuple[int, int, int]:
        """Output shape ``(C + 1, 2W + 1, H + 1)`` (``(C + 1, 2k + 1, H + 1)`` with ``half_width = k``)."""
        k = width if self.half_width is None else self.half_width
        return (self.channels(), 2 * k + 1, height + 1)

    def __call__(self, state: BuildState) -> np.ndarray:
        """Encode ``state`` (a :class:`~drystone.game.state.BuildState`: it needs ``last_element``)."""
        s = state.structure
        w, h = s.width, s.height
        tip = int(s.elements[state.last_element].cells[:, 0].min())  # type: ignore[attr-defined]
        k = w if self.half_width is None else self.half_width
        # window column j shows grid column tip - k + j (the base's guard column w included)
        out = np.zeros(self.shape(w, h), dtype=np.float32)
        c = self.base.channels()
        lo, hi = max(tip - k, 0), min(tip + k, w)  # the grid columns in view (tip is among them)
        j0 = lo - (tip - k)
        out[:c, j0 : j0 + hi - lo + 1] = self.base(state)[:, lo : hi + 1]
        inside = min(hi, w - 1) - lo + 1
        out[c, j0 : j0 + inside, :h] = 1.0
        if self.span is not None:
            out[c + 1 :, j0 : j0 + inside, :h] = SPAN_KINDS[self.span][0](state)[:, None, None]
        if self.ahead is not None:  # (a whole window: the last block sits in column w)
            if _far_side(state) < 0:
                out[:, : w - self.ahead] = 0.0
            else:
                out[:, w + self.ahead + 1 :] = 0.0
        return out


SPAN_CHANNELS = 3
"""Channels that ``TipCentredGrid(span=...)`` appends (:func:`span_features`, :func:`progress_features`)."""

SPAN_EDGES = 32.0
"""Triangle edges that a span feature of 1 stands for (gap 19 of exp 5.3 starts at 0.625)."""

SPAN_ROWS = 16.0
"""Rows that the far-ground height feature of 1 stands for."""

SPAN_SCALE = np.array([2.0 * SPAN_EDGES, 2.0 * SPAN_EDGES, SPAN_ROWS])
"""The integer each span channel is a multiple of ``1 /`` (half edges and rows): the grid codec's
channel scales, so the replay stores the features exactly as ``int8``."""


def _planar_x(cells: np.ndarray) -> np.ndarray:
    """Horizontal centroid of each cell ``[n, 3]`` (``x, y, r``) in the plane, in triangle edges
    (``P(x, y) = (x + y/2, ·)``; an up cell's centroid is ``1/2`` right of ``P``, a down cell's ``1``)."""
    return cells[:, 0] + 0.5 * cells[:, 1] + 0.5 + 0.5 * cells[:, 2]


def _stored(steps: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``steps`` rounded to whole storage steps, clipped to the int8 range ``±127``, over ``scale``
    (``float32``): what the grid codec stores exactly with channel scales ``scale``."""
    return (np.clip(np.rint(steps), -127, 127) / scale).astype(np.float32)


def _span_measures(state: BuildState) -> tuple[float, float, float]:
    """``(to_go, done, rise)`` of :func:`span_features` in triangle edges and rows, unscaled."""
    task = state.task  # type: ignore[attr-defined]
    s = state.structure
    side = float(_far_side(state))
    start = task.start_ground
    last = s.elements[state.last_element].cells  # type: ignore[attr-defined]
    far = [g.cells for i, g in enumerate(s.grounds) if i != start]
    px_last = side * _planar_x(last)
    px_start = side * _planar_x(s.grounds[start].cells)
    if far:
        far_cells = np.concatenate(far)
        to_go = float((side * _planar_x(far_cells)).min() - px_last.max())
        far_top = float(far_cells[:, 1].max())
    else:
        to_go, far_top = 0.0, 0.0
    done = float(px_last.min() - px_start.max())
    rise = far_top - float(last[:, 1].min())
    return to_go, done, rise


def span_features(state: BuildState) -> np.ndarray:
    """The three numbers of the ``"oi-local-span"`` encoder, ``float32 [3]``, measured from the last
    element (``state.last_element``: the last block, the start ground before any block):

    0. the span still to bridge: horizontal distance (triangle edges, between cell centroids) from
       the last element's cell nearest the far grounds to the nearest far-ground cell, over
       :data:`SPAN_EDGES`;
    1. the span already bridged: from the start ground's cell nearest the far grounds to the last
       element's cell farthest back, over :data:`SPAN_EDGES` (negative before any block);
    2. the far grounds' top row minus the last element's lowest row, over :data:`SPAN_ROWS`.

    The divisors are fixed (not the grid's size), so a number means the same on every layout; each is
    clipped to ``±127`` of its storage step (half an edge, one row), which no layout of the thesis
    reaches.  "Far" is the side of the grounds other than the start ground (:func:`_far_side`) and the
    distances are measured along it; the numbers do not change under a horizontal translation.
    """
    to_go, done, rise = _span_measures(state)
    return _stored(np.array([2.0 * to_go, 2.0 * done, rise]), SPAN_SCALE)  # (half edges, rows)


PROGRESS_STEPS = 64.0
"""The fractions of :func:`progress_features` are multiples of ``1 / PROGRESS_STEPS``."""

PROGRESS_SCALE = np.array([PROGRESS_STEPS, PROGRESS_STEPS, SPAN_ROWS])
"""The grid codec's channel scales of the ``"oi-local-progress"`` channels."""


def progress_features(state: BuildState) -> np.ndarray:
    """The three scale-free numbers of the ``"oi-local-progress"`` encoder, ``float32 [3]``, from the
    measures of :func:`span_features` (``to_go``, ``done`` in edges, ``rise`` in rows; the whole span
    ``S = max(done, 0) + max(to_go, 0)``):

    0. the share of the span bridged, ``max(done, 0) / S`` (1 once nothing is left to bridge),
       rounded to ``1/64``;
    1. the far ground's height over the span, ``rise / S``, rounded to ``1/64`` and clipped to ``±127/64``;
    2. the height itself, ``rise`` over :data:`SPAN_ROWS` (as :func:`span_features`).

    A gap twice as wide, built twice as high, gives the same first two numbers at the same share of
    the way, so the states of a wide gap are not larger values than any training state showed.
    """
    to_go, done, rise = _span_measures(state)
    total = max(done, 0.0) + max(to_go, 0.0)
    share = 1.0 if total <= 0.0 else max(done, 0.0) / total
    slope = 0.0 if total <= 0.0 else rise / total
    return _stored(np.array([PROGRESS_STEPS * share, PROGRESS_STEPS * slope, rise]), PROGRESS_SCALE)


SPAN_KINDS: dict[str, tuple[Callable[[BuildState], np.ndarray], np.ndarray]] = {
    "distances": (span_features, SPAN_SCALE),
    "fractions": (progress_features, PROGRESS_SCALE),
}
"""``TipCentredGrid(span=...)``: the function of the three channels and their codec scales."""


def grid_encoder(name: str, max_blocks: int, n_robots: int, n_regions: int, obstacles: bool = False) -> GridEncoderLike:
    """The grid encoder registered as ``name`` (``"od"``, ``"oi"`` or one added with
    :func:`~drystone.encoders.registry.register_encoder`) for a game with these sizes.

    Args:
        max_blocks: the step limit (blocks; blocks × robots in the decentralized game).
        n_robots: robots.
        n_regions: ground regions of the layout.
        obstacles: the layout has obstacle cells (two more channels).

    Raises:
        ValueError: ``name`` is not registered.
    """
    return build_encoder(name, max_blocks, n_robots, n_regions, obstacles)


def _od(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> OrderDependentGrid:
    return OrderDependentGrid(max_blocks, n_robots, n_regions, obstacles)


def _oi(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> OrderIndependentGrid:
    return OrderIndependentGrid(n_robots, n_regions, obstacles)


def _oi_tip(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> TipCentredGrid:
    return TipCentredGrid(_oi(max_blocks, n_robots, n_regions, obstacles))


def _od_tip(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> TipCentredGrid:
    return TipCentredGrid(_od(max_blocks, n_robots, n_regions, obstacles))


LOCAL_HALF_WIDTH = 8
"""Columns on each side of the last block that the ``"oi-local"`` encoder shows (and ahead of it, on the
far grounds' side, that ``"oi-horizon"`` shows)."""


NARROW_HALF_WIDTHS = (4, 5)
"""Half widths of the narrower ``"oi-local"`` windows ``"oi-local4"`` and ``"oi-local5"`` (the generalisation
probes of docs/results.md: a far ground comes into view only 4 or 5 columns away)."""


def _oi_local(k: int) -> Callable[[int, int, int, bool], TipCentredGrid]:
    """The factory of the ``oi-tip`` window cut to ``k`` columns on each side of the last block."""

    def factory(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> TipCentredGrid:
        return TipCentredGrid(_oi(max_blocks, n_robots, n_regions, obstacles), k)

    return factory


def _oi_local_span(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> TipCentredGrid:
    return TipCentredGrid(_oi(max_blocks, n_robots, n_regions, obstacles), LOCAL_HALF_WIDTH, span="distances")


def _oi_local_progress(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> TipCentredGrid:
    return TipCentredGrid(_oi(max_blocks, n_robots, n_regions, obstacles), LOCAL_HALF_WIDTH, span="fractions")


def _oi_horizon(max_blocks: int, n_robots: int, n_regions: int, obstacles: bool) -> TipCentredGrid:
    return TipCentredGrid(_oi(max_blocks, n_robots, n_regions, obstacles), ahead=LOCAL_HALF_WIDTH)


register_encoder("od", _od, replace=True)
register_encoder("oi", _oi, replace=True)
register_encoder("oi-tip", _oi_tip, replace=True)
register_encoder("od-tip", _od_tip, replace=True)
register_encoder("oi-local", _oi_local(LOCAL_HALF_WIDTH), replace=True)
register_encoder("oi-horizon", _oi_horizon, replace=True)
register_encoder("oi-local-span", _oi_local_span, replace=True)
register_encoder("oi-local-progress", _oi_local_progress, replace=True)
for _k in NARROW_HALF_WIDTHS:
    register_encoder(f"oi-local{_k}", _oi_local(_k), replace=True)

__all__ = ["EncoderInput", "OrderDependentGrid", "OrderIndependentGrid", "TipCentredGrid", "grid_encoder",
           "progress_features", "span_features"]
