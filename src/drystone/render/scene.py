"""What a picture shows, computed with numpy from the simulator's results (no matplotlib here).

A :class:`Scene` is a structure with its equilibrium LP result (solved once), the soft-LP failure
points when it does not stand, and the intended placements to outline.  The functions below turn it
into the quantities the thesis draws (facts §9, thesis §2.2.9):

* :func:`block_forces` — each block's load in weight units (the fill colour, scaled when drawn), and
  :func:`block_loads` — the same relative to the smallest robot force limit (the thesis's scale);
* :func:`force_arrows` — per interface the resultant normal force and the resultant friction at the
  amplitude-weighted point, each block's weight at its centroid, each robot's force at the centroid of
  the block it holds;
* :func:`failure_markers` — where and in which direction the soft LP needed glue.

Coordinates are cartesian, in side lengths; forces in weight units (a triangle weighs ``density``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from drystone.game.replay import Frame
from drystone.sim import lattice
from drystone.sim.episode import Action, ActionKind, Placement
from drystone.sim.physics import FailurePoint, StaticsResult, StaticsSolver, Status
from drystone.sim.structure import Element, Structure, default_solver
from drystone.sim.types import BoolArray, FloatArray, IntArray

_EPS = 1.0e-9


@dataclass(frozen=True)
class Intent:
    """An intended placement, drawn as an outline in the colour of ``robot`` (thesis Fig. 6c–7);
    ``robot = -1`` draws it in the failure colour (a block that does not fit)."""

    robot: int
    element: Element


@dataclass(frozen=True)
class Scene:
    """Everything one picture shows.

    Attributes:
        structure: the structure (grid, grounds, blocks, holds).
        result: its equilibrium LP with the structure's holds (with forces when it stands).
        failure_points: soft-LP failure points (when ``result`` is not stable).
        intents: placements to outline in the acting robot's colour.
        caption: a line of text drawn at the top (``""``: none).
    """

    structure: Structure
    result: StaticsResult
    failure_points: tuple[FailurePoint, ...] = ()
    intents: tuple[Intent, ...] = ()
    caption: str = ""

    @property
    def stable(self) -> bool:
        """Whether the structure stands with its holds."""
        return self.result.stable


def scene_of(
    structure: Structure,
    solver: StaticsSolver | None = None,
    intents: Sequence[Intent] = (),
    caption: str = "",
) -> Scene:
    """The scene of ``structure``: solves its LP once (and the soft LP when it does not stand).

    Raises:
        RuntimeError: the LP solver failed.
    """
    solver = solver or default_solver()
    res = structure.stability(solver, forces=True)
    if res.status is Status.ERROR:
        raise RuntimeError(f"the LP solver failed: {res.message}")
    fps = () if res.stable else tuple(structure.failure_points(solver))
    return Scene(structure, res, fps, tuple(intents), caption)


def intent_of(robot: int, placement: Placement) -> Intent:
    """The outline of ``placement`` in robot ``robot``'s colour."""
    return Intent(robot, placement.element)


def scene_of_frame(frame: Frame, next_action: Action | None = None, caption: str | None = None) -> Scene:
    """The scene of a replayed frame (its LP is reused, nothing is solved).

    Args:
        frame: the frame.
        next_action: the episode's next action; when it places a block, the block is outlined in the
            acting robot's colour (the intention, as in thesis Fig. 9).
        caption: the caption (default: :meth:`Frame.caption`).
    """
    intents: list[Intent] = []
    if frame.attempt is not None and frame.action is not None:
        intents.append(intent_of(frame.action.robot, frame.attempt))
    if next_action is not None and next_action.kind is ActionKind.PLACE and next_action.placement is not None:
        intents.append(intent_of(next_action.robot, next_action.placement))
    return Scene(
        frame.structure,
        frame.result,
        frame.failure_points,
        tuple(intents),
        frame.caption() if caption is None else caption,
    )


# ---------------------------------------------------------------------------------------- loads


def robot_limit(structure: Structure) -> float:
    """The smallest robot force limit ``min(Fx_max, Fy_max)`` (the top of the colour map)."""
    return float(min(structure.physics.robot_max_force))


