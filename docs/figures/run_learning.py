"""Run the learning experiments of docs/results.md on this machine (no Ray needed), then draw them.

    python docs/figures/run_learning.py                 # the grid of docs/results.md (GRID below)
    python docs/figures/run_learning.py --scale 4       # the same grid with 4x the step budgets
    python docs/figures/run_learning.py --only exp5.3-sac-cpu+demos-bc

Every trial trains in ``ROOT/LABEL/seedN`` through ``drystone.train.experiments.run_trial``, in the
order of :data:`GRID` (so a grid cut short has the most important rows); ``--jobs`` trials run at
once, each with ``threads = cores // jobs`` torch threads.  Stopping and running the command again
continues every unfinished trial from its checkpoint and skips the finished ones.  At the end it
condenses the runs and redraws the figures and tables (``make_learning_figures.py --root ROOT``).

The same grid on Ray (this machine or a cluster): ``drystone sweep --presets … --seeds … --set …``.
"""

from __future__ import annotations

import argparse
import os
import runpy
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

HERE = Path(__file__).resolve().parent
NO_EVAL = ("eval_every=0",)  # evaluate once, at the end (curves come from the training success)
GRID: list[tuple[str, tuple[int, ...], float, tuple[str, ...], str]] = [
    # (preset, seeds, share of the preset's total_steps, overrides, tag) — what docs/results.md ran
    ("exp5.1-od-cpu", (0,), 0.25, (), ""),
    ("exp5.1-oi-cpu", (0,), 0.25, (), ""),
    ("exp5.1-gnn-cpu", (0,), 0.25, (), ""),
    ("exp5.3-sac-cpu", (0, 1, 2), 0.15, NO_EVAL, ""),
    ("exp5.3-a2c-cpu", (0, 1, 2), 0.15, NO_EVAL, ""),
    ("exp5.3-sac-cpu", (0, 1), 0.15, (*NO_EVAL, "demos=both"), "demos-both"),
    ("exp5.3-sac-cpu", (0, 1), 0.15, (*NO_EVAL, "demos=bc"), "demos-bc"),
    ("exp5.3-sac-cpu", (0, 1), 0.15, (*NO_EVAL, "demos=both", "bc_weight=1"), "demos-both-bcreg"),
    ("exp5.3-sac-cpu", (0, 1), 0.15, (*NO_EVAL, "demos=buffer"), "demos-buffer"),
    ("exp5.2-central-cpu", (0, 1, 2), 0.10, NO_EVAL, ""),
    ("exp5.2-decentral-cpu", (0, 1, 2), 0.10, NO_EVAL, ""),
    ("exp5.1-od-cpu", (1, 2), 0.25, (), ""),
    ("exp5.1-oi-cpu", (1, 2), 0.25, (), ""),
    ("exp5.1-gnn-cpu", (1, 2), 0.25, (), ""),
]


def _one(preset: str, seed: int, overrides: tuple[str, ...], root: str, tag: str) -> tuple[str, str, float, int]:
    from drystone.train.experiments import Trial, run_trial

    t0 = time.perf_counter()
    out = run_trial(Trial(preset, seed, overrides, tag), root)
    return out.trial.name, out.status, time.perf_counter() - t0, out.env_steps


def jobs(scale: float, threads: int, root: str, only: str | None) -> list[tuple[str, int, tuple[str, ...], str, str]]:
    """The trials of :data:`GRID` as :func:`_one` arguments."""
    from drystone.train.presets import get_preset

    out = []
    for preset, seeds, share, extra, tag in GRID:
        label = f"{preset}+{tag}" if tag else preset
        if only is not None and label != only:
            continue
        steps = get_preset(preset).total_steps
        assert steps is not None
        budget = (f"total_steps={max(1, round(steps * share * scale))}",)
        for seed in seeds:
            out.append((preset, seed, (f"threads={threads}", "checkpoint_every=50", *budget, *extra), root, tag))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2, help="trials at once (default 2)")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every step budget (default 1)")
    ap.add_argument("--root", default="runs/learning")
    ap.add_argument("--only", metavar="LABEL", help="only the trials of one row (PRESET or PRESET+TAG)")
    ap.add_argument("--report-only", action="store_true", help="redraw from the runs, train nothing")
    args = ap.parse_args()
    if not args.report_only:
        todo = jobs(args.scale, max(1, (os.cpu_count() or 1) // args.jobs), args.root, args.only)
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_one, *j) for j in todo]  # started in submission order
            for i, fut in enumerate(as_completed(futures), 1):
                name, status, dt, steps = fut.result()
                print(f"[{i}/{len(todo)}] {name}: {status}, {steps} steps, {dt / 60:.1f} min "
                      f"(grid {(time.perf_counter() - t0) / 60:.1f} min)", flush=True)
    sys.argv = [str(HERE / "make_learning_figures.py"), "--root", args.root]
    runpy.run_path(str(HERE / "make_learning_figures.py"), run_name="__main__")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
