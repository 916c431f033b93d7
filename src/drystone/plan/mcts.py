"""Monte Carlo tree search over constructions, sharing the beam search's expander and its
transposition table (statistics are kept per transposition key, so the same structure reached by two
orders of placements is one node).

* **Selection**: UCT, ``Q + c √(ln N_parent / (1 + N_child))``, with ``Q`` in ``[0, 1]``.
* **Expansion**: the ``children_per_node`` best viable children of the expander (LP-checked).
* **Evaluation**: a greedy rollout — at each step one of the ``rollout_top`` best viable children at
  random — until the bridge stands (value 1, and the plan is returned), a dead end, or the depth limit;
  otherwise the value is the progress ``0.5 · (1 − d*/d*₀)``.
* **Priors and leaf values** can come from a policy (``prior``, ``value`` callables): the hooks a
  trained actor-critic plugs into (AlphaZero-style, :class:`drystone.plan.guide.PolicyGuide`); the
  prior weights ``w_i`` (mean 1 over a node's children) scale the exploration term, and with
  ``rollout_policy`` the rollouts draw children in proportion to them instead of uniformly among the
  ``rollout_top`` best.  By default the heuristic orders children and the rollout evaluates leaves.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from drystone.plan.search import Child, Expander, Heuristic, Mode, Move, Plan, SearchStats
from drystone.sim.physics import StaticsSolver
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure

Key = tuple[object, ...]


@dataclass
class _Stats:
    visits: int = 0
    value: float = 0.0
    children: list[Child] | None = None


@dataclass
class MCTS:
    """UCT search (see the module docstring).

    Args:
        shapes, mode, heuristic, start_ground: as :class:`~drystone.plan.search.BeamSearch`.
        children_per_node: children expanded per node.
        rollout_top: a rollout picks among this many best children.
        exploration: UCT constant ``c``.
        max_blocks: depth limit.
        seed: random seed (deterministic for a given seed).
        prior: optional ``(structure, children) -> weights`` to bias selection (policy prior; one
            non-negative weight per child, mean about 1).
        value: optional ``(structure, robot) -> value in [0, 1]`` replacing the rollout (value
            network; ``robot`` acts next).
        rollout_policy: rollouts draw children in proportion to ``prior`` (needs ``prior``).
        rank: optional policy ordering of each node's candidates (:class:`~drystone.plan.search.Expander`):
            the children expanded are the policy's best, not the heuristic's.
    """

    shapes: Sequence[Shape]
    mode: Mode = "last"
    heuristic: Heuristic = field(default_factory=Heuristic)
    start_ground: int = -1
    children_per_node: int = 6
    rollout_top: int = 3
    exploration: float = 0.7
    max_blocks: int = 30
    seed: int = 0
    prior: Callable[[Structure, list[Child]], Sequence[float]] | None = None
    value: Callable[[Structure, int], float] | None = None
    rollout_policy: bool = False
    rank: Callable[[Structure, int, list[Move]], Sequence[float]] | None = None

    def search(
        self, start: Structure, time_budget: float = 60.0, node_budget: int = 100_000,
        solver: StaticsSolver | None = None, robot: int = 0,
    ) -> Plan | SearchStats:
        """Search from ``start`` — any state of an episode, blocks and holds included — with robot
        ``robot`` to act; a :class:`Plan` (at most ``max_blocks`` more blocks) or the stats of a failure."""
        robot0 = robot
        solver = solver or StaticsSolver()
        lp0 = solver.solves
        t0 = time.perf_counter()
        rng = np.random.default_rng(self.seed)
        ex = Expander(self.shapes, self.mode, self.heuristic, self.start_ground % max(1, start.n_grounds), self.seed, solver,
                      rank=self.rank)
        d0 = float(start.dstar.max()) if start.n_grounds > 1 else 1.0
        ex.best_dstar = d0
        table: dict[Key, _Stats] = {}
        iterations = 0

        def stats(solved: bool) -> SearchStats:
            elapsed = time.perf_counter() - t0
            return SearchStats(solved, iterations, ex.generated, solver.solves - lp0, elapsed,
                               elapsed if solved else None, 0.0 if solved else ex.best_dstar, ex.max_force, ex.merged)

        def expand(s: Structure, robot: int, key: Key) -> list[Child]:
            st = table.setdefault(key, _Stats())
            if st.children is None:
                st.children = ex.children(s, robot, self.children_per_node)
            return st.children

        while time.perf_counter() - t0 < time_budget and iterations < node_budget:
            iterations += 1
            s, robot, moves = start, robot0, ()
            path: list[Key] = [ex.key(s, robot)]
            outcome: float | None = None
            # selection / expansion
            while len(moves) < self.max_blocks:
                kids = expand(s, robot, path[-1])
                if not kids:
                    outcome = 0.0
                    break
                if kids[0].finished is not None:
                    return Plan((*moves, kids[0].move), kids[0].finished, stats(True))
                parent = table[path[-1]]
                weights = list(self.prior(s, kids)) if self.prior else [1.0] * len(kids)
                best, best_u = 0, -math.inf
                for i, c in enumerate(kids):
                    ck = ex.key(c.structure, c.robot)
                    cs = table.get(ck)
                    n = cs.visits if cs else 0
                    q = cs.value / n if cs and n else 0.5
                    u = q + self.exploration * weights[i] * math.sqrt(math.log(parent.visits + 2) / (1 + n))
                    if u > best_u:
                        best, best_u = i, u
                c = kids[best]
                s, robot, moves = c.structure, c.robot, (*moves, c.move)
                key = ex.key(s, robot)
                path.append(key)
                if key not in table:
                    table[key] = _Stats()
                    break
            # evaluation
            if outcome is None:
                if self.value is not None:
                    outcome = float(self.value(s, robot))
                else:
                    outcome, plan = self._rollout(ex, s, robot, moves, rng, d0)
                    if plan is not None:
                        return Plan(plan[0], plan[1], stats(True))
            for key in path:
                st = table.setdefault(key, _Stats())
                st.visits += 1
                st.value += outcome
        return stats(False)

    def _rollout(
        self, ex: Expander, s: Structure, robot: int, moves: tuple[Move, ...], rng: np.random.Generator, d0: float
    ) -> tuple[float, tuple[tuple[Move, ...], Structure] | None]:
        best = float(s.dstar.max()) if s.n_grounds > 1 else 0.0
        while len(moves) < self.max_blocks:
            kids = ex.children(s, robot, self.rollout_top)
            if not kids:
                break
            if kids[0].finished is not None:
                return 1.0, ((*moves, kids[0].move), kids[0].finished)
            if self.rollout_policy and self.prior is not None:
                w = np.maximum(np.asarray(self.prior(s, kids), dtype=np.float64), 0.0)
                c = kids[int(rng.choice(len(kids), p=w / w.sum()))] if w.sum() > 0 else kids[int(rng.integers(len(kids)))]
            else:
                c = kids[int(rng.integers(len(kids)))]
            s, robot, moves = c.structure, c.robot, (*moves, c.move)
            best = min(best, float(s.dstar.max()) if s.n_grounds > 1 else 0.0)
        return 0.5 * max(0.0, 1.0 - best / max(d0, 1e-9)), None
