"""Sweeps over presets × seeds with Ray Tune, each trial through drystone's own resumable runner.

Every trial is a :class:`~drystone.train.experiments.Trial` trained by
:func:`~drystone.train.experiments.run_trial` in ``ROOT/PRESET/seedN``: Ray Tune only schedules the
trials (one Tune trial per drystone trial, ``cpus_per_trial`` cores each, on this machine or a
cluster), while checkpoints, logs and ``status.json`` are drystone's.  So a killed sweep is continued by
running it again: finished trials are skipped, unfinished ones resume from their last checkpoint.  A
trial that raises is reported as ``failed`` with its error (also kept in ``ROOT/PRESET/seedN/error.json``
until the trial succeeds), never dropped.

The summary (:func:`write_summary`) is ``ROOT/summary.md`` — the success table per gap bucket for the
greedy and the stochastic policy (mean and min–max over seeds, :func:`~drystone.train.tables.bucket_table`)
and one status line per trial — and the same data in ``ROOT/summary.json``, both written atomically.
On a cluster, ROOT must be a folder every node sees at the same path, and drystone installed on every node.
"""

from __future__ import annotations

import json
import logging
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drystone.scale._ray import ray_session, require_ray
from drystone.train.experiments import STATUS_NAME, RunSummary, Trial, collect
from drystone.train.tables import bucket_table

log = logging.getLogger(__name__)

ERROR_NAME = "error.json"
"""A failed trial's error, in its run directory (removed when the trial later succeeds)."""
SUMMARY_NAME = "summary.md"
SUMMARY_JSON = "summary.json"


@dataclass(frozen=True)
class TrialReport:
    """What became of one trial of a sweep.

    Attributes:
        trial: the trial.
        out_dir: its run directory ``ROOT/PRESET/seedN``.
        status: ``"finished"`` (trained to its budget now), ``"skipped"`` (finished before),
            ``"interrupted"`` (stopped early; resumable), ``"failed"`` (raised or its worker died;
            resumable), ``"partial"`` (has a checkpoint but no status: killed), ``"not run"``.
        episodes, env_steps: the run's totals (0 when unknown).
        wall_s: training time over all resumptions (s; 0 when unknown).
        error: ``"ExceptionType: message"`` of a failed trial, else ``None``.
    """

    trial: Trial
    out_dir: Path
    status: str
    episodes: int = 0
    env_steps: int = 0
    wall_s: float = 0.0
    error: str | None = None

    @property
    def ok(self) -> bool:
        """The trial is finished (now or before)."""
        return self.status in ("finished", "skipped")


@dataclass(frozen=True)
class SweepResult:
    """A sweep's outcome.

    Attributes:
        root: the sweep's folder.
        reports: one per trial, in grid order.
        runs: every evaluated run below ``root`` (:func:`~drystone.train.experiments.collect`).
        summary_md, summary_json: the written summary files.
    """

    root: Path
    reports: tuple[TrialReport, ...]
    runs: tuple[RunSummary, ...]
    summary_md: Path
    summary_json: Path

    @property
    def failed(self) -> list[TrialReport]:
        """The trials that are not finished."""
        return [r for r in self.reports if not r.ok]


def _run_dir(root: Path, trial: Trial) -> Path:
    return root / trial.preset / f"seed{trial.seed}"


def _trainable(config: dict[str, Any]) -> None:
    """The Tune function trainable: one drystone trial (runs in a Ray worker)."""
    from ray import tune

    from drystone.train.experiments import run_trial

    trial = Trial(config["preset"], int(config["seed"]), tuple(config["overrides"]))
    root = Path(config["root"])
    err = _run_dir(root, trial) / ERROR_NAME
    try:
        outcome = run_trial(trial, root, tensorboard=bool(config["tensorboard"]))
    except Exception as exc:
        _write_json(err, {"error": _one_line(exc), "traceback": traceback.format_exc()})
        raise
    err.unlink(missing_ok=True)
    metrics: dict[str, Any] = {"status": outcome.status, "episodes": outcome.episodes,
                               "env_steps": outcome.env_steps, "wall_s": outcome.wall_s}
    for policy, rates in outcome.final.items():
        for key, rate in rates.items():
            metrics[f"{policy}/{key}"] = rate
    tune.report(metrics)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def _write_json(path: Path, obj: Any) -> None:
    from drystone.sim.atomic import write_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(obj, indent=1) + "\n")


def _with_threads(trials: Sequence[Trial], cpus_per_trial: int) -> list[Trial]:
    """Trials whose overrides set ``threads`` to the cores Tune gives each (unless they set it)."""
    out = []
    for t in trials:
        if any(o.split("=", 1)[0].strip() in ("threads",) for o in t.overrides):
            out.append(t)
        else:
            out.append(Trial(t.preset, t.seed, (*t.overrides, f"threads={cpus_per_trial}")))
    return out


