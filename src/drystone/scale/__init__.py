"""Scale out on Ray: sweeps over presets × seeds, parallel evaluation and planning, an RLlib adapter.

Everything that needs Ray imports it lazily, so ``import drystone.scale`` works without it; a function
that needs Ray raises :class:`RayNotInstalled` (an ``ImportError`` whose message says
``pip install 'drystone[ray]'``).

- :func:`sweep` runs a grid of :class:`~drystone.train.experiments.Trial` with Ray Tune, each through
  :func:`~drystone.train.experiments.run_trial` (so killed trials resume from drystone's own checkpoints),
  and writes ``ROOT/summary.md`` and ``ROOT/summary.json``; :func:`sweep_report` writes them from what
  is on disk without running anything.
- :func:`evaluate_checkpoint` evaluates a checkpoint per gap, serially or one Ray task per gap (the same
  numbers either way, for the same seed).
- :func:`plan_gaps` plans many gaps, serially or one Ray task per gap (the same plans either way).
- :mod:`drystone.scale.rllib`: RLlib PPO with action masking on the centralized environment and
  multi-agent PPO on the PettingZoo environment (``python -m drystone.scale.rllib --help``).

See docs/scale.md.
"""

from __future__ import annotations

from drystone.scale._ray import RAY_HINT, RayNotInstalled, ray_session, require_ray
from drystone.scale.parallel import GapPlan, evaluate_checkpoint, plan_gap, plan_gaps
from drystone.scale.sweep import SweepResult, TrialReport, sweep, sweep_report

__all__ = ["RAY_HINT", "GapPlan", "RayNotInstalled", "SweepResult", "TrialReport", "evaluate_checkpoint",
           "plan_gap", "plan_gaps", "ray_session", "require_ray", "sweep", "sweep_report"]
