"""The per-bucket success table of learning results: the one place it is written.

:func:`bucket_table` makes the Markdown table of ``docs/figures/learning-tables.md``
(:func:`drystone.train.report.write_tables`) and of a sweep's ``summary.md``
(:func:`drystone.scale.sweep.write_summary`): one row per run label, and per policy and gap bucket
(:data:`drystone.tasks.buckets.GAP_BUCKETS`) the mean over the label's runs (seeds) of each run's bucket
success rate — the mean of its evaluated gaps' rates — with the min–max over runs when there are several.
Its rows come from anything shaped like a :class:`TableRun`: a run directory read back
(:class:`drystone.train.experiments.RunSummary`) or condensed results (:class:`RunRates`).

Example::

    >>> runs = [RunRates("sac", 100, 60.0, {"greedy": {1: 1.0, 2: 0.5}}),
    ...         RunRates("sac", 300, 180.0, {"greedy": {1: 0.0, 2: 0.5, 5: 0.0}})]
    >>> print(bucket_table(runs, policies=("greedy",)))
    | run | seeds | env steps | train min | greedy 1–4 | greedy 5–7 | greedy 8–10 | greedy 11–19 |
    |---|---:|---:|---:|---:|---:|---:|---:|
    | sac | 2 | 200 | 2.0 | 50 % (25–75) | 0 % | — | — |
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from drystone.tasks.buckets import GAP_BUCKETS, GapBucket, rates_by_bucket

POLICY_HEADS = {"greedy": "greedy", "stochastic": "stoch."}
"""Policy name → its word in the table's header."""


class TableRun(Protocol):
    """One run as the table needs it."""

    @property
    def label(self) -> str:
        """The row it belongs to (preset, or preset+tag)."""
        ...

    @property
    def env_steps(self) -> int:
        """Environment steps of the run."""
        ...

    @property
    def wall_s(self) -> float:
        """Training time of the run (s)."""
        ...

    def gap_rates(self, policy: str) -> Mapping[int, float]:
        """Gap → final success rate of ``policy`` (``"greedy"`` or ``"stochastic"``); empty if not evaluated."""
        ...


@dataclass(frozen=True)
class RunRates:
    """A :class:`TableRun` from plain numbers.

    Attributes:
        label: the row.
        env_steps: environment steps.
        wall_s: training time (s).
        rates: policy → gap → success rate.
    """

    label: str
    env_steps: int
    wall_s: float
    rates: Mapping[str, Mapping[int, float]] = field(default_factory=dict)

    def gap_rates(self, policy: str) -> Mapping[int, float]:
        """``rates[policy]`` (empty when absent)."""
        return self.rates.get(policy, {})


def _cell(values: list[float]) -> str:
    if not values:
        return "—"
    mean = 100 * sum(values) / len(values)
    spread = f" ({100 * min(values):.0f}–{100 * max(values):.0f})" if len(values) > 1 else ""
    return f"{mean:.0f} %{spread}"


def bucket_table(runs: Iterable[TableRun], labels: Sequence[str] | None = None,
                 policies: Sequence[str] = ("greedy", "stochastic"),
                 buckets: Sequence[GapBucket] = GAP_BUCKETS) -> str:
    """A Markdown table: per run label, the mean (min–max over its runs) final success per policy and
    gap bucket (module docstring), with the runs' count, mean environment steps and mean training minutes.

    Args:
        runs: the runs.
        labels: rows in this order (default: every label present, sorted); labels without runs are left out.
        policies: column groups, in order (``"greedy"``, ``"stochastic"``).
        buckets: the gap buckets (default :data:`~drystone.tasks.buckets.GAP_BUCKETS`).

    A bucket in which no run of a label evaluated a gap is shown as "—".
    """
    runs = list(runs)
    order = list(labels) if labels is not None else sorted({r.label for r in runs})
    heads = [f"{POLICY_HEADS.get(p, p)} {b.span}" for p in policies for b in buckets]
    lines = ["| run | seeds | env steps | train min | " + " | ".join(heads) + " |",
             "|---|---:|---:|---:|" + "---:|" * len(heads)]
    for label in order:
        mine = [r for r in runs if r.label == label]
        if not mine:
            continue
        cells = []
        for policy in policies:
            per_run = [rates_by_bucket(r.gap_rates(policy), buckets) for r in mine]
            cells += [_cell([rb[b.key] for rb in per_run if b.key in rb]) for b in buckets]
        steps = sum(r.env_steps for r in mine) / len(mine)
        wall = sum(r.wall_s for r in mine) / len(mine) / 60
        lines.append(f"| {label} | {len(mine)} | {steps:.0f} | {wall:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


__all__ = ["POLICY_HEADS", "RunRates", "TableRun", "bucket_table"]
