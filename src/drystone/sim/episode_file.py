"""Reading and writing ``drystone.episode/1`` files (the format of :mod:`drystone.sim.episode`)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from drystone.sim import fileio
from drystone.sim.atomic import write_atomic
from drystone.sim.episode import (
    _ACTION_KEYS,
    _OUTCOMES,
    _PLACE_KEYS,
    _SETUP_KEYS,
    _TOP_KEYS,
    EPISODE_FORMAT,
    Action,
    ActionKind,
    EpisodeFileError,
    EpisodeSpec,
    Placement,
)
from drystone.sim.physics import Physics
from drystone.sim.shapes import BLOCK_NAMES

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
    return loads_episode(Path(path).read_text(encoding="utf-8-sig"))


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
