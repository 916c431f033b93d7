"""The planner front end: a portfolio of searches within one time budget, and what a plan becomes
(environment actions, a ``drystone.episode/1`` file).

The portfolio tries, in order, beam searches with a few heuristic weightings and growing beams, then
MCTS, each with the time that is left; the first plan wins.  Everything is deterministic for a seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from drystone.plan.mcts import MCTS
from drystone.plan.search import BeamSearch, Child, Heuristic, Mode, Move, Plan, SearchStats
from drystone.sim.episode import EpisodeRecorder, EpisodeSpec
from drystone.sim.physics import StaticsSolver
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure

Algorithm = Literal["portfolio", "beam", "mcts"]

PORTFOLIO: tuple[tuple[Heuristic, int, int], ...] = (
    (Heuristic(dstar=1.0, force=0.3, sides=0.3, height=-0.6), 24, 6),
    (Heuristic(dstar=1.0, force=0.0, sides=0.2, height=-0.3), 24, 6),
    (Heuristic(dstar=0.5, force=0.3, sides=0.2, height=-0.5), 24, 6),
    (Heuristic(dstar=1.0, force=0.5, sides=0.05, height=0.05), 64, 12),
    (Heuristic(dstar=1.0, force=0.3, sides=0.3, height=-0.6), 96, 12),
    (Heuristic(dstar=0.7, force=0.3, sides=0.3, height=-0.9), 96, 12),
)
"""(heuristic, beam width, children per node) tried in order by the portfolio."""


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
    prior: Callable[[Structure, list[Child]], Sequence[float]] | None = None,
    value: Callable[[Structure, int], float] | None = None,
    rollout_policy: bool = False,
) -> PlanResult:
    """Find a construction from ``start`` (grounds only) within ``budget`` seconds.

    Args:
        start: the task's structure (grounds, obstacles, no blocks).
        shapes: the block types.
        mode: ``"last"`` or ``"any"`` support.
        start_ground: ground of the first block in "last" mode (default: the last ground).
        budget: seconds for all attempts together.
        seed: seed of every attempt.
        algorithm: ``"portfolio"`` (default), ``"beam"`` (the first portfolio entry only) or ``"mcts"``.
        max_blocks: most blocks a plan may use.
        prior, value, rollout_policy: the MCTS's policy hooks (:class:`~drystone.plan.MCTS`; e.g. a
            :class:`~drystone.plan.guide.PolicyGuide`), used by its attempt.
    """
    t0 = time.perf_counter()
    solver = StaticsSolver()
    attempts: list[SearchStats] = []
    configs = PORTFOLIO[:1] if algorithm == "beam" else PORTFOLIO if algorithm == "portfolio" else ()
    for heuristic, width, children in configs:
        left = budget - (time.perf_counter() - t0)
        if left <= 0:
            break
        search = BeamSearch(shapes, mode, width, children, max_blocks, heuristic, seed, start_ground)
        result = search.search(start, time_budget=left, solver=solver)
        if isinstance(result, Plan):
            attempts.append(result.stats)
            return PlanResult(result, tuple(attempts), time.perf_counter() - t0)
        attempts.append(result)
    if algorithm in ("portfolio", "mcts"):
        left = budget - (time.perf_counter() - t0)
        if left > 0:
            mcts = MCTS(shapes, mode, PORTFOLIO[0][0], start_ground, max_blocks=max_blocks, seed=seed,
                        prior=prior, value=value, rollout_policy=rollout_policy)
            result = mcts.search(start, time_budget=left, solver=solver)
            if isinstance(result, Plan):
                attempts.append(result.stats)
                return PlanResult(result, tuple(attempts), time.perf_counter() - t0)
            attempts.append(result)
    return PlanResult(None, tuple(attempts), time.perf_counter() - t0)


def plan_episode(start: Structure, found: Plan, shapes: Sequence[Shape], **meta: Any) -> EpisodeSpec:
    """The plan as a ``drystone.episode/1`` episode (robots alternate; each holds what it places)."""
    rec = EpisodeRecorder(start)
    for m in found.moves:
        rec.place(m.robot, shapes[m.shape], m.offset)
    return rec.spec(**meta)


def move_action(action_set: Any, structure: Structure, move: Move) -> int:
    """The flat action of :class:`drystone.envs.ActionSet` ``action_set`` that makes ``move`` in
    ``structure`` (the state before the move, holds included)."""
    from drystone.envs.actions import Decoded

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
        released = s.release(m.robot) if s.holds[m.robot] >= 0 else s
        s = released.place(aset.block_shapes[m.shape], m.offset, held_by=m.robot).structure
    return out
