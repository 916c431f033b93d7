"""Gymnasium vector environments over drystone ids (issue 14): ``make_vec`` in sync and async mode and
``SyncVectorEnv`` / ``AsyncVectorEnv`` over ``gym.make`` lambdas batch the Dict observations (the grid
and the action mask), step with masked random actions, autoreset, and give identical rollouts for the
same seeds."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import drystone.envs  # noqa: F401 - registers the ids

N_ENVS = 2
IDS = ["drystone/Exp52-v0", "drystone/Exp53-v0"]


def makers(env_id: str) -> dict[str, Callable[[], gym.vector.VectorEnv]]:
    def one() -> gym.Env[Any, Any]:
        return gym.make(env_id)

    return {
        "make_vec sync": lambda: gym.make_vec(env_id, num_envs=N_ENVS, vectorization_mode="sync"),
        "make_vec async": lambda: gym.make_vec(env_id, num_envs=N_ENVS, vectorization_mode="async"),
        "SyncVectorEnv": lambda: gym.vector.SyncVectorEnv([one] * N_ENVS),
        "AsyncVectorEnv": lambda: gym.vector.AsyncVectorEnv([one] * N_ENVS),
    }


def rollout(make: Callable[[], gym.vector.VectorEnv], steps: int = 30, seed: int = 11) -> list[tuple[Any, ...]]:
    """Masked random actions (any action at a terminal state, whose mask is all zero: Gymnasium's
    next-step autoreset ignores it); every step's batch, checked against the spaces."""
    env = make()
    try:
        single = env.single_observation_space
        assert isinstance(single, gym.spaces.Dict)
        mask_space = single["action_mask"]
        assert isinstance(mask_space, gym.spaces.MultiBinary)
        n = mask_space.n
        assert isinstance(n, int)
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out: list[tuple[Any, ...]] = []
        ended = np.zeros(N_ENVS, dtype=bool)
        for _ in range(steps):
            assert env.observation_space.contains(obs)
            assert obs["observation"].shape == (N_ENVS, *(single["observation"].shape or ()))
            assert obs["observation"].dtype == np.float32
            assert obs["action_mask"].shape == (N_ENVS, n) and obs["action_mask"].dtype == np.int8
            assert np.array_equal(obs["action_mask"], info["action_mask"])
            acts = np.array([int(rng.choice(np.flatnonzero(m))) if m.any() else 0 for m in obs["action_mask"]])
            obs, reward, term, trunc, info = env.step(acts)
            assert info["event"].shape == (N_ENVS,) and info["_event"].all()
            for i in np.flatnonzero(ended):  # the step after an episode's end resets it: a live mask
                assert obs["action_mask"][i].any() and info["event"][i] == "reset"
                assert reward[i] == 0 and not term[i] and not trunc[i]
            for i in np.flatnonzero(term):
                assert not obs["action_mask"][i].any(), "a terminal state carries an all-zero mask"
            ended = term | trunc
            out.append((obs["observation"].tobytes(), obs["action_mask"].tobytes(), reward.tolist(),
                        term.tolist(), trunc.tolist(), info["event"].tolist()))
        return out
    finally:
        env.close()


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("kind", ["make_vec sync", "make_vec async", "SyncVectorEnv", "AsyncVectorEnv"])
def test_vector_envs_step_with_masked_actions_and_same_seed_twins_agree(env_id: str, kind: str) -> None:
    make = makers(env_id)[kind]
    first = rollout(make)
    assert any(any(t) or any(tr) for *_, t, tr, _ in first), "some episode ended and was reset"
    assert rollout(make) == first, "same seeds, same rollout"


@pytest.mark.parametrize("env_id", IDS)
def test_every_vectorisation_gives_the_same_rollout(env_id: str) -> None:
    runs = {kind: rollout(make) for kind, make in makers(env_id).items()}
    reference = runs.pop("make_vec sync")
    for kind, run in runs.items():
        assert run == reference, kind


def test_a_vector_env_matches_its_single_environments() -> None:
    """Sub-environment ``i`` of a vector env reset with ``seed=s`` is the single env reset with
    ``seed=s + i`` (Gymnasium's convention), step for step until its first episode ends."""
    env_id = "drystone/Exp52-v0"
    vec = gym.make_vec(env_id, num_envs=N_ENVS, vectorization_mode="sync")
    singles = [gym.make(env_id) for _ in range(N_ENVS)]
    obs, _ = vec.reset(seed=20)
    single_obs = [e.reset(seed=20 + i)[0] for i, e in enumerate(singles)]
    rng = np.random.default_rng(1)
    live = [True] * N_ENVS
    for _ in range(20):
        for i in range(N_ENVS):
            if live[i]:
                assert np.array_equal(obs["observation"][i], single_obs[i]["observation"])
                assert np.array_equal(obs["action_mask"][i], single_obs[i]["action_mask"])
        acts = [int(rng.choice(np.flatnonzero(m))) if m.any() else 0 for m in obs["action_mask"]]
        obs, reward, term, trunc, _ = vec.step(np.array(acts))
        for i, e in enumerate(singles):
            if live[i]:
                single_obs[i], r, t, tr, _ = e.step(acts[i])
                assert (r, t, tr) == (reward[i], term[i], trunc[i])
                live[i] = not (t or tr)
        if not any(live):
            break
    vec.close()
