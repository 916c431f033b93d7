"""Drawing a :class:`~drystone.render.scene.Scene` on a matplotlib figure, as the thesis draws it.

Layers, bottom up: the optional isometric grid; grounds (dark grey); blocks filled by their load
(``plasma``: dark blue = no force, yellow = the top of the load scale); outer sides (grey); the
optional robot arms; intended placements outlined in the acting robot's colour; a dot in the robot's
colour on every held block; the optional force arrows; the failure points as thick red arrows; the
caption and the colour bar, whose label states the load scale.

The load scale (``RenderOptions.load_scale``, see :class:`LoadNorm`): ``"auto"`` (the default) puts
the largest load drawn at the top of the colour map — of the one structure of a picture, of every
frame of an animation (so that colours compare across frames) — so the blocks' colours spread
whatever the robots' limit; ``"robot"`` is the thesis's scale, the smallest robot force limit (with
the default limit of 1000 every block of a bridge is the same dark blue); a number is that many weight
units.  Loads are :func:`~drystone.render.scene.block_forces`.  An unstable structure has no forces (its
blocks count at their weight), so ``"auto"`` takes the largest load of the *standing* scenes only and
falls back to ``"robot"`` when there is none (a picture of an unstable structure alone).  With
``"auto"`` and ``"robot"`` a held block whose robot cannot hold it
(:func:`~drystone.render.scene.overloaded_blocks`) is drawn in the top colour, as the thesis does; a
number draws it at the force its robot would need.

Force arrows (``forces=True``): the resultant normal force and the resultant friction of each
interface at its amplitude-weighted point, each block's weight at its centroid — all in the colour of
the block they act on (thesis Fig. 12) — and each robot's force (and torque, as a vertical pair at
``±½``) in the robot's colour.  The largest force is drawn ``arrow_length`` side lengths long and the
others to the same scale.  Every arrow has a thin dark edge inside a light halo, so that it reads on
dark-blue and on yellow blocks alike, and a shaft at least ``Style.arrow_points`` points wide however
small the structure is drawn.  Nothing here solves an LP: the scene carries the solution.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal, TypeAlias, cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from drystone.render._figure import check_size
from drystone.render.scene import (
    Scene,
    block_forces,
    block_loads,
    content_box,
    failure_markers,
    force_arrows,
    grid_box,
    overloaded_blocks,
    robot_limit,
)
from drystone.render.style import DEFAULT_STYLE, Style
from drystone.sim import lattice
from drystone.sim.types import FloatArray

Box = tuple[float, float, float, float]
"""``(x0, x1, y0, y1)`` in side lengths."""

_MIN_ARROW = 0.05  # arrows shorter than this (side lengths) or than their shaft width are not drawn
_MAX_SHAFT = 0.25  # the widest shaft (side lengths) the minimum width in points may ask for

LoadScale: TypeAlias = Literal["auto", "robot"] | float
"""The top of the block colour map: ``"auto"``, ``"robot"`` or a positive number of weight units."""
LOAD_SCALES = ("auto", "robot")


@dataclass(frozen=True)
class RenderOptions:
    """What a picture shows and how large it is.

    Attributes:
        size: ``(width, height)`` in pixels, respected exactly (PNG) or declared exactly (SVG).
        dpi: dots per inch: how large text and line widths (in points) are relative to the pixels.
        grid: draw the isometric grid.
        colorbar: draw the load colour bar at the right; its label states the load scale.
        load_scale: the load at the top of the colour map: ``"auto"`` the largest load drawn (of every
            frame of an animation), ``"robot"`` the smallest robot force limit (the thesis), or a
            positive number of weight units (see the module docstring).
        forces: draw the force arrows (only when the structure stands).
        robots: draw the held-block dots and the intended placements in the robots' colours.
        arms: draw the robot arms (thesis Fig. 6).
        failures: draw the failure points (only when the structure does not stand).
        caption: draw the scene's caption at the top.
        crop: show the structure and the grounds near it (:func:`~drystone.render.scene.content_box`)
            instead of the whole grid.
        arrow_length: length, in side lengths, of the largest force arrow.
        style: colours and sizes.
    """

    size: tuple[int, int] = (800, 450)
    dpi: float = 100.0
    grid: bool = False
    colorbar: bool = True
    load_scale: LoadScale = "auto"
    forces: bool = False
    robots: bool = True
    arms: bool = False
    failures: bool = True
    caption: bool = True
    crop: bool = True
    arrow_length: float = 1.0
    style: Style = field(default=DEFAULT_STYLE)

    def __post_init__(self) -> None:
        check_size(self.size, self.dpi)
        if not 0 < self.arrow_length < 100:
            raise ValueError(f"arrow_length must be in (0, 100) side lengths, got {self.arrow_length}")
        check_load_scale(self.load_scale)


def check_load_scale(value: object) -> None:
    """Raise ``ValueError`` unless ``value`` is ``"auto"``, ``"robot"`` or a positive finite number."""
    if isinstance(value, str) and value in LOAD_SCALES:
        return
    number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if number and math.isfinite(float(value)) and float(value) > 0:  # type: ignore[arg-type]
        return
    raise ValueError(
        f"the load scale must be 'auto', 'robot' or a positive number of weight units, got {value!r}"
    )


# ---------------------------------------------------------------------------------------- load scale


def _num(v: float) -> str:
    text = f"{v:.3g}"
    return f"{v:.0f}" if "e+" in text else text


@dataclass(frozen=True)
class LoadNorm:
    """How the block loads of one picture or animation map to the colour map: ``load / top``.

    Attributes:
        mode: ``"auto"``, ``"robot"`` or ``"fixed"`` (a number was given).
        top: the load (weight units) at the top of the colour map; with ``"robot"`` the smallest robot
            force limit of the scenes (each scene is still divided by its own, as the thesis does).
        label: the colour bar's label, which states the scale.
        beyond: some block is drawn at a value above 1.  The top tick reads "≥ 1" then, and always on
            the ``"robot"`` and fixed scales; on the ``"auto"`` scale it reads "1" otherwise.
    """

    mode: Literal["auto", "robot", "fixed"]
    top: float
    label: str
    beyond: bool = False

    def values(self, scene: Scene) -> FloatArray:
        """``[n_blocks]`` colour-map value of every block of ``scene`` (1 = the top colour; may exceed 1)."""
        if self.mode == "robot":
            return block_loads(scene)
        forces = block_forces(scene)
        if self.top > 0:
            out = forces / self.top
        else:
            out = np.where(forces > 1e-9, np.inf, 0.0)
        if self.mode == "auto":
            over = overloaded_blocks(scene)
            out[over] = np.maximum(out[over], 1.0)
        return out


def load_norm(scenes: Sequence[Scene], options: RenderOptions) -> LoadNorm:
    """The load scale shared by ``scenes`` (one picture, or every frame of an animation).

    ``"auto"``: the largest :func:`~drystone.render.scene.block_forces` of the scenes whose structure
    stands (an unstable one has no forces); when there is none, or no block (all scenes empty), it
    falls back to ``"robot"``.
    """
    scale = options.load_scale
    if scale == "auto":
        loads = [block_forces(sc) for sc in scenes if sc.stable]
        top = max((float(v.max()) for v in loads if len(v)), default=0.0)
        if top > 1e-9:
            where = "in picture" if len(scenes) == 1 else "in any frame"
            return _with_beyond(LoadNorm("auto", top, f"load / {_num(top)} (largest {where})"), scenes)
        scale = "robot"
    if scale == "robot":
        limit = min((robot_limit(sc.structure) for sc in scenes), default=0.0)
        return _with_beyond(LoadNorm("robot", limit, f"load / robot limit {_num(limit)}"), scenes)
    top = float(scale)
    return _with_beyond(LoadNorm("fixed", top, f"load / {_num(top)} (fixed scale)"), scenes)


def _with_beyond(norm: LoadNorm, scenes: Sequence[Scene]) -> LoadNorm:
    beyond = any(bool((norm.values(sc) > 1.0 + 1e-9).any()) for sc in scenes)
    return LoadNorm(norm.mode, norm.top, norm.label, beyond)


def view_box(scenes: Sequence[Scene], options: RenderOptions) -> Box:
    """The region drawn: with ``crop`` (the default) the blocks, placements and nearby grounds of all
    ``scenes`` (:func:`~drystone.render.scene.content_box`), plus room for the arrows and arms; without,
    the whole grid (as the thesis draws it)."""
    if options.crop:
        margin = 1.0 + (0.6 * options.arrow_length if options.forces else 0.0)
        x0, x1, y0, y1 = content_box(scenes, margin)
        if options.arms:
            x0, x1, y1 = x0 - _ARM_ROOM, x1 + _ARM_ROOM, max(y1, y0 + 3.5)
        return x0, x1, y0, y1
    boxes = np.array([grid_box(s.structure) for s in scenes])
    return (
        float(boxes[:, 0].min()),
        float(boxes[:, 1].max()),
        float(boxes[:, 2].min()),
        float(boxes[:, 3].max()),
    )


def fit_box(box: Box, ax: Axes, options: RenderOptions) -> Box:
    """``box`` grown about its centre in one direction so that one side length is as many pixels
    along x as along y in ``ax`` (equal scales, the whole box visible)."""
    x0, x1, y0, y1 = box
    pos = ax.get_position()
    aw, ah = pos.width * options.size[0], pos.height * options.size[1]
    bw, bh = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
    if bw / bh < aw / ah:
        extra = (bh * aw / ah - bw) / 2
        return x0 - extra, x1 + extra, y0, y1
    extra = (bw * ah / aw - bh) / 2
    return x0, x1, y0 - extra, y1 + extra


# ---------------------------------------------------------------------------------------- layout

_CAPTION_PT = 10.0
_CBAR_PT = (10.0, 46.0)  # bar width, room for its tick labels and one label line (points)
_CBAR_LABEL_PT = 8.0


def colorbar_label_lines(label: str, options: RenderOptions) -> list[str]:
    """The colour bar's label, on two lines (before the bracket) when one does not fit the bar."""
    bar_pt = 0.8 * options.size[1] * 72.0 / options.dpi
    if len(label) * 0.6 * _CBAR_LABEL_PT <= bar_pt or " (" not in label:
        return [label]
    head, tail = label.split(" (", 1)
    return [head, "(" + tail]