def _interface_normal_sums(result: StaticsResult) -> tuple[IntArray, IntArray, FloatArray]:
    """Per interface: owner block, support element id, and the summed normal force of its two points."""
    cf = result.contact_forces()
    q = len(cf.normal) // 2
    return cf.block[::2], cf.support[::2], cf.normal.reshape(q, 2).sum(axis=1)


def block_forces(scene: Scene) -> FloatArray:
    """``[n_blocks]`` load of every block in weight units (a triangle weighs ``density``; facts §9).

    A held block: ``max(|Fx|, |Fy|)`` of its robot.  Any other block: the largest of its weight and of
    the summed normal force of each of its interfaces (those it owns and those it supports).

    When the structure does not stand, the LP has no forces: a held block whose robot the soft LP names
    in a ``robot_force`` failure (see :func:`overloaded_blocks`) gets ``limit + amount`` (the force its
    robot would need: more than it can hold), every other block its weight.
    """
    s = scene.structure
    n = s.n_blocks
    if n == 0:
        return np.zeros(0)
    load = np.array([s.physics.density * b.shape.n_cells for b in s.blocks], dtype=np.float64)
    if scene.result.stable:
        owner, support, nsum = _interface_normal_sums(scene.result)
        if len(nsum):
            np.maximum.at(load, owner, nsum)
            sb = support - s.n_grounds
            ok = sb >= 0
            np.maximum.at(load, sb[ok], nsum[ok])
        for robot, b in enumerate(s.holds):
            if b >= 0:
                fx, fy = scene.result.robot_force(robot)
                load[b] = max(abs(fx), abs(fy))
        return load
    limit = robot_limit(s)
    for fp in scene.failure_points:
        if fp.kind == "robot_force" and 0 <= fp.block < n:
            load[fp.block] = max(load[fp.block], limit + fp.amount)
    return load


def overloaded_blocks(scene: Scene) -> BoolArray:
    """``[n_blocks]`` whether each block is held by a robot that cannot hold it: the structure does not
    stand and the soft LP names the block in a ``robot_force`` failure."""
    s = scene.structure
    out = np.zeros(s.n_blocks, dtype=bool)
    if not scene.result.stable:
        for fp in scene.failure_points:
            if fp.kind == "robot_force" and 0 <= fp.block < s.n_blocks:
                out[fp.block] = True
    return out


def block_loads(scene: Scene) -> FloatArray:
    """``[n_blocks]`` load of every block relative to the smallest robot force limit (facts §9).

    :func:`block_forces` divided by ``min(Fx_max, Fy_max)``, so 1 means "as much as a robot can hold";
    values above 1 are possible.  A held block whose robot cannot hold it (the structure does not
    stand; :func:`overloaded_blocks`) gets ``1 + amount / limit``.  (The pictures' colours use this
    scale with ``RenderOptions(load_scale="robot")``; their default scales by the largest load drawn.)
    """
    s = scene.structure
    limit = robot_limit(s)
    rel = _relative(block_forces(scene), limit)
    if limit <= 0:
        rel[overloaded_blocks(scene)] = np.inf
    return rel


def _relative(load: FloatArray, limit: float) -> FloatArray:
    if limit > 0:
        return load / limit
    return np.where(load > _EPS, np.inf, 0.0)


# ---------------------------------------------------------------------------------------- arrows


@dataclass(frozen=True)
class ForceArrows:
    """The force arrows of a standing structure, in force units (scale them for drawing).

    Attributes:
        contact_tail: ``[q, 2]`` amplitude-weighted point of each interface.
        contact_normal: ``[q, 2]`` resultant normal force on the interface's owner.
        contact_friction: ``[q, 2]`` resultant friction force on the owner (along the tangent).
        contact_block: ``[q]`` owner block of each interface (its arrow colour).
        weight_tail: ``[n, 2]`` block centroids; ``weight`` ``[n, 2]`` the weights ``(0, −m)``.
        robot_tail: ``[h, 2]`` centroids of held blocks; ``robot_force`` ``[h, 2]`` the robots' forces;
        robot_torque: ``[h]`` their torques (counter-clockwise positive); ``robot`` ``[h]`` robot ids.
    """

    contact_tail: FloatArray
    contact_normal: FloatArray
    contact_friction: FloatArray
    contact_block: IntArray
    weight_tail: FloatArray
    weight: FloatArray
    robot_tail: FloatArray
    robot_force: FloatArray
    robot_torque: FloatArray
    robot: IntArray

    def largest(self) -> float:
        """The largest force magnitude among all arrows (0 when there are none)."""
        parts = [self.contact_normal, self.contact_friction, self.weight, self.robot_force]
        mags = [np.hypot(p[:, 0], p[:, 1]) for p in parts if len(p)]
        return float(max((m.max() for m in mags), default=0.0))


