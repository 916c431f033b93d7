"""Playing episodes: the episode loops of training, evaluation and the RLlib adapter.

:func:`play_episode` runs an episode of :class:`~drystone.envs.AssemblyEnv` (one action per step, by
the robot whose turn it is) or of :class:`~drystone.envs.AssemblyParallelEnv` (all robots at once, each
from its own observation and mask) with a *policy act* callable ``act(agent, observation, mode,
generator) → action``:

* with an :class:`~drystone.train.environments.Observer`, ``observation`` is the learner's observation
  (a grid or a graph, :func:`Observer.observe`) and ``action`` a learner action that the observer turns
  into the environment's (:func:`learner_act` makes such an ``act`` from learners);
* without one, ``observation`` is the environment's own ``{"observation", "action_mask"}`` dict and
  ``action`` an environment action (e.g. an RLlib module's choice, :mod:`drystone.scale.rllib`).

:func:`play_episodes` runs one episode in each of several environments in lockstep (a training run's
``num_envs``): at every step the live environments' observations are collated into one batch and the
learner acts on it once (per robot when decentralized), then each live environment steps in turn.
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


BatchAct = Callable[[int, list[Any], ActMode, torch.Generator | None], list[int]]
"""``act(agent, observations, mode, generator) → actions``: :data:`PolicyAct` for a list of learner
observations at once (:func:`learner_act_batch`)."""


def learner_act_batch(observer: Observer, learners: Sequence[Learner]) -> BatchAct:
    """The batched policy act of ``learners``: ``learners[agent]`` acts once on the collated list of
    observations (for :func:`play_episodes`)."""
    collate = observer.codec.collate

    def act(agent: int, os_: list[Any], mode: ActMode, generator: torch.Generator | None) -> list[int]:
        return [int(q) for q in learners[agent].act(collate(os_), mode, generator).tolist()]

    return act


def play_episodes(envs: Sequence[Env], act: BatchAct, mode: ActMode, generator: torch.Generator | None, *,
                  observer: Observer, starts: Sequence[tuple[int, dict[str, Any] | None]],
                  on_transition: Transition | None = None, on_step: Callable[[], None] | None = None,
                  on_end: Callable[[int, EpisodeResult], None] | None = None) -> list[EpisodeResult]:
    """One episode in each of ``envs[:len(starts)]`` at the same time (module docstring).

    Args:
        envs: the environments (all of one kind and configuration).
        act: the batched policy act (learner observations and actions, through ``observer``).
        starts: ``(seed, options)`` of each environment's ``reset``.
        on_transition: sees every transition, environment by environment in index order at each step
            (per robot and round when decentralized).
        on_step: runs after every environment step (of each environment).
        on_end: ``on_end(k, result)`` for environment ``k``'s episode when it ends (in the order the
            episodes end; at one step, in index order).

    Returns:
        the results, in the order of ``starts``.

    Raises:
        ValueError: more starts than environments.
    """
    n = len(starts)
    if n > len(envs):
        raise ValueError(f"{n} episodes need {n} environments, got {len(envs)}")
    results: list[EpisodeResult | None] = [None] * n
    rets = [[0.0] for _ in range(n)]
    lengths = [0] * n
    if all(isinstance(e, AssemblyParallelEnv) for e in envs[:n]):
        penvs = cast(list[AssemblyParallelEnv], list(envs[:n]))
        agents = list(penvs[0].possible_agents)
        views: list[list[Any]] = []
        for k, (seed, options) in enumerate(starts):
            obs_d, _ = penvs[k].reset(seed=seed, options=options)
            st = penvs[k].state
            assert st is not None
            views.append([observer.observe(obs_d[a], st, robot=i) for i, a in enumerate(agents)])
            rets[k] = [0.0] * len(agents)
        live = list(range(n))
        while live:
            qs = [act(i, [views[k][i] for k in live], mode, generator) for i in range(len(agents))]
            for j, k in enumerate(live):
                env = penvs[k]
                obs_d, rewards, terms, truncs, infos = env.step(
                    {a: observer.env_action(views[k][i], qs[i][j]) for i, a in enumerate(agents)})
                st = env.state
                assert st is not None
                for i, a in enumerate(agents):
                    o2 = observer.observe(obs_d[a], st, robot=i)
                    if on_transition is not None:
                        on_transition(i, views[k][i], qs[i][j], float(rewards[a]), o2, bool(terms[a]))
                    views[k][i] = o2
                    rets[k][i] += float(rewards[a])
                lengths[k] += 1
                if on_step is not None:
                    on_step()
                if any(terms.values()) or any(truncs.values()):
                    info = infos[agents[0]]
                    event = "+".join(str(infos[a]["event"]) for a in agents)
                    res = results[k] = EpisodeResult(info["gap"], rets[k], lengths[k], bool(info["success"]), event)
                    if on_end is not None:
                        on_end(k, res)
            live = [k for k in live if results[k] is None]
    else:
        cenvs = cast(list[AssemblyEnv], list(envs[:n]))
        os_: list[Any] = []
        for k, (seed, options) in enumerate(starts):
            obs, _ = cenvs[k].reset(seed=seed, options=options)
            st = cenvs[k].state
            assert st is not None
            os_.append(observer.observe(obs, st))
        live = list(range(n))
        while live:
            qs1 = act(0, [os_[k] for k in live], mode, generator)
            for k, q in zip(live, qs1, strict=True):
                env1 = cenvs[k]
                obs, r, term, trunc, info = env1.step(observer.env_action(os_[k], q))
                st = env1.state
                assert st is not None
                o2 = observer.observe(obs, st)
                if on_transition is not None:
                    on_transition(0, os_[k], q, float(r), o2, bool(term))
                os_[k] = o2
                rets[k][0] += float(r)
                lengths[k] += 1
                if on_step is not None:
                    on_step()
                if term or trunc:
                    res = results[k] = EpisodeResult(info["gap"], rets[k], lengths[k], bool(info["success"]),
                                                     str(info["event"]))
                    if on_end is not None:
                        on_end(k, res)
            live = [k for k in live if results[k] is None]
    return [r for r in results if r is not None]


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


__all__ = ["BatchAct", "Env", "EpisodeResult", "OnAction", "PolicyAct", "Transition", "learner_act",
           "learner_act_batch", "play_episode", "play_episodes"]
