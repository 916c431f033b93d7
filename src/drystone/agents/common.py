"""Pieces both learners share: soft target updates, evaluation mode, gradient clipping, the protocol."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any, Literal, Protocol

import torch
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.replay import TransitionBatch

ActMode = Literal["explore", "greedy", "sample"]
"""How a learner acts: ``"explore"`` its behaviour policy while training (SAC: sample π; A2C:
ε-greedy), ``"greedy"`` the most probable action, ``"sample"`` a draw from π."""


@torch.no_grad()
def soft_update(target: nn.Module, online: nn.Module, tau: float) -> None:
    """``θ′ ← (1 − τ) θ′ + τ θ`` over the whole ``state_dict``: weights **and** BatchNorm running
    statistics (facts §8.4); integer buffers (``num_batches_tracked``) are copied."""
    src = online.state_dict()
    for name, t in target.state_dict().items():
        o = src[name]
        if t.dtype.is_floating_point:
            t.mul_(1.0 - tau).add_(o, alpha=tau)
        else:
            t.copy_(o)


@contextlib.contextmanager
def evaluating(*modules: nn.Module) -> Iterator[None]:
    """Put modules in eval mode (BatchNorm running statistics) for the block, then restore."""
    modes = [m.training for m in modules]
    for m in modules:
        m.eval()
    try:
        yield
    finally:
        for m, mode in zip(modules, modes):
            m.train(mode)


def clip_and_norm(module: nn.Module, max_norm: float | None) -> float:
    """Clip the gradient of ``module`` to ``max_norm`` (if given); the norm before clipping."""
    params = [p for p in module.parameters() if p.grad is not None]
    if not params:
        return 0.0
    norm = torch.nn.utils.clip_grad_norm_(params, max_norm if max_norm is not None else float("inf"))
    return float(norm)


def module_device(module: nn.Module) -> torch.device:
    """The device of a module's first parameter (CPU for a module without any)."""
    for p in module.parameters():
        return p.device
    return torch.device("cpu")


def frozen_copy(module: nn.Module) -> nn.Module:
    """A deep copy in eval mode without gradients (a target network)."""
    import copy

    target = copy.deepcopy(module)
    target.eval()
    for p in target.parameters():
        p.requires_grad_(False)
    return target


class Learner(Protocol):
    """What the training loop needs from a learner."""

    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` long actions (indices into the network output)."""
        ...

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        """One gradient update; returns the metrics of the update."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Networks, targets, optimisers and any learned scalars."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        ...


__all__ = ["ActMode", "Learner", "clip_and_norm", "evaluating", "frozen_copy", "module_device", "soft_update"]