def force_arrows(scene: Scene) -> ForceArrows | None:
    """The arrows of thesis §2.2.9, or ``None`` when the structure does not stand (no forces).

    The two contact points of an interface are combined: the resultant normal force
    ``(N1 + N2) n̂`` and the resultant friction ``(F1 + F2) t̂`` act at the amplitude-weighted point
    ``(N1 p1 + N2 p2) / (N1 + N2)``, which gives the normal forces' moment exactly (thesis footnote 2);
    an interface with no normal force uses the friction amplitudes, then the side's middle.
    """
    if not scene.result.stable:
        return None
    s = scene.structure
    cf = scene.result.contact_forces()
    q = len(cf.normal) // 2
    N = cf.normal.reshape(q, 2)
    F = cf.friction.reshape(q, 2)
    P = cf.point.reshape(q, 2, 2)
    n_hat = cf.direction_normal[::2]
    t_hat = cf.direction_tangent[::2]
    w = N.copy()
    weak = w.sum(axis=1) <= _EPS
    w[weak] = np.abs(F[weak])
    none = w.sum(axis=1) <= _EPS
    w[none] = 1.0
    tail = (w[:, :, None] * P).sum(axis=1) / w.sum(axis=1)[:, None]
    centroids = np.array([b.centroid for b in s.blocks]).reshape(-1, 2)
    masses = np.array([s.physics.density * b.shape.n_cells for b in s.blocks], dtype=np.float64)
    weight = np.zeros((len(masses), 2))
    weight[:, 1] = -masses
    held = [(n, b) for n, b in enumerate(s.holds) if b >= 0]
    rf = np.array([scene.result.robot_force(n) for n, _ in held], dtype=np.float64).reshape(-1, 2)
    rt = np.array([scene.result.robot_torque(n) for n, _ in held], dtype=np.float64)
    return ForceArrows(
        contact_tail=tail,
        contact_normal=N.sum(axis=1)[:, None] * n_hat,
        contact_friction=F.sum(axis=1)[:, None] * t_hat,
        contact_block=cf.block[::2].copy(),
        weight_tail=centroids,
        weight=weight,
        robot_tail=centroids[[b for _, b in held]].reshape(-1, 2),
        robot_force=rf,
        robot_torque=rt,
        robot=np.array([n for n, _ in held], dtype=np.int64),
    )


@dataclass(frozen=True)
class FailureMarker:
    """How one failure point is drawn: red arrows ``(tail, unit direction)`` and/or a red ring.

    ``tension``: one arrow along ``−n̂`` (the pull the mortar would supply on the owner);
    ``friction``: a double arrow along the interface's tangent (the soft LP does not report the
    sign of the missing friction); ``robot_torque``: a vertical pair at ``±½`` of the centroid (as the
    thesis code draws a torque); ``unsupported``: an upward arrow at the centroid; ``robot_force``:
    a ring around the held block's centroid (the missing force's direction is not reported).
    """

    kind: str
    block: int
    point: FloatArray
    arrows: tuple[tuple[FloatArray, FloatArray], ...]
    ring: bool = False


def _interface_frame(scene: Scene, fp: FailurePoint) -> tuple[FloatArray, FloatArray] | None:
    m = scene.result.model
    cand = np.flatnonzero((m.iface_block == fp.block) & (m.iface_support == fp.support))
    if len(cand) == 0:
        return None
    pts = m.iface_points[cand]  # [c, 2, 2]
    d = np.hypot(*(pts - np.asarray(fp.point)[None, None, :]).transpose(2, 0, 1)).min(axis=1)
    i = int(cand[int(np.argmin(d))])
    return np.asarray(m.iface_normal[i], dtype=np.float64), np.asarray(m.iface_tangent[i], dtype=np.float64)


