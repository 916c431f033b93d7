"""Search algorithms by name: a small protocol and a registry, so that a new search is one file and one line.

A *searcher* is anything with ``search(start, time_budget, *, solver) -> Plan | SearchStats``
(:class:`Searcher`; :class:`~drystone.plan.search.BeamSearch` and :class:`~drystone.plan.mcts.MCTS`
are two).  A *factory* turns the problem :func:`drystone.plan.plan` was given (a :class:`SearchProblem`:
block types, support mode, start ground, depth limit, seed, policy hooks) into one searcher or a
sequence of them.  :func:`~drystone.plan.plan` runs them in order, each with the time left of the budget
and the one LP solver of the call; the first plan wins, and the stats of every searcher that ran are
kept (:attr:`drystone.plan.PlanResult.attempts`).

Registered (:data:`SEARCHES`, in this order):

* ``"portfolio"`` — the first two beam searches of :data:`PORTFOLIO` side by side, then the others in
  order, then MCTS (with the hooks);
* ``"beam"`` — the first :data:`PORTFOLIO` beam search only;
* ``"mcts"`` — MCTS with the first portfolio heuristic and the policy hooks.

A new built-in search is one module in ``drystone/plan/`` whose factory is registered with
``register_search("NAME", factory)`` at its end, plus one line ``import drystone.plan.MODULE`` at the end
of this module (after the built-in registrations).  From outside the package, call
:func:`register_search` before planning; ``plan(algorithm=NAME)`` and, in the same process,
``drystone plan --algorithm NAME`` then offer it::

    >>> from drystone.plan import BeamSearch, Heuristic, SearchProblem, register_search
    >>> def flat_beam(p: SearchProblem) -> BeamSearch:
    ...     return BeamSearch(p.shapes, p.mode, beam_width=8, max_blocks=p.max_blocks,
    ...                       heuristic=Heuristic(height=0.0), seed=p.seed, start_ground=p.start_ground)
    >>> register_search("flat-beam", flat_beam)
    >>> "flat-beam" in SEARCHES
    True
    >>> del SEARCHES["flat-beam"]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from drystone.plan.mcts import MCTS
from drystone.plan.search import BeamSearch, Child, Heuristic, Interleaved, Mode, Move, Plan, SearchStats
from drystone.sim.physics import StaticsSolver
from drystone.sim.shapes import Shape
from drystone.sim.structure import Structure

Prior = Callable[[Structure, list[Child]], Sequence[float]]
"""Policy prior hook: ``(structure, children) -> one non-negative weight per child`` (mean about 1)."""

Value = Callable[[Structure, int], float]
"""Leaf value hook: ``(structure, robot to act) -> value in [0, 1]`` (1 = a finished bridge)."""

Rank = Callable[[Structure, int, list[Move]], Sequence[float]]
"""Policy ordering hook: ``(structure, robot to act, candidate moves) -> one score per move`` (higher
first); a guided search expands the policy's best candidates (:class:`~drystone.plan.search.Expander`)."""

GUIDED_CHILDREN = 2
"""Children per node of an MCTS whose candidates a policy orders (``rank``): the policy's choice is
nearly always among its first three, so fewer children cost fewer LP solves (the heuristic MCTS keeps 6)."""

PORTFOLIO: tuple[tuple[Heuristic, int, int, int], ...] = (
    (Heuristic(dstar=1.0, force=0.3, sides=0.3, height=-0.6), 24, 6, 64),
    (Heuristic(dstar=1.0, force=0.0, sides=0.2, height=-0.3), 24, 6, 64),
    (Heuristic(dstar=0.5, force=0.3, sides=0.2, height=-0.5), 24, 6, 0),
    (Heuristic(dstar=1.0, force=0.5, sides=0.05, height=0.05), 64, 12, 0),
    (Heuristic(dstar=1.0, force=0.3, sides=0.3, height=-0.6), 96, 12, 0),
    (Heuristic(dstar=0.7, force=0.3, sides=0.3, height=-0.9), 96, 12, 0),
)
"""(heuristic, beam width, children per node, backtracks) of the portfolio's beam searches.

The first two run side by side (:data:`INTERLEAVED_SHARES`), the first plan winning; the rest are
tried in order after them.  The first two backtrack out of dead ends (an arch that joins the grounds
but cannot stand without robots) instead of giving up: together they bridge every gap of exp 5.3
(1–19), exp 5.1 (1–10) and exp 5.2 (1–7); the others are fallbacks for other tasks."""

INTERLEAVED_SHARES: tuple[float, ...] = (3.0, 1.0)
"""LP-solve shares of the portfolio's first beam searches, run side by side (:class:`~drystone.plan.search.Interleaved`):
the first weighting is the better one on most gaps; the second finds much shorter bridges where the
first takes a long way round (exp 5.2 gap 3: 5 blocks instead of 15; exp 5.3 gap 10: 8 instead of 10)."""


