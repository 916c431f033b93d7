"""Figures of an exact pixel size, drawn with the Agg canvas (no display, no pyplot, no global state).

PNG output is exactly ``width × height`` pixels.  SVG output has ``width="{w}px" height="{h}px"`` and
a view box in points, so that it looks like the PNG at the same ``dpi``.  Metadata that names the
software (and a web address) is left out of both.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from drystone.sim.atomic import write_atomic

FORMATS = ("png", "svg")
"""File formats of a still picture."""


def check_size(size: tuple[int, int], dpi: float) -> None:
    """Raise ``ValueError`` unless ``size`` is two integers in 16..8192 and ``dpi`` in 10..1000."""
    w, h = size
    if not all(isinstance(v, (int, np.integer)) and 16 <= v <= 8192 for v in (w, h)):
        raise ValueError(f"the size must be two integers in 16..8192 pixels, got {w}x{h}")
    if not 10 <= dpi <= 1000:
        raise ValueError(f"dpi must be in 10..1000, got {dpi}")


def new_figure(size: tuple[int, int], dpi: float, background: str = "white") -> Figure:
    """A figure of ``size = (width, height)`` pixels at ``dpi``, attached to an Agg canvas."""
    check_size(size, dpi)
    w, h = size
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, facecolor=background)
    FigureCanvasAgg(fig)
    return fig


def rgba(fig: Figure) -> np.ndarray:
    """Draw ``fig`` and return its pixels, ``[height, width, 4]`` uint8 (a copy)."""
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)
    canvas.draw()  # type: ignore[no-untyped-call]
    return np.asarray(canvas.buffer_rgba()).copy()  # type: ignore[no-untyped-call]


def png_bytes(fig: Figure) -> bytes:
    """The figure as PNG bytes, at its own size and dpi, without software metadata."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=fig.dpi, facecolor=fig.get_facecolor(), metadata={"Software": None})
    return buf.getvalue()


_SVG_SIZE = re.compile(r'(<svg[^>]*?)\swidth="[^"]*"\s+height="[^"]*"', re.DOTALL)


def svg_text(fig: Figure) -> str:
    """The figure as SVG text whose ``width``/``height`` are the figure's size in pixels."""
    buf = io.StringIO()
    fig.savefig(
        buf,
        format="svg",
        facecolor=fig.get_facecolor(),
        metadata={"Creator": None, "Date": None, "Format": None, "Type": None},
    )
    text = buf.getvalue()
    w, h = (round(float(v)) for v in fig.get_size_inches() * fig.dpi)
    return _SVG_SIZE.sub(lambda m: f'{m.group(1)} width="{w}px" height="{h}px"', text, count=1)


def format_of(path: str | os.PathLike[str], allowed: tuple[str, ...] = FORMATS) -> str:
    """The output format named by ``path``'s suffix.

    Raises:
        ValueError: the suffix is not one of ``allowed``.
    """
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in allowed:
        raise ValueError(
            f"cannot write {os.fspath(path)!r}: the file name must end in "
            + " or ".join(f".{a}" for a in allowed)
        )
    return suffix


def save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` to ``path`` (``.png`` or ``.svg``), atomically.

    Raises:
        ValueError: another suffix.
        OSError: the file cannot be written.
    """
    fmt = format_of(path)
    data: str | bytes = png_bytes(fig) if fmt == "png" else svg_text(fig)
    return write_atomic(path, data)
