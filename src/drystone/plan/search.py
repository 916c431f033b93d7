"""Search over the exact simulator: beam search with a transposition table and documented heuristics.

The search space is the centralized game (the same macro-action: the acting robot lets go of its block
— the structure must stand — places a block against the last block or, in "any support" mode, against
any element, and holds it; robots alternate).  Every transition is decided by the one rules layer,
:func:`drystone.game.rules.let_go` and :func:`drystone.game.rules.apply`, so every plan it returns is a
legal, successful episode.  A search may start from any state of an episode, blocks and holds included
(the acting robot's release is checked first).

Cheap filters run before any LP: a candidate placement must be inside the grid and collide with
nothing (one vectorised occupancy lookup for all candidates).  Candidates are then ordered by the cheap
part of the heuristic, and the LP (the next robot's release check: will the structure stand with only
the new block held?) is solved for them in that order until ``children_per_node`` viable children are
found.  A child that connects the grounds is tried without robots at once: if it stands, it is a plan.

**Transposition table.** A node is keyed by its blocks (shape and position, as a set), the holds
(which block each robot holds), the robot to act, and in "last block" mode the last block: the same
placements reached in another order are one node, kept once with its shortest path.

**Heuristic** (lower is better), every term weighted by :class:`Heuristic`:

* ``dstar``: the free-air distance ``d*`` between the grounds after the placement (thesis §3.2.2) —
  progress towards the other ground;
* ``force``: the force the holding robot must apply at the next release, relative to its limit (from
  the LP solution; a structure that needs little help is closer to standing alone);
* ``sides``: minus the number of contact sides of the new block (more contact, more ways to carry load);
* ``height``: the height of the new block's centroid above the floor, in side lengths.  Its default
  weight is *negative*: rising first is what lets a cantilever built from one side turn into an arch
  (the thesis's semicircle argument, §3.2.3); greedy progress along the floor builds straight chains,
  which fall after four or five blocks.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from drystone.game.rules import Transition, apply, let_go
from drystone.sim.actions import FeasiblePlacements, feasible_placements
from drystone.sim.episode import Action
from drystone.sim.physics import StaticsSolver
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure

Mode = Literal["last", "any"]


@dataclass(frozen=True)
class Heuristic:
    """Weights of the heuristic terms (see the module docstring); 0 switches a term off."""

    dstar: float = 1.0
    force: float = 0.3
    sides: float = 0.3
    height: float = -0.6

    def cheap(self, dstar: float, sides: int, height: float) -> float:
        """The part known before any LP."""
        return self.dstar * dstar - self.sides * sides + self.height * height


@dataclass(frozen=True)
class Move:
    """One step of a plan: ``robot`` places ``shape`` (index into the block types) at ``offset``
    against element ``support`` (relative placement ``k``, support side ``j``, new side ``i``)."""

    robot: int
    shape: int
    offset: tuple[int, int]
    support: int
    k: int
    support_side: int
    new_side: int


@dataclass
class _Node:
    structure: Structure
    robot: int
    depth: int
    moves: tuple[Move, ...]
    score: float


@dataclass(frozen=True)
class SearchStats:
    """What a search cost.

    Attributes:
        solved: a plan was found.
        nodes: nodes expanded.
        generated: children evaluated with the LP.
        lp_solves: LP solves (all kinds).
        seconds: wall time until the search returned.
        seconds_to_solution: wall time to the first plan (None without one).
        best_dstar: smallest free-air distance between the grounds reached.
        max_robot_force: largest robot force any viable node needed (how hard the robots worked).
        merged: children dropped because their transposition key was already known.
        backtracks: dead ends after which a beam search went back to an earlier level.
    """

    solved: bool
    nodes: int
    generated: int
    lp_solves: int
    seconds: float
    seconds_to_solution: float | None
    best_dstar: float
    max_robot_force: float
    merged: int
    backtracks: int = 0


@dataclass(frozen=True)
class Plan:
    """A successful construction: the moves, the final (released) structure, and the search's stats."""

    moves: tuple[Move, ...]
    structure: Structure
    stats: SearchStats

    @property
    def n_blocks(self) -> int:
        """Blocks used."""
        return len(self.moves)


