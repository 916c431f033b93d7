"""The ``drystone.structure/1`` file format (DESIGN.md §4): parsing, validation and the verdict.

A structure file is JSON::

    {"format": "drystone.structure/1",
     "grid": [W, H],
     "physics": {"friction": 0.5, "kernel": 0.2, "density": 1.0, "robots": 2,
                 "robot_max_force": 1000.0, "robot_max_torque": 0.0},       (every key optional)
     "grounds": [{"cells": [[x, y, r], ...]}, ...],                          (order = region id)
     "blocks":  [{"shape": "hexagon", "cells": [[x, y, r], ...], "held_by": 0}, ...]}

``shape`` is optional: absent, the block is a custom shape made of ``cells`` (edge-connected, first
cell = anchor); present, ``cells`` must be that catalogue shape translated, in any order.  A ground is
any non-empty set of cells inside the grid.  ``held_by`` is a robot index below ``robots`` or
absent/null; a block may carry its own ``friction``.  ``robot_max_force`` is one number (the bound on
``|Fx|`` and on ``|Fy|``) or a pair ``[Fx_max, Fy_max]``.

Malformed input raises :class:`StructureFileError` with a one-line message that names the problem;
an unstable or colliding structure is a verdict, not an error.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from drystone.sim.physics import MAX_ROBOTS, Physics, StaticsSolver, Status
from drystone.sim.shapes import BLOCK_NAMES, Shape, ShapeError, catalogue, make_shape
from drystone.sim.structure import PlacementError, Structure
from drystone.sim.types import Cell

FORMAT = "drystone.structure/1"
"""Value of the ``format`` key of a structure file."""

_TOP_KEYS = {"format", "grid", "physics", "grounds", "blocks"}
_PHYSICS_KEYS = {"friction", "kernel", "density", "robots", "robot_max_force", "robot_max_torque"}
_GROUND_KEYS = {"cells", "friction"}
_BLOCK_KEYS = {"shape", "cells", "held_by", "friction"}


class StructureFileError(ValueError):
    """A malformed structure file; the message is one line naming the problem and the fix."""


@dataclass(frozen=True)
class BlockSpec:
    """One block of a structure file: its shape, offset of the anchor, holder and friction."""

    shape: Shape
    offset: tuple[int, int]
    cells: tuple[Cell, ...]
    held_by: int | None
    friction: float | None


@dataclass(frozen=True)
class StructureSpec:
    """A validated structure file (not yet built: blocks may collide or lie outside the grid)."""

    width: int
    height: int
    physics: Physics
    grounds: tuple[tuple[Cell, ...], ...]
    ground_friction: tuple[float | None, ...]
    blocks: tuple[BlockSpec, ...]


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


MAX_GRID = 2048
"""Largest accepted grid width or height."""

MAX_COORD = 1_000_000
"""Largest accepted absolute cell coordinate."""


def _is_num(v: object) -> bool:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _cells(v: object, where: str) -> tuple[Cell, ...]:
    if not isinstance(v, list) or not v:
        raise StructureFileError(f"{where}: 'cells' must be a non-empty list of [x, y, r] triples")
    out: list[Cell] = []
    lo, hi = -MAX_COORD, MAX_COORD
    for c in v:
        # fast path: what json.loads gives for a valid cell; anything else is checked (and named) below
        if type(c) is list and len(c) == 3:
            x, y, r = c
            if type(x) is int and type(y) is int and type(r) is int and lo <= x <= hi and lo <= y <= hi and (
                r == 0 or r == 1
            ):
                out.append((x, y, r))
                continue
        out.append(_cell(c, where))
    if len(set(out)) != len(out):
        raise StructureFileError(f"{where}: a cell is listed twice")
    return tuple(out)


def _cell(c: object, where: str) -> Cell:
    """One cell, validated (raises StructureFileError naming the problem)."""
    if not (isinstance(c, list) and len(c) == 3 and all(_is_int(a) for a in c)):
        raise StructureFileError(f"{where}: cell {json.dumps(c)} is not an [x, y, r] integer triple")
    if abs(c[0]) > MAX_COORD or abs(c[1]) > MAX_COORD:
        raise StructureFileError(f"{where}: cell {json.dumps(c)} is too far out (|x|, |y| <= {MAX_COORD})")
    if c[2] not in (0, 1):
        raise StructureFileError(f"{where}: cell {json.dumps(c)} has r={c[2]}; r must be 0 (up) or 1 (down)")
    return (c[0], c[1], c[2])


@lru_cache(maxsize=64)
def _catalogue_cells(name: str) -> tuple[Cell, ...]:
    """The cells of catalogue shape ``name`` relative to its anchor, sorted."""
    return tuple(sorted((int(x), int(y), int(r)) for x, y, r in catalogue(name).cells.tolist()))


@lru_cache(maxsize=4096)
def _custom_shape(cells: tuple[Cell, ...]) -> Shape:
    """The (cached) custom shape of ``cells`` given relative to their first cell."""
    return make_shape(cells)


def _translation(name: str, cells: tuple[Cell, ...]) -> tuple[int, int] | None:
    """``match_translation(catalogue(name), cells)``: the offset that moves the catalogue shape onto
    exactly ``cells`` (any order), or None.  A translation keeps the lexicographic order of cells, so
    the smallest cell of ``cells`` must be the image of the shape's smallest cell."""
    rel = _catalogue_cells(name)
    if len(cells) != len(rel):
        return None
    ordered = sorted(cells)
    mx, my, mr = ordered[0]
    ax, ay, ar = rel[0]
    if mr != ar:
        return None
    dx, dy = mx - ax, my - ay
    if any(c != (x + dx, y + dy, r) for c, (x, y, r) in zip(ordered, rel)):
        return None
    return dx, dy


