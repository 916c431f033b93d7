"""Behaviour cloning: pretrain a learner's actor on demonstrations (e.g. the planner's solutions).

The loss is the cross-entropy of the masked policy at the demonstrated action,
``l = −mean_b log π(a_b | s_b)``, minimised with the actor's own optimiser (NAdam, the learner's
learning rate and gradient clipping), so that reinforcement learning continues from the cloned policy
without a change of optimiser.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from drystone.agents.codecs import GridCodec, GridObservation, Observations
from drystone.agents.common import clip_and_norm, evaluating, module_device
from drystone.agents.distributions import MaskedCategorical


def bc_loss(dist: MaskedCategorical, actions: Tensor) -> Tensor:
    """``−mean_b log π(a_b | s_b)`` (``actions``: ``[B]`` positions among the legal actions)."""
    return -dist.log_prob(actions).mean()


@dataclass(frozen=True)
class BCStats:
    """What :func:`behaviour_clone` did.

    Attributes:
        updates: gradient steps taken.
        first_loss, last_loss: the loss of the first and the last mini-batch (nats).
        accuracy: share of the demonstrations whose action is the actor's greedy choice after training.
    """

    updates: int
    first_loss: float
    last_loss: float
    accuracy: float


def behaviour_clone(learner: Any, codec: GridCodec, demos: Sequence[tuple[GridObservation, int]],
                    updates: int, batch_size: int, rng: np.random.Generator,
                    max_grad_norm: float | None = None) -> BCStats:
    """Fit ``learner.actor`` to ``demos`` with :func:`bc_loss`.

    Args:
        learner: a :class:`~drystone.agents.SAC` or :class:`~drystone.agents.A2C` (``actor`` and
            ``opt_actor`` attributes).
        codec: the grid codec the learner was built for.
        demos: ``(observation, action)`` pairs, ``action`` the position of the demonstrated action
            among the observation's legal actions (:meth:`GridCodec.position`).
        updates: gradient steps.
        batch_size: demonstrations per step (all of them when fewer).
        rng: draws the mini-batches (without replacement within a batch).
        max_grad_norm: gradient clipping of the actor.

    Raises:
        ValueError: no demonstrations.
    """
    if not demos:
        raise ValueError("behaviour cloning needs at least one demonstration")
    actor: torch.nn.Module = learner.actor
    device = module_device(actor)
    first = last = float("nan")
    for i in range(updates):
        last = bc_step(learner, codec, demos, batch_size, rng, 1.0, max_grad_norm)
        if i == 0:
            first = last
    correct = 0
    with torch.no_grad(), evaluating(actor):
        for start in range(0, len(demos), 256):
            chunk = demos[start:start + 256]
            whole: Observations = codec.collate([d[0] for d in chunk]).to(device)
            mode = MaskedCategorical(actor(whole), whole.mask).mode().cpu()
            correct += int((mode == torch.as_tensor([d[1] for d in chunk])).sum())
    return BCStats(updates, first, last, correct / len(demos))


def bc_step(learner: Any, codec: GridCodec, demos: Sequence[tuple[GridObservation, int]], batch_size: int,
            rng: np.random.Generator, weight: float, max_grad_norm: float | None = None) -> float:
    """One gradient step of ``weight · bc_loss`` on a mini-batch of ``demos`` (the actor's optimiser):
    the regulariser that keeps a cloned actor near the demonstrations while reinforcement learning
    goes on.  Returns the (unweighted) loss."""
    actor: torch.nn.Module = learner.actor
    opt: torch.optim.Optimizer = learner.opt_actor
    device = module_device(actor)
    idx = rng.choice(len(demos), size=min(batch_size, len(demos)), replace=False)
    batch = codec.collate([demos[j][0] for j in idx]).to(device)
    target = torch.as_tensor([demos[j][1] for j in idx], dtype=torch.long, device=device)
    loss = bc_loss(MaskedCategorical(actor(batch), batch.mask), target)
    opt.zero_grad(set_to_none=True)
    (weight * loss).backward()  # type: ignore[no-untyped-call]
    clip_and_norm(actor, max_grad_norm)
    opt.step()
    return float(loss.detach())


__all__ = ["BCStats", "bc_loss", "bc_step", "behaviour_clone"]
