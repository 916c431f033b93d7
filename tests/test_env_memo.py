"""The environment's memo of its episodes' first states (drystone.envs.memo) changes no result."""

from __future__ import annotations

import numpy as np
import pytest

import drystone.envs as de
from drystone.envs.memo import ShallowMemo


def _rollout(env: de.AssemblyEnv, steps: int, seed: int, illegal_every: int = 0) -> list[tuple]:
    """Every step's action, reward, flags, info (mask as indices) and observation, random legal
    actions (and, every ``illegal_every`` steps, an action outside the mask)."""
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out: list[tuple] = [("reset", obs["observation"].tobytes(), np.flatnonzero(obs["action_mask"]).tolist(),
                         info["gap"], info["robot"])]
    for t in range(steps):
        legal = env.legal_actions()
        if illegal_every and t % illegal_every == illegal_every - 1:
            action = int(np.setdiff1d(np.arange(8), legal)[0])
        else:
            action = int(legal[rng.integers(len(legal))])
        obs, reward, term, trunc, info = env.step(action)
        out.append((action, reward, term, trunc, info["event"], info["success"], info["n_blocks"], info["robot"],
                    obs["observation"].tobytes(), np.flatnonzero(obs["action_mask"]).tolist(),
                    env.legal_actions().tolist()))
        if term or trunc:
            obs, info = env.reset()
            out.append(("reset", obs["observation"].tobytes(), np.flatnonzero(obs["action_mask"]).tolist(),
                        info["gap"], info["robot"]))
    return out


@pytest.mark.parametrize("setup,overrides", [
    ("exp5.3", {"remove_colliding": True}),
    ("exp5.3", {}),
    ("exp5.2", {}),
    ("quick", {"encoder": "oi-tip"}),
])
def test_memo_changes_no_step(setup: str, overrides: dict) -> None:
    """Twin rollouts, one environment remembering its first states and one not: the same observations,
    masks, rewards, events and legal sets at every step, and the memo was used."""
    cfg = de.make_config(setup, **overrides)
    plain, memo = de.AssemblyEnv(cfg), de.AssemblyEnv(cfg)
    plain.memo = ShallowMemo(-1)
    steps = 600
    a = _rollout(plain, steps, seed=3, illegal_every=97)
    b = _rollout(memo, steps, seed=3, illegal_every=97)
    assert a == b
    assert memo.memo.hits > 0, "episodes start from few states: some must come from the memo"
    assert plain.memo.hits == plain.memo.misses == 0


def test_memo_hands_out_fresh_arrays() -> None:
    """An observation or legal set from the memo is a new array each time: writing into one (or keeping
    it) changes nothing the environment hands out later."""
    env = de.AssemblyEnv(de.make_config("exp5.3"))
    outs, legals = [], []
    for k in range(3):
        obs, _ = env.reset(seed=0 if k == 0 else None, options={"gap": 4})
        outs.append(obs["observation"])
        legals.append(env.legal_actions())
    assert env.memo.hits >= 2
    kept = outs[0].copy()
    outs[0][:] = 7.0
    outs[1][:] = 8.0
    again, _ = env.reset(options={"gap": 4})
    np.testing.assert_array_equal(again["observation"], kept)
    np.testing.assert_array_equal(outs[2], kept)
    assert len({id(a) for a in (*outs, again["observation"])}) == 4
    assert len({id(a) for a in legals}) == 3
    for legal in legals:
        np.testing.assert_array_equal(legal, legals[0])
        assert not legal.flags.writeable


def test_memo_keeps_only_shallow_states_and_stays_bounded() -> None:
    """States deeper than ``max_blocks`` are never remembered, and neither table grows past its bound."""
    cfg = de.make_config("exp5.3", remove_colliding=True)
    env = de.AssemblyEnv(cfg)
    env.memo = ShallowMemo(max_blocks=0, transitions=5, view_bytes=0)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    deepest_seen = 0
    for _ in range(400):
        st = env.state
        assert st is not None
        deepest_seen = max(deepest_seen, st.structure.n_blocks)
        legal = env.legal_actions()
        _, _, term, trunc, _ = env.step(int(legal[rng.integers(len(legal))]))
        if term or trunc:
            env.reset()
    assert deepest_seen >= 2
    memo = env.memo
    assert len(memo._transitions.data) <= 5
    assert memo._views is not None and len(memo._views.data) <= 64
    for s, _, _ in memo._transitions.data.values():
        assert s.n_blocks == 0
    for s, _, _, _ in memo._views.data.values():
        assert s.n_blocks == 0


@pytest.mark.parametrize("setup", ["exp5.2", "quick"])
def test_memo_changes_no_round(setup: str) -> None:
    """The same for the decentralized game: twin rollouts of random rounds (each agent a random legal
    action or staying), with and without the memo, see the same observations, masks, rewards, flags
    and events."""
    cfg = de.make_config(setup)
    envs = [de.AssemblyParallelEnv(cfg), de.AssemblyParallelEnv(cfg)]
    envs[0].memo = ShallowMemo(-1)
    logs: list[list[tuple]] = [[], []]
    for env, log in zip(envs, logs):
        rng = np.random.default_rng(5)
        obs, _ = env.reset(seed=5)
        for _ in range(400):
            if not env.agents:
                obs, _ = env.reset()
            acts = {}
            for a in env.agents:
                legal = env.legal_actions(a)
                acts[a] = int(legal[rng.integers(len(legal))]) if rng.random() < 0.7 else env.action_set.stay_index
            obs, rewards, terms, truncs, infos = env.step(acts)
            log.append((sorted(acts.items()), sorted(rewards.items()), sorted(terms.items()), sorted(truncs.items()),
                        [(a, infos[a]["event"], infos[a]["n_blocks"]) for a in sorted(infos)],
                        [(a, obs[a]["observation"].tobytes(), np.flatnonzero(obs[a]["action_mask"]).tolist())
                         for a in sorted(obs)]))
    assert logs[0] == logs[1]
    assert envs[1].memo.hits > 0
