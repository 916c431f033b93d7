"""What both environments share: their configuration and the encoding of a state.

The rules themselves — the macro-action, success, illegal actions, the simultaneous round — are
decided once in :mod:`drystone.game.rules` (STYLE.md §2); the environments add only what belongs to an
RL interface:

* **Illegal actions** (not in the mask) never raise: they end the episode as a failure.
* **Terminal states** carry an all-zero mask.
* **Dead ends**: when the robot to act next has no legal action left (possible with collision
  removal), the episode ends as a failure (event ``no_legal_action``) — the step that led there is
  scored as a failing step.
* **The step limit** truncates the episode (Gymnasium's ``truncated``) by default; with
  ``timeout_is_failure`` it ends it as a failure, as the thesis code did (facts §5). A success on the
  last step is a success (the thesis code let failure win, facts §11.6).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from drystone.encoders.registry import ENCODERS
from drystone.game.actions import Mode
from drystone.sim.physics import Physics
from drystone.sim.shapes import Shape, catalogue
from drystone.tasks.layouts import Layout, RandomGap
from drystone.tasks.rewards import ModularReward, RewardFn

if TYPE_CHECKING:
    from drystone.game.state import BuildState


@dataclass(frozen=True)
class EnvConfig:
    """Configuration shared by both environments.

    Attributes:
        layout: the ground layout (default: the thesis's random gap, exp 5.1 sizes).
        blocks: names of the block types (catalogue names).
        n_robots: number of robots.
        mode: ``"last"`` (place against the last block; the first block on the task's start ground)
            or ``"any"`` (against any ground or block).
        remove_colliding: mask out placements that would collide or leave the grid (thesis
            "collision check": no in exp 5.1/5.3, yes in exp 5.2).
        max_blocks: the step limit (blocks, or rounds in the decentralized game) and, in ``"any"``
            mode, how many blocks may serve as supports.
        timeout_is_failure: end the episode as a failure at the step limit instead of truncating.
        reward: the reward function (default: thesis Table 8).
        encoder: observation encoding, ``"oi"`` (order-independent grid, 14 channels), ``"od"``
            (order-dependent grid, 6 channels) or ``"none"`` (a zero-size placeholder; use
            :mod:`drystone.encoders` on ``env.unwrapped.state``).
        legal_actions_info: also put the sparse form of the mask in ``info["legal_actions"]``
            (``int64 [m]``, the sorted flat indices of the legal actions, read-only).  Off by default:
            Gymnasium's vector environments stack info arrays and cannot stack ones of different
            lengths; a single environment (or a PettingZoo one) can turn it on.
    """

    layout: Layout = field(default_factory=RandomGap)
    blocks: tuple[str, ...] = ("hexagon", "linkr", "linkl", "linkh")
    n_robots: int = 2
    mode: Mode = "last"
    remove_colliding: bool = False
    max_blocks: int = 30
    timeout_is_failure: bool = False
    reward: RewardFn = field(default_factory=ModularReward)
    encoder: str = "oi"
    legal_actions_info: bool = False

    def __post_init__(self) -> None:
        if self.n_robots < 1:
            raise ValueError(f"n_robots must be >= 1, got {self.n_robots}")
        if self.max_blocks < 1:
            raise ValueError(f"max_blocks must be >= 1, got {self.max_blocks}")
        if self.encoder != "none" and self.encoder not in ENCODERS:
            raise ValueError(f"encoder must be 'none' or a registered grid encoder ({', '.join(ENCODERS)}), "
                             f"got {self.encoder!r}")
        for name in self.blocks:
            catalogue(name)  # raises a clear error for unknown names
        if self.layout.physics.robots != self.n_robots:
            raise ValueError(
                f"the layout's physics has {self.layout.physics.robots} robots but n_robots={self.n_robots}; "
                "give the layout Physics(robots=n_robots)"
            )

    @property
    def physics(self) -> Physics:
        """The layout's physical parameters."""
        return self.layout.physics

    @property
    def block_shapes(self) -> tuple[Shape, ...]:
        """The block types as shapes."""
        return tuple(catalogue(n) for n in self.blocks)

    def with_(self, **changes: object) -> EnvConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)  # type: ignore[arg-type]


def encode(encoder: Callable[[BuildState], np.ndarray] | None, state: BuildState) -> np.ndarray:
    """The ``"observation"`` of ``state``: ``encoder(state)``, or an empty ``float32 [0]`` array for an
    environment without one (``encoder="none"``: graph agents build their own input)."""
    return encoder(state) if encoder is not None else np.zeros((0,), np.float32)

