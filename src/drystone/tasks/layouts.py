"""Ground layouts: the thesis's gap generators, fixed layouts, random targets, more grounds, obstacles.

A layout is a small object with ``width``, ``height``, ``physics``, ``ground_shapes()`` (the ground
types of its family, which fix the size of the base action set) and ``sample(rng) -> Task``.
Coordinates follow DESIGN.md §2; gaps are measured between ground corners in side lengths (the initial
free-air distance ``d*``, facts §6.1).
"""

from __future__ import annotations

import dataclasses

import functools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, cast, runtime_checkable

import numpy as np

from drystone.sim.fileio import build, loads_structure
from drystone.sim.physics import Physics
from drystone.sim.shapes import Shape, catalogue, make_shape
from drystone.sim.structure import Structure
from drystone.sim.types import Cell

Recipe = tuple[tuple[str, int, int, int], ...]
"""A last-block construction: ``(shape name, k, support side j, new side i)`` per step, each block
placed against the previous one (the first against the task's start ground), robots alternating."""


@dataclass(frozen=True)
class Task:
    """One episode's starting point.

    Attributes:
        structure: grounds (and obstacles), no blocks, no holds.
        start_ground: the ground the first block goes on in "last block" mode (thesis: region 1).
        gap: the gap in side lengths, when the layout has one.
        solution: a known last-block construction that succeeds, when the layout knows one.
    """

    structure: Structure
    start_ground: int
    gap: int | None = None
    solution: Recipe | None = None


class Layout(Protocol):
    """What environments need from a ground layout."""

    @property
    def width(self) -> int:
        """Grid width."""
        ...

    @property
    def height(self) -> int:
        """Grid height."""
        ...

    @property
    def physics(self) -> Physics:
        """Physical parameters of the tasks."""
        ...

    def ground_shapes(self) -> tuple[Shape, ...]:
        """The ground types this layout can produce (the action set's ground-type dimension)."""
        ...

    def sample(self, rng: np.random.Generator) -> Task:
        """A new task."""
        ...


@runtime_checkable
class GapLayout(Layout, Protocol):
    """A layout whose tasks are indexed by a gap: ``gaps`` is the inclusive range, ``make(gap)`` the task."""

    @property
    def gaps(self) -> tuple[int, int]:
        """Inclusive range ``(lo, hi)`` of the gaps, in side lengths."""
        ...

    def make(self, gap: int) -> Task:
        """The task of gap ``gap``."""
        ...


@runtime_checkable
class ObstacleLayout(Layout, Protocol):
    """A layout that adds obstacle cells to its tasks (fixed ``cells`` and/or ``count`` random ones)."""

    @property
    def cells(self) -> tuple[Cell, ...]:
        """Fixed obstacle cells."""
        ...

    @property
    def count(self) -> int:
        """Random obstacle cells per task."""
        ...


def gap_range(layout: Layout) -> tuple[int, int] | None:
    """The inclusive gap range of a :class:`GapLayout`, ``None`` for a layout without gaps."""
    return tuple(layout.gaps) if isinstance(layout, GapLayout) else None  # type: ignore[return-value]


def with_physics(layout: Layout, physics: Physics) -> Layout:
    """``layout`` with its tasks built with ``physics`` (e.g. weaker robots or less friction for a
    robustness evaluation): a layout with a ``physics`` field, or a wrapper (``layout`` field) of one.

    Raises:
        ValueError: a layout whose physics comes from a fixed structure (:class:`FixedLayout`) or that
            has neither field, or ``physics`` with another number of robots.
    """
    if physics.robots != layout.physics.robots:
        raise ValueError(f"the perturbed physics has {physics.robots} robots, the layout {layout.physics.robots}")
    if dataclasses.is_dataclass(layout):
        names = {f.name for f in dataclasses.fields(layout)}
        if "physics" in names:
            return cast(Layout, dataclasses.replace(layout, physics=physics))  # type: ignore[type-var]
        if "layout" in names:
            inner = with_physics(layout.layout, physics)  # type: ignore[attr-defined]
            return cast(Layout, dataclasses.replace(layout, layout=inner))  # type: ignore[type-var]
    raise ValueError(f"{type(layout).__name__} takes its physics from a fixed structure; perturb the "
                     "structure file's physics instead")