def caption_lines(caption: str, options: RenderOptions) -> list[str]:
    """``caption`` wrapped to the picture's width (at most 3 lines; empty for no caption)."""
    if not caption:
        return []
    chars = max(int(options.size[0] / (0.56 * _CAPTION_PT * options.dpi / 72.0)), 12)
    lines = textwrap.wrap(caption, width=chars, break_long_words=True)
    if len(lines) > 3:
        lines = [*lines[:2], textwrap.shorten(" ".join(lines[2:]), width=chars, placeholder=" …")]
    return lines


def layout(
    fig: Figure, options: RenderOptions, caption_rows: int = 0, label_rows: int = 1
) -> tuple[Axes, Axes | None]:
    """The main axes (and the colour-bar axes, with room for ``label_rows`` label lines) of a picture on
    ``fig``, below ``caption_rows`` lines."""
    w, h = options.size
    px_per_pt = options.dpi / 72.0
    top = min(((0.9 + 1.3 * caption_rows) * _CAPTION_PT * px_per_pt) / h, 0.5) if caption_rows else 0.0
    right = 0.0
    cax = None
    if options.colorbar:
        bar_pt, room_pt = _CBAR_PT
        room_pt += 1.25 * _CBAR_LABEL_PT * (max(label_rows, 1) - 1)
        bar, room = bar_pt * px_per_pt / w, room_pt * px_per_pt / w
        right = bar + room + 8 * px_per_pt / w
        cax = fig.add_axes((1.0 - right + 4 * px_per_pt / w, 0.1, bar, 0.8))
    ax = fig.add_axes((0.0, 0.0, 1.0 - right, 1.0 - top))
    ax.set_axis_off()
    return ax, cax


