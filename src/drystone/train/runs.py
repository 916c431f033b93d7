"""One entry point for every learner's run: :func:`make_trainer` and :func:`resume_trainer` pick the
loop of the configuration's algorithm (:class:`~drystone.train.trainer.Trainer` for SAC and A2C,
:class:`~drystone.train.exit.ExItTrainer` for expert iteration), so the command line, the sweeps and
the experiment grid never branch on the algorithm."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from drystone.train.checkpoints import CHECKPOINT_NAME, load_checkpoint
from drystone.train.config import TrainConfig
from drystone.train.exit import ExItTrainer
from drystone.train.trainer import Trainer

AnyTrainer = Trainer | ExItTrainer
"""A training run of any learner (the same ``run``, ``request_stop``, ``save``, ``close`` interface)."""


def make_trainer(cfg: TrainConfig, out_dir: Path | str, tensorboard: bool = True,
                 resume: dict[str, Any] | None = None, overwrite: bool = False) -> AnyTrainer:
    """The run of ``cfg`` in ``out_dir`` (arguments as :class:`~drystone.train.trainer.Trainer`)."""
    cls = ExItTrainer if cfg.algo == "exit" else Trainer
    return cls(cfg, out_dir, tensorboard=tensorboard, resume=resume, overwrite=overwrite)


def resume_trainer(out_dir: Path | str, overrides: tuple[str, ...] | list[str] = (),
                   tensorboard: bool = True) -> AnyTrainer:
    """Continue the run in ``out_dir`` from its checkpoint (``overrides`` may, e.g., raise the budget).

    Raises:
        FileNotFoundError: no checkpoint in ``out_dir``.
        ConfigError: the checkpoint is not a drystone checkpoint or does not fit the overrides.
    """
    payload = load_checkpoint(Path(out_dir) / CHECKPOINT_NAME)
    cls = ExItTrainer if payload["config"].get("algo") == "exit" else Trainer
    run: AnyTrainer = cls.from_payload(out_dir, payload, overrides, tensorboard)
    return run


__all__ = ["AnyTrainer", "make_trainer", "resume_trainer"]
