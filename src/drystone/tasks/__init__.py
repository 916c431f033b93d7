"""Tasks: ground layouts (what must be bridged) and reward functions (how building is scored).

Both are small protocols so that environments never change when a layout or a reward does:
a :class:`~drystone.tasks.layouts.Layout` samples a :class:`~drystone.tasks.layouts.Task`
(a structure with grounds and obstacles but no blocks); a reward function maps a
:class:`~drystone.tasks.rewards.StepOutcome` to a number.
"""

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
from drystone.tasks.rewards import ModularReward, RewardFn, StepOutcome, aggregate

__all__ = [
    "CenteredGap", "FixedLayout", "Layout", "ModularReward", "MultiGap", "Obstacles", "RandomGap",
    "RandomTargets", "RewardFn", "StepOutcome", "Task", "aggregate",
]