@dataclass(frozen=True)
class Child:
    """A viable successor: the structure after ``move`` (the new block held), the robot to act next,
    its heuristic score, and — when the move finishes the bridge — the released, standing structure."""

    structure: Structure
    robot: int
    move: Move
    score: float
    finished: Structure | None = None


@dataclass
class Expander:
    """Generates the viable children of a state (shared by every search in this package).

    Args:
        shapes: the block types.
        mode: ``"last"`` or ``"any"`` support.
        heuristic: weights of the heuristic.
        start_ground: the ground the first block goes on in "last" mode.
        seed: tie-breaking jitter.
        solver: the LP solver (counts LP solves).
        rank: optional policy ordering ``(structure, robot, candidate moves) -> one score per move``
            (higher first; e.g. a policy's probabilities): candidates are built and checked in this
            order instead of the heuristic's (ties broken by the heuristic), so a search guided by a
            good policy spends its LP solves on the policy's choices.
        pruned: optional table of pruning verdicts (state key → stands, the acting robot's force), shared
            by searches over the same task (:class:`Interleaved`) so that no state's pruning LP is solved
            twice.
    """

    shapes: Sequence[Shape]
    mode: Mode = "last"
    heuristic: Heuristic = field(default_factory=Heuristic)
    start_ground: int = 1
    seed: int = 0
    solver: StaticsSolver = field(default_factory=StaticsSolver)
    rank: Callable[[Structure, int, list[Move]], Sequence[float]] | None = None
    pruned: dict[tuple[object, ...], tuple[bool, tuple[float, float]]] | None = None
    generated: int = 0
    merged: int = 0
    best_dstar: float = math.inf
    max_force: float = 0.0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._verdicts: dict[tuple[object, ...], bool] = {}

    def _state_key(self, s: Structure) -> tuple[object, ...]:
        blocks = [(b.shape.name, b.offset) for b in s.blocks]
        return (frozenset(blocks), tuple(blocks[h] if h >= 0 else None for h in s.holds))

    def stands(self, s: Structure) -> bool:
        """The stability verdict the rules ask for (the LP, or the verdict this search already paid for
        when it checked the next robot's release of a child)."""
        key = self._state_key(s)
        v = self._verdicts.get(key)
        if v is None:
            v = s.is_stable(self.solver)
            self._remember(key, v)
        return v

    def _remember(self, key: tuple[object, ...], verdict: bool) -> None:
        if len(self._verdicts) > 200_000:
            self._verdicts.clear()
        self._verdicts[key] = verdict

    def key(self, structure: Structure, robot: int) -> tuple[object, ...]:
        """Transposition key of a node (see the module docstring)."""
        blocks = [(b.shape.name, b.offset) for b in structure.blocks]
        holds = tuple(blocks[h] if h >= 0 else None for h in structure.holds)
        last = blocks[-1] if (self.mode == "last" and blocks) else None
        return (frozenset(blocks), holds, robot, last)

    def _child_key(self, released: Structure, robot: int, nxt: int, shape: int, offset: tuple[int, int]) -> tuple[object, ...]:
        """:meth:`key` of ``released`` with block ``shape`` at ``offset`` added and held by ``robot``."""
        blocks = [(b.shape.name, b.offset) for b in released.blocks]
        new = (self.shapes[shape].name, offset)
        holds = tuple(
            new if n == robot else (blocks[h] if h >= 0 else None) for n, h in enumerate(released.holds)
        )
        last = new if self.mode == "last" else None
        return (frozenset([*blocks, new]), holds, nxt, last)

    def transition(self, s: Structure, robot: int, shape: int, offset: tuple[int, int]) -> Transition:
        """What the rules make of robot ``robot`` placing block type ``shape`` at ``offset`` in ``s``
        (the acting robot lets go first): the one decision :meth:`children` builds on."""
        released, ok = let_go(s, [robot], self.stands)
        action = Action.place(robot, self.shapes[shape], offset)
        if not ok:
            return Transition(action, "unstable_release", released, released)
        return self._place(released, action)

    def _place(self, released: Structure, action: Action) -> Transition:
        # the robot has let go already: the rules do not ask for the release again
        return apply(released, action, self.stands)

    def supports(self, s: Structure) -> list[int]:
        """Elements the next block may be placed against."""
        if self.mode == "last":
            return [len(s.elements) - 1] if s.n_blocks else [self.start_ground % s.n_grounds]
        return list(range(len(s.elements)))

    def candidates(self, s: Structure, robot: int) -> Candidates | None:
        """Every placement robot ``robot`` could make in ``s`` after letting go, with the cheap part of
        the heuristic from previews (no child is built, no LP); ``None`` when the release fails or
        nothing fits.  Candidates are ordered by the heuristic, or by ``rank`` when it is set."""
        h = self.heuristic
        released, ok = let_go(s, [robot], self.stands)
        if not ok:
            return None
        fp = feasible_placements(released, self.shapes, self.supports(released))
        if len(fp) == 0:
            return None
        offsets = [(int(fp.offset[q, 0]), int(fp.offset[q, 1])) for q in range(len(fp))]
        previews = [released.preview(self.shapes[int(fp.shape[q])], offsets[q]) for q in range(len(fp))]
        dstars = np.array([float(p.dstar.max()) if len(p.dstar) > 1 else 0.0 for p in previews])
        cheap = np.array(
            [h.cheap(d, int(p.n_sides.sum()), float(p.centroid[1])) for d, p in zip(dstars, previews)]
        )
        cheap += 1e-6 * self._rng.random(len(cheap))
        order = np.argsort(cheap, kind="stable")
        if self.rank is not None:  # the policy's order; the heuristic breaks ties
            moves = [Move(robot, int(fp.shape[q]), offsets[q], int(fp.support[q]), int(fp.k[q]),
                          int(fp.support_side[q]), int(fp.new_side[q])) for q in range(len(fp))]
            scores = np.asarray(self.rank(s, robot, moves), dtype=np.float64)
            order = np.lexsort((cheap, -scores))
        connects = np.array([p.connected for p in previews], dtype=bool)
        return Candidates(released, robot, (robot + 1) % len(s.holds), fp, offsets, dstars, cheap, order, connects)

    def evaluate(self, c: Candidates, q: int, seen: set[tuple[object, ...]] | None = None) -> Child | None:
        """Candidate ``q`` of ``c`` built and checked: the :class:`Child` (``finished`` set when it
        completes the bridge), or ``None`` when it is a known transposition, does not fit, or will not
        stand when the next robot lets go (one LP, whose robot force enters the score).

        ``seen`` (a transposition table) is updated with the candidate's key.
        """
        fp, robot, nxt = c.placements, c.robot, c.next_robot
        if seen is not None:
            # the key needs only the blocks and holds: compute it before building the child
            key = self._child_key(c.released, robot, nxt, int(fp.shape[q]), c.offsets[q])
            if key in seen:
                self.merged += 1
                return None
            seen.add(key)
        t = self._place(c.released, Action.place(robot, self.shapes[int(fp.shape[q])], c.offsets[q]))
        if t.placed is None:
            return None
        child = t.placed.structure
        move = Move(
            robot, int(fp.shape[q]), c.offsets[q],
            int(fp.support[q]), int(fp.k[q]), int(fp.support_side[q]), int(fp.new_side[q]),
        )
        self.generated += 1
        self.best_dstar = min(self.best_dstar, float(c.dstars[q]))
        if t.success:
            return Child(child, nxt, move, float(c.cheap[q]), t.structure)
        # pruning: will it stand when the next robot lets go (only the new block held)?
        after = child.release(nxt) if child.holds[nxt] >= 0 else child
        akey = self._state_key(after)
        known = self.pruned.get(akey) if self.pruned is not None else None
        if known is None:
            res = after.stability(self.solver, forces=True)
            known = (res.stable, res.robot_force(robot) if res.stable else (0.0, 0.0))
            if self.pruned is not None:
                self.pruned[akey] = known
        stable, robot_force = known
        self._remember(akey, stable)
        if not stable:
            return None
        fx, fy = child.physics.robot_max_force
        force_limit = max(min(fx, fy), 1e-9)
        force = max(abs(v) for v in robot_force) / force_limit
        self.max_force = max(self.max_force, force * force_limit)
        return Child(child, nxt, move, float(c.cheap[q]) + self.heuristic.force * force)

    def children(
        self, s: Structure, robot: int, limit: int, seen: set[tuple[object, ...]] | None = None
    ) -> list[Child]:
        """Up to ``limit`` viable children, best heuristic first; a finishing child ends the list.

        ``seen`` (a transposition table) is updated: a child whose key is in it is skipped.
        """
        c = self.candidates(s, robot)
        if c is None:
            return []
        out: list[Child] = []
        for q in c.order.tolist():
            child = self.evaluate(c, q, seen)
            if child is None:
                continue
            if child.finished is not None:
                return [child]
            out.append(child)
            if len(out) >= limit:
                break
        return out


