"""Grids of training runs (presets × seeds): run one trial, resume it, and summarise finished runs.

A *trial* is one preset, one seed and optional ``key=value`` overrides; it trains in its own run
directory ``ROOT/PRESET/seedN`` (the layout ``drystone sweep`` and ``docs/figures/run_learning.py``
share). :func:`run_trial` starts a trial, resumes it from its checkpoint when one exists, and returns
at once when it is already finished, so a killed grid is continued by running it again.
:func:`collect` reads the run directories back (``config.json``, ``eval.csv``, ``episodes.csv``), and
:func:`drystone.train.tables.bucket_table` turns them into the results table (mean and spread over seeds
of the final greedy and stochastic success per gap bucket).

Nothing here imports torch until a trial runs.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drystone.sim.atomic import write_atomic
from drystone.tasks.buckets import GAP_BUCKETS
from drystone.train.records import read_csv

STATUS_NAME = "status.json"
"""A trial's outcome in its run directory (:func:`run_trial`)."""


@dataclass(frozen=True)
class Trial:
    """One training run of a grid.

    Attributes:
        preset: a preset name (:data:`drystone.train.presets.PRESETS`).
        seed: the run's seed (``seed=N`` override).
        overrides: further ``key=value`` overrides, applied after the seed.
        tag: a variant's name (e.g. ``"demos"``): the run goes to ``PRESET+TAG/seedN`` so that
            variants of one preset do not share a directory.
    """

    preset: str
    seed: int
    overrides: tuple[str, ...] = ()
    tag: str = ""

    def __post_init__(self) -> None:
        if self.tag and not re.fullmatch(r"[A-Za-z0-9_.=-]+", self.tag):
            raise ValueError(f"tag {self.tag!r}: use letters, digits and _ . = - only")

    @property
    def label(self) -> str:
        """``PRESET`` or ``PRESET+TAG``: the trial's row in the tables."""
        return f"{self.preset}+{self.tag}" if self.tag else self.preset

    @property
    def name(self) -> str:
        """``LABEL/seedN``: the trial's directory below the grid's root."""
        return f"{self.label}/seed{self.seed}"

    def all_overrides(self) -> tuple[str, ...]:
        """The seed override followed by :attr:`overrides`."""
        return (f"seed={self.seed}", *self.overrides)


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"0-4"``, ``"0,2,7"`` or a mix (``"0-2,9"``), in order, without repeats.

    Raises:
        ValueError: not a list of non-negative integers or ranges ``lo-hi`` with ``lo <= hi``.
    """
    seeds: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if m is None:
            raise ValueError(f"seeds {text!r}: {part!r} is not N or LO-HI (e.g. --seeds 0-4 or --seeds 0,3)")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise ValueError(f"seeds {text!r}: range {part!r} is empty (write LO-HI with LO <= HI)")
        seeds += [s for s in range(lo, hi + 1) if s not in seeds]
    return seeds


def grid(presets: Sequence[str], seeds: Sequence[int], overrides: Sequence[str] = (), tag: str = "") -> list[Trial]:
    """Every (preset, seed) trial, seed-major (all presets of seed 0 first), so that a grid cut short
    still has every preset.

    Raises:
        drystone.train.config.ConfigError: an unknown preset or override (checked before anything runs).
    """
    from drystone.train.presets import get_preset

    for p in presets:
        get_preset(p).with_overrides(overrides)
    return [Trial(p, s, tuple(overrides), tag) for s in seeds for p in presets]


@dataclass(frozen=True)
class TrialOutcome:
    """What :func:`run_trial` did.

    Attributes:
        trial: the trial.
        out_dir: its run directory.
        status: ``"finished"``, ``"interrupted"`` (a stop was requested; resumable) or ``"skipped"``
            (already finished).
        episodes, env_steps, updates: totals of the run.
        wall_s: training time over all resumptions (s).
        final: last evaluation, ``{policy: {bucket_or_gap: success_rate}}``.
    """

    trial: Trial
    out_dir: Path
    status: str
    episodes: int
    env_steps: int
    updates: int
    wall_s: float
    final: dict[str, dict[str, float]] = field(default_factory=dict)


def run_trial(trial: Trial, root: Path | str, tensorboard: bool = True,
              callback: Callable[[Any], None] | None = None,
              should_stop: Callable[[], bool] | None = None) -> TrialOutcome:
    """Train ``trial`` in ``root/LABEL/seedN`` (:attr:`Trial.name`), resuming from its checkpoint when there is one.

    Args:
        trial: what to train.
        root: the grid's directory.
        tensorboard: write TensorBoard events as well as the CSV logs.
        callback: called with the run (:func:`~drystone.train.runs.make_trainer`) after every episode.
        should_stop: polled after every episode; ``True`` ends the run with a checkpoint
            (status ``"interrupted"``).

    Returns:
        the outcome; ``status.json`` in the run directory records it (written atomically).

    Raises:
        drystone.train.config.ConfigError: the preset or an override is invalid, or the directory
            holds a run of another preset.
    """
    from drystone.train.checkpoints import CHECKPOINT_NAME
    from drystone.train.config import ConfigError
    from drystone.train.presets import get_preset
    from drystone.train.runs import make_trainer, resume_trainer

    out = Path(root) / trial.label / f"seed{trial.seed}"
    status_path = out / STATUS_NAME
    if status_path.exists():
        saved = json.loads(status_path.read_text(encoding="utf-8"))
        if saved.get("status") == "finished" and saved.get("overrides") == list(trial.all_overrides()):
            return _outcome_from(trial, out, saved, "skipped")
    if (out / CHECKPOINT_NAME).exists():
        trainer = resume_trainer(out, list(trial.overrides), tensorboard=tensorboard)
        if trainer.cfg.preset != trial.preset:
            trainer.close()
            raise ConfigError(f"{out} holds a run of preset {trainer.cfg.preset!r}, not {trial.preset!r}")
    else:
        cfg = get_preset(trial.preset).with_overrides(trial.all_overrides())
        trainer = make_trainer(cfg, out, tensorboard=tensorboard)

    def on_episode(t: Any) -> None:
        if callback is not None:
            callback(t)
        if should_stop is not None and should_stop():
            t.request_stop()

    try:
        result = trainer.run(on_episode)
    finally:
        trainer.close()
    final = {policy: {str(g): float(r) for g, r in rates.items()} for policy, rates in result.last_eval.items()}
    record = {"preset": trial.preset, "label": trial.label, "seed": trial.seed, "overrides": list(trial.all_overrides()),
              "status": result.status, "episodes": result.episodes, "env_steps": result.env_steps,
              "updates": result.updates, "wall_s": round(result.wall_s, 2), "final": final}
    _write_json_atomic(status_path, record)
    return _outcome_from(trial, out, record, result.status)


def _outcome_from(trial: Trial, out: Path, rec: dict[str, Any], status: str) -> TrialOutcome:
    return TrialOutcome(trial, out, status, int(rec["episodes"]), int(rec["env_steps"]), int(rec["updates"]),
                        float(rec["wall_s"]), rec.get("final", {}))


def _write_json_atomic(path: Path, obj: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(obj, indent=1) + "\n")


# ------------------------------------------------------------------------------------------ summaries
@dataclass(frozen=True)
class RunSummary:
    """One run directory read back.

    Attributes:
        preset: the preset of ``config.json``.
        label: the name of the run's parent directory (``PRESET`` or ``PRESET+TAG``).
        seed: its seed.
        out_dir: the run directory.
        finished: ``status.json`` says the run finished (else it is partial or still running).
        episodes, env_steps: of the last evaluation.
        wall_s: training time (s) of the last episode row.
        greedy, stochastic: last evaluation's success rate per bucket and per gap (keys as in
            ``eval.csv``: ``"1-4"``, ``"3"``, …).

    It is a :class:`drystone.train.tables.TableRun` (a row of the results table).
    """

    preset: str
    label: str
    seed: int
    out_dir: Path
    finished: bool
    episodes: int
    env_steps: int
    wall_s: float
    greedy: dict[str, float]
    stochastic: dict[str, float]

    def gap_rates(self, policy: str) -> Mapping[int, float]:
        """Gap → last evaluation's success rate of ``policy`` (``"greedy"`` or ``"stochastic"``); the
        bucket entries are left out.

        Raises:
            ValueError: another policy name.
        """
        if policy not in ("greedy", "stochastic"):
            raise ValueError(f"policy must be 'greedy' or 'stochastic', got {policy!r}")
        rates: dict[str, float] = getattr(self, policy)
        return {int(k): v for k, v in rates.items() if k.isdigit()}


def read_run(out_dir: Path | str) -> RunSummary | None:
    """The summary of one run directory, or ``None`` when it has no ``config.json`` or no evaluation."""
    out = Path(out_dir)
    try:
        cfg = json.loads((out / "config.json").read_text(encoding="utf-8"))
        rows = read_csv(out / "eval.csv")
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    if not rows:
        return None
    last = max(int(r["episode"]) for r in rows)
    final = [r for r in rows if int(r["episode"]) == last]
    by_policy: dict[str, dict[str, float]] = {"greedy": {}, "stochastic": {}}
    for r in final:
        by_policy.setdefault(r["policy"], {})[r["gaps"]] = float(r["success_rate"])
    wall = 0.0
    try:
        eps = read_csv(out / "episodes.csv")
        if eps:
            wall = float(eps[-1]["wall_s"])
    except FileNotFoundError:
        pass
    finished = False
    try:
        finished = json.loads((out / STATUS_NAME).read_text(encoding="utf-8")).get("status") == "finished"
    except (FileNotFoundError, json.JSONDecodeError):
        pass
    return RunSummary(str(cfg.get("preset", out.parent.name)), out.parent.name, int(cfg.get("seed", 0)), out, finished, last,
                      int(final[0]["env_steps"]), wall, by_policy["greedy"], by_policy["stochastic"])


def collect(root: Path | str) -> list[RunSummary]:
    """Every evaluated run below ``root`` (any depth), sorted by preset and seed."""
    runs = [read_run(p.parent) for p in Path(root).rglob("config.json")]
    return sorted((r for r in runs if r is not None), key=lambda r: (r.label, r.seed))


def curves(out_dir: Path | str, buckets: bool = True) -> dict[str, tuple[list[int], list[float]]]:
    """Training success curves of one run from ``episodes.csv``: per bucket (mean of its gaps' EMA,
    facts §6.4) or per gap, as ``{name: (episodes, success)}``; ``math.nan``-free."""
    rows = read_csv(Path(out_dir) / "episodes.csv")
    if not rows:
        return {}
    gaps = sorted(int(k.removeprefix("success_ema_gap")) for k in rows[0] if k.startswith("success_ema_gap"))
    groups: dict[str, list[int]] = {}
    if buckets:
        for bucket in GAP_BUCKETS:
            inside = [g for g in gaps if bucket.holds(g)]
            if inside:
                groups[bucket.key] = inside
    else:
        groups = {str(g): [g] for g in gaps}
    x = [int(r["episode"]) for r in rows]
    out: dict[str, tuple[list[int], list[float]]] = {}
    for name, members in groups.items():
        y = [sum(float(r[f"success_ema_gap{g}"]) for g in members) / len(members) for r in rows]
        out[name] = (x, [v if math.isfinite(v) else 0.0 for v in y])
    return out


__all__ = ["STATUS_NAME", "RunSummary", "Trial", "TrialOutcome", "collect", "curves", "grid", "parse_seeds",
           "read_run", "run_trial"]
