r"""Discrete soft actor-critic with a target entropy: thesis Alg. 8, with the details of facts §8.4.

Networks: an actor ``f`` (logits), two critics ``g_1, g_2`` (Q-values over the same entries) and their
target copies ``g′_1, g′_2``.  ``α`` is a raw learned scalar; wherever it acts as a bonus the
non-negative ``α⁺ = max(α, 0)`` is used (thesis §4.5.2).  For a mini-batch ``(s, m, a, r, s′, m′)``:

.. math::

    V′_k(s′) &= Σ_a π(a|s′) g′_k(s′, a) + α⁺ H(π(·|s′)),\qquad V′ = \min_k V′_k \\
    V′ &= α⁺ H_t \text{ if } s′ \text{ is terminal},\qquad V′ ← \max(V′, V_{lb}) \\
    y &= r + γ V′ \\
    l_{g_k} &= \text{mean Huber}_δ(g_k(s, a) − y) \\
    Q^- &= \min(g_1(s), g_2(s)) \text{ (action-wise, after the critic step, detached)} \\
    l_f &= \text{mean}_s [ −α⁺ H(π(·|s)) − Σ_a π(a|s) Q^-(s, a) ] \\
    l_α &= \text{ELU}(α) (\bar H − H_t),\quad \bar H = \text{batch-mean entropy (detached)}

then one NAdam step for each critic, for α and for the actor (its gradient clipped to
``max_grad_norm``), and the soft update ``θ′ ← (1 − τ)θ′ + τθ`` of both targets, BatchNorm buffers
included.  ``π(·|s′)`` and the targets are evaluated in eval mode (BatchNorm running statistics),
``π(·|s)`` and ``g_k(s)`` for the losses in train mode.  Which choices follow the thesis text and which
its code is in ``docs/algorithms.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from drystone.agents.codecs import Observations
from drystone.agents.common import ActMode, clip_and_norm, evaluating, frozen_copy, module_device, soft_update
from drystone.agents.config import LearnerConfig
from drystone.agents.distributions import MaskedCategorical
from drystone.agents.replay import TransitionBatch


@dataclass
class SACTarget:
    """The regression target of the critics.

    Attributes:
        y: ``[B]`` ``r + γ V′``.
        v_next: ``[B]`` ``V′`` after the terminal value and the lower bound.
        v_next_no_entropy: ``[B]`` ``min_k Σ_a π(a|s′) g′_k(s′, a)`` (0 where terminal): the value
            without the entropy bonus (thesis Fig. 37a's second curve).
    """

    y: Tensor
    v_next: Tensor
    v_next_no_entropy: Tensor


def sac_target(reward: Tensor, terminal: Tensor, next_dist: MaskedCategorical, next_q1: Tensor, next_q2: Tensor,
               alpha_plus: Tensor, gamma: float, target_entropy: float, lower_bound: float | None) -> SACTarget:
    """The critics' target (module docstring); every input ``[B]`` or ``[B, A]``, no gradient needed."""
    h = next_dist.entropy()
    e1, e2 = next_dist.expectation(next_q1), next_dist.expectation(next_q2)
    v = torch.minimum(e1, e2) + alpha_plus * h
    v = torch.where(terminal, alpha_plus * target_entropy * torch.ones_like(v), v)
    if lower_bound is not None:
        v = v.clamp(min=lower_bound)
    no_entropy = torch.where(terminal, torch.zeros_like(v), torch.minimum(e1, e2))
    return SACTarget(reward + gamma * v, v, no_entropy)


def sac_critic_loss(q: Tensor, action: Tensor, y: Tensor, delta: float) -> Tensor:
    """Mean Huber loss between ``q[b, a_b]`` (``q``: ``[B, A]``) and ``y`` (``[B]``)."""
    q_sa = q.gather(-1, action.unsqueeze(-1)).squeeze(-1)
    return F.huber_loss(q_sa, y, delta=delta)


def sac_actor_loss(dist: MaskedCategorical, q_min: Tensor, alpha_plus: Tensor) -> Tensor:
    """``mean_s[−α⁺ H(π(·|s)) − Σ_a π(a|s) Q⁻(s, a)]`` (``q_min`` detached, ``[B, A]``)."""
    return (-alpha_plus * dist.entropy() - dist.expectation(q_min)).mean()


def sac_alpha_loss(alpha: Tensor, mean_entropy: Tensor, target_entropy: float) -> Tensor:
    """``ELU(α)(H̄ − H_t)`` (thesis §4.5.2; ``mean_entropy`` detached)."""
    return F.elu(alpha) * (mean_entropy - target_entropy)


class SAC(nn.Module):
    """Discrete SAC (module docstring).

    Args:
        actor: observations → ``[B, A]`` logits.
        critic1, critic2: observations (and mask) → ``[B, A]`` Q-values, initialised independently.
        cfg: hyper-parameters.
    """

    def __init__(self, actor: nn.Module, critic1: nn.Module, critic2: nn.Module, cfg: LearnerConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.actor = actor
        self.critics = nn.ModuleList([critic1, critic2])
        self.targets = nn.ModuleList([frozen_copy(critic1), frozen_copy(critic2)])
        self.alpha = nn.Parameter(torch.tensor(float(cfg.init_alpha)))
        self.opt_actor = torch.optim.NAdam(actor.parameters(), lr=cfg.lr * cfg.policy_lr_ratio,
                                           weight_decay=cfg.weight_decay, foreach=True)
        self.opt_critics = [torch.optim.NAdam(c.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=True)
                            for c in (critic1, critic2)]
        self.opt_alpha = torch.optim.NAdam([self.alpha], lr=cfg.lr_alpha, foreach=True)

    @property
    def alpha_plus(self) -> Tensor:
        """``α⁺ = max(α, 0)`` (detached)."""
        return torch.relu(self.alpha.detach())

    @torch.no_grad()
    def act(self, obs: Observations, mode: ActMode, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` actions: ``"greedy"`` the mode of π, ``"explore"``/``"sample"`` a draw from π."""
        with evaluating(self.actor):
            logits = self.actor(obs.to(module_device(self.actor))).cpu()  # sample on the CPU generator
        dist = MaskedCategorical(logits, obs.mask.cpu())
        return dist.mode() if mode == "greedy" else dist.sample(generator)

    def update(self, batch: TransitionBatch) -> dict[str, float]:
        """One update of Alg. 8 on ``batch``; returns its metrics."""
        cfg = self.cfg
        batch = batch.to(module_device(self.actor))
        s, s2, a = batch.obs, batch.next_obs, batch.action
        alpha_plus = self.alpha_plus
        with torch.no_grad():
            with evaluating(self.actor):
                next_dist = MaskedCategorical(self.actor(s2), s2.mask)
            nq1, nq2 = (t(s2) for t in self.targets)
            tgt = sac_target(batch.reward, batch.terminal, next_dist, nq1, nq2, alpha_plus, cfg.gamma,
                             cfg.target_entropy, cfg.lower_bound_v)
        metrics: dict[str, float] = {}
        for k, (critic, opt) in enumerate(zip(self.critics, self.opt_critics)):
            q = critic(s)
            loss = sac_critic_loss(q, a, tgt.y, cfg.huber_delta)
            opt.zero_grad(set_to_none=True)
            loss.backward()  # type: ignore[no-untyped-call]
            clip_and_norm(critic, cfg.critic_max_grad_norm)
            opt.step()
            metrics[f"critic_loss_{k}"] = float(loss.detach())
            metrics[f"q_{k}"] = float(q.detach().gather(-1, a.unsqueeze(-1)).mean())
        with torch.no_grad(), evaluating(*self.critics):
            q_min = torch.minimum(*(c(s) for c in self.critics))
        dist = MaskedCategorical(self.actor(s), s.mask)
        entropy = dist.entropy()
        actor_loss = sac_actor_loss(dist, q_min, alpha_plus)
        alpha_loss = sac_alpha_loss(self.alpha, entropy.mean().detach(), cfg.target_entropy)
        self.opt_alpha.zero_grad(set_to_none=True)
        alpha_loss.backward()  # type: ignore[no-untyped-call]
        self.opt_alpha.step()
        self.opt_actor.zero_grad(set_to_none=True)
        actor_loss.backward()  # type: ignore[no-untyped-call]
        grad_norm = clip_and_norm(self.actor, cfg.max_grad_norm)
        self.opt_actor.step()
        for target, critic in zip(self.targets, self.critics):
            soft_update(target, critic, cfg.tau)
        metrics.update(
            actor_loss=float(actor_loss.detach()), alpha_loss=float(alpha_loss.detach()), alpha=float(alpha_plus),
            alpha_raw=float(self.alpha.detach()), policy_entropy=float(entropy.detach().mean()),
            policy_grad_norm=grad_norm, v_target=float(tgt.v_next.mean()),
            v_target_no_entropy=float(tgt.v_next_no_entropy.mean()), target=float(tgt.y.mean()),
            reward=float(batch.reward.mean()), terminal_fraction=float(batch.terminal.float().mean()),
        )
        return metrics

    def state_dict(self, *args: Any, **kwargs: Any) -> dict[str, Any]:  # type: ignore[override]
        """Networks, targets, α and the four optimisers."""
        return {
            "modules": super().state_dict(*args, **kwargs),
            "opt_actor": self.opt_actor.state_dict(),
            "opt_critics": [o.state_dict() for o in self.opt_critics],
            "opt_alpha": self.opt_alpha.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any], strict: bool = True, assign: bool = False) -> Any:  # type: ignore[override]
        """Restore :meth:`state_dict`."""
        result = super().load_state_dict(state["modules"], strict=strict, assign=assign)
        self.opt_actor.load_state_dict(state["opt_actor"])
        for o, st in zip(self.opt_critics, state["opt_critics"]):
            o.load_state_dict(st)
        self.opt_alpha.load_state_dict(state["opt_alpha"])
        return result


__all__ = ["SAC", "SACTarget", "sac_actor_loss", "sac_alpha_loss", "sac_critic_loss", "sac_target"]
