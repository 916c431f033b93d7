"""The modular reward of thesis §3.2.3 (facts §5), with Table 8's weights as defaults.

``failure`` returns only the failure weight; otherwise the reward is the action's cost, plus the
success bonus, plus the "closer" bonus, plus a bonus per contact side and a (default 0) weight per pair
of opposite contact sides.  The thesis code's opposite-sides test fired also when a direction had no
contact at all (facts §11.9); here it counts the orientations ``o`` for which the new block touches on
both ``o`` and ``o + 3``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Literal, Protocol

import numpy as np

from drystone.sim.types import IntArray


@dataclass(frozen=True)
class StepOutcome:
    """What one robot's action did, as the reward sees it.

    Attributes:
        action: ``"place"`` or ``"stay"``.
        failure: the action ended the episode as a failure (unstable release, collision, invalid).
        success: the structure connects every ground and stands without robots.
        closer: the new block lowered the free-air distance ``d*`` between two regions.
        n_sides: ``[6]`` contact sides of the new block per orientation (zeros for "stay").
    """

    action: Literal["place", "stay"]
    failure: bool = False
    success: bool = False
    closer: bool = False
    n_sides: IntArray = field(default_factory=lambda: np.zeros(6, dtype=np.int64))


class RewardFn(Protocol):
    """A reward function: one number for one robot's step."""

    def __call__(self, outcome: StepOutcome) -> float: ...


@dataclass(frozen=True)
class ModularReward:
    """Thesis §3.2.3 with the weights of its Table 8 (every weight configurable).

    Attributes:
        success: bonus when the structure is finished (+5).
        failure: the whole reward of a failing step (−2).
        closer: bonus when the block lowers ``d*`` (+0.4).
        per_side: bonus per contact side of the new block (+0.05).
        opposite_sides: weight per orientation pair touched on both sides (0).
        place: cost of a place action (−0.2).
        stay: cost of a stay action (−0.3; the thesis code's example used −0.1).

    A training run sets them with ``--set reward.NAME=VALUE`` (:class:`drystone.train.config.TrainConfig`).
    """

    success: float = 5.0
    failure: float = -2.0
    closer: float = 0.4
    per_side: float = 0.05
    opposite_sides: float = 0.0
    place: float = -0.2
    stay: float = -0.3

    def __call__(self, outcome: StepOutcome) -> float:
        """The reward of ``outcome``."""
        if outcome.failure:
            return self.failure
        r = self.place if outcome.action == "place" else self.stay
        if outcome.success:
            r += self.success
        if outcome.closer:
            r += self.closer
        n = np.asarray(outcome.n_sides)
        r += self.per_side * float(n.sum())
        if self.opposite_sides:
            both = (n[:3] > 0) & (n[3:] > 0)
            r += self.opposite_sides * float(both.sum())
        return float(r)


REWARD_WEIGHTS: tuple[str, ...] = tuple(f.name for f in fields(ModularReward))
"""The names of :class:`ModularReward`'s weights (``drystone train --set reward.NAME=VALUE``)."""

Aggregation = Literal["mean", "sum", "individual"]


def aggregate(rewards: Sequence[float], how: Aggregation) -> list[float]:
    """Per-agent rewards after aggregation (thesis §3.2.3, §5.2).

    ``"individual"`` keeps each robot's own reward; ``"mean"`` gives every robot the mean (what the
    thesis code ran in exp 5.2: it keeps the single-robot scale, so the failure reward stays the
    value lower bound); ``"sum"`` gives every robot the sum (the thesis text's wording).
    """
    if how == "individual":
        return [float(r) for r in rewards]
    total = float(sum(rewards))
    if how == "sum":
        return [total] * len(rewards)
    if how == "mean":
        return [total / max(1, len(rewards))] * len(rewards)
    raise ValueError(f"unknown reward aggregation {how!r}; use 'mean', 'sum' or 'individual'")
