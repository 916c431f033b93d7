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

minimised by one Adam step (fused kernel) over both networks (each clipped to ``max_grad_norm``).
With weight averaging (``average = d > 0``, ``TrainConfig.exit_average``) the apprentice also keeps an
exponential moving average of both networks' weights (and BatchNorm statistics), updated after every
step ``t`` (from 0) as ``θ̄ ← θ̄ + (1 − d_t)(θ − θ̄)`` with ``d_t = min(d, (1 + t)/(10 + t))`` (the
warm-up of TensorFlow's ``ExponentialMovingAverage``, so early averages are not dominated by the
initial weights): the averaged networks act, give probabilities and values (evaluation, ``drystone
eval``, the planner's guide), while the trained ones act inside :meth:`ExpertIteration.acting_live`
(the rollouts), so averaging leaves the course of training unchanged.  ``π`` is the
masked categorical of the actor's logits (the same actor networks as SAC and A2C: the CNN or the GNN),
``v`` a value network (``ValueCNN``; for graphs a ``GraphNet`` whose per-action outputs are averaged
over the legal actions) read through a sigmoid as the probability that the bridge can still be
completed — which is what the planner's guide wants as a leaf value.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.common import ActMode, clip_and_norm, evaluating, frozen_copy, module_device, soft_update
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
        average: the weight-averaging decay ``d`` in ``[0, 1)`` (0: none; module docstring).
    """

    def __init__(self, actor: nn.Module, value: nn.Module, cfg: LearnerConfig, value_coef: float = 0.5,
                 average: float = 0.0) -> None:
        self.actor = actor
        self.value = value
        self.cfg = cfg
        self.value_coef = value_coef
        self.average = 0.0
        self.averaged: tuple[nn.Module, nn.Module] | None = None
        self.average_steps = 0
        self._live = False
        self.set_average(average)
        # Adam with the fused kernel: the action head of a large action set has millions of weights
        # (exp 5.3: 64 512 × 64), and a step of the unfused NAdam over them cost 90 ms of a 200 ms update
        # on the 2-core machine, the fused Adam 11 ms
        self.opt = torch.optim.Adam(
            [*actor.parameters(), *value.parameters()], lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True
        )
        # the name behaviour cloning (drystone.agents.bc) steps the actor with
        self.opt_actor = self.opt

    def set_average(self, decay: float) -> None:
        """Start weight averaging with decay ``decay`` (0: stop it); the average starts at the current
        weights.

        Raises:
            ValueError: ``decay`` is not in ``[0, 1)``.
        """
        if not 0.0 <= decay < 1.0:  # (NaN fails both)
            raise ValueError(f"the weight-averaging decay must be in [0, 1), got {decay}")
        self.average = float(decay)
        self.averaged = (frozen_copy(self.actor), frozen_copy(self.value)) if decay > 0 else None
        self.average_steps = 0

    @contextlib.contextmanager
    def acting_live(self) -> Iterator[None]:
        """Within it, act with the trained networks rather than their average (a no-op without averaging)."""
        before, self._live = self._live, True
        try:
            yield
        finally:
            self._live = before

    def _acting(self) -> tuple[nn.Module, nn.Module]:
        """The networks that act: the average, unless there is none or inside :meth:`acting_live`."""
        if self.averaged is None or self._live:
            return self.actor, self.value
        return self.averaged

    @property
    def acting_actor(self) -> nn.Module:
        """The actor that acts (:meth:`act`): the averaged one when averaging, outside :meth:`acting_live`."""
        return self._acting()[0]

    def to(self, device: torch.device | str) -> ExpertIteration:
        """Move the networks (and the optimiser's state) to ``device``."""
        self.actor.to(device)
        self.value.to(device)
        if self.averaged is not None:
            for net in self.averaged:
                net.to(device)
        for state in self.opt.state.values():
            for k, v in state.items():
                if isinstance(v, Tensor):
                    state[k] = v.to(device)
        return self

    def _value_logits(self, obs: Observations, value: nn.Module | None = None) -> Tensor:
        out: Tensor = (self.value if value is None else value)(obs)
        if out.dim() == 2:  # a graph network: one output per action node
            m = obs.mask.to(out.dtype)
            out = (out * m).sum(-1) / m.sum(-1).clamp(min=1.0)
        return out

    @torch.no_grad()
    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` positions among the legal actions: the most probable one (``"greedy"``) or a draw
        from ``π`` (``"sample"``, ``"explore"``); the averaged actor when averaging (module docstring)."""
        actor = self._acting()[0]
        with evaluating(actor):
            dist = MaskedCategorical(actor(obs), obs.mask)
        if mode == "greedy":
            return dist.mode()
        return dist.sample(generator)

    @torch.no_grad()
    def probabilities(self, obs: Observations) -> Tensor:
        """``[B, K]`` ``π(·|s)`` over each state's legal entries (0 elsewhere)."""
        actor = self._acting()[0]
        with evaluating(actor):
            dist = MaskedCategorical(actor(obs), obs.mask)
        return dist.probs * obs.mask

    @torch.no_grad()
    def state_value(self, obs: Observations) -> Tensor:
        """``[B]`` ``σ(v(s))``: the estimated probability that the bridge can be completed from ``s``."""
        value = self._acting()[1]
        with evaluating(value):
            return torch.sigmoid(self._value_logits(obs, value))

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
        if self.averaged is not None:
            t = self.average_steps
            tau = 1.0 - min(self.average, (1.0 + t) / (10.0 + t))
            soft_update(self.averaged[0], self.actor, tau)
            soft_update(self.averaged[1], self.value, tau)
            self.average_steps += 1
        return metrics

    def state_dict(self) -> dict[str, Any]:
        """Networks and optimiser (and the averaged networks, when averaging)."""
        out = {"actor": self.actor.state_dict(), "value": self.value.state_dict(), "opt": self.opt.state_dict()}
        if self.averaged is not None:
            out["average"] = {"decay": self.average, "steps": self.average_steps,
                              "actor": self.averaged[0].state_dict(), "value": self.averaged[1].state_dict()}
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (a state with averaged networks turns averaging on, with its decay)."""
        self.actor.load_state_dict(state["actor"])
        self.value.load_state_dict(state["value"])
        self.opt.load_state_dict(state["opt"])
        avg = state.get("average")
        self.set_average(0.0 if avg is None else float(avg["decay"]))
        if avg is not None and self.averaged is not None:
            self.averaged[0].load_state_dict(avg["actor"])
            self.averaged[1].load_state_dict(avg["value"])
            self.average_steps = int(avg["steps"])
        device = module_device(self.actor)
        self.to(device)


__all__ = ["ExItBatch", "ExpertIteration"]
