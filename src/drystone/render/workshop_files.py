"""Writing the workshop's files: cutting templates (SVG, PDF, DXF) and assembly sheets (PDF, SVG, PNG).

The geometry comes from :mod:`drystone.render.workshop`; this module only draws it.  Drawings are
made in millimetres through a transform ``mm → inches → display`` on an Agg-backed
:class:`~matplotlib.figure.Figure` (no pyplot), so a printed or imported file is at real size:

* **SVG** templates: every sheet side by side, 20 mm apart, in one drawing whose ``width``/``height``
  are stated in mm.  Cut paths are red (``#ff0000``) hairlines (0.1 mm) in groups ``id="cut-S-NAME-N"``
  (sheet ``S``, 1-based), labels blue (``#0000ff``) text converted to paths (``id="engrave-..."``),
  sheet borders grey dashed (``id="sheet-S"``: where the sheet is, not to be cut), and the key
  (outlines ``id="key-NAME"``) green.  Most laser software maps colours to operations: cut red, engrave blue,
  ignore the rest.
* **PDF** templates: one page per sheet, the page the size of the sheet, then one key page.
* **DXF** templates (ezdxf, ``pip install 'drystone[workshop]'``; R2010, units mm): closed
  ``LWPOLYLINE`` cut paths on layer ``CUT``, ``TEXT`` labels on ``ENGRAVE``, sheet borders on
  ``SHEET``, the key on ``KEY``; sheets side by side as in SVG.
* Assembly **sheets**: A4 portrait pages (PDF), the same content as one long page (SVG, text kept
  as text, panel groups ``id="panel-K"``), or one page as a PNG preview.
"""

from __future__ import annotations

import io
import os
import re
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrow, PathPatch, Polygon
from matplotlib.path import Path as MplPath
from matplotlib.transforms import Affine2D, Transform

from drystone.render._figure import png_bytes
from drystone.render.style import ROBOT_COLOURS
from drystone.render.workshop import (
    ORIENTATION_WORDS,
    AssemblyPlan,
    AssemblyStep,
    HandForce,
    Nesting,
    Outline,
    fmt_mm,
    hand_name,
    piece_groups,
    side_marks,
)
from drystone.sim import lattice
from drystone.sim.atomic import write_atomic
from drystone.sim.types import FloatArray

TEMPLATE_FORMATS = ("svg", "pdf", "dxf")
"""File formats of cutting templates."""

SHEET_FORMATS = ("pdf", "svg", "png")
"""File formats of assembly sheets (``png``: one page)."""

CUT_COLOUR = "#ff0000"
ENGRAVE_COLOUR = "#0000ff"
SHEET_COLOUR = "#999999"
KEY_COLOUR = "#008000"
CUT_WIDTH_MM = 0.1
"""Line width of cut paths (a hairline: laser software cuts the path, not the stroke)."""

SHEET_GAP_MM = 20.0
"""Distance between two sheets (and the key) laid side by side in an SVG or DXF file."""

_PT_PER_MM = 72.0 / 25.4
_TITLE_BAND_MM = 12.0  # room above the sheets (SVG/DXF) for their titles
A4 = (210.0, 297.0)
_PAGE_MARGIN = 12.0


class MissingDependency(RuntimeError):
    """An optional library (ezdxf) is not installed; the message says what to install."""


# ---------------------------------------------------------------------------------------- helpers


def _mm_transform(fig: Figure) -> Transform:
    return Affine2D().scale(1.0 / 25.4) + fig.dpi_scale_trans


