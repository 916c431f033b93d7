"""Planner solutions as demonstrations: transitions of the centralized environment, ready for a
replay buffer (to seed an off-policy learner) or for behaviour cloning.

Each plan is replayed step by step in a fresh :class:`~drystone.envs.AssemblyEnv`, so the transitions
are exactly what the environment produces (observation encoding, masks, rewards, termination).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from drystone.envs.central import AssemblyEnv
from drystone.envs.core import EnvConfig
from drystone.plan.planner import plan, plan_actions, time_limit
from drystone.tasks.layouts import gap_range, make_gap


@dataclass(frozen=True)
class Transition:
    """One environment step: ``obs``/``next_obs`` are the encoded grids, masks int8, ``done`` is
    ``terminated`` (truncation never happens in a demonstration)."""

    obs: np.ndarray
    mask: np.ndarray
    action: int
    reward: float
    next_obs: np.ndarray
    next_mask: np.ndarray
    done: bool
    gap: int | None


def demonstrations(
    config: EnvConfig, gaps: Iterable[int], budget: float = 30.0, seed: int = 0, lp_budget: int | None = None
) -> Iterator[Transition]:
    """Plan every gap of ``gaps`` (skipping those without a plan within ``budget`` seconds, or, with
    ``lp_budget``, within that many LP solves and no time limit: then the demonstrations do not depend
    on the machine's speed or load) and yield the transitions of each plan replayed in the environment.

    Raises:
        ValueError: the configuration's layout has no gaps.
        RuntimeError: a planned action is not legal in the environment (a bug; never expected).
    """
    env = AssemblyEnv(config)
    if gap_range(config.layout) is None:
        raise ValueError("demonstrations need a layout with gaps (make(gap))")
    for gap in gaps:
        task = make_gap(config.layout, gap)
        result = plan(task.structure, config.block_shapes, mode=config.mode, start_ground=task.start_ground,
                      budget=time_limit(budget, lp_budget), seed=seed,
                      max_blocks=config.max_blocks, lp_budget=lp_budget)
        if result.plan is None:
            continue
        obs, _ = env.reset(seed=seed, options={"task": task})
        for a in plan_actions(result.plan, env):
            if not obs["action_mask"][a]:
                raise RuntimeError(f"gap {gap}: a planned action is not legal in the environment")
            nxt, reward, terminated, truncated, _ = env.step(a)
            yield Transition(obs["observation"], obs["action_mask"], int(a), float(reward),
                             nxt["observation"], nxt["action_mask"], bool(terminated), gap)
            obs = nxt
            if terminated or truncated:
                break