def failure_markers(scene: Scene) -> list[FailureMarker]:
    """One marker per distinct failure point of the scene (see :class:`FailureMarker`)."""
    out: list[FailureMarker] = []
    seen: set[tuple[str, int, float, float]] = set()
    up = np.array([0.0, 1.0])
    for fp in scene.failure_points:
        key = (fp.kind, fp.block, round(fp.point[0], 6), round(fp.point[1], 6))
        if key in seen:
            continue
        seen.add(key)
        p = np.asarray(fp.point, dtype=np.float64)
        if fp.kind in ("tension", "friction"):
            frame = _interface_frame(scene, fp)
            if frame is None:
                continue
            n_hat, t_hat = frame
            arrows = ((p, -n_hat),) if fp.kind == "tension" else ((p, t_hat), (p, -t_hat))
            out.append(FailureMarker(fp.kind, fp.block, p, arrows))
        elif fp.kind == "robot_torque":
            off = np.array([0.5, 0.0])
            out.append(FailureMarker(fp.kind, fp.block, p, ((p - off, up), (p + off, -up))))
        elif fp.kind == "unsupported":
            out.append(FailureMarker(fp.kind, fp.block, p, ((p, up),)))
        else:
            out.append(FailureMarker(fp.kind, fp.block, p, (), ring=True))
    return out


# ---------------------------------------------------------------------------------------- geometry


def grid_box(structure: Structure) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` of the whole grid, as the thesis draws it: ``x ∈ [−½, W + H/2]``,
    ``y ∈ [−√3/2, H √3/2]``."""
    w, h = structure.width, structure.height
    return -0.5, w + h / 2.0, -lattice.SQRT3_2, h * lattice.SQRT3_2


def elements_box(elements: Iterable[Element]) -> tuple[float, float, float, float] | None:
    """Bounding box ``(x0, x1, y0, y1)`` of the cells of ``elements`` (``None`` when there are none)."""
    cells = [e.cells for e in elements]
    if not cells:
        return None
    v = lattice.cell_vertices(np.concatenate(cells)).reshape(-1, 2)
    return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max())


GROUND_CONTEXT = 3.0
"""Side lengths of ground a cropped view keeps beyond the ground's part nearest the structure."""


def _unique_rows(cells: list[IntArray]) -> IntArray:
    if not cells:
        return np.zeros((0, 3), dtype=np.int64)
    return np.unique(np.concatenate(cells).reshape(-1, 3), axis=0)


def content_box(
    scenes: Iterable[Scene], margin: float = 1.0, ground_context: float = GROUND_CONTEXT
) -> tuple[float, float, float, float]:
    """Bounding box of the blocks and intended placements of ``scenes`` and of the grounds near them,
    plus ``margin``.

    Of each ground only the cells within ``ground_context`` side lengths (between cell centroids) of
    its part nearest to anything else — a block, a placement, another ground — count: a long ground is
    cut off a few side lengths from the structure (it runs on to the picture's edge) instead of
    filling the picture, and the other ground across a gap is always shown.  A ground alone counts
    whole; ``ground_context=inf`` counts every ground whole.
    """
    scenes = list(scenes)
    others = _unique_rows(
        [e.cells for sc in scenes for e in [*sc.structure.blocks, *(i.element for i in sc.intents)]]
    )
    n_grounds = max((sc.structure.n_grounds for sc in scenes), default=0)
    grounds = [
        _unique_rows([sc.structure.grounds[g].cells for sc in scenes if g < sc.structure.n_grounds])
        for g in range(n_grounds)
    ]
    kept = [others] if len(others) else []
    for g, cells in enumerate(grounds):
        near = [others, *(c for h, c in enumerate(grounds) if h != g)]
        rest = np.concatenate(near) if near else np.zeros((0, 3), dtype=np.int64)
        if len(rest) == 0 or not np.isfinite(ground_context):
            kept.append(cells)
            continue
        a, b = lattice.cell_centroids(cells), lattice.cell_centroids(rest)
        d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1]).min(axis=1)
        kept.append(cells[d <= d.min() + ground_context])
    kept = [k for k in kept if len(k)]
    if not kept:
        return -margin, margin, -margin, margin
    v = lattice.cell_vertices(np.concatenate(kept)).reshape(-1, 2)
    return (
        float(v[:, 0].min()) - margin,
        float(v[:, 0].max()) + margin,
        float(v[:, 1].min()) - margin,
        float(v[:, 1].max()) + margin,
    )
