"""Training: loops (centralized and decentralized), presets of the thesis tables, logs, checkpoints.

* :class:`~drystone.train.config.TrainConfig` and ``key=value`` overrides;
* :data:`~drystone.train.presets.PRESETS` (``exp5.1-od``, …, and ``-cpu`` versions);
* :class:`~drystone.train.trainer.Trainer` (SAC, A2C) and :class:`~drystone.train.exit.ExItTrainer` (expert
  iteration) — run, stop, checkpoint, resume; :func:`~drystone.train.runs.make_trainer` picks one;
* :func:`~drystone.train.guide.load_guide` — a checkpoint as the planner's hooks.

The ``train`` and ``eval`` commands are in :mod:`drystone.commands.train`.  The names below are imported
on first use, so that importing this package does not import torch until a learning function runs.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "ConfigError": "drystone.train.config", "TrainConfig": "drystone.train.config",
    "PRESETS": "drystone.train.presets", "get_preset": "drystone.train.presets",
    "RunResult": "drystone.train.trainer", "Trainer": "drystone.train.trainer",
    "ExItTrainer": "drystone.train.exit", "make_trainer": "drystone.train.runs",
    "evaluate_policy": "drystone.train.evaluation", "evaluate_learners": "drystone.train.evaluation",
    "load_checkpoint": "drystone.train.checkpoints", "load_policy": "drystone.train.checkpoints",
    "load_guide": "drystone.train.guide",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'drystone.train' has no attribute {name!r}")


__all__ = ["PRESETS", "ConfigError", "ExItTrainer", "RunResult", "TrainConfig", "Trainer", "evaluate_learners",
           "evaluate_policy", "get_preset", "load_checkpoint", "load_guide", "load_policy", "make_trainer"]
