r"""Expert iteration's learner: a policy and a value network fitted to the labels of a search.

Expert iteration (Anthony et al. 2017, "Thinking fast and slow"; the DAgger family of Ross et al. 2011
with an exact-model planner as the expert) alternates *roll out the apprentice* and *label what it
visited with the expert*; the training loop is :mod:`drystone.train.exit`.  This module is the
apprentice: for a mini-batch of states ``s`` with masks ``m``, policy targets ``a*`` (the position of
the expert's action among the legal actions; ``-1`` where the expert found no plan, so there is no
policy target) and value targets ``z ∈ [0, 1]`` (1: the expert completed the bridge from ``s``),

.. math::

    l_π &= −\frac{1}{|P|} \sum_{b ∈ P} \log π(a^*_b | s_b),\quad P = \{b : a^*_b ≥ 0\} \\
    l_V &= \text{mean}_b\, \text{BCE}(σ(v(s_b)), z_b) \\
    l &= l_π + c_V\, l_V

minimised by one Adam step (fused kernel) over both networks (each clipped to ``max_grad_norm``).  ``π`` is the
masked categorical of the actor's logits (the same actor networks as SAC and A2C: the CNN or the GNN),
``v`` a value network (``ValueCNN``; for graphs a ``GraphNet`` whose per-action outputs are averaged
over the legal actions) read through a sigmoid as the probability that the bridge can still be
completed — which is what the planner's guide wants as a leaf value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.common import ActMode, clip_and_norm, evaluating, module_device
from drystone.agents.config import LearnerConfig
from drystone.agents.distributions import MaskedCategorical


@dataclass
class ExItBatch:
    """A mini-batch of labelled states.

    Attributes:
        obs: the observations (``B`` states).
        target: ``long [B]`` the expert action's position among each state's legal actions, ``-1``
            for a state without a policy target.
        value: ``float [B]`` in ``[0, 1]``: 1 when the expert completed the bridge from the state.
    """

    obs: Observations
    target: Tensor
    value: Tensor

    def to(self, device: torch.device | str) -> ExItBatch:
        """The same batch on ``device``."""
        return ExItBatch(self.obs.to(device), self.target.to(device), self.value.to(device))


class ExpertIteration:
    """The apprentice of expert iteration (module docstring).

    Args:
        actor: logits network (``PolicyCNN`` or ``GraphNet``).
        value: value network (``ValueCNN`` → ``[B]``, or ``GraphNet`` → ``[B, K]`` averaged over the
            legal entries).
        cfg: ``lr`` (both networks), ``weight_decay``, ``max_grad_norm``.
        value_coef: ``c_V``.
    """

    def __init__(self, actor: nn.Module, value: nn.Module, cfg: LearnerConfig, value_coef: float = 0.5) -> None:
        self.actor = actor
        self.value = value
        self.cfg = cfg
        self.value_coef = value_coef
        # Adam with the fused kernel: the action head of a large action set has millions of weights
        # (exp 5.3: 64 512 × 64), and a step of the unfused NAdam over them cost 90 ms of a 200 ms update
        # on the 2-core machine, the fused Adam 11 ms
        self.opt = torch.optim.Adam(
            [*actor.parameters(), *value.parameters()], lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True
        )
        # the name behaviour cloning (drystone.agents.bc) steps the actor with
        self.opt_actor = self.opt

    def to(self, device: torch.device | str) -> ExpertIteration:
        """Move the networks (and the optimiser's state) to ``device``."""
        self.actor.to(device)
        self.value.to(device)
        for state in self.opt.state.values():
            for k, v in state.items():
                if isinstance(v, Tensor):
                    state[k] = v.to(device)
        return self

    def _value_logits(self, obs: Observations) -> Tensor:
        out: Tensor = self.value(obs)
        if out.dim() == 2:  # a graph network: one output per action node
            m = obs.mask.to(out.dtype)
            out = (out * m).sum(-1) / m.sum(-1).clamp(min=1.0)
        return out

    @torch.no_grad()
    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` positions among the legal actions: the most probable one (``"greedy"``) or a draw
        from ``π`` (``"sample"``, ``"explore"``)."""
        with evaluating(self.actor):
            dist = MaskedCategorical(self.actor(obs), obs.mask)
        if mode == "greedy":
            return dist.mode()
        return dist.sample(generator)

    @torch.no_grad()
    def probabilities(self, obs: Observations) -> Tensor:
        """``[B, K]`` ``π(·|s)`` over each state's legal entries (0 elsewhere)."""
        with evaluating(self.actor):
            dist = MaskedCategorical(self.actor(obs), obs.mask)
        return dist.probs * obs.mask

    @torch.no_grad()
    def state_value(self, obs: Observations) -> Tensor:
        """``[B]`` ``σ(v(s))``: the estimated probability that the bridge can be completed from ``s``."""
        with evaluating(self.value):
            return torch.sigmoid(self._value_logits(obs))

    def losses(self, batch: ExItBatch) -> tuple[Tensor, Tensor, dict[str, float]]:
        """``(l_π, l_V, metrics)`` of a batch, in train mode, with gradients."""
        dist = MaskedCategorical(self.actor(batch.obs), batch.obs.mask)
        has = batch.target >= 0
        if bool(has.any()):
            logp = dist.log_prob(batch.target.clamp(min=0))
            policy_loss = -(logp * has).sum() / has.sum()
            acc = float(((dist.mode() == batch.target) & has).sum()) / float(has.sum())
        else:
            policy_loss = dist.logits.sum() * 0.0
            acc = float("nan")
        v_logit = self._value_logits(batch.obs)
        value_loss = F.binary_cross_entropy_with_logits(v_logit, batch.value)
        metrics = {
            "policy_loss": float(policy_loss.detach()),
            "value_loss": float(value_loss.detach()),
            "accuracy": acc,
            "entropy": float(dist.entropy().mean().detach()),
            "value_mean": float(torch.sigmoid(v_logit).mean().detach()),
        }
        return policy_loss, value_loss, metrics

    def update(self, batch: ExItBatch) -> dict[str, float]:
        """One gradient step on ``l_π + c_V l_V``; the metrics of the batch (before the step).

        Raises:
            FloatingPointError: a loss is not finite (e.g. a learning rate too large): the networks are
                left as they were before the step.
        """
        self.actor.train()
        self.value.train()
        policy_loss, value_loss, metrics = self.losses(batch)
        loss = policy_loss + self.value_coef * value_loss
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"the expert-iteration loss is not finite (policy {metrics['policy_loss']}, value "
                f"{metrics['value_loss']}); lower lr"
            )
        self.opt.zero_grad(set_to_none=True)
        loss.backward()  # type: ignore[no-untyped-call]
        metrics["grad_norm"] = clip_and_norm(self.actor, self.cfg.max_grad_norm)
        clip_and_norm(self.value, self.cfg.max_grad_norm)
        self.opt.step()
        return metrics

    def state_dict(self) -> dict[str, Any]:
        """Networks and optimiser."""
        return {"actor": self.actor.state_dict(), "value": self.value.state_dict(), "opt": self.opt.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.actor.load_state_dict(state["actor"])
        self.value.load_state_dict(state["value"])
        self.opt.load_state_dict(state["opt"])
        device = module_device(self.actor)
        self.to(device)


__all__ = ["ExItBatch", "ExpertIteration"]
