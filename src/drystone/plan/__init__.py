"""Planning: search with the exact simulator (beam search, MCTS, a portfolio of both).

Searches are chosen by name from a registry (:mod:`drystone.plan.registry`): a new one is a factory
and one :func:`register_search` call.  Policy hooks (a prior and a leaf value) plug into MCTS; loading a
trained checkpoint into them is :func:`drystone.train.guide.load_guide`'s job (search takes hooks, not
checkpoints).

>>> from drystone.envs import make_config
>>> from drystone.plan import plan
>>> cfg = make_config("exp5.1")
>>> task = cfg.layout.make(4)
>>> result = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=30)
>>> result.plan is not None and result.plan.structure.connected
True
"""

from drystone.plan.mcts import MCTS
from drystone.plan.planner import (
    PORTFOLIO,
    GapPlan,
    PlanResult,
    check_gaps,
    plan,
    plan_actions,
    plan_episode,
    plan_gap,
)
from drystone.plan.registry import SEARCHES, Searcher, SearchProblem, get_search, register_search
from drystone.plan.search import BeamSearch, Child, Expander, Heuristic, Move, Plan, SearchStats

__all__ = [
    "MCTS", "PORTFOLIO", "SEARCHES", "BeamSearch", "Child", "Expander", "GapPlan", "Heuristic", "Move", "Plan",
    "PlanResult", "SearchProblem", "SearchStats", "Searcher", "check_gaps", "get_search",
    "plan", "plan_actions", "plan_episode", "plan_gap", "register_search",
]
