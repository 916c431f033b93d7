"""``drystone sweep``: presets × seeds on Ray Tune (:func:`drystone.scale.sweep`), then the results table."""

from __future__ import annotations

import argparse
import sys
from typing import Any

SWEEP_HELP = """\
Train every (preset, seed) combination with Ray Tune, on this machine (a local Ray with all its cores,
or --num-cpus) or on a running cluster (--address), then write the results table.

  drystone sweep --presets quick-sac,quick-a2c --seeds 0-4
  drystone sweep --presets exp5.3-sac-cpu --seeds 0-2 --set total_steps=50000 --cpus-per-trial 2
  drystone sweep --presets exp5.3-sac-cpu --seeds 0-2 --address auto --root /shared/runs/s1
  drystone sweep --presets quick-sac,quick-a2c --seeds 0-4 --report-only     (tables only, no Ray)

Each trial trains with drystone's own runner in ROOT/PRESET/seedN (config.json, CSV logs, checkpoint.pt,
status.json), with threads=--cpus-per-trial unless --set gives threads.  Running the same command
again skips finished trials and resumes the others from their checkpoints (a trial killed with its
worker, or stopped with Ctrl-C, continues from its last checkpoint).  A trial that raises is reported
as failed with its error (kept in ROOT/PRESET/seedN/error.json until it succeeds); the others go on.

ROOT/summary.md has the success rate of the last evaluation per gap bucket (1-4, 5-7, 8-10, 11-19), for
the greedy and the stochastic policy, as mean (min-max) over seeds, and one status line per trial;
ROOT/summary.json the same data.  Both are written atomically.

--seeds is N, LO-HI or a comma-separated mix (0-2,7).  Presets and --set keys are checked before Ray
starts (drystone train --list-presets / --list-keys).  On a cluster ROOT must be a folder every node
sees at the same path, and drystone must be installed on every node.  Tune's own records go to
--ray-results (default ROOT/.tune); Ray's temporary files to --ray-temp (default Ray's, /tmp/ray; keep
it short: Ray's unix socket paths are limited to 107 characters).

Exit status: 0 every trial finished, 1 some trial failed or is unfinished (rerun to resume), 2 bad
arguments or Ray / torch missing (pip install 'drystone[ray]').
"""


def _error(msg: str) -> int:
    sys.stderr.write(f"drystone sweep: error: {msg}\n")
    return 2


def add_commands(subparsers: Any) -> None:
    """Register ``sweep`` on an ``argparse`` subparsers object."""
    p = subparsers.add_parser("sweep", help="train presets x seeds with Ray Tune and tabulate the results",
                              description=SWEEP_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--presets", required=True, metavar="A,B", help="comma-separated preset names")
    p.add_argument("--seeds", default="0", metavar="LIST", help="seeds: N, LO-HI or a list (default 0)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a configuration field of every trial (repeatable)")
    p.add_argument("--root", default="runs/sweep", metavar="DIR", help="the sweep's folder (default runs/sweep)")
    p.add_argument("--address", metavar="ADDR", help="a running Ray cluster's address (e.g. auto, ray://host:10001)")
    p.add_argument("--cpus-per-trial", type=int, default=1, metavar="N", help="cores per trial (default 1)")
    p.add_argument("--num-cpus", type=int, metavar="N", help="cores of a local Ray (default all)")
    p.add_argument("--ray-temp", metavar="DIR", help="Ray's temporary folder for a local Ray (short path)")
    p.add_argument("--ray-results", metavar="DIR", help="Tune's result folder (default ROOT/.tune)")
    p.add_argument("--tensorboard", action="store_true", help="trials also write TensorBoard events")
    p.add_argument("--verbose", type=int, choices=(0, 1, 2), default=1, help="Tune's console output (default 1)")
    p.add_argument("--report-only", action="store_true", help="write the tables from ROOT without running anything")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``drystone sweep``: run (or tabulate) the trials and print one line per trial; the exit status as
    :data:`SWEEP_HELP` says."""
    from drystone.train.config import ConfigError
    from drystone.train.experiments import grid, parse_seeds

    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        return _error(f"--seeds: {exc}")
    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    if not presets:
        return _error("--presets needs at least one preset name (drystone train --list-presets)")
    if args.cpus_per_trial < 1:
        return _error(f"--cpus-per-trial must be >= 1, got {args.cpus_per_trial}")
    if args.num_cpus is not None and args.num_cpus < 1:
        return _error(f"--num-cpus must be >= 1, got {args.num_cpus}")
    try:
        trials = grid(presets, seeds, args.overrides)
    except ConfigError as exc:
        return _error(str(exc))
    from drystone.scale.sweep import sweep, sweep_report

    if args.report_only:
        result = sweep_report(trials, args.root, args.cpus_per_trial)
    else:
        try:
            import torch  # noqa: F401
        except ImportError:
            return _error("torch is not installed; install the learners with pip install 'drystone[graph,learn]'")
        from drystone.scale import RayNotInstalled

        try:
            result = sweep(trials, args.root, cpus_per_trial=args.cpus_per_trial, address=args.address,
                           num_cpus=args.num_cpus, temp_dir=args.ray_temp, storage_path=args.ray_results,
                           tensorboard=args.tensorboard, verbose=args.verbose)
        except (RayNotInstalled, ValueError) as exc:
            return _error(str(exc))
    out = sys.stdout
    for r in result.reports:
        line = f"{r.trial.name}: {r.status}"
        if r.episodes:
            line += f" ({r.episodes} episodes, {r.env_steps} env steps, {r.wall_s:.1f} s)"
        if r.error:
            line += f": {r.error}"
        out.write(line + "\n")
    out.write(f"tables: {result.summary_md} and {result.summary_json}\n")
    if result.failed:
        out.write(f"{len(result.failed)} of {len(result.reports)} trials not finished; "
                  "run the same command again to resume them\n")
        return 1
    return 0


__all__ = ["SWEEP_HELP", "add_commands", "cmd_sweep"]