def sweep(trials: Sequence[Trial], root: Path | str, *, cpus_per_trial: int = 1, address: str | None = None,
          num_cpus: int | None = None, temp_dir: Path | str | None = None, storage_path: Path | str | None = None,
          name: str = "drystone-sweep", tensorboard: bool = False, verbose: int = 0,
          set_threads: bool = True) -> SweepResult:
    """Train every trial with Ray Tune, then write the summary (:func:`write_summary`).

    Args:
        trials: the grid (:func:`drystone.train.experiments.grid`).
        root: the sweep's folder; trial ``t`` trains in ``root/PRESET/seedN``.
        cpus_per_trial: cores Tune reserves for each trial (≥ 1); trials run concurrently as the cores
            allow.
        address: a Ray cluster's address; ``None``: a local Ray (or the one already running).
        num_cpus: cores of a local Ray (default all).
        temp_dir: Ray's temporary folder for a local Ray (short: Ray's unix sockets go below it).
        storage_path: Tune's result folder (default ``root/.tune``).
        name: Tune's experiment name (a folder below ``storage_path``).
        tensorboard: trials also write TensorBoard events.
        verbose: Tune's console verbosity (0 silent, 1 status, 2 detail).
        set_threads: add ``threads=cpus_per_trial`` to each trial's overrides unless it sets ``threads``.

    Returns:
        the reports (failed trials included, with their errors) and the summary's paths.

    Raises:
        ValueError: ``cpus_per_trial < 1`` or no trials.
        RayNotInstalled: no Ray Tune.
    """
    if cpus_per_trial < 1:
        raise ValueError(f"cpus_per_trial must be >= 1, got {cpus_per_trial}")
    if not trials:
        raise ValueError("the sweep has no trials")
    require_ray("tune")
    from ray import tune

    root = Path(root).resolve()
    root.mkdir(parents=True, exist_ok=True)
    runnable = _with_threads(trials, cpus_per_trial) if set_threads else list(trials)
    storage = Path(storage_path).resolve() if storage_path is not None else root / ".tune"
    space = [{"preset": t.preset, "seed": t.seed, "overrides": list(t.overrides), "root": str(root),
              "tensorboard": tensorboard} for t in runnable]
    with ray_session(address, num_cpus, temp_dir):
        # the Tune config nests the trial under "trial"; unwrap it for the trainable
        tuner = tune.Tuner(
            tune.with_resources(_unwrap, {"cpu": cpus_per_trial}),
            param_space={"trial": tune.grid_search(space)},
            tune_config=tune.TuneConfig(trial_name_creator=_tune_name, trial_dirname_creator=_tune_name),
            run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=verbose,
                                      failure_config=tune.FailureConfig(max_failures=0)),
        )
        grid_result = tuner.fit()
    errors: dict[tuple[str, int], str] = {}
    statuses: dict[tuple[str, int], str] = {}
    for res in grid_result:
        cfg = (res.config or {}).get("trial", {})
        key = (str(cfg.get("preset")), int(cfg.get("seed", -1)))
        if res.error is not None:
            errors[key] = _error_text(res.error)
        elif res.metrics and "status" in res.metrics:
            statuses[key] = str(res.metrics["status"])
    reports = [_report(root, t, errors.get((t.preset, t.seed)), statuses.get((t.preset, t.seed)))
               for t in runnable]
    return write_summary(root, reports)


def _unwrap(config: dict[str, Any]) -> None:
    _trainable(config["trial"])


def _tune_name(trial: Any) -> str:
    cfg = trial.config.get("trial", {})
    return f"{cfg.get('preset', 'trial')}_seed{cfg.get('seed', trial.trial_id)}"


def _error_text(error: BaseException) -> str:
    """The innermost exception of a Tune error, on one line."""
    cause: BaseException = error
    seen = set()
    while True:
        inner = getattr(cause, "cause", None) or cause.__cause__
        if inner is None or id(inner) in seen or not isinstance(inner, BaseException):
            break
        seen.add(id(inner))
        cause = inner
    return _one_line(cause)


