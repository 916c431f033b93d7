"""The planner front end: a named search (a portfolio of searches by default) within one time budget,
one gap of a named setup planned end to end, and what a plan becomes (environment actions, a
``drystone.episode/1`` file).

The portfolio tries, in order, beam searches with a few heuristic weightings and growing beams, then
MCTS, each with the time that is left; the first plan wins.  Its first beam search backtracks out of
dead ends (:class:`~drystone.plan.search.BeamSearch`), so it rarely needs the others.  Everything is deterministic for a seed.
Searches are looked up by name in :data:`drystone.plan.registry.SEARCHES`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from drystone.game.rules import apply
from drystone.plan.registry import PORTFOLIO, Prior, Rank, SearchProblem, Value, get_search, searchers
from drystone.plan.search import Mode, Move, Plan, SearchStats
from drystone.sim.episode import Action, EpisodeSpec
from drystone.sim.physics import LPBudgetExhausted, SolveLimit, StaticsSolver
from drystone.sim.recording import EpisodeRecorder
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure
from drystone.tasks.layouts import gap_range, make_gap

Algorithm = str
"""The name of a registered search (:data:`drystone.plan.registry.SEARCHES`): ``"portfolio"``,
``"beam"``, ``"mcts"``, or one added with :func:`~drystone.plan.registry.register_search`."""


@dataclass(frozen=True)
class PlanResult:
    """The outcome of :func:`plan`: the plan (or None), the stats of every search tried, the total time."""

    plan: Plan | None
    attempts: tuple[SearchStats, ...]
    seconds: float

    @property
    def nodes(self) -> int:
        """Nodes expanded over all attempts."""
        return sum(a.nodes for a in self.attempts)

    @property
    def lp_solves(self) -> int:
        """LP solves over all attempts."""
        return sum(a.lp_solves for a in self.attempts)

    @property
    def seconds_to_solution(self) -> float | None:
        """Wall time to the plan (all earlier attempts included)."""
        if self.plan is None:
            return None
        return sum(a.seconds for a in self.attempts)


def plan(
    start: Structure,
    shapes: Sequence[Shape],
    mode: Mode = "last",
    start_ground: int = -1,
    budget: float = 60.0,
    seed: int = 0,
    algorithm: Algorithm = "portfolio",
    max_blocks: int = 30,
    *,
    prior: Prior | None = None,
    value: Value | None = None,
    rollout_policy: bool = False,
    rank: Rank | None = None,
    robot: int = 0,
    lp_budget: int | None = None,
) -> PlanResult:
    """Find a construction from ``start`` (grounds only) within ``budget`` seconds.

    Args:
        start: the task's structure (grounds, obstacles, no blocks).
        shapes: the block types.
        mode: ``"last"`` or ``"any"`` support.
        start_ground: ground of the first block in "last" mode (default: the last ground).
        budget: seconds for all attempts together.
        seed: seed of every attempt.
        algorithm: a registered search (:data:`~drystone.plan.registry.SEARCHES`): ``"portfolio"``
            (default), ``"beam"`` (the first portfolio entry only), ``"mcts"``, or one added with
            :func:`~drystone.plan.registry.register_search`.  Its searchers run in order, each with
            the time left; the first plan wins.
        max_blocks: most blocks a plan may use.
        robot: the robot to act first (a search may start from any state of an episode: ``start`` may
            hold blocks and holds; the acting robot lets go first, as the rules say).
        prior, value, rollout_policy, rank: the policy hooks (:class:`~drystone.plan.MCTS`; e.g. a
            :class:`~drystone.plan.guide.PolicyGuide`), for the searchers that take them.
        lp_budget: also stop after this many LP solves, all attempts together
            (:class:`~drystone.sim.physics.SolveLimit`; ``None``: no such limit).  A search that ends
            by solves rather than seconds does the same work, and so finds the same plan or none, on
            any machine however fast or loaded: give a ``budget`` that never binds (e.g.
            ``math.inf``) for results that do not depend on the machine's speed.

    Raises:
        ValueError: ``algorithm`` is not a registered search, or ``lp_budget < 0``.
    """
    get_search(algorithm)  # an unknown name fails before any time is spent
    problem = SearchProblem(shapes, mode, start_ground, max_blocks, seed, prior, value, rollout_policy, rank)
    t0 = time.perf_counter()
    limit = None if lp_budget is None else SolveLimit(int(lp_budget))
    solver = StaticsSolver(limit=limit)
    attempts: list[SearchStats] = []
    for searcher in searchers(algorithm, problem):
        left = budget - (time.perf_counter() - t0)
        if left <= 0 or (limit is not None and limit.remaining <= 0):
            break
        before = None if limit is None else limit.remaining
        t1 = time.perf_counter()
        try:
            result = searcher.search(start, time_budget=left, solver=solver, robot=robot)
        except LPBudgetExhausted:  # (the searches of a portfolio share the budget: none is left)
            assert before is not None
            attempts.append(SearchStats(False, 0, 0, before, time.perf_counter() - t1, None, math.inf, 0.0, 0, 0))
            break
        if isinstance(result, Plan):
            attempts.append(result.stats)
            return PlanResult(result, tuple(attempts), time.perf_counter() - t0)
        attempts.append(result)
    return PlanResult(None, tuple(attempts), time.perf_counter() - t0)


def plan_moves(start: Structure, shapes: Sequence[Shape], mode: Mode, start_ground: int, budget: float,
               seed: int, algorithm: Algorithm, max_blocks: int, robot: int,
               lp_budget: int | None = None) -> tuple[tuple[Move, ...] | None, int, float]:
    """:func:`plan` reduced to what crosses a process boundary cheaply: ``(moves or None, LP solves,
    seconds)`` (e.g. for a pool of worker processes labelling states in parallel)."""
    t0 = time.perf_counter()
    result = plan(start, shapes, mode, start_ground, budget, seed, algorithm, max_blocks, robot=robot,
                  lp_budget=lp_budget)
    moves = result.plan.moves if result.plan is not None else None
    return moves, result.lp_solves, time.perf_counter() - t0


# ------------------------------------------------------------------------------- one gap of a setup
def check_gaps(setup: str, gaps: Sequence[int]) -> None:
    """Raise ``ValueError`` (one line) when ``setup`` is unknown, has no gap range, or a gap is outside it."""
    from drystone.envs.registration import make_config

    try:
        layout = make_config(setup).layout
    except KeyError as exc:
        raise ValueError(exc.args[0]) from None
    span = gap_range(layout)
    if span is None:
        raise ValueError(f"setup {setup!r} has no gap range to plan over")
    lo, hi = span
    bad = [g for g in gaps if not lo <= g <= hi]
    if bad or not gaps:
        raise ValueError(f"gaps must be in {lo}..{hi} for setup {setup}, got {list(gaps)}")


@dataclass(frozen=True)
class GapPlan:
    """The planner's result on one gap of a setup (:func:`plan_gap`).

    Attributes:
        setup, gap, mode, seed: what was planned (gap in side lengths).
        found: a plan was found (and replays to a success).
        n_blocks: blocks of the plan (0 when none).
        nodes, lp_solves: search effort over all attempts.
        seconds: wall time of the search (s); the only field that differs between equal runs.
        episode: the plan as a ``drystone.episode/1`` spec, or ``None``.
        message: why there is no plan (closest approach ``d*`` and largest robot force), else ``""``.
        best_dstar: the smallest free-air distance between the grounds any attempt reached (side
            lengths; 0 for a plan, NaN when no attempt ran).
        max_robot_force: the largest robot force any viable state needed.
    """

    setup: str
    gap: int
    mode: str
    seed: int
    found: bool
    n_blocks: int
    nodes: int
    lp_solves: int
    seconds: float
    episode: EpisodeSpec | None
    message: str = ""
    best_dstar: float = math.nan
    max_robot_force: float = 0.0

    def key(self) -> tuple[Any, ...]:
        """Everything but :attr:`seconds` (and the diagnostics already in :attr:`message`): equal for
        equal searches."""
        return (self.setup, self.gap, self.mode, self.seed, self.found, self.n_blocks, self.nodes,
                self.lp_solves, self.episode, self.message)


def check_budgets(budget: float, lp_budget: int | None) -> None:
    """Raise ``ValueError`` unless ``budget`` (seconds) is a positive number — or ``math.inf`` with an
    ``lp_budget`` — and ``lp_budget`` (LP solves), when given, a positive integer."""
    if lp_budget is not None and (isinstance(lp_budget, bool) or not isinstance(lp_budget, int) or lp_budget <= 0):
        raise ValueError(f"the LP budget must be a positive number of LP solves, got {lp_budget}")
    if math.isnan(budget) or budget <= 0 or (math.isinf(budget) and lp_budget is None):
        raise ValueError(f"the budget must be a positive number of seconds, got {budget}")


def time_limit(seconds: float, lp_budget: int | None) -> float:
    """The seconds to give :func:`plan`: ``seconds`` without an LP budget, ``math.inf`` with one (an LP
    budget alone ends the search, so its result does not depend on the machine's speed or load)."""
    return seconds if lp_budget is None else math.inf


def budget_text(budget: float, lp_budget: int | None) -> str:
    """``"60 s"``, ``"3000 LP solves"`` or ``"60 s or 3000 LP solves"``: what a search was given."""
    parts = ([f"{budget:g} s"] if math.isfinite(budget) else []) + (
        [f"{lp_budget} LP solves"] if lp_budget is not None else [])
    return " or ".join(parts)


def plan_gap(setup: str, gap: int, mode: str = "last", budget: float = 60.0, seed: int = 0,
             algorithm: Algorithm = "portfolio", *, prior: Prior | None = None, value: Value | None = None,
             rollout_policy: bool = False, rank: Rank | None = None, lp_budget: int | None = None) -> GapPlan:
    """Plan one gap of a named setup and turn the plan into an episode (``drystone plan --gap``).

    Args:
        setup: a named setup (:data:`drystone.envs.registration.SETUPS`: ``quick``, ``exp5.1``,
            ``exp5.2``, ``exp5.3``); its block types and block limit are used.
        gap: the gap in side lengths (in the setup's range).
        mode: ``"last"`` or ``"any"`` support.
        budget: seconds for the whole search (> 0; ``math.inf`` with ``lp_budget``).
        seed: the search's seed.
        algorithm: a registered search (:func:`plan`).
        prior, value, rollout_policy, rank: policy hooks for the search (:func:`plan`), e.g. of a
            :class:`~drystone.plan.guide.PolicyGuide` made for the same setup and gap.
        lp_budget: also stop after this many LP solves (> 0; :func:`plan`): with ``budget=math.inf``
            the plan is the same on any machine however fast or loaded.

    Returns:
        the :class:`GapPlan`; its episode (titled ``"SETUP, gap N: K blocks"``, source
        ``"drystone plan"``) replays to a success.

    Raises:
        ValueError: unknown setup or search, gap out of range, or a budget that is not a positive number.
    """
    from drystone.envs.registration import make_config

    check_gaps(setup, [gap])
    check_budgets(budget, lp_budget)
    cfg = make_config(setup)
    task = make_gap(cfg.layout, gap)
    result = plan(task.structure, cfg.block_shapes, mode=mode, start_ground=task.start_ground,  # type: ignore[arg-type]
                  budget=budget, seed=seed, algorithm=algorithm, max_blocks=cfg.max_blocks,
                  prior=prior, value=value, rollout_policy=rollout_policy, rank=rank, lp_budget=lp_budget)
    best = min((a.best_dstar for a in result.attempts), default=math.nan)
    force = max((a.max_robot_force for a in result.attempts), default=0.0)
    if result.plan is None:
        msg = (f"no plan within {budget_text(budget, lp_budget)}: closest approach d* = {best:.2f}, "
               f"largest robot force needed {force:.1f}")
        return GapPlan(setup, gap, mode, seed, False, 0, result.nodes, result.lp_solves, result.seconds, None, msg,
                       best, force)
    found = result.plan
    spec = plan_episode(task.structure, found, cfg.block_shapes,
                        title=f"{setup}, gap {gap}: {found.n_blocks} blocks", source="drystone plan",
                        gap=gap, setup=setup, mode=mode, seed=seed)
    return GapPlan(setup, gap, mode, seed, True, found.n_blocks, result.nodes, result.lp_solves, result.seconds,
                   spec, "", best, force)


def plan_episode(start: Structure, found: Plan, shapes: Sequence[Shape], **meta: Any) -> EpisodeSpec:
    """The plan as a ``drystone.episode/1`` episode (robots alternate; each holds what it places)."""
    rec = EpisodeRecorder(start)
    for m in found.moves:
        rec.place(m.robot, shapes[m.shape], m.offset)
    return rec.spec(**meta)


def move_action(action_set: Any, structure: Structure, move: Move) -> int:
    """The flat action of :class:`drystone.envs.ActionSet` ``action_set`` that makes ``move`` in
    ``structure`` (the state before the move, holds included)."""
    from drystone.game.actions import Decoded

    u = action_set.support_type(structure, move.support)
    d = Decoded(move.robot, False, move.support, u, move.shape, move.support_side, move.new_side, move.k)
    return int(action_set.encode(structure, d))


def plan_actions(found: Plan, env: Any) -> list[int]:
    """The plan as flat actions of a :class:`drystone.envs.AssemblyEnv` that was just reset on the
    plan's task (the env's block types must be the plan's shapes)."""
    aset = env.action_set
    s = env.state.structure
    out = []
    for m in found.moves:
        out.append(move_action(aset, s, m))
        # the plan was verified by the rules: the state after each move is the held placement
        t = apply(s, Action.place(m.robot, aset.block_shapes[m.shape], m.offset), lambda _: True)
        assert t.placed is not None
        s = t.placed.structure
    return out


__all__ = ["PORTFOLIO", "Algorithm", "GapPlan", "PlanResult", "budget_text", "check_budgets", "check_gaps",
           "move_action", "plan", "plan_actions", "plan_episode", "plan_gap", "plan_moves", "time_limit"]
