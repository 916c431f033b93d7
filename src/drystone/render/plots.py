"""Result plots that the learning and planning issues use (DESIGN.md §7), as PNG or SVG.

* :func:`plot_success_by_gap` — success rate per difficulty bucket as stacked bars, each bar split
  into the contributions of the single gaps of the bucket (thesis Fig. 25 and 31);
* :func:`plot_metric_curves` — a metric against training steps, one line per method: the mean over
  seeds with a shaded band from the minimum to the maximum (thesis Fig. 36–38).

The aggregation is done by :func:`success_by_gap` and :func:`band`, which are plain numpy and tested
on their own.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from numpy.typing import ArrayLike

from drystone.game import GAP_BUCKETS as GAP_BUCKETS  # the thesis's buckets (drystone.tasks.buckets): (label, lo, hi)
from drystone.render import _figure
from drystone.sim.types import FloatArray

Counts = Mapping[int, tuple[int, int]]
"""Per gap: ``(successes, episodes)``."""


@dataclass(frozen=True)
class BucketRates:
    """Success of one method in one bucket.

    Attributes:
        label: bucket label.
        gaps: the bucket's gaps that have episodes.
        parts: ``[len(gaps)]`` successes at each gap divided by the bucket's episodes (they sum to the rate).
        rate: successes / episodes over the bucket (``nan`` when it has no episodes).
        episodes: episodes in the bucket.
    """

    label: str
    gaps: tuple[int, ...]
    parts: FloatArray
    rate: float
    episodes: int


def success_by_gap(
    counts: Counts, buckets: Sequence[tuple[str, int, int]] = GAP_BUCKETS
) -> list[BucketRates]:
    """Aggregate ``counts`` (gap → (successes, episodes)) into ``buckets``.

    Raises:
        ValueError: negative counts, or more successes than episodes.

    Example::

        >>> r = success_by_gap({1: (9, 10), 2: (5, 10), 6: (0, 4)})
        >>> [(b.label, round(b.rate, 3), b.parts.round(3).tolist()) for b in r[:2]]
        [('easy 1–4', 0.7, [0.45, 0.25]), ('hard 5–7', 0.0, [0.0])]
    """
    for gap, (ok, n) in counts.items():
        if n < 0 or ok < 0 or ok > n:
            raise ValueError(f"gap {gap}: {ok} successes out of {n} episodes is not a count")
    out = []
    for label, lo, hi in buckets:
        gaps = tuple(sorted(g for g, (_, n) in counts.items() if lo <= g <= hi and n > 0))
        total = sum(counts[g][1] for g in gaps)
        if total == 0:
            out.append(BucketRates(label, (), np.zeros(0), float("nan"), 0))
            continue
        parts = np.array([counts[g][0] / total for g in gaps], dtype=np.float64)
        out.append(BucketRates(label, gaps, parts, float(parts.sum()), total))
    return out


def plot_success_by_gap(
    results: Mapping[str, Counts],
    path: str | os.PathLike[str],
    buckets: Sequence[tuple[str, int, int]] = GAP_BUCKETS,
    size: tuple[int, int] = (900, 420),
    dpi: float = 100.0,
    title: str = "",
) -> Path:
    """Stacked bars of the success rate per bucket for every method of ``results`` (thesis Fig. 25).

    Args:
        results: method label → gap → ``(successes, episodes)``.
        path: ``.png`` or ``.svg``.
        buckets: ``(label, first gap, last gap)`` of each group of bars.
        size: pixels; ``dpi`` as for pictures.

    Each group is a bucket, each bar a method, and each bar is split into the gaps of the bucket
    (colour = gap, legend at the right); a bucket without episodes shows "n/a".  The buckets' names
    are above the bars, the methods' below them (slanted when there are many, and the bars raised
    until they fit).
    """
    _figure.format_of(path)
    return _figure.save(success_by_gap_figure(results, buckets, size, dpi, title), path)


_NAME_SIZE = 7
"""Font size (points) of the method names under the bars."""


def success_by_gap_figure(
    results: Mapping[str, Counts],
    buckets: Sequence[tuple[str, int, int]] = GAP_BUCKETS,
    size: tuple[int, int] = (900, 420),
    dpi: float = 100.0,
    title: str = "",
) -> Figure:
    """The figure :func:`plot_success_by_gap` writes (drawn on an Agg canvas, not saved)."""
    fig = _figure.new_figure(size, dpi)
    ax = fig.add_axes((0.08, 0.2, 0.76, 0.7 if title else 0.75))
    labels = list(results)
    agg = {m: success_by_gap(results[m], buckets) for m in labels}
    all_gaps = sorted({g for m in labels for b in agg[m] for g in b.gaps})
    cmap = mpl.colormaps["viridis"]
    colour = {g: cmap(i / max(len(all_gaps) - 1, 1)) for i, g in enumerate(all_gaps)}
    n = max(len(labels), 1)
    width = 0.8 / n
    ticks, ticklabels = [], []
    for bi, (blabel, _, _) in enumerate(buckets):
        for mi, m in enumerate(labels):
            x = bi + (mi - (n - 1) / 2) * width
            br = agg[m][bi]
            ticks.append(x)
            ticklabels.append(m)
            if br.episodes == 0:
                ax.text(x, 0.01, "n/a", ha="center", va="bottom", fontsize=7, color="#666666", rotation=90)
                continue
            bottom = 0.0
            for g, part in zip(br.gaps, br.parts):
                ax.bar(
                    x, part, width * 0.92, bottom=bottom, color=colour[g], edgecolor="white", linewidth=0.5
                )
                bottom += float(part)
            ax.text(x, bottom + 0.01, f"{br.rate:.0%}", ha="center", va="bottom", fontsize=7 if n <= 5 else 6)
    # the buckets' names above the bars (below them, the rotated method names of many bars would run
    # into them)
    top = ax.secondary_xaxis("top")
    top.set_xticks(range(len(buckets)), [b[0] for b in buckets], fontsize=9)
    top.tick_params(length=0)
    top.spines["top"].set_visible(False)
    ax.set_xticks(ticks)
    # slanted when there are many bars, steeper the narrower they are: neighbouring names are parallel
    # lines whose baselines must be a line height (1.2 em) apart
    spacing_px = ax.get_position().width * fig.bbox.width * width / len(buckets)
    em_px = _NAME_SIZE * fig.dpi / 72
    rotation = 0 if n <= 2 else next(
        (a for a in (30, 45, 60) if spacing_px * np.sin(np.radians(a)) >= 1.2 * em_px), 90
    )
    ax.set_xticklabels(ticklabels, fontsize=_NAME_SIZE, rotation=rotation, ha="right" if rotation else "center",
                       rotation_mode="anchor" if rotation else "default")
    ax.set_xlim(-0.5, len(buckets) - 0.5)
    ax.set_ylim(0.0, 1.08)
    ax.set_ylabel("success rate")
    ax.spines[["top", "right"]].set_visible(False)
    if title:
        ax.set_title(title, fontsize=10, pad=18)
    handles = [Patch(color=colour[g], label=f"gap {g}") for g in all_gaps]
    if handles:
        fig.legend(
            handles=handles,
            loc="center right",
            fontsize=7,
            frameon=False,
            ncols=1 if len(handles) <= 12 else 2,
        )
    _fit_labels(fig, ax)
    return fig


def _fit_labels(fig: Figure, ax: Axes, pad_px: float = 6.0) -> None:
    """Move the bottom of ``ax`` up (keeping its top) and its left edge right (keeping its right edge)
    so that its x tick labels lie inside ``fig``, ``pad_px`` from the edges; margins already wide
    enough are kept, and the axes never shrink below half their size."""
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    boxes = [t.get_window_extent(renderer) for t in ax.get_xticklabels() if t.get_text()]
    if not boxes:
        return
    x0, y0, w, h = ax.get_position().bounds
    up = max(0.0, pad_px - min(b.y0 for b in boxes)) / fig.bbox.height
    right = max(0.0, pad_px - min(b.x0 for b in boxes)) / fig.bbox.width
    if up or right:
        up, right = min(up, h * 0.5), min(right, w * 0.5)
        ax.set_position((x0 + right, y0 + up, w - right, h - up))


Curve = tuple[ArrayLike, ArrayLike]
"""One seed's curve: ``(x, y)`` of equal length, ``x`` increasing (e.g. environment steps)."""