def make_gap(layout: Layout, gap: int) -> Task:
    """The task of gap ``gap`` of a :class:`GapLayout`.

    Raises:
        ValueError: the layout has no gaps, or ``gap`` is outside its range.
    """
    if not isinstance(layout, GapLayout):
        raise ValueError(f"the layout {type(layout).__name__} has no gaps to choose from; use a gap layout or give a task")
    return layout.make(int(gap))


def shifted_task(task: Task, dx: int) -> Task:
    """``task`` translated by ``dx`` cells along ``x`` (negative: to the left), for training on
    translated copies of a layout's tasks (``TrainConfig.train_shift``).

    Every ground and obstacle cell moves by ``dx`` (a lattice translation: cell ``(x, y, r)`` becomes
    ``(x + dx, y, r)``); cells that leave the grid are dropped, so a wide ground that runs to the grid's
    edge gets shorter and the gap (the free span between the grounds) is unchanged.  The known
    solution is not carried over.

    Raises:
        ValueError: the task has blocks, a ground would leave the grid entirely, or the start ground
            would lose a cell.
    """
    s0 = task.structure
    if s0.n_blocks:
        raise ValueError("only a task without blocks can be shifted")
    dx = int(dx)
    if dx == 0:
        return task
    move = np.array([dx, 0, 0], dtype=np.int64)
    s = Structure.empty(s0.width, s0.height, s0.physics)
    for i, g in enumerate(s0.grounds):
        cells = g.cells + move
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < s0.width)
        if not inside.any():
            raise ValueError(f"ground {i} leaves the {s0.width}-wide grid when shifted by {dx}; use a smaller shift")
        if i == task.start_ground and not inside.all():
            raise ValueError(f"the start ground (ground {i}) would lose cells when shifted by {dx}; use a smaller shift")
        s = s.add_ground(cells[inside], friction=g.friction)
    if len(s0.obstacles):
        cells = s0.obstacles + move
        cells = cells[(cells[:, 0] >= 0) & (cells[:, 0] < s0.width)]
        if len(cells):
            s = s.add_obstacle(cells)
    return Task(s, task.start_ground, task.gap, None)


