"""Evaluation with one generator per gap: the same numbers whichever gaps are evaluated, and where.

``drystone eval`` and its parallel version (``drystone eval --ray``, one Ray task per gap, see
:mod:`drystone.scale.parallel`) both use :func:`evaluate_seeded`, so they agree for a seed.
"""

from __future__ import annotations

import numpy as np
import torch

from drystone.agents.common import ActMode, Learner
from drystone.train.environments import Observer
from drystone.train.loop import Env, GapStats, evaluate


def gap_generator(seed: int, gap: int) -> torch.Generator:
    """The generator of one gap's evaluation episodes, seeded from ``(seed, gap)`` alone."""
    return torch.Generator().manual_seed(int(np.random.SeedSequence([seed, gap]).generate_state(1)[0]))


def evaluate_seeded(env: Env, observer: Observer, learners: list[Learner], gaps: list[int], mode: ActMode,
                    episodes: int, seed: int) -> dict[int, GapStats]:
    """:func:`~drystone.train.loop.evaluate` (``episodes`` episodes per gap, ``mode`` ``"greedy"`` or
    ``"explore"``) with each gap's own generator :func:`gap_generator` ``(seed, gap)``.

    Returns:
        ``{gap: GapStats}`` in the order of ``gaps``.
    """
    out: dict[int, GapStats] = {}
    for g in gaps:
        stats = evaluate(env, observer, learners, [g], mode, episodes, gap_generator(seed, g))
        assert stats is not None
        out[g] = stats[g]
    return out


__all__ = ["evaluate_seeded", "gap_generator"]