def _report(root: Path, trial: Trial, error: str | None = None, status_now: str | None = None) -> TrialReport:
    """A trial's state from its run directory (and what Tune says of it, when it ran this time)."""
    out = _run_dir(root, trial)
    saved: dict[str, Any] = {}
    try:
        saved = json.loads((out / STATUS_NAME).read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        pass
    if error is None:
        try:
            error = str(json.loads((out / ERROR_NAME).read_text(encoding="utf-8"))["error"])
        except (FileNotFoundError, json.JSONDecodeError, KeyError):
            error = None
    if error is not None:
        status = "failed"
    elif status_now is not None:
        status = status_now
    elif saved.get("status") == "finished":
        status = "finished"
    elif saved:
        status = str(saved.get("status", "partial"))
    elif (out / "checkpoint.pt").exists():
        status = "partial"
    else:
        status = "not run"
    return TrialReport(trial, out, status, int(saved.get("episodes", 0)), int(saved.get("env_steps", 0)),
                       float(saved.get("wall_s", 0.0)), error)


def sweep_report(trials: Sequence[Trial], root: Path | str, cpus_per_trial: int = 1,
                 set_threads: bool = True) -> SweepResult:
    """Write the summary of ``trials`` from what is on disk below ``root``, running nothing (no Ray).

    ``cpus_per_trial`` and ``set_threads`` must be those of the sweep, so that the trials are named
    with the same overrides.
    """
    root = Path(root).resolve()
    runnable = _with_threads(trials, cpus_per_trial) if set_threads else list(trials)
    return write_summary(root, [_report(root, t) for t in runnable])


def write_summary(root: Path, reports: Sequence[TrialReport]) -> SweepResult:
    """Write ``root/summary.md`` and ``root/summary.json`` (atomically) for ``reports``.

    The Markdown has the success tables per gap bucket (greedy, then stochastic: mean and min–max over
    the seeds of each preset's evaluated runs below ``root``) and a table of every trial's status.
    """
    from drystone.sim.atomic import write_atomic

    runs = collect(root)
    presets = list(dict.fromkeys(r.trial.preset for r in reports))
    mine = [r for r in runs if r.preset in presets]
    n_failed = sum(1 for r in reports if not r.ok)
    lines = [f"# Sweep {root}", "",
             (f"{len(reports)} trials ({len(reports) - n_failed} finished, {n_failed} not)."
             " Success rate of the last evaluation per gap bucket, mean (min–max) over seeds."), ""]
    for policy in ("greedy", "stochastic"):
        lines += [f"## {policy.capitalize()} policy", "", bucket_table(mine, presets, (policy,)), ""]
    lines += ["## Trials", "", "| trial | status | episodes | env steps | train time (s) | error |",
              "|---|---|---:|---:|---:|---|"]
    for r in reports:
        err = (r.error or "").replace("|", "\\|")
        lines.append(f"| {r.trial.name} | {r.status} | {r.episodes} | {r.env_steps} | {r.wall_s:.1f} | {err} |")
    root.mkdir(parents=True, exist_ok=True)
    figures = _figures(root, {r.trial.label for r in reports})
    if figures:
        lines += ["", "## Figures", "", *(f"![{p.stem}]({p.relative_to(root)})" for p in figures)]
    md = write_atomic(root / SUMMARY_NAME, "\n".join(lines) + "\n")
    data = {
        "root": str(root),
        "trials": [{"preset": r.trial.preset, "seed": r.trial.seed, "overrides": list(r.trial.overrides),
                    "out_dir": str(r.out_dir), "status": r.status, "episodes": r.episodes,
                    "env_steps": r.env_steps, "wall_s": r.wall_s, "error": r.error} for r in reports],
        "runs": [{"preset": r.preset, "seed": r.seed, "out_dir": str(r.out_dir), "finished": r.finished,
                  "episodes": r.episodes, "env_steps": r.env_steps, "wall_s": r.wall_s, "greedy": r.greedy,
                  "stochastic": r.stochastic} for r in mine],
    }
    js = write_atomic(root / SUMMARY_JSON, json.dumps(data, indent=1) + "\n")
    return SweepResult(root, tuple(reports), tuple(mine), md, js)


def _figures(root: Path, labels: set[str]) -> list[Path]:
    """The success bars, training curves and learner metrics of the sweep's runs (``root/figures``);
    a run that cannot be drawn is logged and left out, never fatal to the summary."""
    from drystone.train.report import condense, draw

    try:
        data = condense(root)
        data["runs"] = [r for r in data["runs"] if r["label"] in labels]
        if not data["runs"]:
            return []
        return draw(data, root / "figures")
    except Exception as exc:  # noqa: BLE001 - the tables must still be written
        log.warning("sweep figures not drawn: %s: %s", type(exc).__name__, exc)
        return []


__all__ = ["ERROR_NAME", "SUMMARY_JSON", "SUMMARY_NAME", "SweepResult", "TrialReport", "sweep", "sweep_report",
           "write_summary"]
