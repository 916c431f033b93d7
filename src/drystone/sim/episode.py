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
``actions[k − 1]`` and frame ``k`` of a :class:`Replay` shows the state after it (frame 0 is the setup).

Semantics, action by action (thesis §3.2.2 and facts §2.4, the robot-level operators):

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

A failed step ends the episode.  :func:`replay` with ``strict=True`` raises
:class:`EpisodeFileError` (``"step 3: ..."``) for a failing or superfluous action; with
``strict=False`` it keeps the failing frame, stops there and reports the message in
:attr:`Replay.message`.

Every frame carries the equilibrium LP of its state, solved once with forces, and the soft-LP failure
points when that state does not stand, so that pictures and animations never solve anything again.

Example (the linkh–hexagon–linkh arch across gap 3, built by two robots in turn)::

    >>> from drystone.sim import Structure, catalogue
    >>> setup = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    >>> rec = EpisodeRecorder(setup)
    >>> rec.place(0, catalogue("linkh"), (8, 0)).place(1, catalogue("hexagon"), (7, 0))
    EpisodeRecorder(2 actions)
    >>> _ = rec.place(0, catalogue("linkh"), (5, 0))
    >>> r = replay(rec.spec())
    >>> [f.outcome.value for f in r.frames], r.outcome.value
    (['ok', 'ok', 'ok', 'success'], 'success')
    >>> parse_episode(episode_to_dict(rec.spec())) == rec.spec()
    True
