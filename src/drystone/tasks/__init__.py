"""Tasks: ground layouts (what must be bridged), reward functions (how building is scored) and the gap
buckets results are reported in (:mod:`drystone.tasks.buckets`).

Layouts and rewards are small protocols so that environments never change when a layout or a reward does:
a :class:`~drystone.tasks.layouts.Layout` samples a :class:`~drystone.tasks.layouts.Task`
(a structure with grounds and obstacles but no blocks); a reward function maps a
:class:`~drystone.tasks.rewards.StepOutcome` to a number.
"""

from drystone.tasks.buckets import BUCKET_KEYS, GAP_BUCKETS, GapBucket, rates_by_bucket
from drystone.tasks.layouts import (
    CenteredGap,
    FixedLayout,
    Layout,
    MultiGap,
    Obstacles,
    RandomGap,
    RandomTargets,
    Task,
)
from drystone.tasks.rewards import REWARD_WEIGHTS, ModularReward, RewardFn, StepOutcome, aggregate

__all__ = [
    "BUCKET_KEYS", "GAP_BUCKETS", "REWARD_WEIGHTS", "CenteredGap", "FixedLayout", "GapBucket", "Layout",
    "ModularReward", "MultiGap", "Obstacles", "RandomGap", "RandomTargets", "RewardFn", "StepOutcome", "Task",
    "aggregate", "rates_by_bucket",
]