# ---------------------------------------------------------------------------------------- pieces


@lru_cache(maxsize=32)
def _grid_segments(width: int, height: int) -> FloatArray:
    """``[k, 2, 2]`` unique sides of every cell of a ``width × height`` grid."""
    xs, ys = np.meshgrid(np.arange(width), np.arange(height), indexing="ij")
    up = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size, dtype=np.int64)], axis=1).astype(np.int64)
    down = up.copy()
    down[:, 2] = 1
    ends = lattice.side_lattice_endpoints(lattice.all_cell_sides(np.concatenate([up, down])))
    a, b = ends[:, 0], ends[:, 1]  # integer lattice points: de-duplication is exact
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    lo = np.where(swap[:, None], b, a)
    hi = np.where(swap[:, None], a, b)
    uniq = np.unique(np.concatenate([lo, hi], axis=1), axis=0)
    pts = lattice.lattice_to_xy(uniq.reshape(-1, 2)).reshape(-1, 2, 2)
    pts.setflags(write=False)
    return pts


def _seq(a: np.ndarray) -> Sequence[Any]:
    """An ``[k, m, 2]`` array where matplotlib's stubs ask for a sequence of ``[m, 2]`` paths."""
    return cast("Sequence[Any]", a)


def _outline_segments(elements: Sequence[object]) -> FloatArray:
    segs = [lattice.side_endpoints(e.sides) for e in elements]  # type: ignore[attr-defined]
    return np.concatenate(segs) if segs else np.zeros((0, 2, 2))