"""

from __future__ import annotations

import enum
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drystone.sim import fileio
from drystone.sim.atomic import write_atomic
from drystone.sim.physics import FailurePoint, Physics, StaticsResult, StaticsSolver, Status
from drystone.sim.shapes import BLOCK_NAMES, Shape
from drystone.sim.structure import Element, PlacementError, PlacementStatus, Structure, default_solver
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


# ---------------------------------------------------------------------------------------- parsing


def _err(exc: Exception) -> EpisodeFileError:
    return EpisodeFileError(str(exc))


def _parse_setup(setup: object) -> fileio.StructureSpec:
    if not isinstance(setup, dict):
        raise EpisodeFileError("'setup' must be an object with 'grid', 'physics' and 'grounds'")
    extra = sorted(set(setup) - _SETUP_KEYS)
    if extra:
        raise EpisodeFileError(f"setup: unknown key {extra[0]!r} (allowed: {', '.join(sorted(_SETUP_KEYS))})")
    doc = {"format": fileio.FORMAT, **setup, "blocks": []}
    try:
        return fileio.parse_structure(doc)
    except fileio.StructureFileError as exc:
        raise EpisodeFileError(f"setup: {exc}") from None


def _parse_placement(v: object, where: str) -> Placement:
    if not isinstance(v, dict):
        raise EpisodeFileError(f"{where}: 'place' must be an object with 'cells' (and optionally 'shape')")
    extra = sorted(set(v) - _PLACE_KEYS)
    if extra:
        raise EpisodeFileError(
            f"{where}: unknown key {extra[0]!r} in 'place' (allowed: {', '.join(sorted(_PLACE_KEYS))})"
        )
    try:
        cells = fileio._cells(v.get("cells"), where)
        shape, offset = fileio.block_shape(cells, v.get("shape"), where)
    except fileio.StructureFileError as exc:
        raise _err(exc) from None
    fr = v.get("friction")
    if fr is not None and not (fileio._is_num(fr) and fr >= 0):
        raise EpisodeFileError(f"{where}: friction must be a number >= 0")
    return Placement(shape, offset, None if fr is None else float(fr))


def _parse_action(a: object, step: int, robots: int) -> Action:
    where = f"step {step}"
    if not isinstance(a, dict):
        raise EpisodeFileError(f'{where}: an action must be an object such as {{"robot": 0, "stay": true}}')
    extra = sorted(set(a) - _ACTION_KEYS)
    if extra:
        raise EpisodeFileError(
            f"{where}: unknown key {extra[0]!r} (allowed: {', '.join(sorted(_ACTION_KEYS))})"
        )
    robot = a.get("robot")
    if not fileio._is_int(robot):
        raise EpisodeFileError(f"{where}: 'robot' must be a robot index, got {json.dumps(robot)}")
    assert isinstance(robot, int)
    if not 0 <= robot < robots:
        raise EpisodeFileError(f"{where}: robot {robot} does not exist (physics.robots = {robots})")
    kinds = [k for k in ("place", "stay", "release") if k in a]
    if len(kinds) != 1:
        raise EpisodeFileError(f"{where}: give exactly one of 'place', 'stay', 'release' (got {len(kinds)})")
    kind = ActionKind(kinds[0])
    if "hold" in a:
        if kind is not ActionKind.PLACE:
            raise EpisodeFileError(f"{where}: 'hold' is only allowed with 'place'")
        if not isinstance(a["hold"], bool):
            raise EpisodeFileError(f"{where}: 'hold' must be true or false, got {json.dumps(a['hold'])}")
    if kind is ActionKind.PLACE:
        placement = _parse_placement(a["place"], where)
        return Action(robot, kind, placement, bool(a.get("hold", True)))
    if a[kind.value] is not True:
        raise EpisodeFileError(f"{where}: '{kind.value}' must be true, got {json.dumps(a[kind.value])}")
    return Action(robot, kind)


def _parse_meta(meta: object) -> dict[str, Any]:
    if meta is None:
        return {}
    if not isinstance(meta, dict):
        raise EpisodeFileError("'meta' must be an object")
    for key in ("title", "source"):
        if key in meta and not isinstance(meta[key], str):
            raise EpisodeFileError(f"meta.{key} must be a string, got {json.dumps(meta[key])}")
    if "gap" in meta and meta["gap"] is not None and not fileio._is_int(meta["gap"]):
        raise EpisodeFileError(f"meta.gap must be an integer, got {json.dumps(meta['gap'])}")
    if "outcome" in meta and meta["outcome"] not in _OUTCOMES:
        raise EpisodeFileError(
            f"meta.outcome must be one of {', '.join(_OUTCOMES)}, got {json.dumps(meta['outcome'])}"
        )
    return dict(meta)


def parse_episode(data: object) -> EpisodeSpec:
    """Validate a decoded episode file (the JSON of the module docstring).

    Raises:
        EpisodeFileError: anything malformed; the message names it (and the step, from 1).
    """
    if not isinstance(data, dict):
        raise EpisodeFileError("an episode file must hold a JSON object")
    if data.get("format") != EPISODE_FORMAT:
        raise EpisodeFileError(f"'format' must be {EPISODE_FORMAT!r}, got {json.dumps(data.get('format'))}")
    extra = sorted(set(data) - _TOP_KEYS)
    if extra:
        raise EpisodeFileError(f"episode: unknown key {extra[0]!r} (allowed: {', '.join(sorted(_TOP_KEYS))})")
    if "setup" not in data:
        raise EpisodeFileError("an episode needs a 'setup' (grid, physics, grounds)")
    setup = _parse_setup(data["setup"])
    actions_raw = data.get("actions")
    if not isinstance(actions_raw, list):
        raise EpisodeFileError("'actions' must be a list of actions")
    robots = setup.physics.robots
    actions = tuple(_parse_action(a, i + 1, robots) for i, a in enumerate(actions_raw))
    return EpisodeSpec(
        setup.width,
        setup.height,
        setup.physics,
        setup.grounds,
        setup.ground_friction,
        actions,
        _parse_meta(data.get("meta")),
    )


def loads_episode(text: str) -> EpisodeSpec:
    """Parse and validate the text of an episode file.

    Raises:
        EpisodeFileError: bad JSON or malformed content.
    """
    return parse_episode(fileio.decode_json(text, EpisodeFileError, "episode file"))


def load_episode(path: str | os.PathLike[str]) -> EpisodeSpec:
    """Read and validate an episode file.

    Raises:
        OSError: the file cannot be read.
        EpisodeFileError: bad JSON or malformed content.
    """
    return loads_episode(Path(path).read_text(encoding="utf-8"))


# ---------------------------------------------------------------------------------------- writing


def _physics_dict(p: Physics) -> dict[str, Any]:
    fx, fy = p.robot_max_force
    return {
        "friction": p.friction,
        "kernel": p.kernel,
        "density": p.density,
        "robots": p.robots,
        "robot_max_force": fx if fx == fy else [fx, fy],
        "robot_max_torque": p.robot_max_torque,
    }


def _action_dict(a: Action) -> dict[str, Any]:
    d: dict[str, Any] = {"robot": a.robot}
    if a.kind is ActionKind.PLACE:
        assert a.placement is not None
        pl = a.placement
        place: dict[str, Any] = {}
        if pl.shape.name in BLOCK_NAMES:
            place["shape"] = pl.shape.name
        place["cells"] = pl.cells.tolist()
        if pl.friction is not None:
            place["friction"] = pl.friction
        d["place"] = place
        d["hold"] = a.hold
    else:
        d[a.kind.value] = True
    return d


def episode_to_dict(spec: EpisodeSpec) -> dict[str, Any]:
    """The ``drystone.episode/1`` object of ``spec`` (round-trips through :func:`parse_episode`)."""
    grounds: list[dict[str, Any]] = []
    for cells, fr in zip(spec.grounds, spec.ground_friction):
        g: dict[str, Any] = {"cells": [list(c) for c in cells]}
        if fr is not None:
            g["friction"] = fr
        grounds.append(g)
    out: dict[str, Any] = {
        "format": EPISODE_FORMAT,
        "setup": {
            "grid": [spec.width, spec.height],
            "physics": _physics_dict(spec.physics),
            "grounds": grounds,
        },
        "actions": [_action_dict(a) for a in spec.actions],
    }
    if spec.meta:
        out["meta"] = dict(spec.meta)
    return out


def dumps_episode(spec: EpisodeSpec) -> str:
    """The episode as readable JSON text: one ground and one action per line."""
    d = episode_to_dict(spec)
    setup = d["setup"]
    lines = [
        f'{{"format": {json.dumps(EPISODE_FORMAT)},',
        f' "setup": {{"grid": {json.dumps(setup["grid"])},',
        f'           "physics": {json.dumps(setup["physics"])},',
        '           "grounds": [',
    ]
    gl = [f"             {json.dumps(g)}" for g in setup["grounds"]]
    lines += [",\n".join(gl), "           ]},"]
    if d["actions"]:
        lines.append(' "actions": [')
        lines.append(",\n".join(f"  {json.dumps(a)}" for a in d["actions"]))
        lines.append(" ]" + ("," if "meta" in d else ""))
    else:
        lines.append(' "actions": []' + ("," if "meta" in d else ""))
    if "meta" in d:
        lines.append(f' "meta": {json.dumps(d["meta"])}')
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_episode(spec: EpisodeSpec, path: str | os.PathLike[str]) -> Path:
    """Write ``spec`` as a readable episode file, atomically (see :func:`write_atomic`)."""
    return write_atomic(path, dumps_episode(spec))


# ---------------------------------------------------------------------------------------- recording


class EpisodeRecorder:
    """Records an episode action by action, tracking the structure so that relative placements can
    be computed.  Nothing is checked while recording (a colliding placement is recorded and leaves the
    tracked structure unchanged); :func:`replay` validates.

    Args:
        setup: a structure whose grid, physics and grounds are the episode's setup (its blocks, if
            any, are not part of the setup: pass a structure without blocks).

    Raises:
        ValueError: ``setup`` has blocks.
    """

    def __init__(self, setup: Structure) -> None:
        if setup.n_blocks:
            raise ValueError("the setup of an episode has no blocks: record them as place actions")
        self._setup = setup.release_all()
        self.structure: Structure = self._setup
        """The structure after the recorded actions (placements applied, no stability checks)."""
        self.actions: list[Action] = []
        """The recorded actions."""

    def record(self, action: Action) -> EpisodeRecorder:
        """Append ``action`` and apply it to :attr:`structure` (without checks); returns ``self``.

        Raises:
            ValueError: the robot does not exist.
        """
        if not 0 <= action.robot < len(self.structure.holds):
            raise ValueError(f"robot {action.robot} does not exist ({len(self.structure.holds)} robots)")
        self.actions.append(action)
        s = self.structure
        if action.kind is ActionKind.RELEASE:
            self.structure = s.release(action.robot)
        elif action.kind is ActionKind.PLACE:
            assert action.placement is not None
            pl = action.placement
            released = s.release(action.robot)
            try:
                placed = released.place(
                    pl.shape, pl.offset, held_by=action.robot if action.hold else None, friction=pl.friction
                )
            except PlacementError:
                return self
            self.structure = placed.structure
        return self

    def place(
        self,
        robot: int,
        shape: Shape,
        offset: tuple[int, int],
        hold: bool = True,
        friction: float | None = None,
    ) -> EpisodeRecorder:
        """Record robot ``robot`` placing ``shape`` at ``offset``; returns ``self``."""
        return self.record(Action.place(robot, shape, offset, hold, friction))

    def place_relative(
        self,
        robot: int,
        support: int,
        support_side: int,
        shape: Shape,
        new_side: int,
        k: int,
        hold: bool = True,
    ) -> EpisodeRecorder:
        """Record a relative placement (see :meth:`Structure.relative_offset`) against element
        ``support`` of the current structure; returns ``self``."""
        offset = self.structure.relative_offset(support, support_side, shape, new_side, k)
        return self.place(robot, shape, offset, hold)

    def stay(self, robot: int) -> EpisodeRecorder:
        """Record robot ``robot`` staying; returns ``self``."""
        return self.record(Action.stay(robot))

    def release(self, robot: int) -> EpisodeRecorder:
        """Record robot ``robot`` letting go; returns ``self``."""
        return self.record(Action.release(robot))

    def spec(self, **meta: Any) -> EpisodeSpec:
        """The recorded episode (``meta`` keys such as ``title``, ``source``, ``gap``, ``outcome``)."""
        return episode_from_setup(self._setup, self.actions, meta)

    def __repr__(self) -> str:
        return f"EpisodeRecorder({len(self.actions)} actions)"


def episode_from_setup(
    setup: Structure, actions: Sequence[Action], meta: Mapping[str, Any] | None = None
) -> EpisodeSpec:
    """An episode on the grid, physics and grounds of ``setup`` (its blocks are ignored)."""
    grounds = tuple(tuple((int(x), int(y), int(r)) for x, y, r in g.cells.tolist()) for g in setup.grounds)
    return EpisodeSpec(
        setup.width,
        setup.height,
        setup.physics,
        grounds,
        tuple(g.friction for g in setup.grounds),
        tuple(actions),
        dict(meta or {}),
    )


def episode_from_structures(
    states: Sequence[Structure], robots: Sequence[int] | None = None, meta: Mapping[str, Any] | None = None
) -> EpisodeSpec:
    """Recover the actions between consecutive structures of a construction.

    ``states[0]`` is the setup (no blocks); each next state either has one more block (a ``place`` by
    ``robots[i]``, or by the robot holding the new block; ``hold`` is whether it holds it) or the same
    blocks with one robot's hold cleared (a ``release``) or no change (a ``stay`` by ``robots[i]``).
    A last state in which every robot let go (the automatic release of a success) is accepted after a
    place.

    Args:
        states: the structures, ``len(actions) + 1`` of them, each the parent's descendant.
        robots: the acting robot of each step (needed for ``stay`` and for an unheld ``place``).

    Raises:
        ValueError: two consecutive states are not one action apart, or the acting robot is unknown.
    """
    if not states:
        raise ValueError("give at least the setup structure")
    if states[0].n_blocks:
        raise ValueError("states[0] is the setup: it must have no blocks")
    actions: list[Action] = []
    for i in range(1, len(states)):
        prev, cur = states[i - 1], states[i]
        given = robots[i - 1] if robots is not None else None
        step = f"step {i}"
        if cur.n_blocks == prev.n_blocks + 1:
            b = cur.n_blocks - 1
            holder = cur.held_by(b)
            all_free = all(h < 0 for h in cur.holds) and i == len(states) - 1
            robot = given if given is not None else holder
            if robot is None or robot < 0:
                raise ValueError(f"{step}: nobody holds the new block: pass the acting robot in 'robots'")
            e = cur.block(b)
            actions.append(
                Action.place(robot, e.shape, e.offset, hold=holder == robot or all_free, friction=e.friction)
            )
        elif cur.n_blocks == prev.n_blocks:
            changed = [n for n, (a, c) in enumerate(zip(prev.holds, cur.holds)) if a != c]
            if not changed:
                if given is None:
                    raise ValueError(f"{step}: nothing changed (a stay): pass the acting robot in 'robots'")
                actions.append(Action.stay(given))
            elif len(changed) == 1 and cur.holds[changed[0]] < 0:
                actions.append(Action.release(changed[0]))
            else:
                raise ValueError(
                    f"{step}: the holds changed from {prev.holds} to {cur.holds}: not one release"
                )
        else:
            raise ValueError(f"{step}: {prev.n_blocks} → {cur.n_blocks} blocks: not one action apart")
    return episode_from_setup(states[0], actions, meta)


# ---------------------------------------------------------------------------------------- replay


class Outcome(str, enum.Enum):
    """Outcome of one step (frame 0, the setup, is ``OK``)."""

    OK = "ok"
    FAILURE = "failure"
    SUCCESS = "success"


class EpisodeOutcome(str, enum.Enum):
    """Outcome of a whole replay."""

    SUCCESS = "success"
    FAILURE = "failure"
    INCOMPLETE = "incomplete"
    """The actions ran out before the grounds were connected by a structure that stands unheld."""


@dataclass(frozen=True)
class Frame:
    """One state of a replayed episode.

    Attributes:
        index: frame number; 0 is the setup, ``k`` the state after step ``k``.
        structure: the state shown.  After a failed step: the state in which it failed (the robot
            already let go, for "cannot let go"; without the block, for a collision).  After a success:
            the structure with every robot let go.
        action: the step's action (``None`` for frame 0).
        outcome: :class:`Outcome` of the step.
        message: why the step failed (``""`` otherwise), without the ``"step k: "`` prefix.
        result: the equilibrium LP of ``structure`` with its holds, solved once, with forces when it
            stands.
        failure_points: soft-LP failure points when ``result`` is not stable (empty otherwise).
        attempt: a placement that was attempted and is not in ``structure`` (a failed ``place``).
    """

    index: int
    structure: Structure
    action: Action | None
    outcome: Outcome
    message: str
    result: StaticsResult = field(repr=False)
    failure_points: tuple[FailurePoint, ...] = ()
    attempt: Placement | None = None

    @property
    def stable(self) -> bool:
        """Whether the frame's structure stands with its holds."""
        return self.result.stable

    def caption(self) -> str:
        """One line: ``"step 3: robot 0 places linkh at (5, 0) and holds it — success"``."""
        if self.action is None:
            s = self.structure
            return f"setup: {s.n_grounds} grounds, {len(s.holds)} robots"
        text = f"step {self.index}: {self.action.describe()}"
        if self.outcome is Outcome.FAILURE:
            return f"{text} — failure: {self.message}"
        if self.outcome is Outcome.SUCCESS:
            return f"{text} — success: the structure stands on its own"
        return text


