"""The rules of the game, written once: the sequential macro-action and the simultaneous round.

Every consumer — the Gymnasium environment, the PettingZoo environment, the episode replay and the
planners' expander — decides a robot action's outcome by calling :func:`apply` (one robot acts) or
:func:`simultaneous_round` (every robot acts at once); none of them re-derives a rule.

**One robot acts** (thesis §3.2.2 and §3.2.4, facts §2.4), :func:`apply`:

* ``place``: the robot first lets go of the block it holds, if any, and the structure must then stand
  (else event ``unstable_release``); then the block is placed — outside the grid (``out_of_bounds``) or
  on an occupied cell (``collision``) fails — and the robot holds it when ``hold`` is true.  With
  ``hold`` false the structure must stand with the new block unheld (else ``falls_unheld``).  There is
  no stability check right after a held placement: a robot holding a block at its centroid carries it.
* ``stay``: nothing changes.
* ``release``: the robot lets go of its block (a no-op when it holds none); the structure must stand.
* **Finish**: after every action that did not fail, if every ground is connected, all robots try to let
  go; if the structure then stands the action is a **success** (the released structure is the result);
  otherwise the robots keep holding and nothing is lost.

**Every robot acts at once**, :func:`simultaneous_round` (the decentralized game of exp 5.2): an
illegal action (``None``) of any robot fails the round; otherwise every placing robot lets go of its
block and the structure must stand with all those releases (one verdict for all: if it falls, every
placing robot fails with ``unstable_release``); then the robots place in index order — a block that
overlaps one placed earlier in the same round is a *dynamic collision* and fails; robots after a
failure get ``not_placed``.  After a round without failure the finish rule above applies once.

Stability is asked of a ``stands`` callable (``Structure -> bool``), so that each consumer chooses how
verdicts are computed: the environments call the LP, the replay also keeps each state's forces and
failure points for the pictures, the planner reuses the verdicts its pruning already paid for.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from drystone.sim.episode import Action, ActionKind, Placement
from drystone.sim.structure import Placed, PlacementError, PlacementStatus, Structure
from drystone.sim.types import IntArray
from drystone.tasks.rewards import StepOutcome

Event = Literal[
    "placed", "stayed", "released", "success", "unstable_release", "collision", "out_of_bounds",
    "falls_unheld", "illegal", "timeout", "no_legal_action", "not_placed",
]
"""What one robot's action did.  Failures: ``unstable_release``, ``collision``, ``out_of_bounds``,
``falls_unheld``, ``illegal`` (not in the mask), ``timeout`` (the step limit with
``timeout_is_failure``), ``no_legal_action`` (a dead end).  ``not_placed``: a placing robot of a round
that another robot's failure stopped."""

FAILURES: frozenset[str] = frozenset(
    {"unstable_release", "collision", "out_of_bounds", "falls_unheld", "illegal", "timeout", "no_legal_action"}
)
"""The events that end an episode as a failure."""

Stands = Callable[[Structure], bool]
"""A stability verdict: True when the structure (with its holds) stands."""


def _no_sides() -> IntArray:
    return np.zeros(6, dtype=np.int64)


@dataclass(frozen=True)
class Transition:
    """The outcome of one robot's action (:func:`apply`) or of one robot's part of a round.

    Attributes:
        action: the action.
        event: what it did (:data:`Event`).
        structure: the state after the action; on a failure, the state in which it failed (the
            released structure when letting go made it fall, the released structure before the block
            when the block collides or leaves the grid, the placed structure when an unheld block
            falls); on a success, the released standing structure.
        released: the structure right after the robot let go of its block (``None``: it held none or
            did not let go).
        placed: the placement's details (new block, contact sides, ``closer``), ``None`` without one.
        hit: the element the block collides with (``collision`` only, else -1).
    """

    action: Action
    event: Event
    structure: Structure
    released: Structure | None = None
    placed: Placed | None = None
    hit: int = -1

    @property
    def failure(self) -> bool:
        """The action ended the episode as a failure."""
        return self.event in FAILURES

    @property
    def success(self) -> bool:
        """The action finished the structure (every ground connected, standing without robots)."""
        return self.event == "success"

    def step_outcome(self) -> StepOutcome:
        """The action as the reward functions see it (:class:`~drystone.tasks.rewards.StepOutcome`)."""
        stay = self.action.kind is not ActionKind.PLACE and self.event != "illegal"
        kind: Literal["place", "stay"] = "stay" if stay else "place"
        if self.placed is None:
            return StepOutcome(kind, failure=self.failure, success=self.success)
        return StepOutcome(
            kind, failure=self.failure, success=self.success, closer=self.placed.closer,
            n_sides=self.placed.n_sides,
        )


def let_go(structure: Structure, robots: list[int], stands: Stands) -> tuple[Structure, bool]:
    """Every robot in ``robots`` lets go of its block; the structure and whether it still stands.

    One verdict for all releases (none is asked when no robot in ``robots`` holds anything).
    """
    s = structure
    changed = False
    for r in robots:
        if s.holds[r] >= 0:
            s = s.release(r)
            changed = True
    if not changed:
        return s, True
    return s, stands(s)


