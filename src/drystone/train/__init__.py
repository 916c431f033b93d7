"""Training: loops (centralized and decentralized), presets of the thesis tables, logs, checkpoints.

* :class:`~drystone.train.config.TrainConfig` and ``key=value`` overrides;
* :data:`~drystone.train.presets.PRESETS` (``exp5.1-od``, …, and ``-cpu`` versions);
* :class:`~drystone.train.loop.Trainer` — run, stop, checkpoint, resume;
* :mod:`drystone.train.cli` — the ``train`` and ``eval`` commands.

The names below are imported on first use, so that ``drystone.train.cli`` (which the ``drystone``
command imports) does not import torch until a learning command runs.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "ConfigError": "drystone.train.config", "TrainConfig": "drystone.train.config",
    "PRESETS": "drystone.train.presets", "get_preset": "drystone.train.presets",
    "RunResult": "drystone.train.loop", "Trainer": "drystone.train.loop", "evaluate": "drystone.train.loop",
    "load_checkpoint": "drystone.train.loop", "load_policy": "drystone.train.loop",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'drystone.train' has no attribute {name!r}")


__all__ = ["PRESETS", "ConfigError", "RunResult", "TrainConfig", "Trainer", "evaluate", "get_preset",
           "load_checkpoint", "load_policy"]
