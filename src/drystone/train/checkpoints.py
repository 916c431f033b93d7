"""Checkpoint files: writing and reading them, and loading a checkpoint's policy for evaluation or planning.

A checkpoint (``checkpoint.pt`` in a run directory, format :data:`CHECKPOINT_FORMAT`) is a
``torch.save`` of the whole run — configuration, counters, networks, optimisers, α, replay buffers, the
generators and the size of every log file (:meth:`drystone.train.trainer.Trainer.state_dict`) — written
atomically (:func:`drystone.sim.atomic.write_atomic`), so a reader never sees half a file and a crash
leaves the previous checkpoint in place.  It is a pickle: load only files you trust.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from drystone.agents import build_learner
from drystone.agents.common import Learner
from drystone.sim.atomic import write_atomic
from drystone.train.config import ConfigError, TrainConfig
from drystone.train.environments import Observer, eval_gaps, make_env
from drystone.train.rollout import Env

CHECKPOINT_FORMAT = "drystone.checkpoint/1"
"""The ``"format"`` entry of every checkpoint."""
CHECKPOINT_NAME = "checkpoint.pt"
"""The checkpoint's file name in a run directory."""


def save_checkpoint(path: Path | str, payload: dict[str, Any]) -> None:
    """``torch.save`` of ``payload`` written atomically (:func:`drystone.sim.atomic.write_atomic`);
    missing parent folders are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    torch.save(payload, buf)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path: Path | str) -> dict[str, Any]:
    """A checkpoint written by :meth:`~drystone.train.trainer.Trainer.save` (a pickle: load only files
    you trust); ``path`` is the file or the run directory that holds it (``CHECKPOINT_NAME``).

    Raises:
        FileNotFoundError: no such file.
        ConfigError: not a drystone checkpoint.
    """
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise ConfigError(f"{path} is not a readable checkpoint: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{path} is not a {CHECKPOINT_FORMAT} file")
    return payload


@dataclass
class Policy:
    """A trained policy loaded from a checkpoint (:func:`load_policy`).

    Attributes:
        cfg: the run's configuration.
        env: a fresh environment of that configuration.
        observer: the observer of ``env`` for the run's encoder.
        learners: the learners (one, or one per robot), on ``cfg``'s device.
        gaps: the gaps of the task (``[]`` for layouts without gaps).
        episode: training episodes behind the checkpoint.
    """

    cfg: TrainConfig
    env: Env
    observer: Observer
    learners: list[Learner]
    gaps: list[int]
    episode: int


def load_learner_state(learner: Any, state: dict[str, Any], source: Path | str) -> None:
    """``learner.load_state_dict(state)`` (any learner: SAC, A2C, expert iteration), with a one-line error
    when the saved networks do not fit.

    Raises:
        ConfigError: the networks saved in ``source`` (named in the message) do not fit ``learner``'s
            (torch's first mismatched tensor as the detail).
    """
    try:
        learner.load_state_dict(state)
    except (RuntimeError, KeyError, ValueError) as exc:
        # torch's message: a header line, then one line per mismatched tensor
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        detail = lines[1] if len(lines) > 1 else (lines[0] if lines else type(exc).__name__)
        raise ConfigError(f"{source}: the saved networks do not fit the networks its configuration makes "
                          f"({detail}); was its config or an encoder it uses changed since it was trained?") from exc


def load_policy(path: Path | str) -> Policy:
    """The learners of a checkpoint with a fresh environment of its configuration (for evaluation).

    Raises:
        FileNotFoundError, ConfigError: as :func:`load_checkpoint`; ``ConfigError`` also when the saved
            networks do not fit the ones the saved configuration builds (an edited checkpoint, or an
            encoder registered with another shape since the run).
    """
    payload = load_checkpoint(path)
    cfg = TrainConfig.from_dict(payload["config"])
    torch.set_num_threads(cfg.threads)
    env = make_env(cfg)
    observer = Observer.for_env(env, cfg.encoder)
    learners: list[Learner] = []
    for st in payload["agents"]:
        learner = build_learner(cfg.algo, observer.codec, cfg.net, cfg.learner).to(cfg.torch_device())
        load_learner_state(learner, st["learner"], path)
        learners.append(learner)
    return Policy(cfg, env, observer, learners, eval_gaps(env), int(payload["counters"]["episode"]))


ENVIRONMENT_KEYS = ("setup", "encoder", "training", "gaps", "max_blocks", "timeout_is_failure", "reward")
"""The configuration entries that make a run's evaluation environment and observations: the members
of an ensemble (:func:`load_ensemble`) must agree on all of them."""


def load_ensemble(paths: Sequence[Path | str]) -> Policy:
    """The checkpoints' policies acting as one (:class:`~drystone.agents.ensemble.EnsembleLearner`:
    the mean of their probabilities, per robot), with the first one's configuration and environment.

    ``episode`` is the smallest member's.  One path gives that checkpoint's own policy.

    Raises:
        FileNotFoundError, ConfigError: as :func:`load_checkpoint`; ``ConfigError`` also when two
            members differ in an entry of :data:`ENVIRONMENT_KEYS` (which fix the number of robots too).
    """
    if not paths:
        raise ConfigError("an ensemble needs at least one checkpoint")
    policies = [load_policy(p) for p in paths]
    if len(policies) == 1:
        return policies[0]
    from drystone.agents.ensemble import EnsembleLearner

    first = policies[0]
    for path, other in zip(paths[1:], policies[1:]):
        for key in ENVIRONMENT_KEYS:
            if getattr(other.cfg, key) != getattr(first.cfg, key):
                raise ConfigError(
                    f"{path}: {key} = {getattr(other.cfg, key)!r} where {paths[0]} has "
                    f"{getattr(first.cfg, key)!r}; an ensemble's runs must share the environment and encoder")
    learners: list[Learner] = [
        EnsembleLearner([p.learners[k] for p in policies])  # type: ignore[misc]
        for k in range(len(first.learners))
    ]
    return Policy(first.cfg, first.env, first.observer, learners, first.gaps, min(p.episode for p in policies))


__all__ = ["CHECKPOINT_FORMAT", "CHECKPOINT_NAME", "ENVIRONMENT_KEYS", "Policy", "load_checkpoint", "load_ensemble", "load_learner_state",
           "load_policy", "save_checkpoint"]
