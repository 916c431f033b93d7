"""Environments: the centralized Gymnasium env and the decentralized PettingZoo env (thesis §3).

Importing this package registers the Gymnasium ids ``drystone/Quick-v0``, ``drystone/Exp51-v0``,
``drystone/Exp52-v0`` and ``drystone/Exp53-v0``::

    import gymnasium as gym
    import drystone.envs  # registers the ids
    env = gym.make("drystone/Exp53-v0")

The PettingZoo environment: ``drystone.envs.parallel_env("exp5.2")`` (and ``aec_env``).
"""

from __future__ import annotations

from typing import Any

from drystone.envs.central import AssemblyEnv
from drystone.envs.core import EnvConfig
from drystone.envs.parallel import AssemblyParallelEnv
from drystone.envs.registration import IDS, SETUPS, make_config, register_envs
from drystone.game import ActionSet, BuildState, Decoded

register_envs()


def parallel_env(setup: str = "exp5.2", aggregation: str = "mean", render_mode: str | None = None, **overrides: Any) -> AssemblyParallelEnv:
    """The decentralized PettingZoo environment of a named setup."""
    return AssemblyParallelEnv(make_config(setup, **overrides), aggregation=aggregation, render_mode=render_mode)  # type: ignore[arg-type]


def aec_env(setup: str = "exp5.2", **kwargs: Any) -> Any:
    """The decentralized environment in PettingZoo's AEC form."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(setup, **kwargs))


__all__ = [
    "IDS", "SETUPS", "ActionSet", "AssemblyEnv", "AssemblyParallelEnv", "BuildState", "Decoded", "EnvConfig",
    "aec_env", "make_config", "parallel_env", "register_envs",
]
