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

How an update is computed (the same numbers, up to rounding, as the plain sequence of the formulas:
:meth:`SAC._reference_update`, which a test compares it with; ``docs/performance.md`` "SAC updates"):
``π(·|s′)``, ``g′_1(s′)`` and ``g′_2(s′)`` are one stacked forward (their trunks' convolutions as one
grouped convolution, :func:`~drystone.agents.networks.forward_many`) over the non-terminal ``s′`` only
(a terminal one's value is ``α⁺ H_t`` whatever the networks say), so are ``g_1(s), g_2(s)`` for the
losses (one backward of ``l_{g_1} + l_{g_2}``: each critic's parameters get only their own loss's
gradient) and again after the critic step; the optimisers are :class:`~drystone.agents.common.BlockedNAdam`
(NAdam in one compiled pass per tensor, or cache-blocked without numba); both targets are
soft-updated in one multi-tensor call; the metrics are read in one conversion at the end.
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
from drystone.agents.distributions import MaskedCategorical
from drystone.agents.networks import channels_last, forward_many, plain_kernels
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
        self.opt_actor = BlockedNAdam(actor.parameters(), lr=cfg.lr * cfg.policy_lr_ratio,
                                      weight_decay=cfg.weight_decay, foreach=True)
        self.opt_critics = [BlockedNAdam(c.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=True)
                            for c in (critic1, critic2)]
        self.opt_alpha = BlockedNAdam([self.alpha], lr=cfg.lr_alpha, foreach=True)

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

    def update(self, batch: TransitionBatch, actor: bool = True) -> dict[str, float]:
        """One update of Alg. 8 on ``batch``; returns its metrics.

        Args:
            actor: also step the actor and α (``False``: the critics only, e.g. while they are fitted to
                a cloned actor before it may move; the actor's and α's losses are still reported).
        """
        cfg = self.cfg
        batch = batch.to(module_device(self.actor))
        s, s2, a = channels_last(batch.obs), channels_last(batch.next_obs), batch.action
        alpha_plus = self.alpha_plus
        with torch.no_grad():
            with evaluating(self.actor):
                next_logits, nq1, nq2 = self._next_outputs(s2, batch.terminal)
            next_dist = MaskedCategorical(next_logits, s2.mask)
            tgt = sac_target(batch.reward, batch.terminal, next_dist, nq1, nq2, alpha_plus, cfg.gamma,
                             cfg.target_entropy, cfg.lower_bound_v)
        qs = forward_many(self.critics, s)
        critic_losses = [sac_critic_loss(q, a, tgt.y, cfg.huber_delta) for q in qs]
        for opt in self.opt_critics:
            opt.zero_grad(set_to_none=True)
        # each critic's parameters get the gradient of their own loss only
        torch.stack(critic_losses).sum().backward()  # type: ignore[no-untyped-call]
        if cfg.critic_max_grad_norm is not None:
            for critic in self.critics:
                clip_and_norm(critic, cfg.critic_max_grad_norm)
        for opt in self.opt_critics:
            opt.step()
        with torch.no_grad(), evaluating(*self.critics):
            q_min = torch.minimum(*forward_many(self.critics, s))
        dist = MaskedCategorical(self.actor(s), s.mask)
        entropy = dist.entropy()
        actor_loss = sac_actor_loss(dist, q_min, alpha_plus)
        alpha_loss = sac_alpha_loss(self.alpha, entropy.mean().detach(), cfg.target_entropy)
        grad_norm = 0.0
        if actor:
            self.opt_alpha.zero_grad(set_to_none=True)
            alpha_loss.backward()  # type: ignore[no-untyped-call]
            self.opt_alpha.step()
            self.opt_actor.zero_grad(set_to_none=True)
            actor_loss.backward()  # type: ignore[no-untyped-call]
            grad_norm = clip_and_norm(self.actor, cfg.max_grad_norm)
            self.opt_actor.step()
        soft_update(self.targets, self.critics, cfg.tau)
        with torch.no_grad():
            values: dict[str, Tensor] = {}
            for k, (q, loss) in enumerate(zip(qs, critic_losses)):
                values[f"critic_loss_{k}"] = loss
                values[f"q_{k}"] = q.gather(-1, a.unsqueeze(-1)).mean()
            values.update(
                actor_loss=actor_loss, alpha_loss=alpha_loss, alpha=alpha_plus, alpha_raw=self.alpha,
                policy_entropy=entropy.mean(), policy_grad_norm=torch.tensor(grad_norm), v_target=tgt.v_next.mean(),
                v_target_no_entropy=tgt.v_next_no_entropy.mean(), target=tgt.y.mean(),
                reward=batch.reward.mean(), terminal_fraction=batch.terminal.float().mean(),
            )
            numbers = torch.stack([v.detach().cpu().float().reshape(()) for v in values.values()]).tolist()
        metrics = dict(zip(values, numbers))
        metrics["policy_grad_norm"] = grad_norm  # the float itself, not its float32 rounding
        return metrics

    def _next_outputs(self, s2: Observations, terminal: Tensor) -> list[Tensor]:
        """``[π logits, g′_1, g′_2]`` at ``s2`` (``[B, K]`` each, one stacked forward), evaluated on the
        rows of non-terminal transitions only: a terminal row's value is replaced by ``α⁺ H_t`` in the
        target, so its outputs are left 0.  The networks are in eval mode here, so a row's outputs do
        not depend on the other rows of the batch."""
        nets = [self.actor, *self.targets]
        x = s2.inputs
        if not isinstance(x, Tensor) or not bool(terminal.any()):
            return forward_many(nets, s2)
        rows = (~terminal).nonzero().squeeze(1)
        if not rows.numel():
            return [torch.zeros(s2.mask.shape, device=s2.mask.device) for _ in nets]
        live = Observations(x[rows], s2.mask[rows], None if s2.actions is None else s2.actions[rows])
        out = []
        for part in forward_many(nets, live):
            full = part.new_zeros(s2.mask.shape)
            full[rows] = part
            out.append(full)
        return out

    def _reference_update(self, batch: TransitionBatch, actor: bool = True) -> dict[str, float]:
        """:meth:`update` computed plainly, as before it was optimised: every network called on its own
        (:func:`~drystone.agents.networks.plain_kernels`), one backward and step per critic,
        ``torch.optim.NAdam``'s own step, ``clip_grad_norm_``, the soft update tensor by tensor.
        The same numbers up to rounding; for the equality test and ``benchmarks/bench_train.py``."""
        cfg = self.cfg
        batch = batch.to(module_device(self.actor))
        s, s2, a = batch.obs, batch.next_obs, batch.action
        alpha_plus = self.alpha_plus

        def clip(module: nn.Module, max_norm: float | None) -> float:
            params = [p for p in module.parameters() if p.grad is not None]
            bound = max_norm if max_norm is not None else float("inf")
            return float(torch.nn.utils.clip_grad_norm_(params, bound)) if params else 0.0

        with plain_kernels(self):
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
                clip(critic, cfg.critic_max_grad_norm)
                torch.optim.NAdam.step(opt)
                metrics[f"critic_loss_{k}"] = float(loss.detach())
                metrics[f"q_{k}"] = float(q.detach().gather(-1, a.unsqueeze(-1)).mean())
            with torch.no_grad(), evaluating(*self.critics):
                q_min = torch.minimum(*(c(s) for c in self.critics))
            dist = MaskedCategorical(self.actor(s), s.mask)
            entropy = dist.entropy()
            actor_loss = sac_actor_loss(dist, q_min, alpha_plus)
            alpha_loss = sac_alpha_loss(self.alpha, entropy.mean().detach(), cfg.target_entropy)
            grad_norm = 0.0
            if actor:
                self.opt_alpha.zero_grad(set_to_none=True)
                alpha_loss.backward()  # type: ignore[no-untyped-call]
                torch.optim.NAdam.step(self.opt_alpha)
                self.opt_actor.zero_grad(set_to_none=True)
                actor_loss.backward()  # type: ignore[no-untyped-call]
                grad_norm = clip(self.actor, cfg.max_grad_norm)
                torch.optim.NAdam.step(self.opt_actor)
            with torch.no_grad():
                for target, critic in zip(self.targets, self.critics):
                    src = critic.state_dict()
                    for name, t in target.state_dict().items():
                        if t.dtype.is_floating_point:
                            t.mul_(1.0 - cfg.tau).add_(src[name], alpha=cfg.tau)
                        else:
                            t.copy_(src[name])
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
