"""Closed-loop planning: execute a plan under perturbations and replan from wherever the robots are.

A plan is a sequence of actions made for the exact simulator; on real robots an action may not come
out as planned.  :func:`closed_loop` plays a task in the centralized environment: it plans from the
current state (:func:`drystone.plan.plan`, which starts from any state, holds included), takes the
plan's next action — unless the :class:`~drystone.game.perturb.Perturbation` replaces it with a random
legal one (a forced start, noise) — and, whenever the action taken was not the plan's, plans again
from the state it finds itself in.  With a perturbed physics (weaker robots, less friction) the
environment's structures carry it, so the planner plans for the robots it has.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from drystone.envs.central import AssemblyEnv
from drystone.game import BuildState
from drystone.game.perturb import Perturbation, feasible_mask
from drystone.plan.planner import plan, plan_actions
from drystone.tasks.layouts import Task

Step = tuple[int, BuildState, int, Any, bool]
"""``(agent, state, action, mask, replaced)`` of one action, as :data:`drystone.train.rollout.OnAction`."""


@dataclass(frozen=True)
class ClosedLoopResult:
    """One closed-loop episode.

    Attributes:
        gap: the task's gap (``None`` for a layout without gaps).
        success: the bridge was completed.
        length: actions taken.
        event: the last step's event (``success``, ``collapse``, …, or ``no_plan`` when the planner
            found no way on from some state within its budget).
        plans: planner calls (the first plan and every replan).
        replaced: actions a perturbation replaced.
        lp_solves: LP solves of all the planner calls.
        seconds: the planner's time.
        steps: every action taken, ``(agent, state, action, mask, replaced)``.
    """

    gap: int | None
    success: bool
    length: int
    event: str
    plans: int
    replaced: int
    lp_solves: int
    seconds: float
    steps: list[Step] = field(default_factory=list, repr=False)


def closed_loop(env: AssemblyEnv, task: Task, perturbation: Perturbation | None = None, episode_index: int = 0,
                budget: float = 10.0, seed: int = 0, algorithm: str = "portfolio",
                lp_budget: int | None = None) -> ClosedLoopResult:
    """Build ``task`` in ``env`` with the planner in the loop (module docstring).

    Args:
        env: the centralized environment (its physics is the perturbed one, if any).
        task: the task to build (``env.reset(options={"task": task})``).
        perturbation: replaced actions (forced start, noise) drawn from
            ``perturbation.generator(episode_index)``, exactly as a learner's evaluation episode of the
            same index draws them (:func:`drystone.train.evaluation.evaluate_policy`).
        budget: planner seconds per call (``math.inf`` with ``lp_budget``).
        seed, algorithm: the planner's (:func:`drystone.plan.plan`).
        lp_budget: also stop each call after this many LP solves (:func:`drystone.plan.plan`).
    """
    cfg = env.config
    rng = perturbation.generator(episode_index) if perturbation is not None and perturbation.acts else None
    obs, info = env.reset(options={"task": task})
    planned: list[int] = []
    need_plan = True
    plans = replaced = lp = 0
    seconds = 0.0
    steps: list[Step] = []
    event = ""
    success = False
    while True:
        st = env.state
        assert st is not None
        if need_plan:
            t0 = time.perf_counter()
            left = cfg.max_blocks - st.steps
            result = plan(st.structure, cfg.block_shapes, cfg.mode, st.task.start_ground, budget, seed, algorithm,
                          max(left, 0), robot=st.robot, lp_budget=lp_budget)
            seconds += time.perf_counter() - t0
            plans += 1
            lp += result.lp_solves
            planned = plan_actions(result.plan, env) if result.plan is not None else []
            need_plan = False
        forced = None
        if rng is not None and perturbation is not None:
            forced = perturbation.override(st.steps, lambda st=st: feasible_mask(env.action_set, st, st.robot), rng)
        if forced is not None:
            action = forced
            replaced += 1
            if planned and planned[0] == forced:
                planned.pop(0)
            else:
                need_plan = True
        elif planned:
            action = planned.pop(0)
        else:
            event = "no_plan"
            break
        steps.append((0, st, action, obs["action_mask"], forced is not None))
        obs, _, term, trunc, info = env.step(action)
        event = str(info["event"])
        if term or trunc:
            success = bool(info["success"])
            break
    return ClosedLoopResult(task.gap, success, len(steps), event, plans, replaced, lp, seconds, steps)


__all__ = ["ClosedLoopResult", "Step", "closed_loop"]