def _quiver(
    ax: Axes,
    tails: FloatArray,
    vecs: FloatArray,
    colours: Sequence[str] | str,
    width: float,
    edge: str,
    zorder: float,
    edge_width: float = 0.6,
    halo: str | None = None,
    halo_width: float = 0.0,
) -> None:
    """Arrows from ``tails`` ``[k, 2]`` along ``vecs`` ``[k, 2]`` (data units), shaft ``width`` wide,
    with an ``edge`` of ``edge_width`` points and, with ``halo``, a ring of ``halo_width`` points of
    that colour around the edge."""
    if len(tails) == 0:
        return
    # shorter than a shaft width, matplotlib would draw a dot: such arrows are left out
    keep = np.hypot(vecs[:, 0], vecs[:, 1]) >= max(_MIN_ARROW, width)
    if not keep.any():
        return
    cols = colours if isinstance(colours, str) else [c for c, k in zip(colours, keep) if k]
    t, v = tails[keep], vecs[keep]
    shape: dict[str, Any] = {
        "angles": "xy",
        "scale_units": "xy",
        "scale": 1.0,
        "units": "xy",
        "width": width,
        "headwidth": 3.2,
        "headlength": 3.6,
        "headaxislength": 3.2,
        "pivot": "tail",
    }
    if halo is not None and halo_width > 0:
        ax.quiver(
            t[:, 0], t[:, 1], v[:, 0], v[:, 1], color=halo, edgecolor=halo,
            linewidth=edge_width + 2 * halo_width, zorder=zorder - 0.05, **shape,
        )
    ax.quiver(
        t[:, 0], t[:, 1], v[:, 0], v[:, 1], color=cols, edgecolor=edge, linewidth=edge_width,
        zorder=zorder, **shape,
    )


_ARM_ROOM = 2.5  # side lengths added left and right of a cropped view for the arms' bases


def _arm(base: FloatArray, target: FloatArray | None, side: float) -> FloatArray:
    """Points ``[4, 2]`` of a 3-segment arm: base, shoulder straight above it, elbow, hand.

    With a target the hand is on it and the elbow above the line shoulder–hand; without, the arm rests
    folded inwards (``side`` = +1 for a base at the right, −1 at the left).
    """
    shoulder = base + np.array([0.0, 1.0])
    if target is None:
        return np.array(
            [base, shoulder, shoulder + np.array([0.0, 1.2]), shoulder + np.array([-side * 0.9, 0.9])]
        )
    d = target - shoulder
    dist = float(np.hypot(*d))
    seg = max(0.6 * dist, 1.0)
    perp = np.array([-d[1], d[0]]) / max(dist, 1e-9)
    if perp[1] < 0:
        perp = -perp
    elbow = shoulder + d / 2 + perp * np.sqrt(max(seg * seg - dist * dist / 4.0, 0.0))
    return np.array([base, shoulder, elbow, target])