@dataclass(frozen=True)
class Candidates:
    """The placements open to one state (:meth:`Expander.candidates`), before any is built.

    Attributes:
        released: the state after the acting robot let go (it stands).
        robot, next_robot: the acting robot and the one to act after it.
        placements: the fitting placements (``n`` of them).
        offsets: ``n`` offsets as int pairs.
        dstars: ``[n]`` largest ``d*`` between grounds after each placement (side lengths).
        cheap: ``[n]`` the heuristic's cheap part (a lower bound of the full score: the force term is
            never negative).
        order: ``[n]`` the order to try them in.
        connects: ``[n]`` the placement joins every ground (only these can finish the bridge).
    """

    released: Structure
    robot: int
    next_robot: int
    placements: FeasiblePlacements
    offsets: list[tuple[int, int]]
    dstars: np.ndarray
    cheap: np.ndarray
    order: np.ndarray
    connects: np.ndarray


class _Level:
    """The children of one beam level as a lazy stream in heuristic order (best first).

    Every child's score is at least the cheap part of its candidate's (the force term is never
    negative), so candidates of all the level's nodes are built and LP-checked in one cheap-first
    order and a checked child is handed out once no unchecked candidate could beat it: the first
    ``beam_width`` handed out are the ``beam_width`` best children — what a beam search keeps —
    without checking the rest.  Each node gives at most ``children_per_node`` children.  Asking for
    more later (backtracking) goes on where the stream stopped.
    """

    def __init__(self, ex: Expander, expanded: list[tuple[_Node, Candidates]], depth: int, per_node: int,
                 seen: set[tuple[object, ...]]) -> None:
        self.ex, self.expanded, self.depth, self.per_node, self.seen = ex, expanded, depth, per_node, seen
        self.kept = [0] * len(expanded)
        self.pending: list[tuple[float, int, int, _Node]] = []  # heap by (score, node, position)
        queue = [(float(c.cheap[q]), ni, pos) for ni, (_, c) in enumerate(expanded)
                 for pos, q in enumerate(c.order.tolist()) if not c.connects[q]]
        queue.sort()
        self.queue = queue
        self.at = 0

    def finishers(self, over: Callable[[], bool]) -> Plan | None:
        """Check every placement that joins the grounds first (only these can finish the bridge): the
        first that stands without robots is returned as the moves and structure of a plan."""
        for ni, (node, c) in enumerate(self.expanded):
            for pos, q in enumerate(c.order.tolist()):
                if not c.connects[q] or over():
                    continue
                child = self.ex.evaluate(c, q, self.seen)
                if child is None:
                    continue
                if child.finished is not None:
                    return Plan((*node.moves, child.move), child.finished, _NO_STATS)
                self._keep(child, ni, pos, node)
        return None

    def _keep(self, child: Child, ni: int, pos: int, node: _Node) -> None:
        self.kept[ni] += 1
        heapq.heappush(self.pending, (child.score, ni, pos, _Node(
            child.structure, child.robot, self.depth + 1, (*node.moves, child.move), child.score)))

    def take(self, n: int, over: Callable[[], bool]) -> list[_Node]:
        """The next ``n`` children in score order (fewer when the level runs out or time is up)."""
        out: list[_Node] = []
        while len(out) < n:
            if self.pending and (self.at >= len(self.queue) or self.pending[0][0] <= self.queue[self.at][0]):
                out.append(heapq.heappop(self.pending)[3])
                continue
            if self.at >= len(self.queue) or over():
                break
            _, ni, pos = self.queue[self.at]
            self.at += 1
            if self.kept[ni] >= self.per_node:
                continue
            node, c = self.expanded[ni]
            child = self.ex.evaluate(c, int(c.order[pos]), self.seen)
            if child is not None:
                self._keep(child, ni, pos, node)
        return out


