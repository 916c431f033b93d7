"""Evaluation of a policy per gap: the one function every evaluation goes through.

:func:`evaluate_policy` plays, for every gap of a list, a number of episodes of the *greedy* policy
(argmax; deterministic on a fixed gap) and of the *stochastic* one (the learner's behaviour policy: SAC
samples π, A2C is ε-greedy), every episode reset with ``seed=0`` on its gap, and returns the success
rate, mean return and mean length per policy and gap.  Its users differ only in the policy act and in
where the sampling's generators come from:

* the training loop (:class:`~drystone.train.trainer.Trainer`) evaluates its learners with
  :func:`shared_generators` (one generator per policy, drawn from across the gaps in order), so an
  evaluation never changes the course of training;
* ``drystone eval`` and its parallel version (``drystone eval --ray``, one Ray task per gap, see
  :mod:`drystone.scale.parallel`) use :func:`evaluate_learners`, whose :func:`seeded_generators` give
  each gap its own generator :func:`gap_generator` ``(seed, gap)``, so a gap's numbers do not depend
  on the other gaps evaluated, or where;
* :func:`drystone.scale.rllib.evaluate_algorithm` passes an RLlib module's act, with the same
  generators as ``drystone eval``, so PPO and drystone's learners are measured alike.

:func:`bucket_rates` condenses a policy's per-gap numbers into the thesis's gap buckets
(:mod:`drystone.tasks.buckets`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from drystone.agents.common import ActMode, Learner
from drystone.game.perturb import Perturbation
from drystone.tasks.buckets import rates_by_bucket
from drystone.train.environments import Observer
from drystone.train.rollout import Env, EpisodeResult, PolicyAct, learner_act, play_episode

EpisodeSink = Callable[[str, int, int, EpisodeResult, list[tuple[int, Any, int, Any, bool]]], None]
"""``on_episode(policy, gap, i, result, steps)`` after each evaluation episode (see :func:`evaluate_policy`)."""

POLICY_MODES: dict[str, ActMode] = {"greedy": "greedy", "stochastic": "explore"}
"""Evaluation policy name → the act mode it plays with."""

GeneratorOf = Callable[[str, int], torch.Generator | None]
"""``generators(policy, gap)`` → the generator of that policy's episodes on that gap; called once per
policy and gap, before its first episode."""


@dataclass(frozen=True)
class GapStats:
    """Evaluation of one policy on one gap.

    Attributes:
        episodes: episodes played.
        success_rate: fraction of them that finished the structure, in ``[0, 1]``.
        mean_return: mean undiscounted return (mean over agents when decentralized).
        mean_length: mean actions (centralized) or rounds (decentralized) per episode.
    """

    episodes: int
    success_rate: float
    mean_return: float
    mean_length: float


def gap_generator(seed: int, gap: int) -> torch.Generator:
    """The generator of one gap's evaluation episodes, seeded from ``(seed, gap)`` alone."""
    return torch.Generator().manual_seed(int(np.random.SeedSequence([seed, gap]).generate_state(1)[0]))


def seeded_generators(seed: int) -> GeneratorOf:
    """Each policy and gap its own :func:`gap_generator` ``(seed, gap)`` (``drystone eval``)."""
    return lambda policy, gap: gap_generator(seed, gap)


def shared_generators(seed: int) -> GeneratorOf:
    """One generator per policy, seeded with ``seed`` and drawn from across the gaps in their order (the
    training loop's evaluations)."""
    made: dict[str, torch.Generator] = {}

    def of(policy: str, gap: int) -> torch.Generator:
        if policy not in made:
            made[policy] = torch.Generator().manual_seed(seed)
        return made[policy]

    return of