def robot_bases(box: Box, n: int) -> list[FloatArray]:
    """Base of each of ``n`` robot arms in the view ``box``: robot 0 at the bottom right, robot 1 at
    the bottom left, further robots above them."""
    x0, x1, y0, _ = box
    out = []
    for k in range(n):
        x = x1 - 0.8 if k % 2 == 0 else x0 + 0.8
        y = y0 + 0.3 + 3.5 * (k // 2)
        out.append(np.array([x, y]))
    return out


# ---------------------------------------------------------------------------------------- the scene


def draw_scene(
    fig: Figure,
    scene: Scene,
    options: RenderOptions,
    box: Box | None = None,
    caption_rows: int | None = None,
    norm: LoadNorm | None = None,
) -> Axes:
    """Draw ``scene`` on ``fig`` (which should be empty) and return the main axes.

    Args:
        fig: a figure of ``options.size`` pixels at ``options.dpi`` (see ``new_figure``).
        scene: what to draw (its LP is not solved again).
        options: what to show.
        box: the region ``(x0, x1, y0, y1)`` to show (default: :func:`view_box` of the scene); the
            axes keep equal scales, so the region grows in one direction to fill the picture.
        caption_rows: room for this many caption lines at least (animations keep it fixed so that
            the view does not move between frames).
        norm: the load scale (default: :func:`load_norm` of the scene; animations share one).
    """
    st = options.style
    s = scene.structure
    norm = norm if norm is not None else load_norm([scene], options)
    lines = caption_lines(scene.caption, options) if options.caption else []
    label = colorbar_label_lines(norm.label, options)
    ax, cax = layout(fig, options, max(len(lines), caption_rows or 0), len(label))
    box = fit_box(box if box is not None else view_box([scene], options), ax, options)
    x0, x1, y0, y1 = box
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)

    if options.grid:
        ax.add_collection(
            LineCollection(_seq(_grid_segments(s.width, s.height)), colors=st.grid, linewidths=0.6, zorder=0)
        )

    if s.grounds:
        tris = lattice.cell_vertices(np.concatenate([g.cells for g in s.grounds]))
        ax.add_collection(
            PolyCollection(_seq(tris), facecolors=st.ground, edgecolors=st.ground, linewidths=0.4, zorder=1)
        )

    if len(s.obstacles):
        tris = lattice.cell_vertices(s.obstacles)
        ax.add_collection(
            PolyCollection(_seq(tris), facecolors=st.obstacle, edgecolors=st.obstacle_edge, hatch="xx",
                           linewidths=0.6, zorder=1)
        )

    if s.n_blocks:
        colours = st.load_colours(norm.values(scene))
        cells = [b.cells for b in s.blocks]
        per_cell = np.repeat(colours, [len(c) for c in cells], axis=0)
        tris = lattice.cell_vertices(np.concatenate(cells))
        ax.add_collection(
            PolyCollection(_seq(tris), facecolors=per_cell, edgecolors=per_cell, linewidths=0.4, zorder=2)
        )

    segs = _outline_segments(s.elements)
    if len(segs):
        ax.add_collection(
            LineCollection(_seq(segs), colors=st.outline, linewidths=st.outline_width, zorder=3)
        )

    robots = options.robots
    if options.arms and len(s.holds):
        reaching = {i.robot: i.element.centroid for i in scene.intents}
        for n, (base, b) in enumerate(zip(robot_bases(box, len(s.holds)), s.holds)):
            target = s.block(b).centroid if b >= 0 else reaching.get(n)
            pts = _arm(base, target, side=1.0 if n % 2 == 0 else -1.0)
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                color=st.robot(n),
                lw=st.arm_width,
                alpha=0.75,
                solid_capstyle="round",
                solid_joinstyle="round",
                zorder=4,
            )
            ax.plot(pts[:3, 0], pts[:3, 1], "o", color=st.edge, ms=st.arm_width * 0.45, zorder=4.1)

    if robots and scene.intents:
        for intent in scene.intents:  # a dark edge under the robot's colour, so yellow reads on white
            segs = lattice.side_endpoints(intent.element.sides)
            ax.add_collection(
                LineCollection(
                    _seq(segs), colors=st.edge, linewidths=st.intent_width + 1.6, zorder=6, capstyle="round"
                )
            )
            colour = st.robot(intent.robot) if intent.robot >= 0 else st.failure
            ax.add_collection(
                LineCollection(
                    _seq(segs), colors=colour, linewidths=st.intent_width, zorder=6.1, capstyle="round"
                )
            )

    if robots:  # a dark edge in a light halo, so the dot reads on a block as yellow as robot 0
        for n, b in enumerate(s.holds):
            if b >= 0:
                centre = tuple(s.block(b).centroid)
                if st.halo_width > 0:
                    ax.add_patch(
                        Circle(centre, st.dot_radius, facecolor=st.halo, edgecolor=st.halo,
                               linewidth=1.2 + 2 * st.halo_width, zorder=6.9)
                    )
                ax.add_patch(
                    Circle(centre, st.dot_radius, facecolor=st.robot(n), edgecolor=st.edge, linewidth=1.2,
                           zorder=7)
                )

    if options.forces:
        px_per_side = ax.get_position().width * options.size[0] / max(x1 - x0, 1e-9)
        _draw_forces(ax, scene, options, px_per_side)

    if options.failures and not scene.stable:
        for m in failure_markers(scene):
            if m.arrows:
                tails = np.array([a[0] for a in m.arrows])
                vecs = np.array([a[1] for a in m.arrows]) * st.failure_length
                _quiver(ax, tails, vecs, st.failure, st.failure_width, st.failure, zorder=9, edge_width=0.0)
            if m.ring:
                ax.add_patch(
                    Circle(
                        tuple(m.point), 0.5, facecolor="none", edgecolor=st.failure, linewidth=4.0, zorder=9
                    )
                )

    if lines:
        fig.text(
            0.01,
            1.0 - 0.4 * _CAPTION_PT * options.dpi / 72.0 / options.size[1],
            "\n".join(lines),
            ha="left",
            va="top",
            fontsize=_CAPTION_PT,
            color=st.text,
            linespacing=1.25,
        )

    if cax is not None:
        sm = ScalarMappable(norm=Normalize(0.0, 1.0), cmap=st.cmap())
        cb = fig.colorbar(sm, cax=cax)
        cb.set_ticks([0.0, 0.5, 1.0])
        cb.set_ticklabels(["0", "0.5", "≥ 1" if norm.beyond or norm.mode != "auto" else "1"])
        cb.ax.tick_params(labelsize=8)
        cb.set_label("\n".join(label), fontsize=_CBAR_LABEL_PT, linespacing=1.1)
    return ax


