"""A policy ensemble: several trained actors that act as one, by the mean of their probabilities.

For a state with legal actions ``L`` and member policies ``π_1 … π_M`` (each the masked softmax of its
actor's logits, as the member itself acts),

.. math::  \\bar π(a | s) = \\frac{1}{M} \\sum_{m=1}^{M} π_m(a | s), \\quad a ∈ L,

and the ensemble acts greedily with the most probable action of ``π̄`` (the first on ties) or draws
from ``π̄`` (``"sample"`` and ``"explore"``).  Members are the learners of runs of one environment and
encoder (e.g. the same preset trained with different seeds: :func:`drystone.train.checkpoints.load_ensemble`,
``drystone eval RUN RUN ...``); they may differ in network sizes.  It only acts: it has no update.
Averaging probabilities (not logits) keeps a member's confident choice from being overruled by the
others' flat preferences unless they agree on another action.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.common import ActMode, acting_actor, evaluating, module_device
from drystone.agents.distributions import MaskedCategorical
from drystone.agents.replay import TransitionBatch


class EnsembleLearner:
    """The learners ``members`` acting as one policy (module docstring).

    Args:
        members: at least one learner with an ``actor`` network (SAC, A2C, expert iteration) whose
            outputs are logits over the same action set.

    Raises:
        ValueError: no members, or a member without an ``actor``.
    """

    def __init__(self, members: Sequence[Any]) -> None:
        if not members:
            raise ValueError("an ensemble needs at least one member")
        for k, m in enumerate(members):
            if not isinstance(getattr(m, "actor", None), nn.Module):
                raise ValueError(f"ensemble member {k} ({type(m).__name__}) has no actor network")
        self.members = list(members)

    @torch.no_grad()
    def probabilities(self, obs: Observations) -> Tensor:
        """``[B, A]`` ``π̄(·|s)``: the members' mean probabilities (0 at illegal entries)."""
        mask = obs.mask.cpu()
        total: Tensor | None = None
        for m in self.members:
            actor = acting_actor(m)
            with evaluating(actor):
                logits = actor(obs.to(module_device(actor))).cpu()
            p = MaskedCategorical(logits, mask).probs
            total = p if total is None else total + p
        assert total is not None
        return total / len(self.members)

    @torch.no_grad()
    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` actions: ``"greedy"`` the mode of ``π̄``, ``"explore"``/``"sample"`` a draw from it."""
        probs = self.probabilities(obs)
        # log π̄ as logits: the same distribution (illegal entries are masked again)
        dist = MaskedCategorical(torch.log(probs.clamp_min(torch.finfo(probs.dtype).tiny)), obs.mask.cpu())
        return dist.mode() if mode == "greedy" else dist.sample(generator)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        """Not available: an ensemble of trained policies is evaluated, not trained."""
        raise TypeError("an ensemble of trained policies only acts; train its members instead")

    def state_dict(self) -> dict[str, Any]:
        """The members' state dicts, in order."""
        return {"members": [m.state_dict() for m in self.members]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (the same number of members)."""
        if len(state["members"]) != len(self.members):
            raise ValueError(f"the state holds {len(state['members'])} members, the ensemble {len(self.members)}")
        for m, st in zip(self.members, state["members"]):
            m.load_state_dict(st)


__all__ = ["EnsembleLearner"]
