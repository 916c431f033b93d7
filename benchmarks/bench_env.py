"""Environment throughput: steps per second with random masked actions (issue: environments).

Every mode on the exp-5.3 setup (30×20, hexagons and links, μ 0.7, gaps 1–19): the centralized env in
"last block" mode with the OI, OD and no encoder and with the graph encoder, in "any support" mode with
collision removal, and the decentralized PettingZoo env.  The loop is what a learner's collector does:
pick a uniformly random legal action from the mask, step, reset at the end of an episode.  Reported:
steps/s over the whole run (resets included), the median step time, and the mean episode length.

Usage: python benchmarks/bench_env.py [--steps 3000] [--seed 0]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import drystone.envs as de


def run_central(config: de.EnvConfig, steps: int, seed: int, graph: bool = False) -> tuple[float, float, float]:
    env = de.AssemblyEnv(config)
    encoder = None
    if graph:
        from drystone.encoders.graph import GraphEncoder

        encoder = GraphEncoder(env.action_set)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    if encoder is not None:
        encoder(env.state, obs["action_mask"])
    times, lengths, length = [], [], 0
    t_start = time.perf_counter()
    for _ in range(steps):
        t0 = time.perf_counter()
        action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        obs, _, term, trunc, _ = env.step(action)
        if encoder is not None:
            encoder(env.state, obs["action_mask"])
        times.append(time.perf_counter() - t0)
        length += 1
        if term or trunc:
            lengths.append(length)
            length = 0
            obs, _ = env.reset()
            if encoder is not None:
                encoder(env.state, obs["action_mask"])
    total = time.perf_counter() - t_start
    return steps / total, float(np.median(times)) * 1e3, float(np.mean(lengths or [length]))


def run_parallel(config: de.EnvConfig, steps: int, seed: int) -> tuple[float, float, float]:
    env = de.AssemblyParallelEnv(config)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    times, lengths, length = [], [], 0
    t_start = time.perf_counter()
    for _ in range(steps):
        t0 = time.perf_counter()
        acts = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
        obs, _, terms, truncs, _ = env.step(acts)
        times.append(time.perf_counter() - t0)
        length += 1
        if not env.agents:
            lengths.append(length)
            length = 0
            obs, _ = env.reset()
    total = time.perf_counter() - t_start
    return steps / total, float(np.median(times)) * 1e3, float(np.mean(lengths or [length]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    base = de.make_config("exp5.3")
    rows = [
        ("central, last block, OI", lambda: run_central(base, args.steps, args.seed)),
        ("central, last block, OD", lambda: run_central(base.with_(encoder="od"), args.steps, args.seed)),
        ("central, last block, no encoder", lambda: run_central(base.with_(encoder="none"), args.steps, args.seed)),
        ("central, last block, graph", lambda: run_central(base.with_(encoder="none"), args.steps // 3, args.seed, graph=True)),
        ("central, last block + collision removal, OI",
         lambda: run_central(base.with_(remove_colliding=True), args.steps, args.seed)),
        ("central, any support + collision removal, OI",
         lambda: run_central(base.with_(mode="any", remove_colliding=True), args.steps, args.seed)),
        ("decentralized, any support + collision removal, OI (rounds)",
         lambda: run_parallel(base.with_(mode="any", remove_colliding=True), args.steps, args.seed)),
    ]
    print(f"# drystone bench_env: exp 5.3 setup (30x20, hexagons+links), {args.steps} steps per row, "
          f"{platform.machine()}, python {platform.python_version()}, one process")
    print(f"{'mode':<62} {'steps/s':>8} {'median ms':>9} {'mean ep len':>11}")
    for name, fn in rows:
        sps, med, ep = fn()
        print(f"{name:<62} {sps:8.0f} {med:9.3f} {ep:11.2f}")


if __name__ == "__main__":
    main()
