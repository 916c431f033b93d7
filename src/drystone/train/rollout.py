"""Playing one episode: the one episode loop of training, evaluation and the RLlib adapter.

:func:`play_episode` runs an episode of :class:`~drystone.envs.AssemblyEnv` (one action per step, by
the robot whose turn it is) or of :class:`~drystone.envs.AssemblyParallelEnv` (all robots at once, each
from its own observation and mask) with a *policy act* callable ``act(agent, observation, mode,
generator) → action``:

* with an :class:`~drystone.train.environments.Observer`, ``observation`` is the learner's observation
  (a grid or a graph, :func:`Observer.observe`) and ``action`` a learner action that the observer turns
  into the environment's (:func:`learner_act` makes such an ``act`` from learners);
* without one, ``observation`` is the environment's own ``{"observation", "action_mask"}`` dict and
  ``action`` an environment action (e.g. an RLlib module's choice, :mod:`drystone.scale.rllib`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import torch

from drystone.agents.common import ActMode, Learner
from drystone.envs.central import AssemblyEnv
from drystone.envs.parallel import AssemblyParallelEnv
from drystone.game.perturb import Perturbation, feasible_mask
from drystone.train.environments import Observer

Env = AssemblyEnv | AssemblyParallelEnv
"""The two environments a run trains and evaluates on."""

PolicyAct = Callable[[int, Any, ActMode, torch.Generator | None], int]
"""``act(agent, observation, mode, generator) → action``: agent ``0`` in the centralized game, the robot
index in the decentralized one; ``mode`` ``"greedy"`` (argmax) or ``"explore"`` (the behaviour policy);
``generator`` the sampling's generator (module docstring for what ``observation`` and ``action`` are)."""

OnAction = Callable[[int, Any, int, Any, bool], None]
"""``on_action(agent, state, action, mask, replaced)``: the environment action about to be taken in
``state`` (a :class:`~drystone.game.BuildState`), its legal-action mask, and whether a perturbation
replaced the agent's choice."""

Transition = Callable[[int, Any, int, float, Any, bool], None]
"""``on_transition(agent, s, a, r, s′, terminal)``: ``s``, ``s′`` observations, ``a`` the chosen action."""


@dataclass(frozen=True)
class EpisodeResult:
    """One episode.

    Attributes:
        gap: the task's gap (``None`` for layouts without one).
        returns: undiscounted return of each agent.
        length: actions (centralized) or rounds (decentralized).
        success: the structure was finished.
        event: the last step's event (``+``-joined per robot when decentralized).
    """

    gap: int | None
    returns: list[float]
    length: int
    success: bool
    event: str


def learner_act(observer: Observer, learners: Sequence[Learner]) -> PolicyAct:
    """The policy act of ``learners`` (one, or one per robot): ``learners[agent]`` acts on the collated
    observation; the result is a learner action, for :func:`play_episode` with ``observer``."""
    collate = observer.codec.collate

    def act(agent: int, o: Any, mode: ActMode, generator: torch.Generator | None) -> int:
        return int(learners[agent].act(collate([o]), mode, generator)[0])

    return act


