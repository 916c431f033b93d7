"""The gap buckets of the thesis's results (DESIGN.md §7): the one home of their bounds and labels.

Learning results are reported per difficulty bucket of the gap (in side lengths): easy 1–4, hard 5–7,
extreme 8–10, and the 11–19 of exp 5.3.  :data:`GAP_BUCKETS` lists them; :func:`rates_by_bucket` turns
per-gap success rates into per-bucket ones (the mean over the bucket's gaps that have a rate, as
``eval.csv`` records them under the bucket's :attr:`GapBucket.key`).

Example::

    >>> [b.key for b in GAP_BUCKETS]
    ['1-4', '5-7', '8-10', '11-19']
    >>> rates_by_bucket({1: 1.0, 2: 0.5, 6: 0.0})
    {'1-4': 0.75, '5-7': 0.0}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np


class GapBucket(NamedTuple):
    """One bucket of gaps, ``lo`` to ``hi`` inclusive (side lengths).

    It unpacks as ``(label, lo, hi)``, the form :func:`drystone.render.plots.success_by_gap` takes.

    Attributes:
        label: the figures' label, e.g. ``"easy 1–4"``.
        lo: first gap of the bucket.
        hi: last gap of the bucket.
    """

    label: str
    lo: int
    hi: int

    @property
    def key(self) -> str:
        """``"lo-hi"`` (ASCII hyphen): the bucket's name in ``eval.csv``, ``drystone eval --json`` and
        the sweep's ``summary.json``."""
        return f"{self.lo}-{self.hi}"

    @property
    def span(self) -> str:
        """``"lo–hi"`` (en dash): the bucket in table headers."""
        return f"{self.lo}–{self.hi}"

    def holds(self, gap: int) -> bool:
        """``lo <= gap <= hi``."""
        return self.lo <= gap <= self.hi


GAP_BUCKETS: tuple[GapBucket, ...] = (
    GapBucket("easy 1–4", 1, 4),
    GapBucket("hard 5–7", 5, 7),
    GapBucket("extreme 8–10", 8, 10),
    GapBucket("extreme 11–19", 11, 19),
)
"""The thesis's difficulty buckets: easy, hard, extreme, and exp 5.3's 11–19."""

BUCKET_KEYS: tuple[str, ...] = tuple(b.key for b in GAP_BUCKETS)
"""``("1-4", "5-7", "8-10", "11-19")``: the buckets' keys, in order."""


def rates_by_bucket(rates: Mapping[int, float], buckets: Sequence[GapBucket] = GAP_BUCKETS) -> dict[str, float]:
    """Per-bucket success rates from per-gap ones.

    Args:
        rates: gap → success rate in ``[0, 1]`` (only the gaps that were evaluated).
        buckets: the buckets (default :data:`GAP_BUCKETS`).

    Returns:
        bucket key (``"1-4"``, …) → the mean of the rates of its gaps, in the order of ``buckets``; a
        bucket without any evaluated gap is left out.
    """
    out: dict[str, float] = {}
    for b in buckets:
        inside = [float(r) for g, r in rates.items() if b.holds(int(g))]
        if inside:
            out[b.key] = float(np.mean(inside))
    return out


__all__ = ["BUCKET_KEYS", "GAP_BUCKETS", "GapBucket", "rates_by_bucket"]