@dataclass(frozen=True)
class Replay:
    """A replayed episode: one frame per state.

    Attributes:
        spec: the episode.
        frames: frame 0 (the setup) and one frame per replayed step.
        outcome: :class:`EpisodeOutcome`.
        message: ``"step k: ..."`` for a failed step, or for actions after a success (which were not
            replayed); ``""`` otherwise.
    """

    spec: EpisodeSpec
    frames: tuple[Frame, ...]
    outcome: EpisodeOutcome
    message: str = ""

    @property
    def final(self) -> Frame:
        """The last frame."""
        return self.frames[-1]

    @property
    def success(self) -> bool:
        """True when the episode ended in a success."""
        return self.outcome is EpisodeOutcome.SUCCESS


def _element_name(s: Structure, eid: int) -> str:
    return f"ground {eid}" if eid < s.n_grounds else f"block {eid - s.n_grounds}"


class _Solve:
    """Solves each state's LP once (forces, and failure points when it does not stand)."""

    def __init__(self, solver: StaticsSolver) -> None:
        self.solver = solver

    def __call__(self, s: Structure) -> tuple[StaticsResult, tuple[FailurePoint, ...]]:
        res = s.stability(self.solver, forces=True)
        if res.status is Status.ERROR:
            raise RuntimeError(f"the LP solver failed: {res.message}")
        fps: tuple[FailurePoint, ...] = ()
        if not res.stable:
            fps = tuple(s.failure_points(self.solver))
        return res, fps


