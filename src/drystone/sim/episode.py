"""The ``drystone.episode/1`` format (DESIGN.md §4): an episode's setup and actions, and its replay.

An episode file is JSON::

    {"format": "drystone.episode/1",
     "setup": {"grid": [W, H],
               "physics": {...},                                   (the keys of drystone.structure/1)
               "grounds": [{"cells": [[x, y, r], ...]}, ...]},     (order = region id)
     "actions": [{"robot": 0, "place": {"shape": "hexagon", "cells": [[x, y, r], ...]}, "hold": true},
                 {"robot": 1, "stay": true},
                 {"robot": 0, "release": true}],
     "meta": {"title": "...", "source": "...", "gap": 3, "outcome": "success"}}   (optional, free-form)

``place.shape`` is optional, exactly as for a block of a structure file: absent, the block is a custom
shape made of ``cells`` (edge-connected, first cell = anchor); present, ``cells`` must be that
catalogue shape translated, in any order.  ``place`` may carry the block's own ``"friction"``.
``hold`` (default ``true``) is only allowed with ``place``.  Steps are counted from 1: step ``k`` is
``actions[k − 1]`` and frame ``k`` of a :class:`~drystone.game.replay.Replay` shows the state after it (frame 0 is the setup).

Semantics, action by action (thesis §3.2.2 and facts §2.4, the robot-level operators; decided in one
place, :mod:`drystone.game.rules`, and replayed by :func:`drystone.game.replay.replay`):

* ``place``: the robot first lets go of the block it holds, if any, and the structure must then stand
  (else the step fails: "robot r cannot let go of block b: the structure falls"); then the block is
  placed (out of the grid, or on an occupied cell → the step fails), and the robot holds it when
  ``hold`` is true.  With ``hold: false`` the structure must stand with the new block unheld.  There
  is no check after a held placement (a robot holding a block at its centroid carries it, as in the
  thesis code), but every frame's LP is solved and shown.
* ``stay``: nothing changes.
* ``release``: the robot lets go of its block (a no-op when it holds none); the structure must stand.
* After every action that did not fail, if the grounds are connected, all robots try to let go: if the
  structure then stands the episode is a **success** and ends (a later action is an error); otherwise
  the robots keep holding.

A failed step ends the episode.  :func:`drystone.game.replay.replay` with ``strict=True`` raises
:class:`EpisodeFileError` (``"step 3: ..."``) for a failing or superfluous action; with
``strict=False`` it keeps the failing frame, stops there and reports the message in
:attr:`Replay.message`.

Every frame carries the equilibrium LP of its state, solved once with forces, and the soft-LP failure
points when that state does not stand, so that pictures and animations never solve anything again.

This module holds the episode's types; :mod:`drystone.sim.episode_file` reads and writes the file,
:mod:`drystone.sim.recording` records episodes action by action.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from drystone.sim.physics import Physics
from drystone.sim.shapes import Shape
from drystone.sim.structure import Element, Structure
from drystone.sim.types import Cell, IntArray

EPISODE_FORMAT = "drystone.episode/1"
"""Value of the ``format`` key of an episode file."""

_TOP_KEYS = {"format", "setup", "actions", "meta"}
_SETUP_KEYS = {"grid", "physics", "grounds"}
_ACTION_KEYS = {"robot", "place", "hold", "stay", "release"}
_PLACE_KEYS = {"shape", "cells", "friction"}
_OUTCOMES = ("success", "failure", "incomplete")


class EpisodeFileError(ValueError):
    """A malformed episode file or an invalid action; the message is one line naming the problem
    (and the step, counted from 1, for an action)."""


class ActionKind(str, enum.Enum):
    """What a robot does in one step."""

    PLACE = "place"
    STAY = "stay"
    RELEASE = "release"


@dataclass(frozen=True)
class Placement:
    """A block to place: its shape translated by ``offset``.

    Attributes:
        shape: the block's shape (catalogue or custom), anchored.
        offset: ``(dx, dy)`` translation of the shape's anchor.
        friction: the block's own μ (``None``: the structure default).
    """

    shape: Shape
    offset: tuple[int, int]
    friction: float | None = None

    @property
    def cells(self) -> IntArray:
        """``[n, 3]`` absolute cells of the placed block (the shape's order)."""
        return Element.at(self.shape, self.offset).cells

    @property
    def element(self) -> Element:
        """The block as an :class:`Element` (for drawing an intended placement)."""
        return Element.at(self.shape, self.offset, self.friction)

    def describe(self) -> str:
        """``"hexagon at (7, 0)"``."""
        return f"{self.shape.name} at ({self.offset[0]}, {self.offset[1]})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Placement):
            return NotImplemented
        return (
            self.shape.name == other.shape.name
            and self.shape.key == other.shape.key
            and self.offset == other.offset
            and self.friction == other.friction
        )

    def __hash__(self) -> int:
        return hash((self.shape.name, self.shape.key, self.offset, self.friction))


@dataclass(frozen=True)
class Action:
    """One step of an episode: robot ``robot`` places a block, stays, or releases its block.

    Attributes:
        robot: robot index (below ``physics.robots``).
        kind: :class:`ActionKind`.
        placement: the block to place (``PLACE`` only).
        hold: whether the robot holds the block it placed (``PLACE`` only; default true).
    """

    robot: int
    kind: ActionKind
    placement: Placement | None = None
    hold: bool = True

    def __post_init__(self) -> None:
        if (self.kind is ActionKind.PLACE) != (self.placement is not None):
            raise ValueError("a placement is given exactly for a PLACE action")

    @staticmethod
    def place(
        robot: int, shape: Shape, offset: tuple[int, int], hold: bool = True, friction: float | None = None
    ) -> Action:
        """Robot ``robot`` places ``shape`` at ``offset`` (and holds it when ``hold``)."""
        return Action(
            robot, ActionKind.PLACE, Placement(shape, (int(offset[0]), int(offset[1])), friction), hold
        )

    @staticmethod
    def stay(robot: int) -> Action:
        """Robot ``robot`` keeps holding whatever it holds."""
        return Action(robot, ActionKind.STAY)

    @staticmethod
    def release(robot: int) -> Action:
        """Robot ``robot`` lets go of its block."""
        return Action(robot, ActionKind.RELEASE)

    def describe(self) -> str:
        """A short description, e.g. ``"robot 0 places hexagon at (7, 0) and holds it"``."""
        if self.kind is ActionKind.PLACE:
            assert self.placement is not None
            tail = " and holds it" if self.hold else " and lets go"
            return f"robot {self.robot} places {self.placement.describe()}{tail}"
        if self.kind is ActionKind.STAY:
            return f"robot {self.robot} stays"
        return f"robot {self.robot} releases its block"


@dataclass(frozen=True)
class EpisodeSpec:
    """A validated episode file: the setup (grid, physics, grounds) and the ordered actions.

    Attributes:
        width, height: grid size.
        physics: :class:`Physics` of the structure (robots, limits, friction, ...).
        grounds: cells of each ground, in region order.
        ground_friction: each ground's own μ or ``None``.
        actions: the actions, step 1 first.
        meta: free-form metadata (``title``, ``source``, ``gap``, ``outcome``, ...).
    """

    width: int
    height: int
    physics: Physics
    grounds: tuple[tuple[Cell, ...], ...]
    ground_friction: tuple[float | None, ...]
    actions: tuple[Action, ...]
    meta: Mapping[str, Any] = field(default_factory=dict)

    def initial_structure(self) -> Structure:
        """The structure before step 1: the grid with its grounds, no blocks, no holds."""
        s = Structure.empty(self.width, self.height, self.physics)
        for cells, fr in zip(self.grounds, self.ground_friction):
            s = s.add_ground(list(cells), friction=fr)
        return s

    def with_meta(self, **meta: Any) -> EpisodeSpec:
        """The same episode with ``meta`` updated by the given keys."""
        return EpisodeSpec(
            self.width,
            self.height,
            self.physics,
            self.grounds,
            self.ground_friction,
            self.actions,
            {**self.meta, **meta},
        )
