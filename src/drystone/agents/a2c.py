r"""Advantage actor-critic with a soft-updated target value network and ε-greedy exploration:
thesis Alg. 6 (facts §8.5).

Networks: a policy ``f`` (logits), a value network ``g`` and its target copy ``g′``.  For a mini-batch
``(s, m, a, r, s′, m′)`` from the replay buffer:

.. math::

    y &= r \text{ if } s′ \text{ is terminal, else } r + γ \max(g′(s′), V_{lb}) \\
    v &= g(s),\qquad l_v = \text{mean}(v − y)^2 \\
    l_p &= \text{mean}[−(y − v) \log(π(a|s) + ε_{log})] − c_H \text{mean } H(π(·|s))
         \quad (y − v \text{ detached}, c_H = \text{entropy\_coef}, 0 \text{ in the thesis})

(``ε_log = policy_log_eps`` = 1e−10, as the thesis code: the ε-greedy behaviour replays actions whose
probability is nearly 0, and ``−A log π(a)`` is unbounded below for ``A < 0`` — without the floor the
logits diverge; with it the gradient vanishes once ``π(a) ≪ ε_log``.)

one NAdam step for ``g`` and one for ``f`` (its gradient clipped to ``max_grad_norm``), then
``θ′_g ← (1 − τ)θ′_g + τθ_g`` (BatchNorm buffers included).  The behaviour policy is ε-greedy over π
(thesis Alg. 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.common import (
    ActMode,
    BlockedNAdam,
    clip_and_norm,
    evaluating,
    frozen_copy,
    module_device,
    soft_update,
)
from drystone.agents.config import LearnerConfig
from drystone.agents.distributions import MaskedCategorical, epsilon_greedy
from drystone.agents.replay import TransitionBatch


@dataclass
class A2CLosses:
    """Losses of one A2C update.

    Attributes:
        value: ``l_v``.
        policy: ``l_p``.
        y: ``[B]`` the value target.
        advantage: ``[B]`` ``y − v`` (detached).
    """

    value: Tensor
    policy: Tensor
    y: Tensor
    advantage: Tensor


def a2c_target(reward: Tensor, terminal: Tensor, next_v: Tensor, gamma: float, lower_bound: float | None) -> Tensor:
    """``[B]`` ``r`` where terminal, else ``r + γ max(g′(s′), V_lb)``."""
    v = next_v.clamp(min=lower_bound) if lower_bound is not None else next_v
    return torch.where(terminal, reward, reward + gamma * v)


def a2c_losses(v: Tensor, y: Tensor, dist: MaskedCategorical, action: Tensor, entropy_coef: float = 0.0,
               log_eps: float = 1e-10) -> A2CLosses:
    """Value and policy losses (module docstring) from ``v = g(s)`` ``[B]``, target ``y`` ``[B]`` and π."""
    value = F.mse_loss(v, y)
    adv = (y - v).detach()
    p = dist.probs.gather(-1, action.long().unsqueeze(-1)).squeeze(-1)
    logp = torch.log(p + log_eps) if log_eps > 0 else dist.log_prob(action)
    policy = -(adv * logp).mean()
    if entropy_coef:
        policy = policy - entropy_coef * dist.entropy().mean()
    return A2CLosses(value, policy, y, adv)


class A2C(nn.Module):
    """A2C (module docstring).

    Args:
        actor: observations → ``[B, A]`` logits.
        value: observations → ``[B]`` state values.
        cfg: hyper-parameters.
    """

    def __init__(self, actor: nn.Module, value: nn.Module, cfg: LearnerConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.actor = actor
        self.value = value
        self.target = frozen_copy(value)
        self.opt_actor = BlockedNAdam(actor.parameters(), lr=cfg.lr * cfg.policy_lr_ratio,
                                      weight_decay=cfg.weight_decay, foreach=True)
        self.opt_value = BlockedNAdam(value.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=True)

    @torch.no_grad()
    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` actions: ``"explore"`` ε-greedy, ``"greedy"`` the mode, ``"sample"`` a draw from π."""
        with evaluating(self.actor):
            logits = self.actor(obs.to(module_device(self.actor))).cpu()  # sample on the CPU generator
        dist = MaskedCategorical(logits, obs.mask.cpu())
        if mode == "greedy":
            return dist.mode()
        if mode == "sample":
            return dist.sample(generator)
        return epsilon_greedy(dist, self.cfg.epsilon, generator)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        """One update of Alg. 6 on ``batch``; returns its metrics."""
        cfg = self.cfg
        batch = batch.to(module_device(self.actor))
        s, s2, a = batch.obs, batch.next_obs, batch.action
        with torch.no_grad():
            next_v = self.target(s2)
            y = a2c_target(batch.reward, batch.terminal, next_v, cfg.gamma, cfg.lower_bound_v)
        v = self.value(s)
        dist = MaskedCategorical(self.actor(s), s.mask)
        losses = a2c_losses(v, y, dist, a, cfg.entropy_coef, cfg.policy_log_eps)
        self.opt_value.zero_grad(set_to_none=True)
        losses.value.backward()  # type: ignore[no-untyped-call]
        if cfg.critic_max_grad_norm is not None:
            clip_and_norm(self.value, cfg.critic_max_grad_norm)
        self.opt_value.step()
        self.opt_actor.zero_grad(set_to_none=True)
        losses.policy.backward()  # type: ignore[no-untyped-call]
        grad_norm = clip_and_norm(self.actor, cfg.max_grad_norm)
        self.opt_actor.step()
        soft_update(self.target, self.value, cfg.tau)
        live = ~batch.terminal
        return {
            "value_loss": float(losses.value.detach()), "actor_loss": float(losses.policy.detach()),
            "v": float(v.detach().mean()),
            "v_target": float(next_v[live].mean()) if bool(live.any()) else 0.0, "target": float(y.mean()),
            "advantage": float(losses.advantage.mean()), "policy_entropy": float(dist.entropy().detach().mean()),
            "policy_grad_norm": grad_norm, "reward": float(batch.reward.mean()),
            "terminal_fraction": float(batch.terminal.float().mean()),
        }

    def state_dict(self, *args: Any, **kwargs: Any) -> dict[str, Any]:  # type: ignore[override]
        """Networks, target and the two optimisers."""
        return {"modules": super().state_dict(*args, **kwargs), "opt_actor": self.opt_actor.state_dict(),
                "opt_value": self.opt_value.state_dict()}

    def load_state_dict(self, state: dict[str, Any], strict: bool = True, assign: bool = False) -> Any:  # type: ignore[override]
        """Restore :meth:`state_dict`."""
        result = super().load_state_dict(state["modules"], strict=strict, assign=assign)
        self.opt_actor.load_state_dict(state["opt_actor"])
        self.opt_value.load_state_dict(state["opt_value"])
        return result


__all__ = ["A2C", "A2CLosses", "a2c_losses", "a2c_target"]
