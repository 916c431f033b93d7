"""Perturbations of how an episode is carried out: the robustness evaluation of thesis §5.3 (Fig. 43–44).

The thesis argued that SAC's policies resist noise better than A2C's by forcing sub-optimal first
actions and building with weaker robots, and showed a few pictures.  A :class:`Perturbation` makes
each of those a number that an evaluation can sweep:

* **forced start** ``forced = K``: the first ``K`` actions are not the agent's but uniformly random
  feasible ones (legal, no collision, inside the grid: :func:`feasible_mask`) (or, with ``prefix``, the given flat actions), then the agent takes over from the state
  they left (thesis Fig. 43);
* **action noise** ``noise = ε``: after the forced start, each action is replaced by a uniformly
  random legal one with probability ``ε`` (the agent never learns which);
* **weaker robots** ``robot_force = F`` (the bound on ``|Fx|`` and ``|Fy|``) and ``robot_torque = M``
  (the thesis's prototype could apply a torque, appendix A.1), and **less friction** ``friction = μ``:
  the structure's :class:`~drystone.sim.physics.Physics` (thesis Fig. 44).  The agent's observation
  does not show the physics, so it acts as trained while the verdicts change.

A block-size tolerance is not modelled: the lattice has no notion of a block slightly larger than its
cells, and the LP's contact geometry is exact; the ``kernel`` (contact points moved inwards) is the
closest knob and is left to the physics.

Every random choice comes from a generator seeded with ``seed`` and the episode's index, so a
perturbed episode is reproduced by its perturbation and index alone; :meth:`Perturbation.to_meta` is
what an episode file records.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from drystone.game.actions import ActionSet
from drystone.game.state import BuildState, to_action
from drystone.sim.episode import EpisodeSpec
from drystone.sim.physics import Physics
from drystone.sim.recording import episode_from_setup
from drystone.tasks.layouts import Layout, with_physics


@dataclass(frozen=True)
class Perturbation:
    """How an episode's execution is perturbed (module docstring); the default perturbs nothing.

    Attributes:
        forced: the first ``forced`` actions (steps; rounds when decentralized) are random legal ones,
            or ``prefix``'s.
        prefix: flat environment actions taken first, in order (a given forced start); ``forced``
            counts them when it is 0.
        noise: probability ``ε`` that an action after the forced start is replaced by a random legal
            one.
        robot_force: the robots' force bound (``Fx_max = Fy_max``), or ``None`` to keep the setup's.
        robot_torque: the robots' torque bound, or ``None`` to keep the setup's (0).
        friction: the blocks' friction coefficient μ, or ``None`` to keep the setup's.
        seed: seed of the random choices (with the episode index, :meth:`generator`).
    """

    forced: int = 0
    prefix: tuple[int, ...] = ()
    noise: float = 0.0
    robot_force: float | None = None
    robot_torque: float | None = None
    friction: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.forced, bool) or not isinstance(self.forced, int) or self.forced < 0:
            raise ValueError(f"forced must be an integer >= 0 (actions), got {self.forced!r}")
        if any(isinstance(a, bool) or not isinstance(a, (int, np.integer)) or a < 0 for a in self.prefix):
            raise ValueError(f"prefix must be flat action indices >= 0, got {self.prefix!r}")
        if not (0.0 <= self.noise <= 1.0):
            raise ValueError(f"noise must be a probability in [0, 1], got {self.noise}")
        for name, low in (("robot_force", 0.0), ("robot_torque", 0.0), ("friction", 0.0)):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and (v > low if name == "robot_force" else v >= low)):
                raise ValueError(f"{name} must be a finite number {'>' if name == 'robot_force' else '>='} 0, got {v}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")

    @property
    def n_forced(self) -> int:
        """The number of forced actions: ``forced``, or the prefix's length when ``forced`` is 0."""
        return self.forced or len(self.prefix)

    @property
    def acts(self) -> bool:
        """Whether any action is replaced (a forced start or noise)."""
        return self.n_forced > 0 or self.noise > 0

    @property
    def physical(self) -> bool:
        """Whether the physics is changed."""
        return any(v is not None for v in (self.robot_force, self.robot_torque, self.friction))

    def physics(self, base: Physics) -> Physics:
        """``base`` with this perturbation's robot limits and friction."""
        out = base
        if self.robot_force is not None:
            out = replace(out, robot_max_force=(float(self.robot_force), float(self.robot_force)))
        if self.robot_torque is not None:
            out = replace(out, robot_max_torque=float(self.robot_torque))
        if self.friction is not None:
            out = replace(out, friction=float(self.friction))
        return out

    def layout(self, layout: Layout) -> Layout:
        """``layout`` with :meth:`physics` applied (unchanged when the physics is not perturbed).

        Raises:
            ValueError: as :func:`drystone.tasks.layouts.with_physics`.
        """
        return with_physics(layout, self.physics(layout.physics)) if self.physical else layout

    def generator(self, episode: int) -> np.random.Generator:
        """The generator of episode ``episode``'s random choices."""
        return np.random.default_rng(np.random.SeedSequence([self.seed, episode]))

    def override(self, step: int, legal: Callable[[], np.ndarray], rng: np.random.Generator) -> int | None:
        """The flat action that replaces the agent's at ``step`` (0-based), or ``None`` to let the agent
        act; ``legal()`` gives the ``[n]`` mask the random action is drawn from (called only when one
        is drawn; :func:`feasible_mask`).

        A forced step takes ``prefix[step]`` (when given) or a uniformly random legal action; a later
        step draws the noise and, if it strikes, a uniformly random legal action.  The noise is drawn
        at every step after the forced start, so the choices of an episode do not depend on what the
        agent does.
        """
        if step < self.n_forced:
            if step < len(self.prefix):
                return int(self.prefix[step])
            return _random_legal(legal(), rng)
        if self.noise > 0 and rng.random() < self.noise:
            return _random_legal(legal(), rng)
        return None

    def to_meta(self) -> dict[str, Any]:
        """The fields that differ from no perturbation, for an episode file's ``meta``."""
        default = Perturbation()
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()
                if v != getattr(default, k)}

    @classmethod
    def from_meta(cls, meta: dict[str, Any]) -> Perturbation:
        """The inverse of :meth:`to_meta`."""
        kw = dict(meta)
        if "prefix" in kw:
            kw["prefix"] = tuple(int(a) for a in kw["prefix"])
        return cls(**kw)

    def label(self) -> str:
        """A short description, e.g. ``"forced=2 noise=0.1"`` (``"none"`` for no perturbation)."""
        meta = {k: v for k, v in self.to_meta().items() if k != "seed"}
        return " ".join(f"{k}={v}" for k, v in meta.items()) or "none"