def replay(spec: EpisodeSpec, strict: bool = True, solver: StaticsSolver | None = None) -> Replay:
    """Replay ``spec`` action by action with the semantics of the module docstring.

    Args:
        strict: raise on the first failing step (or an action after a success); otherwise keep the
            failing frame and stop there.
        solver: the LP solver (default: the thread's shared one).

    Returns:
        The :class:`Replay`: frame 0 is the setup, frame ``k`` the state after step ``k``.

    Raises:
        EpisodeFileError: (``strict`` only) ``"step k: <why>"`` for a failing step or an action after
            a success.
        RuntimeError: the LP solver failed.
    """
    solve = _Solve(solver or default_solver())
    s = spec.initial_structure()
    res, fps = solve(s)
    frames = [Frame(0, s, None, Outcome.OK, "", res, fps)]

    def fail(
        k: int,
        action: Action,
        why: str,
        state: Structure,
        r: StaticsResult,
        f: tuple[FailurePoint, ...],
        attempt: Placement | None = None,
    ) -> Replay:
        if strict:
            raise EpisodeFileError(f"step {k}: {why}")
        frames.append(Frame(k, state, action, Outcome.FAILURE, why, r, f, attempt))
        return Replay(spec, tuple(frames), EpisodeOutcome.FAILURE, f"step {k}: {why}")

    for k, action in enumerate(spec.actions, start=1):
        prev = frames[-1]
        if prev.outcome is Outcome.SUCCESS:
            why = (
                f"step {k}: the episode already ended in success at step {prev.index}; "
                "remove the actions after it"
            )
            if strict:
                raise EpisodeFileError(why)
            return Replay(spec, tuple(frames), EpisodeOutcome.SUCCESS, why)
        robot = action.robot
        held = s.holds[robot]
        if action.kind is ActionKind.STAY or (action.kind is ActionKind.RELEASE and held < 0):
            nxt, res, fps = s, prev.result, prev.failure_points
        elif action.kind is ActionKind.RELEASE:
            nxt = s.release(robot)
            res, fps = solve(nxt)
            if not res.stable:
                return fail(
                    k,
                    action,
                    f"robot {robot} cannot let go of block {held}: the structure falls",
                    nxt,
                    res,
                    fps,
                )
        else:
            assert action.placement is not None
            pl = action.placement
            base, base_res, base_fps = s, prev.result, prev.failure_points
            if held >= 0:
                base = s.release(robot)
                base_res, base_fps = solve(base)
                if not base_res.stable:
                    return fail(
                        k,
                        action,
                        f"robot {robot} cannot let go of block {held}: the structure falls",
                        base,
                        base_res,
                        base_fps,
                        pl,
                    )
            cells = pl.cells
            status = base.check_cells(cells)
            if status is PlacementStatus.OUT_OF_BOUNDS:
                why = f"the {pl.describe()} lies outside the {base.width}x{base.height} grid"
                return fail(k, action, why, base, base_res, base_fps, pl)
            if status is PlacementStatus.COLLISION:
                hit = sorted(
                    {base.element_of_cell(int(x), int(y), int(r)) for x, y, r in cells.tolist()} - {-1}
                )
                why = f"the {pl.describe()} collides with {_element_name(base, hit[0])}"
                return fail(k, action, why, base, base_res, base_fps, pl)
            nxt = base.place(
                pl.shape, pl.offset, held_by=robot if action.hold else None, friction=pl.friction
            ).structure
            res, fps = solve(nxt)
            if not res.stable and not action.hold:
                why = f"the structure falls when robot {robot} lets go of the new {pl.shape.name}"
                return fail(k, action, why, nxt, res, fps)
        if nxt.connected:
            free = nxt.release_all()
            free_res, free_fps = (res, fps) if free.holds == nxt.holds else solve(free)
            if free_res.stable:
                frames.append(Frame(k, free, action, Outcome.SUCCESS, "", free_res, free_fps))
                s = free
                continue
        frames.append(Frame(k, nxt, action, Outcome.OK, "", res, fps))
        s = nxt
    outcome = EpisodeOutcome.SUCCESS if frames[-1].outcome is Outcome.SUCCESS else EpisodeOutcome.INCOMPLETE
    return Replay(spec, tuple(frames), outcome)