def evaluate_policy(env: Env, act: PolicyAct, gaps: Sequence[int], episodes: Mapping[str, int],
                    generators: GeneratorOf, *, observer: Observer | None = None,
                    modes: Mapping[str, ActMode] = POLICY_MODES,
                    should_stop: Callable[[], bool] | None = None,
                    perturbation: Perturbation | None = None,
                    on_episode: EpisodeSink | None = None) -> dict[str, dict[int, GapStats]] | None:
    """Success rate, mean return and mean length per policy and gap (module docstring).

    Args:
        env: the environment; every episode is ``env.reset(seed=0, options={"gap": gap})``.
        act: the policy act (:data:`~drystone.train.rollout.PolicyAct`), e.g.
            :func:`~drystone.train.rollout.learner_act`.
        gaps: the gaps, in the order they are played.
        episodes: policy name → episodes per gap, e.g. ``{"greedy": 1, "stochastic": 10}``; a policy
            with 0 episodes is left out.  Policies are played in this order, each over all gaps.
        generators: where each policy's and gap's generator comes from (:func:`seeded_generators`,
            :func:`shared_generators`).
        observer: as for :func:`~drystone.train.rollout.play_episode` (``None``: ``act`` sees the
            environment's observation dicts and returns environment actions).
        modes: policy name → act mode (default :data:`POLICY_MODES`).
        should_stop: polled before every episode; ``True`` abandons the evaluation.
        perturbation: replaces actions (forced start, noise) as :func:`play_episode` does; episode
            ``i`` of gap ``g`` draws from ``perturbation.generator(1000·g + i)`` for every policy
            (common random numbers: greedy and stochastic meet the same perturbations).  Its physics
            must already be ``env``'s (:func:`drystone.train.robustness.perturbed_env`).
        on_episode: called after every episode with ``(policy, gap, i, result, steps)``, ``steps``
            the ``(agent, state, action, mask, replaced)`` of every action (e.g. to record it).

    Returns:
        ``{policy: {gap: GapStats}}`` (gaps in the order of ``gaps``), or ``None`` when stopped.

    Raises:
        ValueError: a policy name without a mode, or a negative episode count.
    """
    for policy, n in episodes.items():
        if policy not in modes:
            raise ValueError(f"unknown evaluation policy {policy!r}; use one of {', '.join(modes)}")
        if n < 0:
            raise ValueError(f"{policy} episodes must be >= 0, got {n}")
    out: dict[str, dict[int, GapStats]] = {}
    for policy, n in episodes.items():
        if n == 0:
            continue
        stats: dict[int, GapStats] = {}
        for g in gaps:
            gen = generators(policy, g)
            results = []
            for i in range(n):
                if should_stop is not None and should_stop():
                    return None
                steps: list[tuple[int, Any, int, Any, bool]] = []
                record = None if on_episode is None else (lambda *a: steps.append(a))
                result = play_episode(env, act, modes[policy], gen, observer=observer, seed=0,
                                      options={"gap": g}, perturbation=perturbation, episode_index=1000 * g + i,
                                      on_action=record)
                results.append(result)
                if on_episode is not None:
                    on_episode(policy, g, i, result, steps)
            stats[g] = GapStats(n, float(np.mean([r.success for r in results])),
                                float(np.mean([np.mean(r.returns) for r in results])),
                                float(np.mean([r.length for r in results])))
        out[policy] = stats
    return out


def evaluate_learners(env: Env, observer: Observer, learners: Sequence[Learner], gaps: Sequence[int],
                      episodes: Mapping[str, int], seed: int, *, perturbation: Perturbation | None = None,
                      on_episode: EpisodeSink | None = None) -> dict[str, dict[int, GapStats]]:
    """:func:`evaluate_policy` of ``learners`` with :func:`seeded_generators` ``(seed)``: what
    ``drystone eval`` reports for a checkpoint (:func:`drystone.train.checkpoints.load_policy`).

    Args:
        episodes: e.g. ``{"greedy": 1, "stochastic": 10}`` (episodes per gap).

    Returns:
        ``{policy: {gap: GapStats}}``.
    """
    out = evaluate_policy(env, learner_act(observer, learners), gaps, episodes, seeded_generators(seed),
                          observer=observer, perturbation=perturbation, on_episode=on_episode)
    assert out is not None  # nothing can stop it
    return out


def success_rates(stats: Mapping[int, GapStats]) -> dict[int, float]:
    """``{gap: success rate}`` of one policy's :class:`GapStats`."""
    return {g: s.success_rate for g, s in stats.items()}


def bucket_rates(stats: Mapping[int, GapStats]) -> dict[str, float]:
    """Mean success rate per gap bucket (:data:`drystone.tasks.buckets.GAP_BUCKETS`, keys ``"1-4"``, …)
    over the evaluated gaps in it; buckets without an evaluated gap are left out."""
    return rates_by_bucket(success_rates(stats))


__all__ = ["POLICY_MODES", "EpisodeSink", "GapStats", "GeneratorOf", "bucket_rates", "evaluate_learners", "evaluate_policy",
           "gap_generator", "seeded_generators", "shared_generators", "success_rates"]