def play_episode(env: Env, act: PolicyAct, mode: ActMode, generator: torch.Generator | None, *,
                 observer: Observer | None = None, seed: int | None = None,
                 options: dict[str, Any] | None = None, on_transition: Transition | None = None,
                 on_step: Callable[[], None] | None = None, perturbation: Perturbation | None = None,
                 episode_index: int = 0, on_action: OnAction | None = None) -> EpisodeResult:
    """Play one episode of ``env`` with ``act`` (module docstring).

    Args:
        env: the environment (its ``reset(seed=seed, options=options)`` starts the episode).
        act: the policy act; ``mode`` and ``generator`` are passed to it.
        observer: turns environment output into ``act``'s observations and its actions into the
            environment's; ``None``: ``act`` sees and returns the environment's own.
        on_transition: sees every transition ``(agent, s, a, r, s′, terminal)`` (per robot and round
            when decentralized).
        on_step: runs after every environment step.
        perturbation: replaces some actions (a forced start, noise; :mod:`drystone.game.perturb`)
            with random legal ones drawn from ``perturbation.generator(episode_index)``; a replaced
            action is not the agent's, so ``act`` is not asked and ``on_transition`` not called for it.
            (The physics of a perturbation is the environment's: build it with the perturbed layout.)
        on_action: sees every environment action before it is taken, ``(agent, state, action,
            mask, replaced)`` (e.g. to record the episode).

    Returns:
        the episode's gap, returns, length, success and last event.
    """

    def view(obs: dict[str, Any], state: Any, robot: int | None) -> Any:
        return obs if observer is None else observer.observe(obs, state, robot=robot)

    def to_env(o: Any, q: int) -> int:
        return q if observer is None else observer.env_action(o, q)

    rng = perturbation.generator(episode_index) if perturbation is not None and perturbation.acts else None

    def replaced(step: int, state: Any, robot: int) -> int | None:
        if rng is None or perturbation is None:
            return None
        return perturbation.override(step, lambda: feasible_mask(env.action_set, state, robot), rng)

    if isinstance(env, AssemblyEnv):
        cenv = cast(AssemblyEnv, env)  # AssemblyParallelEnv derives from an untyped base
        obs, info = cenv.reset(seed=seed, options=options)
        assert cenv.state is not None
        o = view(obs, cenv.state, None)
        ret, length = 0.0, 0
        while True:
            forced = replaced(length, cenv.state, cenv.state.robot)
            q = act(0, o, mode, generator) if forced is None else -1
            a = to_env(o, q) if forced is None else forced
            if on_action is not None:
                on_action(0, cenv.state, a, obs["action_mask"], forced is not None)
            obs, r, term, trunc, info = cenv.step(a)
            o2 = view(obs, cenv.state, None)
            if on_transition is not None and forced is None:
                on_transition(0, o, q, float(r), o2, bool(term))
            ret += float(r)
            length += 1
            if on_step is not None:
                on_step()
            if term or trunc:
                return EpisodeResult(info["gap"], [ret], length, bool(info["success"]), str(info["event"]))
            o = o2
    penv: AssemblyParallelEnv = env
    agents = list(penv.possible_agents)
    obs_d, infos = penv.reset(seed=seed, options=options)
    assert penv.state is not None
    os_ = [view(obs_d[a], penv.state, i) for i, a in enumerate(agents)]
    rets = [0.0] * len(agents)
    length = 0
    while True:
        forced = [replaced(length, penv.state, i) for i in range(len(agents))]  # each robot perturbed on its own
        qs = [act(i, os_[i], mode, generator) if forced[i] is None else -1 for i in range(len(agents))]
        actions = {a: to_env(os_[i], qs[i]) if forced[i] is None else int(forced[i])  # type: ignore[arg-type]
                   for i, a in enumerate(agents)}
        if on_action is not None:
            for i, a in enumerate(agents):
                on_action(i, penv.state, actions[a], obs_d[a]["action_mask"], forced[i] is not None)
        obs_d, rewards, terms, truncs, infos = penv.step(actions)
        for i, a in enumerate(agents):
            assert penv.state is not None
            o2 = view(obs_d[a], penv.state, i)
            if on_transition is not None and forced[i] is None:
                on_transition(i, os_[i], qs[i], float(rewards[a]), o2, bool(terms[a]))
            os_[i] = o2
            rets[i] += float(rewards[a])
        length += 1
        if on_step is not None:
            on_step()
        if any(terms.values()) or any(truncs.values()):
            info = infos[agents[0]]
            event = "+".join(str(infos[a]["event"]) for a in agents)
            return EpisodeResult(info["gap"], rets, length, bool(info["success"]), event)


__all__ = ["Env", "EpisodeResult", "OnAction", "PolicyAct", "Transition", "learner_act", "play_episode"]
