"""A training checkpoint as the planner's hooks: :func:`load_guide` loads a centralized run into a
:class:`~drystone.plan.guide.PolicyGuide`, whose ``prior`` and ``value`` plug into
:class:`drystone.plan.MCTS` (or :func:`drystone.plan.plan`).

Search takes hooks, not checkpoints: :mod:`drystone.plan` never imports :mod:`drystone.train`; loading a
checkpoint belongs here.

>>> from drystone.plan import MCTS                                                  # doctest: +SKIP
>>> guide = load_guide("runs/exp5.3-sac-cpu-seed0/checkpoint.pt", gap=8)             # doctest: +SKIP
>>> mcts = MCTS(shapes, prior=guide.prior, value=guide.value, rollout_policy=True)  # doctest: +SKIP

Needs torch (the ``graph`` extra).
"""

from __future__ import annotations

from pathlib import Path

from drystone.plan.guide import PolicyGuide
from drystone.tasks import Task
from drystone.tasks.layouts import gap_range, make_gap


def load_guide(checkpoint: Path | str, gap: int | None = None, task: Task | None = None, *, floor: float = 0.25,
               temperature: float = 1.0) -> PolicyGuide:
    """The planner guide of the centralized checkpoint ``checkpoint`` on ``task`` (or, without one, on
    the task of gap ``gap`` of the checkpoint's own layout).

    Args:
        checkpoint: a ``checkpoint.pt`` written by a training run, or the run's directory.
        gap: the gap in side lengths, when no ``task`` is given.
        task: the task being planned (its start ground and gap enter the observation).
        floor, temperature: as :class:`~drystone.plan.guide.PolicyGuide`.

    Raises:
        FileNotFoundError, drystone.train.config.ConfigError: as :func:`drystone.train.load_policy`.
        ValueError: neither ``gap`` nor ``task``, a layout without gaps, or a decentralized run.
    """
    from drystone.train.checkpoints import load_policy

    policy = load_policy(checkpoint)
    if task is None:
        layout = policy.env.config.layout
        if gap is None or gap_range(layout) is None:
            raise ValueError("give task=..., or gap=N for a layout with gaps")
        task = make_gap(layout, gap)
    return PolicyGuide(policy, task, floor=floor, temperature=temperature)


__all__ = ["load_guide"]
