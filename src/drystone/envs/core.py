"""The rules both environments share, decided once (STYLE.md §2).

* **The macro-action** (thesis §3.2.4, facts §2.4): a robot that places a block first lets go of the
  block it holds; if the structure then falls the step is a *failure*. Then the block is placed: out of
  bounds or colliding is a *failure*. Then the robot holds the new block. There is no stability check
  right after placing (a robot holding a block at its centroid can always carry it).
* **Success** (facts §5): after a valid step, if every ground is connected, all robots try to let go;
  if the structure then stands the episode ends in success; otherwise they keep holding, no penalty.
* **Illegal actions** (not in the mask) never raise: they end the episode as a failure.
* **Terminal states** carry an all-zero mask.
* **Dead ends**: when the robot to act next has no legal action left (possible with collision
  removal), the episode ends as a failure (event ``no_legal_action``) — the step that led there is
  scored as a failing step.
* **The step limit** truncates the episode (Gymnasium's ``truncated``) by default; with
  ``timeout_is_failure`` it ends it as a failure, as the thesis code did (facts §5). A success on the
  last step is a success (the thesis code let failure win, facts §11.6).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from drystone.envs.actions import ActionSet, Decoded, Mode
from drystone.sim.physics import Physics, StaticsSolver
from drystone.sim.shapes import Shape, catalogue
from drystone.sim.structure import PlacementError, Structure
from drystone.tasks.layouts import Layout, RandomGap, Task
from drystone.tasks.rewards import ModularReward, RewardFn, StepOutcome

Event = Literal[
    "placed", "stayed", "success", "unstable_release", "collision", "out_of_bounds", "illegal", "timeout",
    "no_legal_action", "not_placed",
]


@dataclass(frozen=True)
class EnvConfig:
    """Configuration shared by both environments.

    Attributes:
        layout: the ground layout (default: the thesis's random gap, exp 5.1 sizes).
        blocks: names of the block types (catalogue names).
        n_robots: number of robots.
        mode: ``"last"`` (place against the last block; the first block on the task's start ground)
            or ``"any"`` (against any ground or block).
        remove_colliding: mask out placements that would collide or leave the grid (thesis
            "collision check": no in exp 5.1/5.3, yes in exp 5.2).
        max_blocks: the step limit (blocks, or rounds in the decentralized game) and, in ``"any"``
            mode, how many blocks may serve as supports.
        timeout_is_failure: end the episode as a failure at the step limit instead of truncating.
        reward: the reward function (default: thesis Table 8).
        encoder: observation encoding, ``"oi"`` (order-independent grid, 14 channels), ``"od"``
            (order-dependent grid, 6 channels) or ``"none"`` (a zero-size placeholder; use
            :mod:`drystone.encoders` on ``env.unwrapped.state``).
    """

    layout: Layout = field(default_factory=RandomGap)
    blocks: tuple[str, ...] = ("hexagon", "linkr", "linkl", "linkh")
    n_robots: int = 2
    mode: Mode = "last"
    remove_colliding: bool = False
    max_blocks: int = 30
    timeout_is_failure: bool = False
    reward: RewardFn = field(default_factory=ModularReward)
    encoder: Literal["oi", "od", "none"] = "oi"

    def __post_init__(self) -> None:
        if self.n_robots < 1:
            raise ValueError(f"n_robots must be >= 1, got {self.n_robots}")
        if self.max_blocks < 1:
            raise ValueError(f"max_blocks must be >= 1, got {self.max_blocks}")
        if self.encoder not in ("oi", "od", "none"):
            raise ValueError(f"encoder must be 'oi', 'od' or 'none', got {self.encoder!r}")
        for name in self.blocks:
            catalogue(name)  # raises a clear error for unknown names
        if self.layout.physics.robots != self.n_robots:
            raise ValueError(
                f"the layout's physics has {self.layout.physics.robots} robots but n_robots={self.n_robots}; "
                "give the layout Physics(robots=n_robots)"
            )

    @property
    def physics(self) -> Physics:
        """The layout's physical parameters."""
        return self.layout.physics

    @property
    def block_shapes(self) -> tuple[Shape, ...]:
        """The block types as shapes."""
        return tuple(catalogue(n) for n in self.blocks)

    def with_(self, **changes: object) -> EnvConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)  # type: ignore[arg-type]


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


@dataclass(frozen=True)
class RobotStep:
    """What one robot's action did."""

    event: Event
    outcome: StepOutcome
    structure: Structure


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
        make = getattr(layout, "make", None)
        if make is None:
            raise ValueError(f"the layout {type(layout).__name__} has no gaps to choose from")
        made: Task = make(int(options["gap"]))
        return made
    return layout.sample(rng)


def decoded_offset(structure: Structure, aset: ActionSet, d: Decoded) -> tuple[int, int]:
    """Translation of the new block of a decoded place action."""
    return structure.relative_offset(d.support, d.support_side, aset.block_shapes[d.shape], d.new_side, d.k)


def release_for_placement(structure: Structure, robots: list[int], solver: StaticsSolver) -> tuple[Structure, bool]:
    """Every robot in ``robots`` lets go of its block; True when the structure still stands."""
    s = structure
    changed = False
    for r in robots:
        if s.holds[r] >= 0:
            s = s.release(r)
            changed = True
    if not changed:
        return s, True
    return s, s.is_stable(solver)


def place_block(structure: Structure, aset: ActionSet, d: Decoded) -> tuple[Structure, StepOutcome, Event]:
    """Place and hold the block of a decoded action (the robot has already let go)."""
    try:
        offset = decoded_offset(structure, aset, d)
        placed = structure.place(aset.block_shapes[d.shape], offset, held_by=d.robot)
    except PlacementError as exc:
        event: Event = "collision" if exc.status.value == "collision" else "out_of_bounds"
        return structure, StepOutcome("place", failure=True), event
    except IndexError:
        return structure, StepOutcome("place", failure=True), "illegal"
    return placed.structure, StepOutcome("place", closer=placed.closer, n_sides=placed.n_sides), "placed"


def try_finish(structure: Structure, solver: StaticsSolver) -> Structure | None:
    """The released structure when every ground is connected and it stands without robots."""
    if not structure.connected:
        return None
    free = structure.release_all()
    return free if free.is_stable(solver) else None


def failure(structure: Structure, event: Event, action: Literal["place", "stay"] = "place") -> RobotStep:
    """A failing step."""
    return RobotStep(event, StepOutcome(action, failure=True), structure)


def sequential_step(
    state: BuildState, aset: ActionSet, action: int, mask: np.ndarray, solver: StaticsSolver
) -> RobotStep:
    """One action of the centralized game by ``state.robot`` (see the module docstring)."""
    s = state.structure
    if not (0 <= action < aset.n) or not mask[action]:
        return failure(s, "illegal")
    d = aset.decode(s, action, state.task.start_ground)
    if d.robot != state.robot:
        return failure(s, "illegal")
    released, ok = release_for_placement(s, [d.robot], solver)
    if not ok:
        return failure(released, "unstable_release")
    new, outcome, event = place_block(released, aset, d)
    if outcome.failure:
        return RobotStep(event, outcome, new)
    finished = try_finish(new, solver)
    if finished is not None:
        return RobotStep("success", replace(outcome, success=True), finished)
    return RobotStep(event, outcome, new)
