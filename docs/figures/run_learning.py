"""Run the learning experiments of docs/results.md on this machine (no Ray needed), then draw them.

    python docs/figures/run_learning.py                       # the grid of docs/results.md
    python docs/figures/run_learning.py --fraction 1 --jobs 1 # the full -cpu presets (≈ 30 min each)

Every (preset, seed) trial trains in ``ROOT/PRESET/seedN`` with ``drystone.train.experiments.run_trial``;
``--jobs`` trials run at once, each with ``threads = cores // jobs`` torch threads.  ``--fraction``
scales each preset's step budget (``total_steps``).  Stopping and running the command again continues
every unfinished trial from its checkpoint and skips the finished ones.  At the end (or with
``--report-only``) it writes the tables and figures with ``make_learning_figures.py``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

HERE = Path(__file__).resolve().parent
PRESETS = ["exp5.1-od-cpu", "exp5.1-oi-cpu", "exp5.1-gnn-cpu", "exp5.3-sac-cpu", "exp5.3-a2c-cpu",
           "exp5.2-central-cpu", "exp5.2-decentral-cpu"]


def _one(preset: str, seed: int, overrides: tuple[str, ...], root: str, tag: str) -> tuple[str, str, float, int]:
    from drystone.train.experiments import Trial, run_trial

    t0 = time.perf_counter()
    out = run_trial(Trial(preset, seed, overrides, tag), root)
    return out.trial.name, out.status, time.perf_counter() - t0, out.env_steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", default=",".join(PRESETS))
    ap.add_argument("--seeds", default="0-2")
    ap.add_argument("--fraction", type=float, default=0.25, help="share of each preset's total_steps (default 0.25)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--root", default="runs/learning")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--tag", default="", help="variant name: runs go to ROOT/PRESET+TAG/seedN")
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args()

    from drystone.train.experiments import grid, parse_seeds
    from drystone.train.presets import get_preset

    presets = [p for p in args.presets.split(",") if p]
    if not args.report_only:
        threads = max(1, (os.cpu_count() or 1) // args.jobs)
        jobs = []
        for trial in grid(presets, parse_seeds(args.seeds), args.overrides, args.tag):
            steps = get_preset(trial.preset).total_steps
            extra = [f"threads={threads}", "checkpoint_every=50"]
            if steps is not None and args.fraction != 1:
                extra.append(f"total_steps={max(1, round(steps * args.fraction))}")
            jobs.append((trial.preset, trial.seed, tuple(extra) + trial.overrides, args.root, trial.tag))
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_one, *j) for j in jobs]
            for i, fut in enumerate(as_completed(futures), 1):
                name, status, dt, steps = fut.result()
                print(f"[{i}/{len(jobs)}] {name}: {status}, {steps} steps, {dt / 60:.1f} min "
                      f"(grid {(time.perf_counter() - t0) / 60:.1f} min)", flush=True)
    sys.argv = [str(HERE / "make_learning_figures.py"), "--root", args.root]
    import runpy

    runpy.run_path(str(HERE / "make_learning_figures.py"), run_name="__main__")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