_NO_STATS = SearchStats(True, 0, 0, 0, 0.0, None, 0.0, 0.0, 0)


@dataclass
class BeamSearch:
    """Beam search over constructions (see the module docstring).

    Each level's children are checked lazily, best first (:class:`_Level`): a child that cannot be
    among the ``beam_width`` best is never built.  When a level has no viable child left the search
    backtracks (up to ``backtracks`` times): the deepest earlier level hands out its next
    ``beam_width`` children (the ones the beam dropped) and the search goes on from them.

    Args:
        shapes: the block types.
        mode: ``"last"`` or ``"any"`` support.
        beam_width: nodes kept per depth.
        children_per_node: viable children kept per expanded node.
        max_blocks: depth limit.
        heuristic: weights of the heuristic.
        seed: tie-breaking jitter (the search is deterministic for a given seed).
        start_ground: the ground the first block goes on in "last" mode.
        backtracks: how many times a dead end may send the search back to an earlier level (0: a
            plain beam search, which fails at its first dead end).
    """

    shapes: Sequence[Shape]
    mode: Mode = "last"
    beam_width: int = 24
    children_per_node: int = 6
    max_blocks: int = 30
    heuristic: Heuristic = field(default_factory=Heuristic)
    seed: int = 0
    start_ground: int = -1
    backtracks: int = 0

    def search(
        self, start: Structure, time_budget: float = 60.0, node_budget: int = 100_000,
        solver: StaticsSolver | None = None, robot: int = 0,
    ) -> Plan | SearchStats:
        """Search from ``start`` — the empty task or any state of an episode, blocks and holds included —
        with robot ``robot`` to act; a :class:`Plan` (at most ``max_blocks`` more blocks), or the stats
        of a failure."""
        steps = self.steps(start, time_budget, node_budget, solver, robot)
        while True:
            try:
                next(steps)
            except StopIteration as done:
                return done.value  # type: ignore[no-any-return]

    def steps(
        self, start: Structure, time_budget: float = 60.0, node_budget: int = 100_000,
        solver: StaticsSolver | None = None, robot: int = 0,
        pruned: dict[tuple[object, ...], tuple[bool, tuple[float, float]]] | None = None,
    ) -> Generator[None, None, Plan | SearchStats]:
        """:meth:`search` one beam level at a time: the generator yields after every level and returns
        the search's result (how :class:`Interleaved` runs several searches side by side; ``pruned``:
        their shared table of pruning verdicts, :class:`Expander`)."""
        solver = solver or StaticsSolver()
        lp0 = solver.solves
        t0 = time.perf_counter()
        ex = Expander(self.shapes, self.mode, self.heuristic, self.start_ground % max(1, start.n_grounds),
                      self.seed, solver, pruned=pruned)
        ex.best_dstar = float(start.dstar.max()) if start.n_grounds > 1 else 0.0
        seen: set[tuple[object, ...]] = {ex.key(start, robot)}
        nodes = 0

        def stats(solved: bool, at: float | None) -> SearchStats:
            return SearchStats(solved, nodes, ex.generated, solver.solves - lp0, time.perf_counter() - t0, at,
                               0.0 if solved else ex.best_dstar, ex.max_force, ex.merged, backtracks)

        def over() -> bool:
            return time.perf_counter() - t0 > time_budget or nodes >= node_budget

        backtracks = 0
        levels: list[_Level] = []
        beam = [_Node(start, robot, 0, (), 0.0)]
        while True:
            depth = len(levels)
            expanded: list[tuple[_Node, Candidates]] = []
            if depth < self.max_blocks:
                for node in beam:
                    if over():
                        break
                    nodes += 1
                    c = ex.candidates(node.structure, node.robot)
                    if c is not None:
                        expanded.append((node, c))
            level = _Level(ex, expanded, depth, self.children_per_node, seen)
            found = level.finishers(over)
            if found is not None:
                return Plan(found.moves, found.structure, stats(True, time.perf_counter() - t0))
            levels.append(level)
            beam = level.take(self.beam_width, over)
            while not beam and not over() and backtracks < self.backtracks and len(levels) > 1:
                levels.pop()  # a dead end: the next children of the level above
                backtracks += 1
                beam = levels[-1].take(self.beam_width, over)
            if not beam or over():
                return stats(False, None)
            yield


