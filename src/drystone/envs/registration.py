"""The thesis setups (tables 1–3) as named configurations and registered Gymnasium ids."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from drystone.envs.core import EnvConfig
from drystone.sim.physics import Physics
from drystone.tasks.layouts import CenteredGap, RandomGap

LINKS = ("hexagon", "linkr", "linkl", "linkh")

SETUPS: dict[str, EnvConfig] = {
    # a small task for smoke tests and tutorials: hexagons, gaps 1-2, 10x8 grid
    "quick": EnvConfig(layout=RandomGap(10, 8, (1, 2), Physics()), blocks=("hexagon",), max_blocks=8),
    # exp 5.1 (Table 1): 20x15, hexagons and links, gaps 1-10 on the right, mu 0.5, 30 blocks
    "exp5.1": EnvConfig(layout=RandomGap(20, 15, (1, 10), Physics(friction=0.5)), blocks=LINKS, max_blocks=30),
    # exp 5.2 (Table 2): 15x15, hexagons, centred gaps 1-7, collision check, any support, 15 blocks
    "exp5.2": EnvConfig(
        layout=CenteredGap(15, 15, (1, 7), Physics(friction=0.5)), blocks=("hexagon",), mode="any",
        remove_colliding=True, max_blocks=15,
    ),
    # exp 5.3 (Table 3): 30x20, hexagons and links, gaps 1-19, mu 0.7, 30 blocks
    "exp5.3": EnvConfig(layout=RandomGap(30, 20, (1, 19), Physics(friction=0.7)), blocks=LINKS, max_blocks=30),
}
"""Named configurations; pass one to the environments or use the registered ids."""

IDS: dict[str, str] = {
    "drystone/Quick-v0": "quick",
    "drystone/Exp51-v0": "exp5.1",
    "drystone/Exp52-v0": "exp5.2",
    "drystone/Exp53-v0": "exp5.3",
}
"""Registered Gymnasium ids (centralized environment) and their setups."""


def make_config(setup: str, **overrides: Any) -> EnvConfig:
    """The named setup with some fields overridden.

    Raises:
        KeyError: unknown setup (the message lists the known ones).
    """
    if setup not in SETUPS:
        raise KeyError(f"unknown setup {setup!r}; known: {', '.join(SETUPS)}")
    return SETUPS[setup].with_(**overrides) if overrides else SETUPS[setup]


def _entry(setup: str) -> Any:
    def make(**kwargs: Any) -> Any:
        from drystone.envs.central import AssemblyEnv

        render_mode = kwargs.pop("render_mode", None)
        return AssemblyEnv(make_config(setup, **kwargs), render_mode=render_mode)

    return make


def register_envs() -> None:
    """Register the ids of :data:`IDS` with Gymnasium (idempotent)."""
    for env_id, setup in IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=_entry(setup), disable_env_checker=False)