def arrow_shaft(options: RenderOptions, px_per_side: float) -> float:
    """Shaft width (side lengths) of a force arrow when one side length is ``px_per_side`` pixels:
    ``Style.arrow_width``, or wider so that it is at least ``Style.arrow_points`` points (at most
    a quarter side length)."""
    st = options.style
    least = st.arrow_points * options.dpi / 72.0 / max(px_per_side, 1e-9)
    return max(st.arrow_width, min(least, _MAX_SHAFT))


def _draw_forces(ax: Axes, scene: Scene, options: RenderOptions, px_per_side: float) -> None:
    arrows = force_arrows(scene)
    if arrows is None:
        return
    st = options.style
    torque_mag = float(np.abs(arrows.robot_torque).max()) if len(arrows.robot_torque) else 0.0
    largest = max(arrows.largest(), torque_mag)
    if largest <= 0:
        return
    k = options.arrow_length / largest
    w = arrow_shaft(options, px_per_side)
    halo, ring = st.halo, st.halo_width
    blk = arrows.contact_block.tolist()
    contact = [st.force(b) for b in blk]
    weight = [st.force(b) for b in range(len(arrows.weight))]
    for tails, vecs, cols in (
        (arrows.contact_tail, arrows.contact_normal, contact),
        (arrows.contact_tail, arrows.contact_friction, contact),
        (arrows.weight_tail, arrows.weight, weight),
    ):
        _quiver(ax, tails, vecs * k, cols, w, st.edge, 8, halo=halo, halo_width=ring)
    rob = arrows.robot.tolist()
    _quiver(
        ax,
        arrows.robot_tail,
        arrows.robot_force * k,
        [st.robot(r) for r in rob],
        1.8 * w,
        st.edge,
        8.5,
        edge_width=1.2,
        halo=halo,
        halo_width=ring,
    )
    if torque_mag > 0:
        off = np.array([0.5, 0.0])
        for tail, m, r in zip(arrows.robot_tail, arrows.robot_torque, rob):
            if abs(m) * k < _MIN_ARROW:
                continue
            tails = np.array([tail + off, tail - off])
            vecs = np.array([[0.0, m], [0.0, -m]]) * k  # counter-clockwise: up on the right
            _quiver(ax, tails, vecs, st.robot(r), 1.8 * w, st.edge, 8.5, 1.2, halo, ring)