def feasible_mask(action_set: ActionSet, state: BuildState, robot: int) -> np.ndarray:
    """``int8 [n]`` mask of the actions of ``robot`` in ``state`` that place a block without a collision
    and inside the grid (what a random replacement is drawn from: an imprecise robot still puts its
    block somewhere it fits, it does not push it through another one).  In the settings without
    collision removal (exp 5.1, 5.3) the environment's own mask also allows colliding placements,
    which end an episode at once; drawing from those would measure the mask, not the agent."""
    return action_set.mask(state.structure, robot, state.task.start_ground, True)


def recorded_episode(action_set: ActionSet, steps: Sequence[tuple[int, BuildState, int, Any, bool]],
                     perturbation: Perturbation, index: int, outcome: str, agent: str) -> EpisodeSpec:
    """The ``drystone.episode/1`` episode of a centralized (sequential) episode's ``steps``, each
    ``(agent, state before, flat action, mask, replaced)``: its setup (the perturbed physics included),
    its actions and, in ``meta``, the agent, the perturbation, the episode index and which steps
    (1-based) a perturbation replaced.  An illegal action ends the file before it.

    Raises:
        ValueError: no steps, or a state of the simultaneous game (``robot == -1``: rounds are not
            sequential episode files).
    """
    if not steps:
        raise ValueError("an episode without actions")
    first = steps[0][1]
    if first.robot < 0:
        raise ValueError("only centralized episodes can be recorded: the episode format is sequential")
    actions = []
    replaced = []
    for k, (_, state, a, mask, was_replaced) in enumerate(steps, start=1):
        act = to_action(state, action_set, int(a), np.asarray(mask))
        if act is None:
            break
        actions.append(act)
        if was_replaced:
            replaced.append(k)
    gap = first.task.gap
    meta = {"title": f"{agent}, gap {gap}, {perturbation.label()}, episode {index}", "source": "drystone",
            "gap": gap, "agent": agent, "perturbation": perturbation.to_meta(), "episode_index": index,
            "replaced_steps": replaced, "outcome": outcome}
    return episode_from_setup(first.task.structure, actions, meta)


def _random_legal(mask: np.ndarray, rng: np.random.Generator) -> int | None:
    legal = np.flatnonzero(mask)
    return int(rng.choice(legal)) if len(legal) else None


NONE = Perturbation()
"""No perturbation."""

__all__ = ["NONE", "Perturbation", "feasible_mask", "recorded_episode"]