def block_shape(cells: tuple[Cell, ...], name: object, where: str) -> tuple[Shape, tuple[int, int]]:
    """The shape and anchor offset of a block given by its ``cells`` and optional catalogue ``name``.

    Raises:
        StructureFileError: unknown name, cells that are not that shape, or a custom block that is not
            edge-connected (the message starts with ``where``).
    """
    if name is None:
        x0, y0 = cells[0][0], cells[0][1]
        try:
            shape = _custom_shape(tuple((x - x0, y - y0, r) for x, y, r in cells))
        except ShapeError as exc:
            raise StructureFileError(f"{where}: {exc}") from None
        return shape, (x0, y0)
    if not isinstance(name, str) or name not in BLOCK_NAMES:
        raise StructureFileError(
            f"{where}: unknown shape {json.dumps(name)}; known: {', '.join(BLOCK_NAMES)} "
            "(or omit 'shape' for a custom block)"
        )
    shape = catalogue(name)
    found = _translation(name, cells)
    if found is None:
        raise StructureFileError(f"{where}: cells do not form a {name!r} (the catalogue shape translated, any order)")
    return shape, found


def _unknown(d: dict[str, Any], allowed: set[str], where: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        raise StructureFileError(
            f"{where}: unknown key {extra[0]!r} (allowed: {', '.join(sorted(allowed))})"
        )


def _physics(d: object) -> Physics:
    if d is None:
        return Physics()
    if not isinstance(d, dict):
        raise StructureFileError("'physics' must be an object")
    _unknown(d, _PHYSICS_KEYS, "physics")
    kw: dict[str, Any] = {}
    for key in ("friction", "kernel", "density", "robot_max_torque"):
        if key in d:
            if not _is_num(d[key]):
                raise StructureFileError(f"physics.{key} must be a number, got {json.dumps(d[key])}")
            kw[key] = float(d[key])
    if "robots" in d:
        if not _is_int(d["robots"]) or not 0 <= d["robots"] <= MAX_ROBOTS:
            raise StructureFileError(
                f"physics.robots must be an integer in 0..{MAX_ROBOTS}, got {json.dumps(d['robots'])}"
            )
        kw["robots"] = d["robots"]
    if "robot_max_force" in d:
        f = d["robot_max_force"]
        if _is_num(f):
            kw["robot_max_force"] = (float(f), float(f))
        elif isinstance(f, list) and len(f) == 2 and all(_is_num(a) for a in f):
            kw["robot_max_force"] = (float(f[0]), float(f[1]))
        else:
            raise StructureFileError(
                f"physics.robot_max_force must be a number or a pair [Fx_max, Fy_max], got {json.dumps(f)}"
            )
    try:
        return Physics(**kw)
    except ValueError as exc:
        raise StructureFileError(f"physics: {exc}") from None


def parse_structure(data: object) -> StructureSpec:
    """Validate a decoded structure file.

    Raises:
        StructureFileError: anything malformed (the message names it).
    """
    if not isinstance(data, dict):
        raise StructureFileError("a structure file must hold a JSON object")
    if data.get("format") != FORMAT:
        raise StructureFileError(f"'format' must be {FORMAT!r}, got {json.dumps(data.get('format'))}")
    _unknown(data, _TOP_KEYS, "structure")
    grid = data.get("grid")
    if not (isinstance(grid, list) and len(grid) == 2 and all(_is_int(a) and 0 < a <= MAX_GRID for a in grid)):
        raise StructureFileError(
            f"'grid' must be [W, H] with integers in 1..{MAX_GRID}, got {json.dumps(grid)}"
        )
    width, height = grid
    physics = _physics(data.get("physics"))
    grounds_raw = data.get("grounds")
    if not isinstance(grounds_raw, list) or not grounds_raw:
        raise StructureFileError("'grounds' must be a non-empty list of {\"cells\": [...]} objects")
    grounds: list[tuple[Cell, ...]] = []
    gfric: list[float | None] = []
    seen: dict[Cell, str] = {}
    for gi, g in enumerate(grounds_raw):
        where = f"ground {gi}"
        if not isinstance(g, dict):
            raise StructureFileError(f"{where}: must be an object with 'cells'")
        _unknown(g, _GROUND_KEYS, where)
        cells = _cells(g.get("cells"), where)
        if not all(0 <= x < width and 0 <= y < height for x, y, _ in cells):
            raise StructureFileError(f"{where}: cells must lie inside the {width}x{height} grid")
        if not seen.keys().isdisjoint(cells):
            c = next(c for c in cells if c in seen)
            raise StructureFileError(f"{where}: cell {list(c)} is also in {seen[c]}")
        seen.update(dict.fromkeys(cells, where))
        fr = g.get("friction")
        if fr is not None and not (_is_num(fr) and fr >= 0):
            raise StructureFileError(f"{where}: friction must be a number >= 0")
        grounds.append(cells)
        gfric.append(None if fr is None else float(fr))
    blocks_raw = data.get("blocks", [])
    if not isinstance(blocks_raw, list):
        raise StructureFileError("'blocks' must be a list")
    blocks: list[BlockSpec] = []
    holders: dict[int, int] = {}
    for bi, b in enumerate(blocks_raw):
        where = f"block {bi}"
        if not isinstance(b, dict):
            raise StructureFileError(f"{where}: must be an object with 'cells'")
        _unknown(b, _BLOCK_KEYS, where)
        cells = _cells(b.get("cells"), where)
        shape, offset = block_shape(cells, b.get("shape"), where)
        held = b.get("held_by")
        if held is not None:
            if not _is_int(held) or not 0 <= held < physics.robots:
                raise StructureFileError(
                    f"{where}: held_by={json.dumps(held)} is not a robot index below robots={physics.robots}"
                )
            if held in holders:
                raise StructureFileError(
                    f"{where}: robot {held} already holds block {holders[held]} (a robot holds one block)"
                )
            holders[held] = bi
        fr = b.get("friction")
        if fr is not None and not (_is_num(fr) and fr >= 0):
            raise StructureFileError(f"{where}: friction must be a number >= 0")
        blocks.append(BlockSpec(shape, offset, cells, held, None if fr is None else float(fr)))
    return StructureSpec(width, height, physics, tuple(grounds), tuple(gfric), tuple(blocks))


def loads_structure(text: str) -> StructureSpec:
    """Parse and validate the text of a structure file.

    Raises:
        StructureFileError: bad JSON or malformed content.
    """
    return parse_structure(decode_json(text, StructureFileError, "structure file"))


def decode_json(text: str, error: type[ValueError], kind: str) -> object:
    """``json.loads(text)``, with bad or too deeply nested JSON raised as ``error`` in one line."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise error(f"not a {kind}: the JSON is nested too deeply") from None


@dataclass(frozen=True)
class Built:
    """A structure file turned into a :class:`Structure` (``None`` when a block does not fit)."""

    structure: Structure | None
    collision: bool
    out_of_bounds: bool


def build(spec: StructureSpec) -> Built:
    """Place the grounds and blocks of ``spec`` in order and apply the holds, in one pass
    (:meth:`Structure.build`; the same structure as placing the blocks one by one)."""
    w, h = spec.width, spec.height
    base = _grounds(w, h, spec.physics, spec.grounds, spec.ground_friction)
    try:  # a structure that builds has no block out of bounds and no two elements sharing a cell
        return Built(base.place_all(spec.blocks), False, False)
    except PlacementError:
        pass
    out = any(not (0 <= x < w and 0 <= y < h) for b in spec.blocks for x, y, _ in b.cells)
    occupied: set[Cell] = {c for g in spec.grounds for c in g}
    collision = False
    for b in spec.blocks:
        if not occupied.isdisjoint(b.cells):
            collision = True
        occupied.update(b.cells)
    assert out or collision  # (what place_all raised for)
    return Built(None, collision, out)


@lru_cache(maxsize=64)
def _grounds(
    width: int, height: int, physics: Physics, grounds: tuple[tuple[Cell, ...], ...],
    friction: tuple[float | None, ...],
) -> Structure:
    """The (cached: many files share their grounds) structure of the grounds alone; structures are
    immutable and :meth:`Structure.place_all` on one without blocks starts a fresh LP model."""
    return Structure.build(width, height, physics, grounds, (), friction)


def _r(v: float) -> float:
    return round(float(v), 9) + 0.0


def verdict(
    spec: StructureSpec, solver: StaticsSolver | None = None, failure_points: bool = True
) -> dict[str, Any]:
    """The ``drystone check --json`` object of DESIGN.md §4 for a validated structure.

    Keys: ``collision``, ``out_of_bounds``, ``stable`` (null when a block does not fit),
    ``connected`` (same), ``robots`` (each robot holding a block: its force and torque; null when
    the structure is unstable), ``failure_points`` (soft-LP failure points of an unstable structure;
    null for an unstable one when ``failure_points`` is False: the soft LP, about half the cost of
    checking an unstable structure, is then not solved).
    A solver failure adds ``"error"`` and leaves ``stable`` null.
    """
    return judge(build(spec), solver, failure_points)


def judge(built: Built, solver: StaticsSolver | None = None, failure_points: bool = True) -> dict[str, Any]:
    """The :func:`verdict` of a structure file already built (:func:`build`): the LPs and the verdict
    object.  The structure is only read (its regions computed when first asked for), so one thread
    may build the next file while another judges this one, each with its own ``solver`` (the
    default: the calling thread's)."""
    out: dict[str, Any] = {
        "collision": built.collision,
        "out_of_bounds": built.out_of_bounds,
        "stable": None,
        "connected": None,
        "robots": [],
        "failure_points": [],
    }
    s = built.structure
    if s is None:
        return out
    res = s.stability(solver, forces=True)
    out["connected"] = s.connected
    if res.status is Status.ERROR:
        out["error"] = f"LP solver failed: {res.message}"
        return out
    out["stable"] = res.stable
    for n, block in enumerate(s.holds):
        if block < 0:
            continue
        if res.stable:
            fx, fy = res.robot_force(n)
            out["robots"].append(
                {"robot": n, "block": block, "force": [_r(fx), _r(fy)], "torque": _r(res.robot_torque(n))}
            )
        else:
            out["robots"].append({"robot": n, "block": block, "force": None, "torque": None})
    if not res.stable and not failure_points:
        out["failure_points"] = None
    elif not res.stable:
        out["failure_points"] = [
            {"block": f.block, "point": [_r(f.point[0]), _r(f.point[1])], "kind": f.kind, "amount": _r(f.amount)}
            for f in s.failure_points(solver)
        ]
    return out


def structure_to_dict(structure: Structure) -> dict[str, Any]:
    """A ``drystone.structure/1`` object describing ``structure``'s grid, physics, grounds, blocks and
    holds (round-trips through :func:`parse_structure`; obstacles are not part of the format and are
    left out)."""
    p = structure.physics
    fx, fy = p.robot_max_force
    physics: dict[str, Any] = {
        "friction": p.friction, "kernel": p.kernel, "density": p.density, "robots": p.robots,
        "robot_max_force": fx if fx == fy else [fx, fy], "robot_max_torque": p.robot_max_torque,
    }
    grounds = []
    for g in structure.grounds:
        d: dict[str, Any] = {"cells": g.cells.tolist()}
        if g.friction is not None:
            d["friction"] = g.friction
        grounds.append(d)
    blocks = []
    for i, b in enumerate(structure.blocks):
        d = {"cells": b.cells.tolist()}
        if b.shape.name in BLOCK_NAMES:
            d["shape"] = b.shape.name
        holder = structure.held_by(i)
        if holder >= 0:
            d["held_by"] = holder
        if b.friction is not None:
            d["friction"] = b.friction
        blocks.append(d)
    return {
        "format": FORMAT, "grid": [structure.width, structure.height], "physics": physics,
        "grounds": grounds, "blocks": blocks,
    }