def band(
    curves: Sequence[Curve], points: int | None = None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Mean and min–max over seeds of ``curves``, on a common x grid.

    The curves are linearly interpolated onto the x values of all curves that lie in the range every
    curve covers (or onto ``points`` evenly spaced values of that range).

    Returns:
        ``(x, mean, lo, hi)``, each ``[k]``.

    Raises:
        ValueError: no curves, mismatched lengths, or curves whose x ranges do not overlap.

    Example::

        >>> x, mean, lo, hi = band([([0, 2], [0.0, 2.0]), ([0, 1, 2], [1.0, 1.0, 1.0])])
        >>> x.tolist(), mean.tolist(), lo.tolist(), hi.tolist()
        ([0.0, 1.0, 2.0], [0.5, 1.0, 1.5], [0.0, 1.0, 1.0], [1.0, 1.0, 2.0])
    """
    if not curves:
        raise ValueError("band() needs at least one curve")
    xs, ys = [], []
    for i, (x, y) in enumerate(curves):
        xa, ya = np.asarray(x, dtype=np.float64).ravel(), np.asarray(y, dtype=np.float64).ravel()
        if len(xa) != len(ya) or len(xa) == 0:
            raise ValueError(
                f"curve {i}: x and y must be non-empty and of equal length ({len(xa)} vs {len(ya)})"
            )
        order = np.argsort(xa, kind="stable")
        xs.append(xa[order])
        ys.append(ya[order])
    start = max(float(x[0]) for x in xs)
    stop = min(float(x[-1]) for x in xs)
    if start > stop:
        raise ValueError("the curves' x ranges do not overlap")
    if points is not None:
        grid = np.linspace(start, stop, max(int(points), 2)) if stop > start else np.array([start])
    else:
        grid = np.unique(np.concatenate(xs))
        grid = grid[(grid >= start) & (grid <= stop)]
    stack = np.stack([np.interp(grid, x, y) for x, y in zip(xs, ys)])
    return grid, stack.mean(axis=0), stack.min(axis=0), stack.max(axis=0)


def plot_metric_curves(
    panels: Mapping[str, Mapping[str, Sequence[Curve]]],
    path: str | os.PathLike[str],
    xlabel: str = "environment steps",
    ylabel: str = "",
    size: tuple[int, int] = (1000, 320),
    dpi: float = 100.0,
    points: int | None = 200,
    ylim: tuple[float, float] | None = None,
) -> Path:
    """Metric curves, one panel per metric: mean over seeds with a min–max band (thesis Fig. 36–38).

    Args:
        panels: panel title → method label → the seeds' curves ``(x, y)``.
        path: ``.png`` or ``.svg``.
        xlabel, ylabel: axis labels (``ylabel`` on the first panel).
        points: x values per band (``None``: the union of the curves' x values).
        ylim: common y range (default: each panel's own).
    """
    _figure.format_of(path)
    if not panels:
        raise ValueError("plot_metric_curves() needs at least one panel")
    fig = _figure.new_figure(size, dpi)
    k = len(panels)
    methods = list(dict.fromkeys(m for p in panels.values() for m in p))
    cycle = mpl.colormaps["tab10"]
    colour = {m: cycle(i % 10) for i, m in enumerate(methods)}
    axes = fig.subplots(1, k, squeeze=False)[0]
    for ax, (title, curves) in zip(axes, panels.items()):
        for m, seeds in curves.items():
            x, mean, lo, hi = band(seeds, points)
            ax.fill_between(x, lo, hi, color=colour[m], alpha=0.25, linewidth=0)
            ax.plot(x, mean, color=colour[m], lw=1.5, label=f"{m} ({len(seeds)} seeds)")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.tick_params(labelsize=8)
        ax.spines[["top", "right"]].set_visible(False)
        if ylim is not None:
            ax.set_ylim(*ylim)
    if ylabel:
        axes[0].set_ylabel(ylabel, fontsize=9)
    axes[0].legend(fontsize=7, frameon=False)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.16, top=0.88, wspace=0.25)
    return _figure.save(fig, path)