def put(structure: Structure, robot: int, placement: Placement, hold: bool) -> tuple[Event, Structure, Placed | None, int]:
    """Place ``placement`` (the robot has already let go): ``(event, structure, placed, hit)``.

    ``event`` is ``placed``, ``out_of_bounds`` or ``collision`` (then ``structure`` is unchanged and
    ``hit`` the first element the block overlaps).  The robot holds the new block when ``hold``.
    """
    try:
        placed = structure.place(
            placement.shape, placement.offset, held_by=robot if hold else None, friction=placement.friction
        )
    except PlacementError as exc:  # (place checks the bounds first, then the cells, as check_cells does)
        if exc.status is PlacementStatus.OUT_OF_BOUNDS:
            return "out_of_bounds", structure, None, -1
        cells = placement.cells.tolist()
        hit = sorted({structure.element_of_cell(int(x), int(y), int(r)) for x, y, r in cells} - {-1})
        return "collision", structure, None, hit[0] if hit else -1
    return "placed", placed.structure, placed, -1


def finish(structure: Structure, stands: Stands) -> Structure | None:
    """The released structure when every ground is connected and it stands without robots, else None."""
    if not structure.connected:
        return None
    free = structure if all(h < 0 for h in structure.holds) else structure.release_all()
    return free if stands(free) else None


def apply(structure: Structure, action: Action, stands: Stands) -> Transition:
    """One robot's action, with the rules of the module docstring.

    Args:
        structure: the state before the action (holds included).
        action: the robot's action (:class:`~drystone.sim.episode.Action`: place, stay or release).
        stands: the stability verdict.

    Returns:
        The :class:`Transition`.
    """
    robot = action.robot
    released: Structure | None = None
    placed: Placed | None = None
    if action.kind is ActionKind.STAY:
        event: Event = "stayed"
        nxt = structure
    elif action.kind is ActionKind.RELEASE:
        event = "released"
        nxt, ok = let_go(structure, [robot], stands)
        if nxt is not structure:
            released = nxt
        if not ok:
            return Transition(action, "unstable_release", nxt, released)
    else:
        assert action.placement is not None
        base, ok = let_go(structure, [robot], stands)
        if base is not structure:
            released = base
        if not ok:
            return Transition(action, "unstable_release", base, released)
        event, nxt, placed, hit = put(base, robot, action.placement, action.hold)
        if event != "placed":
            return Transition(action, event, nxt, released, None, hit)
        if not action.hold and not stands(nxt):
            return Transition(action, "falls_unheld", nxt, released, placed)
    done = finish(nxt, stands)
    if done is not None:
        return Transition(action, "success", done, released, placed)
    return Transition(action, event, nxt, released, placed)


@dataclass(frozen=True)
class Round:
    """The outcome of a simultaneous round (:func:`simultaneous_round`).

    Attributes:
        structure: the state after the round (the state of the failure when it failed; the released
            standing structure on a success).
        actions: each robot's action (``None``: illegal).
        events: each robot's event.
        placed: each placing robot's placement details (robots that placed only).
        failure: the round ended the episode as a failure.
        success: the round finished the structure.
    """

    structure: Structure
    actions: Mapping[int, Action | None]
    events: dict[int, Event]
    placed: dict[int, Placed] = field(default_factory=dict)
    failure: bool = False
    success: bool = False

    def step_outcome(self, robot: int) -> StepOutcome:
        """Robot ``robot``'s part of the round as the reward functions see it.

        A robot that did not get to place because of another robot's failure (``not_placed``) gets the
        plain place outcome: it did nothing wrong.
        """
        a = self.actions[robot]
        kind: Literal["place", "stay"] = "stay" if a is not None and a.kind is ActionKind.STAY else "place"
        p = self.placed.get(robot)
        failed = self.events[robot] in FAILURES
        if p is None:
            return StepOutcome(kind, failure=failed, success=self.success)
        return StepOutcome(kind, failure=failed, success=self.success, closer=p.closer, n_sides=p.n_sides)


def simultaneous_round(structure: Structure, actions: Mapping[int, Action | None], stands: Stands) -> Round:
    """Every robot acts at the same time, with the rules of the module docstring.

    Args:
        structure: the state before the round.
        actions: each robot's action (place or stay), ``None`` for an illegal one.
        stands: the stability verdict.
    """
    events: dict[int, Event] = {}
    placing: dict[int, Action] = {}
    for r, a in actions.items():
        if a is None:
            events[r] = "illegal"
        elif a.kind is ActionKind.PLACE:
            placing[r] = a
        else:
            events[r] = "stayed"
    s = structure
    failed = any(e == "illegal" for e in events.values())
    placed: dict[int, Placed] = {}
    if placing and not failed:
        s, ok = let_go(s, sorted(placing), stands)
        if not ok:
            events.update({r: "unstable_release" for r in placing})
            failed = True
    if not failed:
        for r in sorted(placing):  # robot 0 places first
            a = placing[r]
            assert a.placement is not None
            ev, s, p, _ = put(s, r, a.placement, a.hold)
            events[r] = ev
            if p is None:
                failed = True
                break
            placed[r] = p
    for r in placing:  # robots that did not get to place (an earlier failure this round)
        events.setdefault(r, "not_placed")
    if failed:
        return Round(s, actions, events, placed, failure=True)
    done = finish(s, stands)
    if done is not None:
        return Round(done, actions, {r: "success" for r in events}, placed, success=True)
    return Round(s, actions, events, placed)


__all__ = [
    "FAILURES", "Event", "Round", "Stands", "Transition", "apply", "finish", "let_go", "put",
    "simultaneous_round",
]
