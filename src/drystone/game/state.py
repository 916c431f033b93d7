"""The build state of an episode and the flat actions of the base action sets, as rule-level actions.

:class:`BuildState` is everything an encoder, a learner or a planner may look at; :func:`to_action`
turns a flat index of an :class:`~drystone.game.actions.ActionSet` into the robot-level
:class:`~drystone.sim.episode.Action` that :func:`drystone.game.rules.apply` decides, and
:func:`sequential_step` is the centralized game's step (mask check, then the macro-action).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from drystone.game.actions import ActionSet, Decoded
from drystone.game.rules import Stands, Transition, apply
from drystone.sim.episode import Action
from drystone.sim.structure import Structure
from drystone.tasks.layouts import Layout, Task, make_gap


@dataclass(frozen=True)
class BuildState:
    """Everything an observation encoder may look at.

    Attributes:
        structure: the current structure (with holds).
        task: the episode's task.
        robot: the robot to act next (centralized game) or -1 (simultaneous).
        steps: actions (centralized) or rounds (decentralized) taken so far.
        done: the episode ended (success or failure).
    """

    structure: Structure
    task: Task
    robot: int
    steps: int
    done: bool = False

    @property
    def last_element(self) -> int:
        """Element id of the last placed block, or of the start ground before any block."""
        s = self.structure
        return len(s.elements) - 1 if s.n_blocks else self.task.start_ground


def next_robot(structure: Structure) -> int:
    """The robot whose turn it is when robots take turns (the centralized game and the planner's
    plans): the lowest-numbered robot that holds nothing, else the one holding the oldest block.

    On a sequential trajectory from the empty task (robot 0 first, then alternating) this is exactly
    the robot to act, so a state of the simultaneous game (``BuildState.robot == -1``) can be planned
    and labelled as the centralized game would (centralized training of decentralized policies:
    the robot to act places, every other robot stays).
    """
    holds = structure.holds
    free = [r for r, b in enumerate(holds) if b < 0]
    if free:
        return free[0]
    return min(range(len(holds)), key=lambda r: holds[r])


def task_from_options(layout: Layout, options: dict[str, Any] | None, rng: np.random.Generator) -> Task:
    """The task of a reset: ``options["task"]`` if given, else ``layout.make(options["gap"])``, else a
    task sampled with ``rng``.

    Raises:
        ValueError: a gap was asked of a layout without gaps (or outside its range).
    """
    options = options or {}
    if "task" in options:
        task: Task = options["task"]
        return task
    if "gap" in options:
        return make_gap(layout, int(options["gap"]))
    return layout.sample(rng)


def decoded_action(structure: Structure, aset: ActionSet, d: Decoded) -> Action:
    """The robot-level action of a decoded place or stay action (the new block held by its robot).

    Raises:
        IndexError: a side id that the support or the new block does not have.
    """
    if d.stay:
        return Action.stay(d.robot)
    shape = aset.block_shapes[d.shape]
    offset = structure.relative_offset(d.support, d.support_side, shape, d.new_side, d.k)
    return Action.place(d.robot, shape, offset)


def is_legal(legal: np.ndarray, index: int) -> bool:
    """Whether ``index`` is one of ``legal``, the sorted flat indices of :meth:`ActionSet.legal
    <drystone.game.actions.ActionSet.legal>` (a binary search)."""
    at = int(np.searchsorted(legal, index))
    return at < len(legal) and int(legal[at]) == index


def to_action(
    state: BuildState, aset: ActionSet, index: int, mask: np.ndarray | None = None, robot: int | None = None,
    *, legal: np.ndarray | None = None,
) -> Action | None:
    """The action of flat index ``index`` in ``state``, or ``None`` when it is illegal: outside the set,
    not in ``mask`` (or not in ``legal``), for another robot than the one to act, or naming sides that
    do not exist.

    Args:
        mask: ``[n]`` the legal actions as a mask; or, instead,
        legal: ``[m]`` the legal actions as sorted flat indices (:meth:`ActionSet.legal
            <drystone.game.actions.ActionSet.legal>`).
        robot: the acting robot (the per-robot set has no robot dimension; default ``state.robot``).

    Raises:
        ValueError: neither ``mask`` nor ``legal`` given.
    """
    if not (0 <= index < aset.n):
        return None
    if mask is not None:
        if not mask[index]:
            return None
    elif legal is None:
        raise ValueError("to_action needs the legal actions: a mask or the sorted legal indices")
    elif not is_legal(legal, index):
        return None
    acting = state.robot if robot is None else robot
    d = aset.decode(state.structure, index, state.task.start_ground, robot=acting if aset.per_robot else None)
    if d.robot != acting:
        return None
    try:
        return decoded_action(state.structure, aset, d)
    except IndexError:
        return None


def sequential_step(
    state: BuildState, aset: ActionSet, index: int, mask: np.ndarray | None, stands: Stands,
    *, legal: np.ndarray | None = None,
) -> Transition:
    """One flat action of the centralized game by ``state.robot``: an illegal one (not in ``mask``, or
    not in the sorted indices ``legal``) is a failure (event ``illegal``, nothing changes); a legal one
    is :func:`drystone.game.rules.apply`."""
    action = to_action(state, aset, int(index), mask, legal=legal)
    if action is None:
        return Transition(Action.stay(state.robot), "illegal", state.structure)
    return apply(state.structure, action, stands)


__all__ = ["BuildState", "decoded_action", "is_legal", "next_robot", "sequential_step", "task_from_options", "to_action"]