def _figure(size_mm: tuple[float, float], dpi: float = 100.0, background: bool = True) -> tuple[Figure, Transform]:
    """A figure of ``size_mm``; without ``background`` no page rectangle is drawn (a laser program
    would import it as one more shape)."""
    fig = Figure(figsize=(size_mm[0] / 25.4, size_mm[1] / 25.4), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    fig.patch.set_visible(background)
    return fig, _mm_transform(fig)


def _loops_path(loops: Sequence[FloatArray]) -> MplPath:
    verts: list[FloatArray] = []
    codes: list[int] = []
    move, line, close = int(MplPath.MOVETO), int(MplPath.LINETO), int(MplPath.CLOSEPOLY)
    for lp in loops:
        verts.append(np.vstack([lp, lp[:1]]))
        codes += [move] + [line] * (len(lp) - 1) + [close]
    return MplPath(np.concatenate(verts), codes)


def _font_mm(text: str, width: float, height: float) -> float:
    """Em size (mm) of ``text`` so that it is at most ``width`` wide and ``height`` tall."""
    return max(0.5, min(height, width / (0.62 * max(len(text), 1))))


def _svg_mm(text: str, size_mm: tuple[float, float]) -> str:
    """Matplotlib's SVG with its ``width``/``height`` stated in mm (the view box stays in points)."""
    w, h = size_mm
    return re.sub(
        r'(<svg[^>]*?)\swidth="[^"]*"\s+height="[^"]*"',
        lambda m: f'{m.group(1)} width="{w:.4f}mm" height="{h:.4f}mm"',
        text,
        count=1,
        flags=re.DOTALL,
    )


def _svg_text(fig: Figure, size_mm: tuple[float, float], fonttype: str) -> str:
    import matplotlib as mpl

    buf = io.StringIO()
    with mpl.rc_context({"svg.fonttype": fonttype, "svg.hashsalt": "drystone"}):
        fig.savefig(buf, format="svg", facecolor="white",
                    metadata={"Creator": None, "Date": None, "Format": None, "Type": None})
    return _svg_mm(buf.getvalue(), size_mm)


def _pdf_bytes(figs: Sequence[Figure]) -> bytes:
    from matplotlib.backends.backend_pdf import PdfPages

    buf = io.BytesIO()
    with PdfPages(buf, metadata={"Creator": None, "Producer": None, "CreationDate": None}) as pdf:
        for fig in figs:
            pdf.savefig(fig, facecolor="white")
    return buf.getvalue()


def format_of(path: str | os.PathLike[str], allowed: tuple[str, ...]) -> str:
    """The format named by ``path``'s suffix.

    Raises:
        ValueError: the suffix is not one of ``allowed``.
    """
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in allowed:
        raise ValueError(f"{os.fspath(path)}: the file name must end in " + ", ".join(f".{a}" for a in allowed))
    return suffix


# ---------------------------------------------------------------------------------------- key


@dataclass(frozen=True)
class KeyItem:
    """One shape of the key (one block per shape with its side ids), positioned in mm.

    Attributes:
        outline: the shape's :class:`~drystone.render.workshop.Outline`.
        shift: ``(dx, dy)`` mm added to the outline's coordinates.
    """

    outline: Outline
    shift: tuple[float, float]


def key_layout(outlines: Sequence[Outline], spacing: float = 15.0) -> tuple[tuple[KeyItem, ...], tuple[float, float]]:
    """The key's shapes in a row, ``spacing`` mm apart, above a legend; and the key's size (mm).

    Returns:
        ``(items, (width, height))``; coordinates of the items are ``>= 0``.
    """
    items: list[KeyItem] = []
    x, top = spacing, 0.0
    legend_h = 22.0
    for o in outlines:
        pts = np.concatenate(o.nominal)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        items.append(KeyItem(o, (float(x - lo[0]), float(legend_h + 10.0 - lo[1]))))
        x += float(hi[0] - lo[0]) + spacing
        top = max(top, float(hi[1] - lo[1]))
    width = max(x, 170.0)
    return tuple(items), (width, legend_h + 10.0 + top + 14.0)


_KEY_LEGEND = (
    "Key (not to cut): each block at real size, side ids marked as o:i = side id i among the sides "
    "facing direction o ("
    + ", ".join(f"{o} {w}" for o, w in enumerate(ORIENTATION_WORDS))
    + "), as placements name them (new block side i of orientation k against support side j of "
    "orientation k+3). Dotted: the triangles; dot: the anchor triangle."
)


def _draw_key(fig: Figure, mm: Transform, items: Sequence[KeyItem], size: tuple[float, float],
              at: tuple[float, float]) -> None:
    ax0, ay0 = at
    for item in items:
        o = item.outline
        sx, sy = item.shift[0] + ax0, item.shift[1] + ay0
        shifted = [lp + (sx, sy) for lp in o.nominal]
        patch = PathPatch(_loops_path(shifted), facecolor="none", edgecolor=KEY_COLOUR, lw=0.6, transform=mm)
        patch.set_gid(f"key-{o.name}")
        fig.add_artist(patch)
        tris = lattice.cell_vertices(o.shape.cells) * o.side + (sx, sy)
        for tri in tris:
            fig.add_artist(Polygon(tri, closed=True, fill=False, edgecolor=KEY_COLOUR, lw=0.3,
                                   ls=(0, (1, 2)), transform=mm))
        anchor = lattice.cell_centroids(o.shape.cells[:1])[0] * o.side + (sx, sy)
        fig.add_artist(Circle((float(anchor[0]), float(anchor[1])), 0.04 * o.side, color=KEY_COLOUR, transform=mm))
        em = min(0.11 * o.side, 4.0)
        for mark in side_marks(o.shape, o.side):
            px = mark.middle[0] - mark.normal[0] * 0.16 * o.side + sx
            py = mark.middle[1] - mark.normal[1] * 0.16 * o.side + sy
            fig.text(px, py, mark.text, transform=mm, ha="center", va="center", color=KEY_COLOUR,
                     fontsize=em * _PT_PER_MM)
        pts = np.concatenate(shifted)
        fig.text(float(pts[:, 0].mean()), float(pts[:, 1].max()) + 4.0, o.name, transform=mm, ha="center",
                 va="bottom", color=KEY_COLOUR, fontsize=4.0 * _PT_PER_MM)
    legend = textwrap.fill(_KEY_LEGEND, width=int(size[0] / 1.5))
    fig.text(ax0 + 8.0, ay0 + 20.0, legend, transform=mm, ha="left", va="top", color=KEY_COLOUR,
             fontsize=2.6 * _PT_PER_MM, linespacing=1.3)


# ---------------------------------------------------------------------------------------- templates


def _draw_sheet(fig: Figure, mm: Transform, nesting: Nesting, sheet: int, at: tuple[float, float],
                title: bool) -> None:
    ox, oy = at
    w, h = nesting.sheet
    border = Polygon([(ox, oy), (ox + w, oy), (ox + w, oy + h), (ox, oy + h)], closed=True, fill=False,
                     edgecolor=SHEET_COLOUR, lw=0.3, ls=(0, (4, 3)), transform=mm)
    border.set_gid(f"sheet-{sheet + 1}")
    fig.add_artist(border)
    if title:
        fig.text(ox, oy + h + 3.0, f"sheet {sheet + 1}/{nesting.n_sheets}: {fmt_mm(w)} x {fmt_mm(h)} mm",
                 transform=mm, ha="left", va="bottom", color=SHEET_COLOUR, fontsize=4.0 * _PT_PER_MM)
    for p in nesting.on_sheet(sheet):
        loops = [lp + (ox, oy) for lp in p.cut]
        patch = PathPatch(_loops_path(loops), facecolor="none", edgecolor=CUT_COLOUR,
                          lw=CUT_WIDTH_MM * _PT_PER_MM, transform=mm)
        patch.set_gid(f"cut-{sheet + 1}-{p.name}-{p.number}")
        fig.add_artist(patch)
        em = _font_mm(p.label, p.label_width, min(0.14 * nesting.outlines[p.name].side, 6.0))
        t = fig.text(p.label_at[0] + ox, p.label_at[1] + oy, p.label, transform=mm, ha="center", va="center",
                     color=ENGRAVE_COLOUR, fontsize=em * _PT_PER_MM)
        t.set_gid(f"engrave-{sheet + 1}-{p.name}-{p.number}")


def _row_layout(nesting: Nesting, key: bool) -> tuple[list[tuple[float, float]], tuple[float, float] | None,
                                                       tuple[KeyItem, ...], tuple[float, float]]:
    w, h = nesting.sheet
    spots = [(i * (w + SHEET_GAP_MM), 0.0) for i in range(nesting.n_sheets)]
    x_end = nesting.n_sheets * (w + SHEET_GAP_MM)
    items: tuple[KeyItem, ...] = ()
    key_at: tuple[float, float] | None = None
    height = h
    if key:
        items, ksize = key_layout(list(nesting.outlines.values()))
        key_at = (x_end, 0.0)
        x_end += ksize[0] + SHEET_GAP_MM
        height = max(height, ksize[1])
    return spots, key_at, items, (x_end - SHEET_GAP_MM, height + _TITLE_BAND_MM)


def templates_svg(nesting: Nesting, key: bool = True) -> str:
    """The templates as SVG text at real size (see the module docstring for groups and colours)."""
    spots, key_at, items, size = _row_layout(nesting, key)
    fig, mm = _figure(size, background=False)
    for i, at in enumerate(spots):
        _draw_sheet(fig, mm, nesting, i, at, title=True)
    if key_at is not None:
        _draw_key(fig, mm, items, key_layout(list(nesting.outlines.values()))[1], key_at)
    return _svg_text(fig, size, fonttype="path")


def templates_pdf(nesting: Nesting, key: bool = True) -> bytes:
    """The templates as PDF bytes: one page per sheet (the page is the sheet), then the key page."""
    figs = []
    w, h = nesting.sheet
    for i in range(nesting.n_sheets):
        fig, mm = _figure((w, h), background=False)
        _draw_sheet(fig, mm, nesting, i, (0.0, 0.0), title=False)
        if nesting.margin >= 3.0:
            fig.text(1.0, h - nesting.margin / 2, f"sheet {i + 1}/{nesting.n_sheets}", transform=mm, ha="left",
                     va="center", color=SHEET_COLOUR, fontsize=min(2.5, nesting.margin * 0.6) * _PT_PER_MM)
        figs.append(fig)
    if key:
        items, ksize = key_layout(list(nesting.outlines.values()))
        fig, mm = _figure(ksize, background=False)
        _draw_key(fig, mm, items, ksize, (0.0, 0.0))
        figs.append(fig)
    return _pdf_bytes(figs)


def templates_dxf(nesting: Nesting, key: bool = True) -> str:
    """The templates as DXF text (R2010, mm; layers ``CUT``, ``ENGRAVE``, ``SHEET``, ``KEY``).

    Raises:
        MissingDependency: ezdxf is not installed.
    """
    try:
        import ezdxf
        from ezdxf.document import Drawing
        from ezdxf.enums import TextEntityAlignment
    except ImportError:
        raise MissingDependency("writing DXF needs ezdxf: pip install 'drystone[workshop]'") from None
    from ezdxf.filemanagement import new

    doc: Drawing = new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    doc.header["$MEASUREMENT"] = 1  # metric
    for name, colour in (("CUT", 1), ("ENGRAVE", 5), ("SHEET", 8), ("KEY", 3)):
        doc.layers.add(name, color=colour)
    msp = doc.modelspace()
    spots, key_at, items, _ = _row_layout(nesting, key)
    w, h = nesting.sheet

    def text(s: str, at: tuple[float, float], height: float, layer: str, align: Any) -> None:
        msp.add_text(s, height=height, dxfattribs={"layer": layer}).set_placement(at, align=align)

    for i, (ox, oy) in enumerate(spots):
        msp.add_lwpolyline([(ox, oy), (ox + w, oy), (ox + w, oy + h), (ox, oy + h)], close=True,
                           dxfattribs={"layer": "SHEET"})
        text(f"sheet {i + 1}/{nesting.n_sheets}: {fmt_mm(w)} x {fmt_mm(h)} mm", (ox, oy + h + 3.0), 4.0, "SHEET",
             TextEntityAlignment.BOTTOM_LEFT)
        for p in nesting.on_sheet(i):
            for lp in p.cut:
                msp.add_lwpolyline([(float(x) + ox, float(y) + oy) for x, y in lp], close=True,
                                   dxfattribs={"layer": "CUT"})
            em = _font_mm(p.label, p.label_width, min(0.14 * nesting.outlines[p.name].side, 6.0))
            text(p.label, (p.label_at[0] + ox, p.label_at[1] + oy), 0.7 * em, "ENGRAVE",
                 TextEntityAlignment.MIDDLE_CENTER)
    if key_at is not None:
        kx, ky = key_at
        for item in items:
            o = item.outline
            sx, sy = item.shift[0] + kx, item.shift[1] + ky
            for lp in o.nominal:
                msp.add_lwpolyline([(float(x) + sx, float(y) + sy) for x, y in lp], close=True,
                                   dxfattribs={"layer": "KEY"})
            em = min(0.11 * o.side, 4.0)
            for mark in side_marks(o.shape, o.side):
                px = mark.middle[0] - mark.normal[0] * 0.16 * o.side + sx
                py = mark.middle[1] - mark.normal[1] * 0.16 * o.side + sy
                text(mark.text, (px, py), 0.7 * em, "KEY", TextEntityAlignment.MIDDLE_CENTER)
            pts = np.concatenate(o.nominal) + (sx, sy)
            text(o.name, (float(pts[:, 0].mean()), float(pts[:, 1].max()) + 4.0), 3.0, "KEY",
                 TextEntityAlignment.BOTTOM_CENTER)
        for k, line in enumerate(textwrap.wrap(_KEY_LEGEND, 110)):
            text(line, (kx + 8.0, ky + 18.0 - 3.5 * k), 2.0, "KEY", TextEntityAlignment.TOP_LEFT)
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue()


def save_templates(path: str | os.PathLike[str], nesting: Nesting, key: bool = True) -> Path:
    """Write the templates to ``path`` (``.svg``, ``.pdf`` or ``.dxf``), atomically.

    Raises:
        ValueError: another suffix.
        MissingDependency: ``.dxf`` without ezdxf.
        OSError: the file cannot be written.
    """
    fmt = format_of(path, TEMPLATE_FORMATS)
    data: str | bytes
    if fmt == "svg":
        data = templates_svg(nesting, key)
    elif fmt == "pdf":
        data = templates_pdf(nesting, key)
    else:
        data = templates_dxf(nesting, key)
    return write_atomic(path, data)


# ---------------------------------------------------------------------------------------- sheets

_PANELS_PER_PAGE = 2
_PANEL_H = (A4[1] - 2 * _PAGE_MARGIN - 8.0) / _PANELS_PER_PAGE
_PANEL_TEXT_H = 44.0  # the text under a panel's drawing
_COLUMN_CHARS = 62
_FONT_PT = 6.8
_NICE_SCALES = (1, 2, 2.5, 4, 5, 10, 20, 25, 40, 50, 100, 200, 250, 500, 1000)
_GROUND = "#2f4f4f"
_PLACED = "#d9d9d9"


def _hand_colour(hand: int) -> str:
    return ROBOT_COLOURS[hand % len(ROBOT_COLOURS)]


def _scale_for(extent: tuple[float, float, float, float], box: tuple[float, float]) -> float:
    """The smallest nice scale denominator with which ``extent`` (mm) fits ``box`` (mm of paper)."""
    w, h = extent[2] - extent[0], extent[3] - extent[1]
    for d in _NICE_SCALES:
        if w / d <= box[0] and h / d <= box[1]:
            return float(d)
    return float(max(w / box[0], h / box[1]))


def _tick_step(span: float) -> float:
    for step in (10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 5000):
        if span / step <= 8:
            return float(step)
    return 10000.0


def _scale_text(d: float) -> str:
    return f"1:{d:g}" if d >= 1 else f"{1 / d:g}:1"


def _drawing_axes(fig: Figure, plan: AssemblyPlan, box: tuple[float, float, float, float],
                  page: tuple[float, float]) -> tuple[Axes, float]:
    """Axes in ``box = (x, y, w, h)`` mm of the page whose data are mm from ``O`` at a nice scale."""
    pad = 0.5 * plan.side
    x0, y0, x1, y1 = plan.extent()
    ext = (x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    bx, by, bw, bh = box
    d = _scale_for(ext, (bw - 12.0, bh - 10.0))
    aw, ah = (ext[2] - ext[0]) / d, (ext[3] - ext[1]) / d
    left, bottom = bx + 10.0 + (bw - 12.0 - aw) / 2, by + bh - 3.0 - ah  # top-aligned
    ax = fig.add_axes((left / page[0], bottom / page[1], aw / page[0], ah / page[1]))
    ax.set_xlim(ext[0], ext[2])
    ax.set_ylim(ext[1], ext[3])
    step = _tick_step(max(ext[2] - ext[0], ext[3] - ext[1]))
    ax.set_xticks(np.arange(np.ceil(ext[0] / step) * step, ext[2] + 1e-9, step))
    ax.set_yticks(np.arange(np.ceil(ext[1] / step) * step, ext[3] + 1e-9, step))
    ax.tick_params(labelsize=5.0, length=2.0, width=0.4, pad=1.0)
    ax.grid(True, lw=0.2, color="#e0e0e0")
    ax.set_axisbelow(True)
    for spine in ax.spines.values():
        spine.set_linewidth(0.4)
    ax.set_xlabel(f"mm from O, scale {_scale_text(d)}", fontsize=5.0, labelpad=1.0)
    return ax, d


def _draw_state(ax: Axes, plan: AssemblyPlan, upto: int, step: AssemblyStep | None) -> None:
    """Grounds, the blocks of panels ``1..upto`` (the last highlighted when ``step``), holds, arrows."""
    for g in plan.grounds:
        for tri in g:
            ax.add_patch(Polygon(tri, closed=True, facecolor=_GROUND, edgecolor=_GROUND, lw=0.3))
    for s in plan.steps[:upto]:
        new = step is not None and s.panel == step.panel
        face = _hand_colour(s.hand) if new else _PLACED
        ax.add_patch(Polygon(s.outline, closed=True, facecolor=face, edgecolor="black", lw=0.9 if new else 0.4))
        ax.text(s.centre[0], s.centre[1] - 0.22 * plan.side, f"B{s.block + 1}", ha="center", va="center",
                fontsize=5.5, color="black", fontweight="bold" if new else "normal")
    x0, _, x1, _ = plan.extent()
    for i, g in enumerate(plan.grounds):
        seen = [tri for tri in g if x0 - 1e-6 <= tri[:, 0].mean() <= x1 + 1e-6]
        if seen:
            mid = np.concatenate(seen).mean(axis=0)
            ax.text(float(mid[0]), float(np.concatenate(seen)[:, 1].min()) - 0.1 * plan.side, f"ground {i}",
                    ha="center", va="top", fontsize=5.0, color=_GROUND)
    ax.plot([0.0], [0.0], marker="+", color="red", ms=6, mew=0.8)
    ax.text(0.0, 0.0, " O", color="red", fontsize=6, ha="left", va="bottom")
    if step is None:
        return
    ax.plot([step.corner[0]], [step.corner[1]], marker="o", ms=3.5, mfc="none", mec="red", mew=0.8)
    by_block = {s.block: s for s in plan.steps}
    for f in step.forces:
        s = by_block[f.block]
        cx, cy = s.centre
        ax.add_patch(Circle((cx, cy), 0.09 * plan.side, facecolor=_hand_colour(f.hand), edgecolor="black", lw=0.4))
        ax.text(cx, cy, hand_name(f.hand).split()[-1], ha="center", va="center", fontsize=4.5)
        fx, fy = f.block_weights
        length = 0.7 * plan.side * float(np.hypot(fx, fy))
        if length > 0.05 * plan.side:
            ux, uy = fx * 0.7 * plan.side, fy * 0.7 * plan.side
            ax.add_patch(FancyArrow(cx, cy, ux, uy, width=0.03 * plan.side, head_width=0.12 * plan.side,
                                    head_length=0.12 * plan.side, length_includes_head=True,
                                    color="black", lw=0))


def _force_text(f: HandForce) -> str:
    def part(v: float, pos: str, neg: str, unit: str) -> str:
        return f"{abs(v):.2f}{unit} {pos if v >= 0 else neg}"

    if f.newtons is not None:
        fx, fy = f.newtons
        grams = float(np.hypot(fx, fy)) / 9.80665 * 1000.0
        text = f"{part(fy, 'up', 'down', ' N')}, {part(fx, 'right', 'left', ' N')} (~{grams:.0f} g)"
    else:
        fx, fy = f.block_weights
        text = f"{part(fy, 'up', 'down', ' W')}, {part(fx, 'right', 'left', ' W')}"
    if abs(f.torque_units) > 1e-9:
        text += f", twist {f.torque_nm:.3f} N·m" if f.torque_nm is not None else f", twist {f.torque_units:.3f}"
    return text


def step_lines(plan: AssemblyPlan, step: AssemblyStep) -> list[tuple[str, str | None]]:
    """The text of a panel: ``(line, gid)`` pairs (``gid`` names the lines a reader may look up:
    ``panel-K-corner``, ``panel-K-centre``)."""
    n = len(plan.steps)
    k = step.panel
    out: list[tuple[str, str | None]] = [
        (f"Step {k} of {n}" + (f"  (episode step {step.step})" if step.step != k else ""), None),
        (f"{hand_name(step.hand)} places B{step.block + 1}, a {step.shape}", None),
        (f"corner ({step.corner[0]:.1f}, {step.corner[1]:.1f}) mm", f"panel-{k}-corner"),
        (f"centre ({step.centre[0]:.1f}, {step.centre[1]:.1f}) mm", f"panel-{k}-centre"),
    ]
    for hand, block in step.released_before:
        out.append((f"before: {hand_name(hand)} lets go of B{block + 1}", None))
    if not step.held:
        out.append((f"{hand_name(step.hand)} lets go of it at once", None))
    if step.holds:
        out.append(("holding (force on the block at its centre):", None))
    by_hand = {f.hand: f for f in step.forces}
    for h in step.holds:
        out.append((f" {hand_name(h.hand)}: B{h.block + 1}", None))
        if h.hand in by_hand:
            out.append((f"   {_force_text(by_hand[h.hand])}", None))
        if step.success:
            when = "then let go: done"
        elif h.until is None:
            when = "keep holding to the end"
        elif h.until > n:
            when = "keep holding; let go after the last step"
        else:
            when = f"keep holding until step {h.until}"
        if h.may_let_go and not step.success:
            when += " (could let go now)"
        out.append((f"   {when}", None))
    if not step.stands:
        out.append(("! the simulator says this state does not stand", None))
    if step.success:
        out.append(("every hand lets go: the structure stands on its own", None))
    return out


def _draw_panel(fig: Figure, mm: Transform, plan: AssemblyPlan, step: AssemblyStep,
                box: tuple[float, float, float, float], page: tuple[float, float]) -> None:
    bx, by, bw, bh = box
    frame = Polygon([(bx, by), (bx + bw, by), (bx + bw, by + bh), (bx, by + bh)], closed=True, fill=False,
                    edgecolor="#bbbbbb", lw=0.4, transform=mm)
    fig.add_artist(frame)
    ax, _ = _drawing_axes(fig, plan, (bx, by + _PANEL_TEXT_H, bw, bh - _PANEL_TEXT_H), page)
    ax.set_gid(f"panel-{step.panel}")
    _draw_state(ax, plan, step.panel, step)
    text_top = min(by + _PANEL_TEXT_H, ax.get_position().y0 * page[1] - 9.0)
    lines = step_lines(plan, step)
    split = next((i for i, (line, _) in enumerate(lines) if line.startswith("holding")), len(lines))
    columns = (lines[:split], lines[split:])
    for c, column in enumerate(columns):
        y = text_top
        tx = bx + 4.0 + c * (bw / 2)
        for line, gid in column:
            first = line.startswith("Step ")
            for j, piece in enumerate(textwrap.wrap(line, _COLUMN_CHARS, subsequent_indent="     ") or [""]):
                t = fig.text(tx, y, piece, transform=mm, ha="left", va="top",
                             fontsize=_FONT_PT + (2.0 if first else 0), fontweight="bold" if first else "normal")
                if gid is not None and j == 0:
                    t.set_gid(gid)
                y -= 4.6 if first else 3.2


def _pieces_note(plan: AssemblyPlan) -> list[str]:
    from drystone.sim.shapes import catalogue

    shapes = []
    for name in plan.bill:
        try:
            shapes.append(catalogue(name))
        except ValueError:
            continue
    lines = []
    for group in piece_groups(shapes):
        if len(group) > 1:
            total = sum(plan.bill[n] for n in group)
            lines.append(f"{', '.join(group)} are one piece turned or flipped: {total} of it in all")
    return lines


def cover_lines(plan: AssemblyPlan, templates_command: str) -> list[str]:
    """The text of the cover page, one entry per paragraph."""
    bill = ", ".join(f"{name} x{n}" for name, n in plan.bill.items())
    n_blocks = sum(plan.bill.values())
    mass = ""
    if plan.cell_mass is not None and plan.newtons_per_unit is not None:
        mass = (f"Forces in newtons for {plan.cell_mass * 1000:g} g per triangle "
                f"(1 simulator unit = {plan.newtons_per_unit:.4g} N); '~g' is the same force as the weight "
                "of that many grams. ")
    else:
        mass = ("Forces in W, the weight of the block held (give --block-mass for newtons). ")
    lines = [
        f"Bill of materials: {n_blocks} blocks: {bill}. " + " ".join(_pieces_note(plan)),
        f"Cut them: {templates_command}",
        (f"Side length {fmt_mm(plan.side)} mm. Coordinates are mm from O, the top corner of ground 0 "
         "facing ground 1 (the edge of the gap): x to the right, y up. A block's corner is its lowest vertex "
         "(the leftmost of the lowest); its centre is its centroid, where a hand holds it."),
        (f"Friction: the plan needs blocks with a friction coefficient of at least {plan.friction:g} "
         "(measure it on an inclined plane: the tangent of the angle at which a block starts to slide on "
         f"another); contacts were checked {plan.kernel * 50:g}% of a side inside each corner."),
        (mass + "A hand pushes its block at the centre "
         "without twisting it. The forces are the simulator's equilibrium with the least total force "
         "(contacts and hands together), one of many: hands often carry a block's whole weight where "
         "less would do. A hand 'could let go now' when the structure stands without it."),
        (f"Hands: {', '.join(hand_name(h) for h in range(plan.robots))} (the robots of the plan). "
         "Build the grounds exactly as drawn (their triangles at real size): blocks may reach beside and "
         "below a ground's top."),
    ]
    if plan.outcome != "success":
        lines.append(f"Note: the episode is {plan.outcome}: the structure does not stand on its own at the end.")
    return lines


def _ground_lines(plan: AssemblyPlan) -> list[str]:
    out = []
    for i, g in enumerate(plan.grounds):
        pts = np.concatenate(g)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        out.append(f"ground {i}: {len(g)} triangle(s), x {lo[0]:.1f} to {hi[0]:.1f} mm, "
                   f"y {lo[1]:.1f} to {hi[1]:.1f} mm")
    return out


def _draw_cover(fig: Figure, mm: Transform, plan: AssemblyPlan, box: tuple[float, float, float, float],
                page: tuple[float, float], templates_command: str) -> None:
    bx, by, bw, bh = box
    fig.text(bx, by + bh, f"Assembly sheet: {plan.title}", transform=mm, ha="left", va="top", fontsize=13,
             fontweight="bold")
    y = by + bh - 9.0
    for para in [*cover_lines(plan, templates_command), *_ground_lines(plan)]:
        wrapped = textwrap.wrap(para, 118)
        fig.text(bx, y, "\n".join(wrapped), transform=mm, ha="left", va="top", fontsize=_FONT_PT, linespacing=1.35)
        y -= 3.3 * len(wrapped) + 1.6
    ax, _ = _drawing_axes(fig, plan, (bx, by, bw, y - by - 4.0), page)
    ax.set_gid("overview")
    ax.set_title("the finished structure (blocks numbered in placement order)", fontsize=6.5, pad=3)
    _draw_state(ax, plan, len(plan.steps), None)


def _pages(plan: AssemblyPlan, templates_command: str, one_page: bool, dpi: float) -> list[Figure]:
    inner_w = A4[0] - 2 * _PAGE_MARGIN
    cover_h = A4[1] - 2 * _PAGE_MARGIN
    n = len(plan.steps)
    figs: list[Figure] = []
    if one_page:
        size = (A4[0], 2 * _PAGE_MARGIN + cover_h + 4.0 + n * _PANEL_H)
        fig, mm = _figure(size, dpi)
        _draw_cover(fig, mm, plan, (_PAGE_MARGIN, size[1] - _PAGE_MARGIN - cover_h, inner_w, cover_h), size,
                    templates_command)
        top = size[1] - _PAGE_MARGIN - cover_h - 4.0
        for i, st in enumerate(plan.steps):
            _draw_panel(fig, mm, plan, st, (_PAGE_MARGIN, top - (i + 1) * _PANEL_H, inner_w, _PANEL_H - 2.0), size)
        return [fig]
    fig, mm = _figure(A4, dpi)
    _draw_cover(fig, mm, plan, (_PAGE_MARGIN, _PAGE_MARGIN, inner_w, cover_h), A4, templates_command)
    figs.append(fig)
    pages = (n + _PANELS_PER_PAGE - 1) // _PANELS_PER_PAGE
    for p in range(pages):
        fig, mm = _figure(A4, dpi)
        top = A4[1] - _PAGE_MARGIN
        fig.text(_PAGE_MARGIN, top, f"{plan.title}: steps {p * _PANELS_PER_PAGE + 1}-"
                 f"{min(n, (p + 1) * _PANELS_PER_PAGE)} of {n}  (page {p + 2}/{pages + 1})", transform=mm,
                 ha="left", va="top", fontsize=7, color="#555555")
        for j, st in enumerate(plan.steps[p * _PANELS_PER_PAGE:(p + 1) * _PANELS_PER_PAGE]):
            _draw_panel(fig, mm, plan, st, (_PAGE_MARGIN, top - 8.0 - (j + 1) * _PANEL_H, inner_w, _PANEL_H - 2.0), A4)
        figs.append(fig)
    return figs


def templates_command(plan: AssemblyPlan, output: str = "blocks.svg") -> str:
    """The ``drystone templates`` command that cuts the plan's blocks at its side length."""
    shapes = ",".join(f"{name}:{n}" for name, n in plan.bill.items())
    return f"drystone templates --shapes {shapes} --side {fmt_mm(plan.side)}mm -o {output}"


def sheet_page_count(plan: AssemblyPlan) -> int:
    """Pages of the PDF sheet: the cover and one page per 3 panels."""
    return 1 + (len(plan.steps) + _PANELS_PER_PAGE - 1) // _PANELS_PER_PAGE


def sheet_pdf(plan: AssemblyPlan) -> bytes:
    """The assembly sheet as PDF bytes: an A4 cover (bill of materials, conventions, the finished
    structure), then 3 step panels per A4 page."""
    return _pdf_bytes(_pages(plan, templates_command(plan), one_page=False, dpi=100.0))


def sheet_svg(plan: AssemblyPlan) -> str:
    """The assembly sheet as one long SVG page (A4 wide), text kept as text, panels ``id="panel-K"``."""
    fig = _pages(plan, templates_command(plan), one_page=True, dpi=100.0)[0]
    w, h = (float(v) * 25.4 for v in fig.get_size_inches())
    return _svg_text(fig, (w, h), fonttype="none")


def sheet_png(plan: AssemblyPlan, page: int = 1, dpi: float = 100.0) -> bytes:
    """Page ``page`` (1-based, as in the PDF) of the assembly sheet as PNG bytes at ``dpi``.

    Raises:
        ValueError: no such page, or ``dpi`` outside 20..600.
    """
    n = sheet_page_count(plan)
    if not 1 <= page <= n:
        raise ValueError(f"the sheet has pages 1..{n}, not {page}")
    if not 20 <= dpi <= 600:
        raise ValueError(f"dpi must be in 20..600, got {dpi:g}")
    figs = _pages(plan, templates_command(plan), one_page=False, dpi=dpi)
    return png_bytes(figs[page - 1])


def save_sheet(path: str | os.PathLike[str], plan: AssemblyPlan, page: int = 1, dpi: float = 100.0) -> Path:
    """Write the assembly sheet to ``path`` (``.pdf``, ``.svg``, or ``.png`` for one ``page``), atomically.

    Raises:
        ValueError: another suffix, or a bad page or dpi for a PNG.
        OSError: the file cannot be written.
    """
    fmt = format_of(path, SHEET_FORMATS)
    data: str | bytes
    if fmt == "pdf":
        data = sheet_pdf(plan)
    elif fmt == "svg":
        data = sheet_svg(plan)
    else:
        data = sheet_png(plan, page, dpi)
    return write_atomic(path, data)


__all__ = [
    "CUT_COLOUR",
    "ENGRAVE_COLOUR",
    "SHEET_FORMATS",
    "TEMPLATE_FORMATS",
    "KeyItem",
    "MissingDependency",
    "cover_lines",
    "format_of",
    "key_layout",
    "save_sheet",
    "save_templates",
    "sheet_page_count",
    "sheet_pdf",
    "sheet_png",
    "sheet_svg",
    "step_lines",
    "templates_command",
    "templates_dxf",
    "templates_pdf",
    "templates_svg",
]
