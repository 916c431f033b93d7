"""Planning: search with the exact simulator (beam search, MCTS, a portfolio of both).

>>> from drystone.envs import make_config
>>> from drystone.plan import plan
>>> cfg = make_config("exp5.1")
>>> task = cfg.layout.make(4)
>>> result = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=30)
>>> result.plan is not None and result.plan.structure.connected
True
"""

from drystone.plan.mcts import MCTS
from drystone.plan.planner import PORTFOLIO, PlanResult, plan, plan_actions, plan_episode
from drystone.plan.search import BeamSearch, Child, Expander, Heuristic, Move, Plan, SearchStats

__all__ = [
    "MCTS", "PORTFOLIO", "BeamSearch", "Child", "Expander", "Heuristic", "Move", "Plan", "PlanResult",
    "SearchStats", "plan", "plan_actions", "plan_episode",
]
