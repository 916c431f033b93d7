"""The one masked categorical distribution every learner and every network head uses.

Illegal actions get the logit ``torch.finfo(dtype).min`` — a large *finite* negative (STYLE.md §3), so
that their probability is exactly 0 after the softmax while log-probabilities and entropies stay finite
(``-inf`` would make ``0 · log 0`` a NaN).  Thesis Alg. 4 (``val + κ(m − 1)``, κ ≫ max val) is the same
idea; the thesis code used −1e10.

A row without any legal action (a terminal state carries an all-zero mask) gives a uniform
distribution over all entries; learners never sample such rows (they substitute the terminal value),
and :attr:`MaskedCategorical.has_legal` tells them apart.
"""

from __future__ import annotations

import torch
from torch import Tensor


def masked_logits(logits: Tensor, mask: Tensor) -> Tensor:
    """``logits`` with every entry where ``mask`` is False set to ``finfo(dtype).min``.

    Args:
        logits: ``[..., A]`` floating tensor.
        mask: ``[..., A]`` boolean (or 0/1) tensor of legal actions, broadcastable to ``logits``.
    """
    return logits.masked_fill(~mask.bool(), torch.finfo(logits.dtype).min)


class MaskedCategorical:
    """A batch of categorical distributions over ``A`` actions restricted to the legal ones.

    Args:
        logits: ``[B, A]`` unnormalised log-probabilities (values at illegal entries are ignored).
        mask: ``[B, A]`` boolean tensor of legal actions.

    Attributes:
        mask: ``[B, A]`` bool.
        logits: ``[B, A]`` the masked logits.
        log_probs: ``[B, A]`` log-softmax of the masked logits (finite everywhere).
        probs: ``[B, A]`` softmax; exactly 0 at illegal entries of rows that have a legal action.
    """

    def __init__(self, logits: Tensor, mask: Tensor) -> None:
        if logits.shape != mask.shape:
            raise ValueError(f"logits {tuple(logits.shape)} and mask {tuple(mask.shape)} must have the same shape")
        self.mask = mask.bool()
        self.logits = masked_logits(logits, self.mask)
        self.log_probs = torch.log_softmax(self.logits, dim=-1)
        self.probs = self.log_probs.exp()

    @property
    def has_legal(self) -> Tensor:
        """``[B]`` bool: the row has at least one legal action."""
        return self.mask.any(dim=-1)

    def entropy(self) -> Tensor:
        """``[B]`` entropy ``−Σ_a π(a) log π(a)`` over the legal actions (nats)."""
        plogp = torch.where(self.mask, self.probs * self.log_probs, torch.zeros_like(self.probs))
        return -plogp.sum(dim=-1)

    def log_prob(self, actions: Tensor) -> Tensor:
        """``[B]`` log-probability of ``actions`` (``[B]`` long)."""
        return self.log_probs.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)

    def expectation(self, values: Tensor) -> Tensor:
        """``[B]`` ``Σ_a π(a) · values[a]`` (``values``: ``[B, A]``; illegal entries contribute 0)."""
        return torch.where(self.mask, self.probs * values, torch.zeros_like(values)).sum(dim=-1)

    def mode(self) -> Tensor:
        """``[B]`` long: the most probable legal action (the first one on ties)."""
        return self.logits.argmax(dim=-1)

    def sample(self, generator: torch.Generator | None = None) -> Tensor:
        """``[B]`` long: one action per row, drawn by inverse CDF with ``generator``.

        An illegal action has probability exactly 0 and is never drawn: the inverse CDF picks the first
        index whose cumulative probability exceeds ``u · total`` with ``u ∈ [0, 1)``, and a zero-probability
        entry never raises the cumulative sum.
        """
        cdf = torch.cumsum(self.probs, dim=-1)
        total = cdf[..., -1:]
        u = torch.rand(total.shape, generator=generator, dtype=cdf.dtype, device=cdf.device)
        idx = torch.searchsorted(cdf, u * total, right=True)
        # u·total < total, so idx < A except for rounding at the very top: fall back to the mode
        return torch.where(idx < cdf.shape[-1], idx, self.mode().unsqueeze(-1)).squeeze(-1)


def epsilon_greedy(dist: MaskedCategorical, epsilon: float, generator: torch.Generator | None = None) -> Tensor:
    """``[B]`` long: with probability ``epsilon`` a uniformly drawn legal action, else the mode
    (thesis Alg. 5)."""
    greedy = dist.mode()
    if epsilon <= 0.0:
        return greedy
    uniform = MaskedCategorical(torch.zeros_like(dist.logits), dist.mask).sample(generator)
    explore = torch.rand(greedy.shape, generator=generator, device=greedy.device) < epsilon
    return torch.where(explore, uniform, greedy)


__all__ = ["MaskedCategorical", "epsilon_greedy", "masked_logits"]
