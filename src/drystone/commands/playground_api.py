"""The playground's JSON API without HTTP: request bodies in, response objects out (``drystone playground``).

The page keeps the history (undo/redo, an episode's frames) and sends the current state with every
request; the server keeps nothing between requests but the planner's jobs
(:mod:`drystone.commands.playground_server`).  A state is a ``drystone.structure/1`` object — grid,
physics, grounds, blocks in placement order, holds — so that what the page shows is what ``drystone
check`` says of the saved file.  Every decision is the library's:

* an action is decided by the one rules layer, :func:`drystone.game.rules.apply` (the robot lets go
  first and the structure must stand, then it places; a success when the grounds are connected and
  the structure stands with every robot let go);
* the verdict of a state is :func:`drystone.sim.fileio.verdict` (``drystone check --json``);
* what is drawn is computed by :mod:`drystone.render.scene` and :mod:`drystone.render.draw` — block
  loads and their colours on the pictures' load scale, the force arrows scaled as the pictures scale
  them, the soft LP's failure markers — and sent as geometry (side lengths, y up) that the page draws
  as SVG without computing anything physical;
* the mask is :meth:`drystone.game.ActionSet.mask` of the setup's action set, the plan is
  :func:`drystone.plan.plan` from the current state.

Errors are :class:`ApiError` with an HTTP status and a one-line message naming the problem.  The
endpoints are documented in ``docs/playground.md``.

Example (a hexagon on the single-triangle ground of gap 3, then robot 0 lets go of it)::

    >>> start = new_session("quick", 2)
    >>> frame = start["frames"][0]
    >>> place = {"robot": 0, "place": {"shape": "hexagon", "support": 1, "support_side": 0,
    ...          "new_side": 0, "k": 0}, "hold": True}
    >>> after = act({"structure": frame["structure"], "action": place, "step": 1})["frame"]
    >>> after["event"], after["verdict"]["stable"], after["structure"]["blocks"][0]["held_by"]
    ('placed', True, 0)
    >>> act({"structure": after["structure"], "action": {"robot": 0, "release": True}, "step": 2})["frame"]["event"]
    'released'
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from threading import Lock
from typing import Any

import numpy as np
from matplotlib.colors import to_hex

from drystone.envs.registration import SETUPS, make_config
from drystone.game.actions import ActionSet
from drystone.game.replay import Frame, Outcome, SolvedStates, failure_reason, replay
from drystone.game.rules import apply
from drystone.game.state import next_robot
from drystone.render.draw import RenderOptions, load_norm, view_box
from drystone.render.scene import (
    Scene,
    block_forces,
    block_loads,
    failure_markers,
    force_arrows,
    grid_box,
    scene_of_frame,
)
from drystone.render.style import DEFAULT_STYLE
from drystone.sim import lattice
from drystone.sim.episode import EPISODE_FORMAT, Action, EpisodeFileError, EpisodeSpec
from drystone.sim.episode_file import episode_to_dict, parse_episode
from drystone.sim.fileio import FORMAT, StructureFileError, build, parse_structure, structure_to_dict, verdict
from drystone.sim.physics import StaticsSolver
from drystone.sim.shapes import BLOCK_NAMES, Shape, catalogue
from drystone.sim.structure import Structure
from drystone.tasks.layouts import gap_range, make_gap

DEFAULT_SETUP = "exp5.3"
"""The setup of a new playground when neither a file nor ``--setup`` is given."""

DEFAULT_GAP = 3
"""The gap of a new playground (the setup's smallest when 3 is outside its range)."""

FILE_BLOCKS = ("hexagon", "linkr", "linkl", "linkh")
"""The palette of a file that names no setup (the thesis's hexagon and links)."""

MAX_PLAN_BUDGET = 120.0
"""Most seconds a "finish this bridge" request may ask for."""

DEFAULT_PLAN_BUDGET = 10.0
"""Seconds of a "finish this bridge" request that gives no budget."""

MAX_MASK_ACTIONS = 5000
"""Most legal actions a mask response lists (``truncated`` says when there were more)."""

_DIGITS = 4  # decimals of the coordinates sent to the page
_MIN_ARROW = 0.05  # the pictures leave out arrows shorter than this (side lengths): drystone.render.draw
_OPTIONS = RenderOptions(forces=True)  # the pictures' defaults: load scale "auto", arrow length 1


class ApiError(Exception):
    """A request the playground cannot serve: ``status`` is the HTTP status (4xx), the message one line."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


# ---------------------------------------------------------------------------------------- context


@dataclass(frozen=True)
class Context:
    """What the state is played with: the setup's block types, support mode and limits.

    Attributes:
        setup: a named setup (:data:`drystone.envs.registration.SETUPS`) or ``None`` (a file's own).
        gap: the setup's gap, when it has one.
        blocks: the palette: catalogue names of the block types (the action set's order).
        mode: ``"last"`` or ``"any"`` support (the mask and the planner).
        max_blocks: the step limit (and the "any" mode's support slots).
        start_ground: the ground of the first block in "last" mode (``-1``: the last ground).
        remove_colliding: the mask leaves out placements that collide or leave the grid.
    """

    setup: str | None
    gap: int | None
    blocks: tuple[str, ...]
    mode: str = "last"
    max_blocks: int = 30
    start_ground: int = -1
    remove_colliding: bool = False

    @property
    def shapes(self) -> tuple[Shape, ...]:
        """The block types as shapes."""
        return tuple(catalogue(n) for n in self.blocks)

    def to_json(self) -> dict[str, Any]:
        """The context as the page echoes it back."""
        return dataclasses.asdict(self) | {"blocks": list(self.blocks)}


_CONTEXT_KEYS = {f.name for f in dataclasses.fields(Context)}


def setup_context(setup: str, gap: int | None = None) -> Context:
    """The context of a named setup (its block types, mode, step limit, start ground, collision check).

    Raises:
        ApiError: 400 for an unknown setup.
    """
    try:
        cfg = make_config(setup)
    except KeyError as exc:
        raise ApiError(400, str(exc.args[0])) from None
    start = -1
    if gap is not None:
        start = make_gap(cfg.layout, gap).start_ground
    return Context(setup, gap, tuple(cfg.blocks), cfg.mode, cfg.max_blocks, start, cfg.remove_colliding)


def parse_context(data: object) -> Context:
    """Validate the ``context`` of a request (as :meth:`Context.to_json` wrote it).

    Raises:
        ApiError: 400 naming the bad field.
    """
    if data is None:
        return Context(None, None, FILE_BLOCKS)
    if not isinstance(data, dict):
        raise ApiError(400, "'context' must be an object (as the playground sent it)")
    extra = sorted(set(data) - _CONTEXT_KEYS)
    if extra:
        raise ApiError(400, f"context: unknown key {extra[0]!r} (allowed: {', '.join(sorted(_CONTEXT_KEYS))})")
    setup = data.get("setup")
    if setup is not None and setup not in SETUPS:
        raise ApiError(400, f"context.setup: unknown setup {setup!r}; known: {', '.join(SETUPS)}")
    gap = data.get("gap")
    if gap is not None and not _is_int(gap):
        raise ApiError(400, "context.gap must be an integer or null")
    blocks = data.get("blocks", list(FILE_BLOCKS))
    if not (isinstance(blocks, list) and blocks and all(isinstance(b, str) and b in BLOCK_NAMES for b in blocks)):
        raise ApiError(400, f"context.blocks must be a non-empty list of block names ({', '.join(BLOCK_NAMES)})")
    mode = data.get("mode", "last")
    if mode not in ("last", "any"):
        raise ApiError(400, f"context.mode must be 'last' or 'any', got {json.dumps(mode)}")
    max_blocks = data.get("max_blocks", 30)
    if not (_is_int(max_blocks) and 1 <= max_blocks <= 200):
        raise ApiError(400, "context.max_blocks must be an integer in 1..200")
    start = data.get("start_ground", -1)
    if not _is_int(start):
        raise ApiError(400, "context.start_ground must be an integer (-1: the last ground)")
    rc = data.get("remove_colliding", False)
    if not isinstance(rc, bool):
        raise ApiError(400, "context.remove_colliding must be true or false")
    return Context(setup, gap, tuple(blocks), mode, max_blocks, start, rc)


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


# ---------------------------------------------------------------------------------------- states

_cache: OrderedDict[str, Structure] = OrderedDict()
_cache_lock = Lock()
_CACHE_SIZE = 256


def _key(doc: Mapping[str, Any]) -> str:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"))


def _remember(doc: Mapping[str, Any], s: Structure) -> None:
    with _cache_lock:
        _cache[_key(doc)] = s
        _cache.move_to_end(_key(doc))
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)


def structure_of(doc: object, where: str = "structure") -> Structure:
    """The :class:`Structure` of a ``drystone.structure/1`` object (the states the playground sent are
    remembered, so that a request does not rebuild the structure it was just given).

    Raises:
        ApiError: 400 for a malformed object or blocks that collide or leave the grid.
    """
    if not isinstance(doc, dict):
        raise ApiError(400, f"'{where}' must be a drystone.structure/1 object")
    key = _key(doc)
    with _cache_lock:
        got = _cache.get(key)
    if got is not None:
        return got
    try:
        built = build(parse_structure(doc))
    except StructureFileError as exc:
        raise ApiError(400, f"{where}: {exc}") from None
    if built.structure is None:
        what = "collide" if built.collision else "lie outside the grid"
        raise ApiError(400, f"{where}: blocks {what}; the playground edits structures whose blocks fit")
    _remember(doc, built.structure)
    return built.structure


def _setup_spec(s: Structure) -> EpisodeSpec:
    """The episode setup of ``s`` (grid, physics, grounds), without actions."""
    return EpisodeSpec(
        s.width, s.height, s.physics, tuple(tuple((x, y, r) for x, y, r in g.cells.tolist()) for g in s.grounds),
        tuple(g.friction for g in s.grounds), (),
    )


def action_json(s: Structure, action: Action) -> dict[str, Any]:
    """``action`` as a ``drystone.episode/1`` action object (written by the episode format itself)."""
    return episode_to_dict(dataclasses.replace(_setup_spec(s), actions=(action,)))["actions"][0]  # type: ignore[no-any-return]


def parse_action(s: Structure, data: object) -> Action:
    """The action of a request: an episode action (``place`` with ``shape`` and ``cells``, ``stay``,
    ``release``) or a relative placement (``place`` with ``shape``, ``support``, ``support_side``,
    ``new_side``, ``k``: the thesis's macro-action, converted by :meth:`Structure.relative_offset`).

    Raises:
        ApiError: 400 naming the problem.
    """
    if not isinstance(data, dict):
        raise ApiError(400, "'action' must be an object such as {\"robot\": 0, \"stay\": true}")
    place = data.get("place")
    if isinstance(place, dict) and "support" in place:
        place = _relative_cells(s, place)
        data = {**data, "place": place}
    doc = episode_to_dict(_setup_spec(s)) | {"actions": [data]}
    try:
        spec = parse_episode(doc)
    except EpisodeFileError as exc:
        raise ApiError(400, str(exc).replace("step 1: ", "action: ", 1)) from None
    return spec.actions[0]


_RELATIVE_KEYS = {"shape", "support", "support_side", "new_side", "k", "friction"}


def _relative_cells(s: Structure, place: dict[str, Any]) -> dict[str, Any]:
    extra = sorted(set(place) - _RELATIVE_KEYS)
    if extra:
        raise ApiError(400, f"action: unknown key {extra[0]!r} in a relative 'place' "
                            f"(allowed: {', '.join(sorted(_RELATIVE_KEYS))})")
    name = place.get("shape")
    if not isinstance(name, str) or name not in BLOCK_NAMES:
        raise ApiError(400, f"action: unknown shape {json.dumps(name)}; known: {', '.join(BLOCK_NAMES)}")
    for key in ("support", "support_side", "new_side", "k"):
        if not _is_int(place.get(key)):
            raise ApiError(400, f"action: relative placement needs an integer '{key}'")
    shape = catalogue(name)
    try:
        offset = s.relative_offset(place["support"], place["support_side"], shape, place["new_side"], place["k"])
    except IndexError as exc:
        raise ApiError(400, f"action: {exc}") from None
    cells = (shape.cells + np.array([offset[0], offset[1], 0])).tolist()
    out: dict[str, Any] = {"shape": name, "cells": cells}
    if "friction" in place:
        out["friction"] = place["friction"]
    return out


def _solved(solver: StaticsSolver | None) -> SolvedStates:
    """The rules' ``stands`` verdict that keeps each state's LP (:class:`drystone.game.replay.SolvedStates`);
    a solver failure is the server's (500), never the request's."""
    return SolvedStates(solver or StaticsSolver())


def _of(stands: SolvedStates, s: Structure) -> tuple[Any, tuple[Any, ...]]:
    try:
        return stands.of(s)
    except RuntimeError as exc:
        raise ApiError(500, str(exc)) from None


def step_frame(s: Structure, action: Action, step: int, solver: StaticsSolver | None = None) -> tuple[Frame, str]:
    """Robot ``action.robot`` acts in ``s`` (:func:`drystone.game.rules.apply`): the frame of step ``step``
    (the state after it, with its LP) and the rules' event."""
    stands = _solved(solver)
    try:
        t = apply(s, action, stands)
    except RuntimeError as exc:
        raise ApiError(500, str(exc)) from None
    res, fps = _of(stands, t.structure)
    if t.failure:
        attempt = action.placement if t.event in ("unstable_release", "out_of_bounds", "collision") else None
        return Frame(step, t.structure, action, Outcome.FAILURE, failure_reason(t, s), res, fps, attempt), t.event
    outcome = Outcome.SUCCESS if t.success else Outcome.OK
    return Frame(step, t.structure, action, outcome, "", res, fps), t.event


def start_frame(s: Structure, solver: StaticsSolver | None = None) -> Frame:
    """Frame 0 of a state loaded or made from a setup."""
    res, fps = _of(_solved(solver), s)
    return Frame(0, s, None, Outcome.OK, "", res, fps)


def view(frame: Frame, event: str | None = None, caption: str | None = None) -> dict[str, Any]:
    """Everything the page shows of one frame: the state, its verdict, the caption and the scene (a
    failed placement outlined in its robot's colour, as the animations do)."""
    s = frame.structure
    doc = structure_to_dict(s)
    _remember(doc, s)
    sc = scene_of_frame(frame, None, caption)
    if frame.index == 0 and caption is None:
        sc = dataclasses.replace(sc, caption=f"{s.n_blocks} blocks, {s.n_grounds} grounds, {len(s.holds)} robots"
                                 if s.n_blocks else frame.caption())
    return {
        "index": frame.index,
        "caption": sc.caption,
        "outcome": frame.outcome.value,
        "event": event,
        "message": frame.message,
        "action": None if frame.action is None else action_json(s, frame.action),
        "structure": doc,
        "verdict": verdict(parse_structure(doc)),
        "next_robot": next_robot(s) if len(s.holds) else -1,
        "scene": scene_json(sc),
    }


# ---------------------------------------------------------------------------------------- the scene


def _r(v: float) -> float:
    return round(float(v), _DIGITS) + 0.0


def _pts(a: object) -> list[float]:
    out: list[float] = (np.round(np.asarray(a, dtype=np.float64).ravel(), _DIGITS) + 0.0).tolist()
    return out


def scene_json(scene: Scene) -> dict[str, Any]:
    """The geometry of a scene as the pictures draw it (:func:`drystone.render.draw.draw_scene`), in
    side lengths with y up: elements (triangles, outer sides with their orientation and id, fill colour
    on the pictures' load scale, load, holder), force arrows (scaled so that the largest is one side
    length), failure markers, intended placements, the colour bar's label, and the view boxes."""
    st = DEFAULT_STYLE
    s = scene.structure
    norm = load_norm([scene], _OPTIONS)
    fills = [to_hex(c) for c in st.load_colours(norm.values(scene))] if s.n_blocks else []
    forces = block_forces(scene)
    loads = block_loads(scene)
    elements = []
    for eid, e in enumerate(s.elements):
        b = eid - s.n_grounds
        sides = np.concatenate(
            [e.sides, e.shape.side_orientation[:, None], e.shape.side_id[:, None]], axis=1
        ).tolist()
        item: dict[str, Any] = {
            "id": eid,
            "ground": e.is_ground,
            "shape": e.shape.name,
            "cells": e.cells.tolist(),
            "tris": _pts(lattice.cell_vertices(e.cells)),
            "sides": sides,
            "ends": _pts(lattice.side_endpoints(e.sides)),
            "centroid": _pts(e.centroid),
        }
        if b >= 0:
            item |= {"block": b, "fill": fills[b], "force": _r(forces[b]),
                     "load": _r(loads[b]) if math.isfinite(loads[b]) else None, "held_by": s.held_by(b)}
        elements.append(item)
    return {
        "grid": [s.width, s.height],
        "grid_box": _pts(grid_box(s)),
        "crop_box": _pts(view_box([scene], _OPTIONS)),
        "elements": elements,
        "holds": list(s.holds),
        "arrows": _arrows(scene),
        "failures": [
            {"kind": m.kind, "block": m.block, "point": _pts(m.point), "ring": m.ring,
             "arrows": [_pts(np.concatenate([t, d * st.failure_length])) for t, d in m.arrows]}
            for m in failure_markers(scene)
        ] if not scene.stable else [],
        "intents": [{"robot": i.robot, "ends": _pts(lattice.side_endpoints(i.element.sides))} for i in scene.intents],
        "colorbar": {"label": norm.label, "mode": norm.mode, "top": _r(norm.top), "beyond": norm.beyond,
                     "top_tick": "≥ 1" if norm.beyond or norm.mode != "auto" else "1"},
        "stable": bool(scene.stable),
    }


def _arrows(scene: Scene) -> list[dict[str, Any]]:
    """The force arrows of :func:`drystone.render.draw._draw_forces`, scaled: the largest force (or
    robot torque) is ``arrow_length`` side lengths long."""
    arrows = force_arrows(scene)
    if arrows is None:
        return []
    st = DEFAULT_STYLE
    torque = float(np.abs(arrows.robot_torque).max()) if len(arrows.robot_torque) else 0.0
    largest = max(arrows.largest(), torque)
    if largest <= 0:
        return []
    k = _OPTIONS.arrow_length / largest
    out: list[dict[str, Any]] = []

    def add(kind: str, tails: np.ndarray, vecs: np.ndarray, colours: Sequence[str], robot: bool) -> None:
        for t, v, c in zip(tails, vecs * k, colours):
            if math.hypot(v[0], v[1]) >= _MIN_ARROW:
                out.append({"kind": kind, "tail": _pts(t), "vec": _pts(v), "colour": c, "robot": robot})

    blk = arrows.contact_block.tolist()
    add("normal", arrows.contact_tail, arrows.contact_normal, [st.force(b) for b in blk], False)
    add("friction", arrows.contact_tail, arrows.contact_friction, [st.force(b) for b in blk], False)
    add("weight", arrows.weight_tail, arrows.weight, [st.force(b) for b in range(len(arrows.weight))], False)
    rob = arrows.robot.tolist()
    add("robot", arrows.robot_tail, arrows.robot_force, [st.robot(r) for r in rob], True)
    if torque > 0:
        off = np.array([0.5, 0.0])
        for tail, m, r in zip(arrows.robot_tail, arrows.robot_torque, rob):
            tails = np.array([tail + off, tail - off])
            vecs = np.array([[0.0, m], [0.0, -m]])
            add("torque", tails, vecs, [st.robot(r)] * 2, True)
    return out


def style_json() -> dict[str, Any]:
    """The pictures' colours and sizes (:class:`drystone.render.style.Style`) for the page."""
    st = DEFAULT_STYLE
    cmap = st.cmap()
    return {
        "ground": to_hex(st.ground), "outline": to_hex(st.outline), "grid": to_hex(st.grid),
        "robots": [to_hex(c) for c in st.robots], "failure": to_hex(st.failure), "edge": to_hex(st.edge),
        "halo": to_hex(st.halo), "background": to_hex(st.background),
        "cmap": [to_hex(cmap(v)) for v in np.linspace(0.0, 1.0, 11)],
        "outline_width": st.outline_width, "dot_radius": st.dot_radius, "intent_width": st.intent_width,
        "arrow_width": st.arrow_width, "arrow_points": st.arrow_points, "failure_width": st.failure_width,
        "halo_width": st.halo_width,
    }


def palette(ctx: Context) -> list[dict[str, Any]]:
    """The block types of ``ctx``: cells and, per orientation, the outer sides in id order (for the page's
    previews of a relative placement)."""
    return [
        {"name": sh.name, "cells": sh.cells.tolist(), "sides": [o.tolist() for o in sh.sides_by_orientation]}
        for sh in ctx.shapes
    ]


def _session(ctx: Context, frames: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    return {"context": ctx.to_json(), "palette": palette(ctx), "style": style_json(), "frames": frames, **extra}


# ---------------------------------------------------------------------------------------- endpoints


def setups() -> dict[str, Any]:
    """``GET /api/setups``: the named setups with their gap ranges and block types."""
    out = []
    for name, cfg in SETUPS.items():
        span = gap_range(cfg.layout)
        out.append({"name": name, "gaps": list(span) if span else None, "blocks": list(cfg.blocks),
                    "mode": cfg.mode, "grid": [cfg.layout.width, cfg.layout.height]})
    return {"setups": out, "default": DEFAULT_SETUP}


def new_session(setup: str = DEFAULT_SETUP, gap: int | None = None) -> dict[str, Any]:
    """``GET /api/new``: frame 0 of a gap of a named setup, its context, palette and style.

    Raises:
        ApiError: 400 for an unknown setup or a gap outside its range.
    """
    ctx = setup_context(setup)
    cfg = make_config(setup)
    span = gap_range(cfg.layout)
    if span is None:
        raise ApiError(400, f"setup {setup!r} has no gaps to choose from")
    lo, hi = span
    if gap is None:
        gap = DEFAULT_GAP if lo <= DEFAULT_GAP <= hi else lo
    if not lo <= gap <= hi:
        raise ApiError(400, f"gap must be in {lo}..{hi} for setup {setup}, got {gap}")
    ctx = setup_context(setup, gap)
    task = make_gap(cfg.layout, gap)
    return _session(ctx, [view(start_frame(task.structure))], kind="setup")


def _body_state(body: Mapping[str, Any]) -> tuple[Structure, str]:
    s = structure_of(body.get("structure"))
    status = body.get("status", "ok")
    if status not in ("ok", "success", "failure"):
        raise ApiError(400, f"'status' must be 'ok', 'success' or 'failure', got {json.dumps(status)}")
    return s, str(status)


def _step(body: Mapping[str, Any]) -> int:
    step = body.get("step", 1)
    if not (_is_int(step) and 1 <= step <= 10_000):
        raise ApiError(400, "'step' must be the number of the action, an integer in 1..10000")
    return int(step)


def _ended(status: str) -> str:
    return ("the episode ended in success: the structure stands on its own; undo to go on building"
            if status == "success" else "the episode ended in a failure; undo to go on building")


def _live_state(body: Mapping[str, Any]) -> tuple[Structure, int]:
    """The state and step number of a request that acts on an episode still going (409 otherwise)."""
    s, status = _body_state(body)
    step = _step(body)
    if status != "ok":
        raise ApiError(409, _ended(status))
    return s, step


def act(body: Mapping[str, Any]) -> dict[str, Any]:
    """``POST /api/act``: one robot action in the current state, decided by the rules.

    Body: ``structure`` (the state), ``action`` (see :func:`parse_action`), ``step`` (its number, from
    1), ``status`` of the state (``ok``; ``success`` and ``failure`` end an episode: 409).

    Raises:
        ApiError: 400 malformed, 409 the episode already ended.
    """
    s, step = _live_state(body)
    action = parse_action(s, body.get("action"))
    frame, event = step_frame(s, action, step)
    return {"frame": view(frame, event)}


def action_set(ctx: Context, s: Structure) -> tuple[ActionSet, str]:
    """The centralized base action set of ``ctx`` for ``s`` and a note on where its ground types come from.

    With a named setup the ground types are the layout's (the environment's flat indices); when the
    state's grounds are not among them (a file), they are the state's own grounds.
    """
    n_regions = s.n_grounds
    if ctx.setup is not None:
        layout = make_config(ctx.setup).layout
        aset = ActionSet(ctx.shapes, layout.ground_shapes(), len(s.holds), ctx.mode, ctx.max_blocks, n_regions)  # type: ignore[arg-type]
        try:
            for eid in range(s.n_grounds):
                aset.support_type(s, eid)
            return aset, f"the action set of setup {ctx.setup} (the environment's flat indices)"
        except ValueError:
            pass
    grounds: list[Shape] = []
    for g in s.grounds:
        if all(g.shape.key != h.key for h in grounds):
            grounds.append(g.shape)
    aset = ActionSet(ctx.shapes, tuple(grounds), len(s.holds), ctx.mode, ctx.max_blocks, n_regions)  # type: ignore[arg-type]
    return aset, "an action set whose ground types are this state's grounds (no named setup matches them)"


def mask(body: Mapping[str, Any]) -> dict[str, Any]:
    """``POST /api/mask``: the legal actions of the robot to act (:meth:`ActionSet.mask`, as the
    environments compute it), each decoded into its placement.

    Body: ``structure``, ``context``, optional ``robot`` (default: the robot whose turn it is,
    :func:`drystone.game.next_robot`) and ``status`` (a terminal state has an all-zero mask).
    """
    s, status = _body_state(body)
    ctx = parse_context(body.get("context"))
    if not len(s.holds):
        raise ApiError(400, "the structure has no robots (physics.robots = 0): there is no action to mask")
    robot = body.get("robot", next_robot(s))
    if not (_is_int(robot) and 0 <= robot < len(s.holds)):
        raise ApiError(400, f"'robot' must be a robot index below {len(s.holds)}")
    aset, note = action_set(ctx, s)
    start = ctx.start_ground % s.n_grounds
    base = {"robot": robot, "n": aset.n, "dims": list(aset.dims), "mode": ctx.mode, "note": note,
            "remove_colliding": ctx.remove_colliding}
    if status != "ok":
        return base | {"legal": 0, "actions": [], "truncated": False,
                       "note": note + "; the episode ended, so the mask is all zero (as the environments give it)"}
    m = aset.mask(s, robot, start, ctx.remove_colliding)
    legal = np.flatnonzero(m)
    out = []
    for idx in legal[:MAX_MASK_ACTIONS].tolist():
        d = aset.decode(s, idx, start)
        shape = aset.block_shapes[d.shape]
        try:
            offset = s.relative_offset(d.support, d.support_side, shape, d.new_side, d.k)
        except IndexError:  # pragma: no cover - a masked action names existing sides
            continue
        cells = shape.cells + np.array([offset[0], offset[1], 0])
        out.append({
            "index": idx, "robot": d.robot, "support": d.support, "shape": shape.name,
            "support_side": d.support_side, "new_side": d.new_side, "k": d.k, "offset": list(offset),
            "cells": cells.tolist(), "fits": bool(s.cells_fit(cells[None])[0]),
        })
    return base | {"legal": len(legal), "actions": out, "truncated": len(legal) > MAX_MASK_ACTIONS}


def _file_context(blocks: Sequence[str], meta: Mapping[str, Any] | None = None) -> Context:
    meta = meta or {}
    setup = meta.get("setup")
    if isinstance(setup, str) and setup in SETUPS:
        gap = meta.get("gap") if _is_int(meta.get("gap")) else None
        ctx = setup_context(setup)
        try:
            ctx = setup_context(setup, gap) if gap is not None else ctx
        except ValueError:
            pass
        if meta.get("mode") in ("last", "any"):
            ctx = dataclasses.replace(ctx, mode=meta["mode"])
        extra = tuple(b for b in blocks if b not in ctx.blocks)
        return dataclasses.replace(ctx, blocks=ctx.blocks + extra)
    names = list(FILE_BLOCKS) + [b for b in dict.fromkeys(blocks) if b not in FILE_BLOCKS]
    return Context(None, None, tuple(names))


def open_document(data: object, name: str = "") -> dict[str, Any]:
    """``GET /api/open`` and ``POST /api/open``: a ``drystone.structure/1`` file becomes one frame, a
    ``drystone.episode/1`` file its replayed frames (:func:`drystone.game.replay.replay`, not strict: a
    failing step is kept and ends the frames), each outlining the next step's block.

    Raises:
        ApiError: 400 for anything malformed (the message names the file and the problem).
    """
    where = f"{name}: " if name else ""
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt == FORMAT:
        try:
            spec = parse_structure(data)
        except StructureFileError as exc:
            raise ApiError(400, f"{where}{exc}") from None
        s = structure_of(data, name or "structure")
        ctx = _file_context([b.shape.name for b in spec.blocks if b.shape.name in BLOCK_NAMES])
        return _session(ctx, [view(start_frame(s))], kind="structure", outcome=None, message="")
    if fmt == EPISODE_FORMAT:
        try:
            spec_e = parse_episode(data)
            rep = replay(spec_e, strict=False)
        except EpisodeFileError as exc:
            raise ApiError(400, f"{where}{exc}") from None
        except RuntimeError as exc:
            raise ApiError(500, f"{where}{exc}") from None
        actions = spec_e.actions
        names = [a.placement.shape.name for a in actions
                 if a.placement is not None and a.placement.shape.name in BLOCK_NAMES]
        ctx = _file_context(names, spec_e.meta)
        # the page outlines the next state's block itself (the history may have changed since)
        frames = [view(f) for f in rep.frames]
        return _session(ctx, frames, kind="episode", outcome=rep.outcome.value, message=rep.message,
                        meta=dict(spec_e.meta))
    raise ApiError(400, f"{where}not a drystone file: 'format' must be {FORMAT!r} or {EPISODE_FORMAT!r}, "
                        f"got {json.dumps(fmt)}")


def open_text(text: str, name: str = "") -> dict[str, Any]:
    """:func:`open_document` of a file's text.

    Raises:
        ApiError: 400 for bad JSON or a malformed file.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        where = f"{name}: " if name else ""
        raise ApiError(400, f"{where}not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise ApiError(400, "the JSON is nested too deeply") from None
    return open_document(data, name)


def dumps_structure(doc: Mapping[str, Any]) -> str:
    """A structure object as readable text: one ground and one block per line (as ``examples/``)."""
    lines = [f'{{"format": {json.dumps(doc["format"])},', f' "grid": {json.dumps(doc["grid"])},']
    if "physics" in doc:
        lines.append(f' "physics": {json.dumps(doc["physics"])},')
    lines.append(' "grounds": [')
    lines.append(",\n".join(f"  {json.dumps(g)}" for g in doc["grounds"]))
    blocks = doc.get("blocks", [])
    if blocks:
        lines += [" ],", ' "blocks": [', ",\n".join(f"  {json.dumps(b)}" for b in blocks), " ]}"]
    else:
        lines += [" ],", ' "blocks": []}']
    return "\n".join(lines) + "\n"


def document_text(kind: object, document: object) -> tuple[str, dict[str, Any]]:
    """The text to save for ``POST /api/save`` (validated by the file format first) and a summary.

    A structure is written as given; an episode is replayed (not strict) and its ``meta.outcome`` set
    to the replay's outcome.

    Raises:
        ApiError: 400 for an unknown kind or a malformed document.
    """
    from drystone.sim.episode_file import dumps_episode

    if kind == "structure":
        try:
            parse_structure(document)
        except StructureFileError as exc:
            raise ApiError(400, f"document: {exc}") from None
        assert isinstance(document, dict)
        return dumps_structure(document), {"kind": "structure", "verdict": verdict(parse_structure(document))}
    if kind == "episode":
        try:
            spec = parse_episode(document)
            rep = replay(spec, strict=False)
        except EpisodeFileError as exc:
            raise ApiError(400, f"document: {exc}") from None
        meta = dict(spec.meta) | {"outcome": rep.outcome.value}
        meta.setdefault("source", "drystone playground")
        spec = dataclasses.replace(spec, meta=meta)
        return dumps_episode(spec), {"kind": "episode", "outcome": rep.outcome.value, "message": rep.message,
                                     "actions": len(spec.actions)}
    raise ApiError(400, f"'kind' must be 'structure' or 'episode', got {json.dumps(kind)}")


# ---------------------------------------------------------------------------------------- planning


def plan_request(body: Mapping[str, Any]) -> dict[str, Any]:
    """Validate ``POST /api/plan`` (before any process starts): the job's payload.

    Body: ``structure``, ``context``, ``status``, ``step`` (the number of the plan's first action),
    optional ``budget`` (seconds, default :data:`DEFAULT_PLAN_BUDGET`, at most
    :data:`MAX_PLAN_BUDGET`), ``seed``, ``robot`` (default: whose turn it is), ``algorithm``.

    Raises:
        ApiError: 400 malformed, 409 the episode already ended.
    """
    from drystone.plan.registry import SEARCHES

    s, step = _live_state(body)
    ctx = parse_context(body.get("context"))
    budget = body.get("budget", DEFAULT_PLAN_BUDGET)
    if not (isinstance(budget, (int, float)) and not isinstance(budget, bool) and math.isfinite(budget)
            and 0 < budget <= MAX_PLAN_BUDGET):
        raise ApiError(400, f"'budget' must be a number of seconds in (0, {MAX_PLAN_BUDGET:g}]")
    seed = body.get("seed", 0)
    if not _is_int(seed):
        raise ApiError(400, "'seed' must be an integer")
    if not len(s.holds):
        raise ApiError(400, "the structure has no robots (physics.robots = 0): nobody can build")
    robot = body.get("robot", next_robot(s))
    if not (_is_int(robot) and 0 <= robot < len(s.holds)):
        raise ApiError(400, f"'robot' must be a robot index below {len(s.holds)}")
    algorithm = body.get("algorithm", "portfolio")
    if algorithm not in SEARCHES:
        raise ApiError(400, f"unknown search {json.dumps(algorithm)}; registered: {', '.join(SEARCHES)}")
    if s.n_grounds < 2:
        raise ApiError(400, "there is nothing to finish: a bridge joins two grounds or more")
    return {"structure": structure_to_dict(s), "context": ctx.to_json(), "step": step, "budget": float(budget),
            "seed": seed, "robot": robot, "algorithm": algorithm}


def run_plan(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Plan from the state of ``payload`` (:func:`plan_request`) and replay the plan's actions by the
    rules: ``found``, ``message``, search effort, ``actions`` and one frame per action."""
    from drystone.plan.planner import plan

    s = structure_of(payload["structure"])
    ctx = parse_context(payload["context"])
    result = plan(s, ctx.shapes, mode=ctx.mode, start_ground=ctx.start_ground,  # type: ignore[arg-type]
                  budget=payload["budget"], seed=payload["seed"], algorithm=payload["algorithm"],
                  max_blocks=ctx.max_blocks, robot=payload["robot"])
    summary = {"nodes": result.nodes, "lp_solves": result.lp_solves, "seconds": round(result.seconds, 3)}
    if result.plan is None:
        best = min((a.best_dstar for a in result.attempts), default=math.nan)
        msg = f"no plan within {payload['budget']:g} s"
        if math.isfinite(best):
            msg += f": closest approach d* = {best:.2f}"
        return summary | {"found": False, "message": msg, "actions": [], "frames": []}
    frames = []
    actions = []
    solver = StaticsSolver()
    state = s
    for n, m in enumerate(result.plan.moves):
        action = Action.place(m.robot, ctx.shapes[m.shape], m.offset)
        frame, event = step_frame(state, action, payload["step"] + n, solver)
        actions.append(action_json(state, action))
        frames.append(view(frame, event))
        state = frame.structure
    return summary | {"found": True, "message": f"{len(actions)} blocks planned in {result.seconds:.2f} s",
                      "actions": actions, "frames": frames}


__all__ = [
    "DEFAULT_GAP", "DEFAULT_PLAN_BUDGET", "DEFAULT_SETUP", "FILE_BLOCKS", "MAX_MASK_ACTIONS", "MAX_PLAN_BUDGET",
    "ApiError", "Context", "act", "action_json", "action_set", "document_text", "dumps_structure", "mask",
    "new_session", "open_document", "open_text", "palette", "parse_action", "parse_context", "plan_request",
    "run_plan", "scene_json", "setup_context", "setups", "start_frame", "step_frame", "structure_of",
    "style_json", "view",
]