@dataclass
class Interleaved:
    """Beam searches run side by side, one level at a time, the first plan winning: each next level
    goes to the search that has used the fewest LP solves relative to its ``share`` (so with shares
    3 and 1 the first search gets three quarters of the solves while both run).  A weighting that needs
    few solves on a task wins there, without the others' dead ends being paid for in full first.

    Each search keeps its own LP solver (the first uses the one given); they share their pruning
    verdicts (a state one search has checked costs the other nothing); the result's stats add up every
    search's effort.
    """

    searches: Sequence[BeamSearch]
    shares: Sequence[float] = ()

    def search(
        self, start: Structure, time_budget: float = 60.0, *, solver: StaticsSolver | None = None,
        robot: int = 0,
    ) -> Plan | SearchStats:
        """The first plan of any of the searches within ``time_budget`` seconds, or the stats of all."""
        n = len(self.searches)
        shares = list(self.shares) or [1.0] * n
        first = solver or StaticsSolver()  # (the others draw on the same budget of LP solves, if any)
        solvers = [first] + [StaticsSolver(limit=first.limit) for _ in range(n - 1)]
        start_solves = [sv.solves for sv in solvers]
        t0 = time.perf_counter()
        pruned: dict[tuple[object, ...], tuple[bool, tuple[float, float]]] = {}
        live = {i: self.searches[i].steps(start, time_budget, solver=solvers[i], robot=robot, pruned=pruned)
                for i in range(n)}
        ended: dict[int, SearchStats] = {}
        while live:
            i = min(live, key=lambda j: ((solvers[j].solves - start_solves[j]) / shares[j], j))
            try:
                next(live[i])
                continue
            except StopIteration as done:
                result = done.value
            del live[i]
            if isinstance(result, Plan):
                for j, g in live.items():  # the others stop where they are; their effort counts
                    g.close()
                    ended[j] = self._partial(solvers[j].solves - start_solves[j], t0)
                return Plan(result.moves, result.structure, self._total([result.stats, *ended.values()], True, t0))
            ended[i] = result
        return self._total(list(ended.values()), False, t0)

    @staticmethod
    def _partial(lp: int, t0: float) -> SearchStats:
        return SearchStats(False, 0, 0, lp, time.perf_counter() - t0, None, math.inf, 0.0, 0)

    @staticmethod
    def _total(parts: list[SearchStats], solved: bool, t0: float) -> SearchStats:
        seconds = time.perf_counter() - t0
        return SearchStats(
            solved, sum(p.nodes for p in parts), sum(p.generated for p in parts), sum(p.lp_solves for p in parts),
            seconds, seconds if solved else None, 0.0 if solved else min(p.best_dstar for p in parts),
            max(p.max_robot_force for p in parts), sum(p.merged for p in parts), sum(p.backtracks for p in parts),
        )


def plan_gap_stats_line(stats: SearchStats) -> str:
    """A one-line summary of search stats."""
    sol = f"{stats.seconds_to_solution:.2f} s" if stats.seconds_to_solution is not None else "-"
    return (
        f"solved={stats.solved} nodes={stats.nodes} generated={stats.generated} lp={stats.lp_solves} "
        f"merged={stats.merged} backtracks={stats.backtracks} time={stats.seconds:.2f}s first={sol} best_d*={stats.best_dstar:.2f} "
        f"max_force={stats.max_robot_force:.1f}"
    )


__all__ = ["BeamSearch", "Candidates", "Child", "Expander", "Heuristic", "Interleaved", "Move", "Plan", "SearchStats"]