def lifted_task(task: Task, rows: int) -> Task:
    """``task`` with its start ground (``rows > 0``) or its other grounds (``rows < 0``) raised by
    ``|rows|`` lattice rows, for training on bridges that must climb or descend (``TrainConfig.train_lift``).

    A raised ground keeps its place in the plane: its cells ``(x, y, r)`` become ``(x − |rows|/2,
    y + |rows|, r)`` (the lattice point ``P(x, y) = (x + y/2, y·√3/2)`` moves straight up by
    ``|rows|·√3/2``), so the horizontal free span between the grounds is unchanged and a raised
    ground stands in the air like a ledge (a ground is fixed; it needs nothing under it).  Cells that
    leave the grid are dropped (a wide ground that runs to the grid's edge gets shorter).  Obstacles
    stay.  The known solution is not carried over.

    Raises:
        ValueError: ``rows`` is odd (the grounds would move by half a cell), the task has blocks, a
            ground would leave the grid entirely or reach its top row, or the start ground would
            lose a cell.
    """
    s0 = task.structure
    rows = int(rows)
    if rows % 2:
        raise ValueError(f"a lift must be an even number of rows (the grounds keep their places), got {rows}")
    if s0.n_blocks:
        raise ValueError("only a task without blocks can be lifted")
    if rows == 0:
        return task
    up = abs(rows)
    move = np.array([-up // 2, up, 0], dtype=np.int64)
    s = Structure.empty(s0.width, s0.height, s0.physics)
    for i, g in enumerate(s0.grounds):
        raised = (i == task.start_ground) == (rows > 0)
        cells = g.cells + move if raised else g.cells
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < s0.width)
        if not inside.any():
            raise ValueError(f"ground {i} leaves the {s0.width}-wide grid when raised by {up} rows; use a smaller lift")
        if int(cells[:, 1].max()) >= s0.height - 1:
            raise ValueError(f"ground {i} reaches the top of the {s0.height}-high grid when raised by {up} rows; "
                             "use a smaller lift")
        if i == task.start_ground and not inside.all():
            raise ValueError(f"the start ground (ground {i}) would lose cells when raised by {up} rows; "
                             "use a smaller lift")
        s = s.add_ground(cells[inside], friction=g.friction)
    if len(s0.obstacles):
        s = s.add_obstacle(s0.obstacles)
    return Task(s, task.start_ground, task.gap, None)


def has_obstacles(layout: Layout) -> bool:
    """True when the layout's tasks may carry obstacle cells (the grid encoders add a channel)."""
    return isinstance(layout, ObstacleLayout) and bool(layout.count or layout.cells)


def _check_gap(gap: int, gaps: tuple[int, int]) -> None:
    lo, hi = gaps
    if not lo <= gap <= hi:
        raise ValueError(f"gap {gap} is outside this layout's range {lo}..{hi}")


def _ground_shape(cells: Sequence[Cell]) -> Shape:
    return make_shape(list(cells), name="ground", require_connected=False)


def wide_cells(x0: int, width: int) -> list[Cell]:
    """The thesis's wide ground of ``width`` down triangles starting at ``x0`` (a saw-tooth)."""
    return [(x0 + i, 0, 1) for i in range(width)]


# Last-block constructions found by exhaustive search on the random_gap layout (μ = 0.5), robots
# alternating; each succeeds for the gaps listed (tests/test_envs.py replays them).
KNOWN_RECIPES: dict[int, Recipe] = {
    1: (("hexagon", 0, 0, 0), ("hexagon", 5, 0, 0), ("hexagon", 1, 0, 0)),
    2: (("hexagon", 0, 0, 0), ("hexagon", 5, 0, 0), ("hexagon", 1, 0, 0)),
    3: (("linkh", 0, 0, 1), ("hexagon", 1, 0, 0), ("linkh", 1, 0, 0)),
    4: (("hexagon", 0, 0, 0), ("linkh", 1, 0, 0), ("hexagon", 1, 0, 0), ("linkh", 1, 0, 0)),
}


@dataclass(frozen=True)
class RandomGap:
    """The thesis's ``random_gap`` (exp 5.1, 5.3): wide ground at ``x = 0`` (region 0), one down
    triangle at ``x = W − 1`` (region 1, where the first block goes), gap drawn uniformly.

    Attributes:
        width, height: grid size.
        gaps: inclusive range ``(lo, hi)`` of gaps (thesis: 1–10 in exp 5.1, 1–19 in exp 5.3).
        physics: physical parameters of the tasks.
    """

    width: int = 20
    height: int = 15
    gaps: tuple[int, int] = (1, 10)
    physics: Physics = field(default_factory=Physics)

    def __post_init__(self) -> None:
        lo, hi = self.gaps
        if not 1 <= lo <= hi or self.width - hi - 1 < 1:
            raise ValueError(f"gaps {self.gaps} do not fit a grid of width {self.width} (need 1 <= lo <= hi <= W - 2)")

    def ground_shapes(self) -> tuple[Shape, ...]:
        """Ground types: the triangle, then one wide ground per gap (facts §6.1)."""
        lo, hi = self.gaps
        return (catalogue("ground_triangle"),) + tuple(
            _ground_shape(wide_cells(0, self.width - g - 1)) for g in range(lo, hi + 1)
        )

    @functools.lru_cache(maxsize=64)  # noqa: B019 - tasks are immutable; the layout is frozen
    def make(self, gap: int) -> Task:
        """The task with this gap.

        Raises:
            ValueError: the gap is outside the layout's range.
        """
        _check_gap(gap, self.gaps)
        s = Structure.empty(self.width, self.height, self.physics)
        s = s.add_ground(wide_cells(0, self.width - gap - 1)).add_ground([(self.width - 1, 0, 1)])
        return Task(s, start_ground=1, gap=gap, solution=KNOWN_RECIPES.get(gap))

    def sample(self, rng: np.random.Generator) -> Task:
        """A task with a uniformly drawn gap."""
        lo, hi = self.gaps
        return self.make(int(rng.integers(lo, hi + 1)))


@dataclass(frozen=True)
class CenteredGap:
    """The centred gap of exp 5.2: two wide grounds, the left of width ``ceil((W − g)/2)`` at
    ``x = 0``, the right of width ``floor((W − g)/2)`` ending at ``W − 1`` (facts §6.1)."""

    width: int = 15
    height: int = 15
    gaps: tuple[int, int] = (1, 7)
    physics: Physics = field(default_factory=Physics)

    def __post_init__(self) -> None:
        lo, hi = self.gaps
        if not 1 <= lo <= hi or (self.width - hi) // 2 < 1:
            raise ValueError(f"gaps {self.gaps} do not fit a grid of width {self.width}")

    def ground_shapes(self) -> tuple[Shape, ...]:
        """Wide grounds of every width a gap in the range can give."""
        lo, hi = self.gaps
        widths = sorted({w for g in range(lo, hi + 1) for w in (math.ceil((self.width - g) / 2), (self.width - g) // 2)})
        return tuple(_ground_shape(wide_cells(0, w)) for w in widths)

    @functools.lru_cache(maxsize=64)  # noqa: B019 - tasks are immutable; the layout is frozen
    def make(self, gap: int) -> Task:
        """The task with this gap.

        Raises:
            ValueError: the gap is outside the layout's range.
        """
        _check_gap(gap, self.gaps)
        left = math.ceil((self.width - gap) / 2)
        right = (self.width - gap) // 2
        s = Structure.empty(self.width, self.height, self.physics)
        s = s.add_ground(wide_cells(0, left)).add_ground(wide_cells(left + gap, right))
        return Task(s, start_ground=1, gap=gap)

    def sample(self, rng: np.random.Generator) -> Task:
        """A task with a uniformly drawn gap."""
        lo, hi = self.gaps
        return self.make(int(rng.integers(lo, hi + 1)))


@dataclass(frozen=True)
class FixedLayout:
    """Always the same grounds (and obstacles), e.g. loaded from a ``drystone.structure/1`` file.

    Attributes:
        structure: grounds and obstacles only (blocks are not allowed).
        start_ground: where the first block goes in last-block mode (default: the last ground).
    """

    structure: Structure
    start_ground: int = -1

    def __post_init__(self) -> None:
        if self.structure.n_blocks:
            raise ValueError("a fixed layout holds grounds only; remove the blocks from the structure")

    @classmethod
    def from_file(cls, path: str | Path, start_ground: int = -1) -> FixedLayout:
        """The grounds of a structure file (its blocks are ignored)."""
        spec = loads_structure(Path(path).read_text(encoding="utf-8-sig"))
        spec = type(spec)(spec.width, spec.height, spec.physics, spec.grounds, spec.ground_friction, ())
        built = build(spec).structure
        assert built is not None
        return cls(built, start_ground)

    @property
    def width(self) -> int:
        return self.structure.width

    @property
    def height(self) -> int:
        return self.structure.height

    @property
    def physics(self) -> Physics:
        return self.structure.physics

    def ground_shapes(self) -> tuple[Shape, ...]:
        """The grounds' own shapes."""
        return tuple(g.shape for g in self.structure.grounds)

    def sample(self, rng: np.random.Generator) -> Task:
        """The fixed task."""
        start = self.start_ground % self.structure.n_grounds
        return Task(self.structure, start_ground=start)


@dataclass(frozen=True)
class RandomTargets:
    """``n`` single-triangle targets at random cells (thesis ``random``: ``2 ≤ x < W − 2``,
    ``y < H − 2``, no target within a 3 × 3 neighbourhood of another); 3 or more targets give the
    multi-ground tasks of thesis Fig. 5f."""

    width: int = 20
    height: int = 15
    n_targets: int = 2
    flat: bool = False
    physics: Physics = field(default_factory=Physics)

    def ground_shapes(self) -> tuple[Shape, ...]:
        """One ground type: the triangle."""
        return (catalogue("ground_triangle"),)

    def sample(self, rng: np.random.Generator) -> Task:
        """Targets drawn one after the other, rejecting ones too close to earlier ones."""
        chosen: list[tuple[int, int]] = []
        for _ in range(1000):
            if len(chosen) == self.n_targets:
                break
            x = int(rng.integers(2, self.width - 2))
            y = 0 if self.flat else int(rng.integers(0, max(1, self.height - 2)))
            if all(abs(x - a) > 1 or abs(y - b) > 1 for a, b in chosen):
                chosen.append((x, y))
        if len(chosen) < self.n_targets:
            raise ValueError(f"could not place {self.n_targets} targets on a {self.width}x{self.height} grid")
        s = Structure.empty(self.width, self.height, self.physics)
        for x, y in chosen:
            s = s.add_ground([(x, y, 1)])
        return Task(s, start_ground=s.n_grounds - 1)


@dataclass(frozen=True)
class MultiGap:
    """Three or more single-triangle grounds on the floor, separated by gaps drawn from ``gaps``."""

    width: int = 30
    height: int = 20
    n_grounds: int = 3
    gaps: tuple[int, int] = (1, 4)
    physics: Physics = field(default_factory=Physics)

    def ground_shapes(self) -> tuple[Shape, ...]:
        """One ground type: the triangle."""
        return (catalogue("ground_triangle"),)

    def sample(self, rng: np.random.Generator) -> Task:
        """Grounds from the right border leftwards; raises if they do not fit."""
        lo, hi = self.gaps
        xs = [self.width - 1]
        for _ in range(self.n_grounds - 1):
            xs.append(xs[-1] - 1 - int(rng.integers(lo, hi + 1)))
        if xs[-1] < 0:
            raise ValueError(f"{self.n_grounds} grounds with gaps up to {hi} do not fit width {self.width}")
        s = Structure.empty(self.width, self.height, self.physics)
        for x in sorted(xs):
            s = s.add_ground([(x, 0, 1)])
        return Task(s, start_ground=s.n_grounds - 1)


@dataclass(frozen=True)
class Obstacles:
    """Another layout with obstacle cells no block may occupy: fixed ``cells`` and/or ``count``
    random down/up cells drawn above the floor (``1 ≤ y < H − 1``) away from the grounds."""

    layout: Layout
    cells: tuple[Cell, ...] = ()
    count: int = 0

    @property
    def width(self) -> int:
        return self.layout.width

    @property
    def height(self) -> int:
        return self.layout.height

    @property
    def physics(self) -> Physics:
        return self.layout.physics

    def ground_shapes(self) -> tuple[Shape, ...]:
        """The wrapped layout's ground types."""
        return self.layout.ground_shapes()

    def sample(self, rng: np.random.Generator) -> Task:
        """The wrapped task with the obstacles added."""
        task = self.layout.sample(rng)
        s = task.structure
        cells = list(self.cells)
        ground_xy = {(int(x), int(y)) for g in s.grounds for x, y, _ in g.cells}
        tries = 0
        while len(cells) < len(self.cells) + self.count and tries < 1000:
            tries += 1
            c = (int(rng.integers(0, self.width)), int(rng.integers(1, max(2, self.height - 1))), int(rng.integers(0, 2)))
            near = any(abs(c[0] - x) <= 2 and abs(c[1] - y) <= 2 for x, y in ground_xy)
            if not near and c not in cells and s.element_of_cell(*c) == -1:
                cells.append(c)
        if cells:
            s = s.add_obstacle(cells)
        return Task(s, task.start_ground, task.gap, None)


def layout_from_json(text: str) -> FixedLayout:
    """A :class:`FixedLayout` from the text of a structure file."""
    data = json.loads(text)
    data["blocks"] = []
    spec = loads_structure(json.dumps(data))
    built = build(spec).structure
    assert built is not None
    return FixedLayout(built)


__all__ = [
    "KNOWN_RECIPES", "CenteredGap", "FixedLayout", "Layout", "MultiGap", "Obstacles", "RandomGap",
    "GapLayout", "ObstacleLayout", "RandomTargets", "Recipe", "Task", "gap_range", "has_obstacles", "layout_from_json",
    "lifted_task", "make_gap", "shifted_task", "wide_cells", "with_physics",
]
