"""Environment throughput: steps per second with random masked actions (issue: environments, issue 14).

Rows, each a loop of what a learner's collector does — pick a uniformly random legal action, step,
reset at the end of an episode:

* the exp-5.3 setup (30×20, hexagons and links, μ 0.7, gaps 1–19): the centralized env in "last block"
  mode with the OI, OD and no encoder and with the graph encoder, in "last block" mode with collision
  removal, in "any support" mode with collision removal (a 2 064 384-entry action set), and the
  decentralized PettingZoo env in "any support" mode;
* the exp-5.2 setup (15×15, hexagons, centred gaps 1–7, any support, collision removal, 15 blocks) as
  registered: the centralized env and the decentralized env (one round per step).

Reported per row: steps/s over the whole run (resets included), the median and 90th-percentile time of
one step (the action pick included, the resets not), and the mean episode length.  With ``--repeat``
each row runs that many times (interleaved with the other rows) and the median of the runs' steps/s is
shown, the step times pooled.

The action is drawn from ``np.flatnonzero(obs["action_mask"])`` (``--pick mask``, what tools that only
know the dense mask do) or from ``info["legal_actions"]`` (``--pick legal``, the sparse form; falls
back to the mask where the environment has no such key; the benchmark turns the key on with
``legal_actions_info``).  Both draw the same actions.

Usage: python benchmarks/bench_env.py [--steps 3000] [--seed 0] [--repeat 1] [--only TEXT] [--pick mask]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import drystone.envs as de

Result = tuple[float, list[float], float]  # steps/s, step times (s), mean episode length


def _configure(config: de.EnvConfig, pick: str) -> de.EnvConfig:
    """With ``--pick legal``, turn ``info["legal_actions"]`` on (where the config knows it)."""
    if pick == "legal" and "legal_actions_info" in {f.name for f in dataclasses.fields(config)}:
        return config.with_(legal_actions_info=True)
    return config


def _legal(obs: dict[str, Any], info: dict[str, Any], pick: str) -> np.ndarray:
    if pick == "legal" and "legal_actions" in info:
        legal: np.ndarray = info["legal_actions"]
        return legal
    return np.flatnonzero(obs["action_mask"])


def _pick(rng: np.random.Generator, legal: np.ndarray) -> int:
    """A uniformly drawn entry of ``legal``: the draw of ``rng.choice(legal)`` (the same index from the
    same generator state) without its 6 µs of argument handling, which the steps/s would count."""
    return int(legal[rng.integers(len(legal))])


def run_central(config: de.EnvConfig, steps: int, seed: int, pick: str, graph: bool = False) -> Result:
    env = de.AssemblyEnv(_configure(config, pick))
    encoder = None
    if graph:
        from drystone.encoders.graph import GraphEncoder

        encoder = GraphEncoder(env.action_set)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    if encoder is not None:
        assert env.state is not None
        encoder(env.state, obs["action_mask"])
    times, lengths, length = [], [], 0
    t_start = time.perf_counter()
    for _ in range(steps):
        t0 = time.perf_counter()
        action = _pick(rng, _legal(obs, info, pick))
        obs, _, term, trunc, info = env.step(action)
        if encoder is not None:
            assert env.state is not None
            encoder(env.state, obs["action_mask"])
        times.append(time.perf_counter() - t0)
        length += 1
        if term or trunc:
            lengths.append(length)
            length = 0
            obs, info = env.reset()
            if encoder is not None:
                assert env.state is not None
                encoder(env.state, obs["action_mask"])
    total = time.perf_counter() - t_start
    return steps / total, times, float(np.mean(lengths or [length]))


def run_parallel(config: de.EnvConfig, steps: int, seed: int, pick: str) -> Result:
    env = de.AssemblyParallelEnv(_configure(config, pick))
    rng = np.random.default_rng(seed)
    obs, infos = env.reset(seed=seed)
    times, lengths, length = [], [], 0
    t_start = time.perf_counter()
    for _ in range(steps):
        t0 = time.perf_counter()
        acts = {a: _pick(rng, _legal(obs[a], infos[a], pick)) for a in env.agents}
        obs, _, _, _, infos = env.step(acts)
        times.append(time.perf_counter() - t0)
        length += 1
        if not env.agents:
            lengths.append(length)
            length = 0
            obs, infos = env.reset()
    total = time.perf_counter() - t_start
    return steps / total, times, float(np.mean(lengths or [length]))


def rows(steps: int, seed: int, pick: str) -> list[tuple[str, Callable[[], Result]]]:
    """The benchmark's rows: name and a function running it once."""
    e53 = de.make_config("exp5.3")
    e52 = de.make_config("exp5.2")
    any53 = e53.with_(mode="any", remove_colliding=True)
    return [
        ("exp5.3 central, last block, OI", lambda: run_central(e53, steps, seed, pick)),
        ("exp5.3 central, last block, OD", lambda: run_central(e53.with_(encoder="od"), steps, seed, pick)),
        ("exp5.3 central, last block, no encoder",
         lambda: run_central(e53.with_(encoder="none"), steps, seed, pick)),
        ("exp5.3 central, last block, graph",
         lambda: run_central(e53.with_(encoder="none"), steps // 3, seed, pick, graph=True)),
        ("exp5.3 central, last block + collision removal, OI",
         lambda: run_central(e53.with_(remove_colliding=True), steps, seed, pick)),
        ("exp5.3 central, any support + collision removal, OI",
         lambda: run_central(any53, max(steps // 4, 1), seed, pick)),
        ("exp5.3 decentralized, any support + collision removal, OI",
         lambda: run_parallel(any53, max(steps // 4, 1), seed, pick)),
        ("exp5.2 central, any support + collision removal, OI", lambda: run_central(e52, steps, seed, pick)),
        ("exp5.2 decentralized, any support + collision removal, OI",
         lambda: run_parallel(e52, steps, seed, pick)),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000, help="steps (rounds) per row and run; the graph row "
                    "runs a third, the exp-5.3 any-support rows a quarter")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1, help="runs per row (median steps/s shown)")
    ap.add_argument("--only", action="append", default=[], metavar="TEXT",
                    help="run only the rows whose name contains TEXT (repeatable)")
    ap.add_argument("--pick", choices=("mask", "legal"), default="mask",
                    help="draw actions from the dense mask or from info['legal_actions']")
    args = ap.parse_args()
    selected = [(n, f) for n, f in rows(args.steps, args.seed, args.pick)
                if not args.only or any(t in n for t in args.only)]
    results: dict[str, list[Result]] = {n: [] for n, _ in selected}
    for _ in range(max(args.repeat, 1)):
        for name, fn in selected:
            results[name].append(fn())
    print(f"# drystone bench_env: {args.steps} steps per row, {args.repeat} run(s), pick {args.pick}, "
          f"{platform.machine()}, python {platform.python_version()}, one process")
    print(f"{'mode':<60} {'steps/s':>8} {'median ms':>9} {'p90 ms':>8} {'mean ep len':>11}")
    for name, runs in results.items():
        sps = float(np.median([r[0] for r in runs]))
        times = np.concatenate([r[1] for r in runs]) * 1e3
        ep = float(np.mean([r[2] for r in runs]))
        print(f"{name:<60} {sps:8.0f} {np.median(times):9.3f} {np.percentile(times, 90):8.3f} {ep:11.2f}")


if __name__ == "__main__":
    main()