@runtime_checkable
class Searcher(Protocol):
    """One search attempt over constructions from a start structure (grounds, no blocks)."""

    def search(
        self, start: Structure, time_budget: float = 60.0, *, solver: StaticsSolver | None = None,
        robot: int = 0,
    ) -> Plan | SearchStats:
        """A :class:`~drystone.plan.Plan` (a verified, successful construction) found within
        ``time_budget`` seconds, or the :class:`~drystone.plan.SearchStats` of a failure; LP solves go
        through ``solver`` (shared by the attempts of one :func:`~drystone.plan.plan` call).  ``start``
        is any state of an episode (blocks and holds included) with robot ``robot`` to act."""
        ...


@dataclass(frozen=True)
class SearchProblem:
    """What a search factory builds its searchers for: the arguments of :func:`drystone.plan.plan`
    other than the start structure, the budget and the algorithm's name.

    Attributes:
        shapes: the block types (``Move.shape`` indexes them).
        mode: ``"last"`` or ``"any"`` support.
        start_ground: ground of the first block in "last" mode (``-1``: the last ground).
        max_blocks: most blocks a plan may use (the depth limit).
        seed: seed of every searcher (a search is deterministic for a seed while it ends within its
            budget).
        prior: policy prior hook (:data:`Prior`), or ``None``.
        value: leaf value hook (:data:`Value`), or ``None``.
        rollout_policy: rollouts draw children in proportion to ``prior``.
        rank: policy ordering hook (:data:`Rank`), or ``None``.
    """

    shapes: Sequence[Shape]
    mode: Mode = "last"
    start_ground: int = -1
    max_blocks: int = 30
    seed: int = 0
    prior: Prior | None = None
    value: Value | None = None
    rollout_policy: bool = False
    rank: Rank | None = None


SearchFactory = Callable[[SearchProblem], Searcher | Iterable[Searcher]]
"""A search by name: the problem → one searcher, or searchers tried in order (made lazily if an iterator)."""

SEARCHES: dict[str, SearchFactory] = {}
"""Registered searches, name → factory (:func:`register_search`); ``plan(algorithm=NAME)`` and
``drystone plan --algorithm NAME`` choose among them."""


def register_search(name: str, factory: SearchFactory, replace: bool = False) -> None:
    """Register ``factory`` as the search ``name`` (for :func:`drystone.plan.plan` and ``drystone plan``).

    Raises:
        ValueError: an empty name, or ``name`` already registered and ``replace`` false.
    """
    if not name or not isinstance(name, str):
        raise ValueError(f"a search needs a non-empty name, got {name!r}")
    if name in SEARCHES and not replace:
        raise ValueError(f"a search {name!r} is already registered; pass replace=True or choose another name")
    SEARCHES[name] = factory


def get_search(name: str) -> SearchFactory:
    """The factory registered as ``name``.

    Raises:
        ValueError: no search of that name (the message lists the registered ones).
    """
    try:
        return SEARCHES[name]
    except KeyError:
        known = ", ".join(SEARCHES)
        raise ValueError(f"unknown search {name!r}; registered: {known} (add one with "
                         "drystone.plan.register_search)") from None


def searchers(name: str, problem: SearchProblem) -> Iterator[Searcher]:
    """The searchers of search ``name`` for ``problem``, in the order to try them.

    Raises:
        ValueError: no search of that name.
    """
    made = get_search(name)(problem)
    if isinstance(made, Searcher):
        yield made
    else:
        yield from made


# ----------------------------------------------------------------------------------- the built-in ones
def beam(problem: SearchProblem) -> BeamSearch:
    """``"beam"``: the first :data:`PORTFOLIO` beam search."""
    return next(_portfolio_beams(problem))


def mcts(problem: SearchProblem) -> MCTS:
    """``"mcts"``: MCTS with the first portfolio heuristic and the problem's policy hooks."""
    return MCTS(problem.shapes, problem.mode, PORTFOLIO[0][0], problem.start_ground,
                children_per_node=GUIDED_CHILDREN if problem.rank is not None else 6, max_blocks=problem.max_blocks,
                seed=problem.seed, prior=problem.prior, value=problem.value, rollout_policy=problem.rollout_policy,
                rank=problem.rank)


def portfolio(problem: SearchProblem) -> Iterator[Searcher]:
    """``"portfolio"``: the first :data:`PORTFOLIO` beam searches side by side
    (:data:`INTERLEAVED_SHARES`), then the others in order, then :func:`mcts`."""
    beams = list(_portfolio_beams(problem))
    k = len(INTERLEAVED_SHARES)
    yield Interleaved(beams[:k], INTERLEAVED_SHARES)
    yield from beams[k:]
    yield mcts(problem)


def _portfolio_beams(problem: SearchProblem) -> Iterator[BeamSearch]:
    for heuristic, width, children, backtracks in PORTFOLIO:
        yield BeamSearch(problem.shapes, problem.mode, width, children, problem.max_blocks, heuristic, problem.seed,
                         problem.start_ground, backtracks)


register_search("portfolio", portfolio)
register_search("beam", beam)
register_search("mcts", mcts)


__all__ = ["GUIDED_CHILDREN", "INTERLEAVED_SHARES", "PORTFOLIO", "SEARCHES", "Prior", "Rank", "SearchFactory", "SearchProblem", "Searcher", "Value", "get_search",
           "register_search", "searchers"]
