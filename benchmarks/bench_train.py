"""Learning throughput: SAC update steps/s (old and new code, threads, idle and loaded), and the CPU
presets' environment steps/s and gradient updates/s.

**Updates** (``--only updates``).  One fixed mini-batch of 64 transitions of the exp 5.3 task (random
legal actions, stored in and sampled from a ``GridReplayBuffer``) and an ``exp5.3-sac-cpu`` learner
(16 channels, 3+1 convolutions, 2×64 FC, dueling, 64 512 base actions); ``SAC.update`` (new) and
``SAC._reference_update`` (the plain code path it replaced, :mod:`drystone.agents.sac`) are timed
alternately on it, after warm-up, and each reported as the median over repeats.  Every configuration
runs in a subprocess of its own, because the OpenMP variables only act before torch is imported:
torch threads 1, 2 (libgomp's default spinning wait) and 2 with ``OMP_WAIT_POLICY=PASSIVE``, each
*idle* and *loaded* — with one busy process (a child spinning a pure-Python loop, one core's worth)
running beside it.  Two more columns say how far the algorithm's arithmetic lets an update go: the
milliseconds of the new update spent in its convolutions (their share of the profiled wall time, by
``torch.profiler``, times the median; the same trunks on the same batch, whatever else an update
does), and the time an update would have to take to run 3× the old path's rate (old ms / 3).

**Presets** (``--only presets``).  Each preset runs for a short budget (``--steps`` environment steps
after the replay buffer holds one batch) in a temporary directory, with the learners' ``update`` and
the buffers' ``sample`` timed separately from everything else (acting, the environment, encoding,
storing), and evaluation excluded (``eval_every=0``).  The preset's cost is extrapolated from the
measured rates: ``total_steps × (1/env_rate + updates_per_step × n_agents / update_rate)``.

    python benchmarks/bench_train.py                      # both sections (presets: every -cpu one, 300 steps)
    python benchmarks/bench_train.py --only updates --repeats 15 --json out/bench_updates.json
    python benchmarks/bench_train.py --only presets --presets exp5.1-oi-cpu --steps 1000 --threads 1
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

UPDATE_PRESET = "exp5.3-sac-cpu"
THREAD_CONFIGS: tuple[tuple[int, str], ...] = ((1, "default"), (2, "default"), (2, "PASSIVE"))
"""``(torch threads, OMP_WAIT_POLICY)`` of the update benchmark; ``"default"`` leaves it unset."""


# ------------------------------------------------------------------------------------------ updates
def _spin() -> None:
    """Burn one core until terminated (the "loaded" condition)."""
    x = 0
    while True:
        x = (x + 1) % 1_000_003


def fixed_batch(preset: str, transitions: int = 400, seed: int = 0) -> tuple[Any, Any, Any]:
    """``(learner, buffer, batch)``: a fresh learner of ``preset`` (seed ``seed``), a grid replay
    buffer filled with ``transitions`` random-action transitions of its task, and one batch of the
    preset's size sampled from it."""
    import numpy as np
    import torch

    from drystone.agents import build_learner
    from drystone.agents.codecs import GridCodec, GridObservation
    from drystone.agents.replay import GridReplayBuffer
    from drystone.train.environments import Observer, make_env
    from drystone.train.presets import get_preset

    cfg = get_preset(preset)
    env = make_env(cfg)
    codec = Observer.for_env(env, cfg.encoder).codec
    assert isinstance(codec, GridCodec), "the update benchmark needs a grid preset"
    buffer = GridReplayBuffer(codec, transitions, seed=seed)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    while len(buffer) < transitions:
        action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
        nxt, reward, term, trunc, _ = env.step(action)
        buffer.add(GridObservation(obs["observation"], obs["action_mask"]),
                   GridCodec.position(obs["action_mask"], action), float(reward),
                   GridObservation(nxt["observation"], nxt["action_mask"]), bool(term))
        obs = env.reset()[0] if term or trunc else nxt
    torch.manual_seed(seed)
    learner = build_learner(cfg.algo, codec, cfg.net, cfg.learner)
    return learner, buffer, buffer.sample(cfg.learner.batch_size)


def update_worker(threads: int, repeats: int, warmup: int, budget_s: float) -> dict[str, Any]:
    """Time ``_reference_update`` and ``update`` alternately in this process (module docstring)."""
    import torch

    torch.set_num_threads(threads)
    learner, buffer, batch = fixed_batch(UPDATE_PRESET)
    fns = {"old": learner._reference_update, "new": learner.update}
    for _ in range(warmup):
        for f in fns.values():
            f(batch)
    times: dict[str, list[float]] = {k: [] for k in fns}
    start = time.perf_counter()
    while len(times["new"]) < repeats and not (len(times["new"]) >= 5 and time.perf_counter() - start > budget_s):
        for name, f in fns.items():
            t = time.perf_counter()
            f(batch)
            times[name].append(time.perf_counter() - t)
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        buffer.sample(len(batch))
        samples.append(time.perf_counter() - t)
    return {"threads": torch.get_num_threads(), "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "default"),
            "repeats": len(times["new"]), "sample_ms": 1e3 * statistics.median(samples),
            "conv_share": convolution_share(learner.update, batch),
            **{f"{k}_ms": 1e3 * statistics.median(v) for k, v in times.items()}}


def convolution_share(update: Any, batch: Any, repeats: int = 3) -> float:
    """The share of ``update(batch)``'s wall time spent in the convolutions (forward and backward,
    ``torch.profiler``'s self time of every operator named ``*convolution*`` over the profiled wall
    time): the arithmetic the algorithm fixes — the same trunks on the same batch — whatever else an
    update does."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        t = time.perf_counter()
        for _ in range(repeats):
            update(batch)
        wall_us = 1e6 * (time.perf_counter() - t)
    conv_us = sum(e.self_cpu_time_total for e in prof.key_averages() if "convolution" in e.key)
    return float(min(1.0, conv_us / wall_us))


def _busy_cpu_s() -> float:
    """CPU seconds the whole machine has spent busy since boot (``/proc/stat``; 0 where unknown)."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
    except OSError:
        return 0.0
    ticks = [int(v) for v in fields]
    idle = ticks[3] + ticks[4]  # idle + iowait
    return (sum(ticks[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _process_cpu_s(pid: int) -> float:
    """CPU seconds of process ``pid`` (``/proc/PID/stat``; 0 where unknown)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_update_config(threads: int, policy: str, loaded: bool, repeats: int, warmup: int,
                      budget_s: float) -> dict[str, Any]:
    """One configuration in a fresh subprocess (with a busy sibling process if ``loaded``).

    Also reports ``other_cores``: the CPU the rest of the machine used meanwhile (busy time of all
    cores, less the worker's and the spinner's, over the wall time) — what makes an "idle" row not
    idle on a shared machine.
    """
    import resource

    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    env.pop("OMP_WAIT_POLICY", None)
    if policy != "default":
        env["OMP_WAIT_POLICY"] = policy
    cmd = [sys.executable, __file__, "--worker", str(threads), "--repeats", str(repeats), "--warmup", str(warmup),
           "--budget", str(budget_s)]
    busy = None
    if loaded:
        busy = multiprocessing.get_context("spawn").Process(target=_spin, daemon=True)
        busy.start()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    machine, t0 = _busy_cpu_s(), time.perf_counter()
    spinner = 0.0
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    finally:
        wall, machine = time.perf_counter() - t0, _busy_cpu_s() - machine
        if busy is not None:
            spinner = _process_cpu_s(busy.pid or 0)
            busy.terminate()
            busy.join()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    worker = (after.ru_utime - children.ru_utime) + (after.ru_stime - children.ru_stime)
    row: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    row.update(load="loaded" if loaded else "idle", old_per_s=1e3 / row["old_ms"], new_per_s=1e3 / row["new_ms"],
               ratio=row["old_ms"] / row["new_ms"], other_cores=max(0.0, (machine - worker - spinner) / wall),
               conv_ms=row["conv_share"] * row["new_ms"], budget_3x_ms=row["old_ms"] / 3)
    return row


def bench_updates(repeats: int, warmup: int, budget_s: float) -> list[dict[str, Any]]:
    """Every thread configuration, idle then loaded; prints the table as it goes."""
    print(f"\n## SAC updates, {UPDATE_PRESET} sizes, batch of 64 (median of up to {repeats} repeats)\n")
    print("| load | torch threads | OMP_WAIT_POLICY | old ms | new ms | old updates/s | new updates/s | new / old "
          "| other load (cores) | convolutions of new (ms) | 3× is (ms) |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    rows = []
    for loaded in (False, True):
        for threads, policy in THREAD_CONFIGS:
            r = run_update_config(threads, policy, loaded, repeats, warmup, budget_s)
            rows.append(r)
            print(f"| {r['load']} | {r['threads']} | {policy} | {r['old_ms']:.0f} | {r['new_ms']:.0f} "
                  f"| {r['old_per_s']:.1f} | {r['new_per_s']:.1f} | {r['ratio']:.2f}× | {r['other_cores']:.2f} "
                  f"| {r['conv_ms']:.0f} | {r['budget_3x_ms']:.0f} |",
                  flush=True)
    print(f"\nsampling the batch from the buffer: {statistics.median(r['sample_ms'] for r in rows):.1f} ms (median)")
    return rows


# ------------------------------------------------------------------------------------------ presets
def bench(name: str, steps: int, threads: int | None = None,
          reference: bool = False, num_envs: int = 1) -> dict[str, float | int | str]:
    """Measure one preset (see the module docstring); ``threads`` overrides the preset's, ``reference``
    makes SAC learners run ``_reference_update`` (the code path before the update was optimised),
    ``num_envs`` collects with that many environments at once (acting batched over them)."""
    from drystone.train.presets import get_preset
    from drystone.train.trainer import Trainer

    cfg = get_preset(name)
    n_agents = 1 if cfg.training == "central" else 2
    warm = cfg.warmup
    overrides = [f"total_steps={warm + steps}", "eval_every=0", "eval_greedy_episodes=1", "eval_episodes=0",
                 "checkpoint_every=1000000", "log_every=1000000", f"num_envs={num_envs}"]
    if threads is not None:
        overrides.append(f"threads={threads}")
    short = cfg.with_overrides(overrides)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(short, Path(tmp), tensorboard=False)
        timers = {"update": 0.0, "sample": 0.0, "eval": 0.0}
        for ag in trainer.agents:
            learner, buffer = ag.learner, ag.buffer
            upd, smp = learner.update, buffer.sample
            if reference and hasattr(learner, "_reference_update"):
                upd = learner._reference_update

            def timed_update(batch, _f=upd):
                t = time.perf_counter()
                out = _f(batch)
                timers["update"] += time.perf_counter() - t
                return out

            def timed_sample(n, _f=smp):
                t = time.perf_counter()
                out = _f(n)
                timers["sample"] += time.perf_counter() - t
                return out

            learner.update = timed_update  # type: ignore[method-assign]
            buffer.sample = timed_sample  # type: ignore[method-assign]
        ev = trainer._evaluate

        def timed_eval():
            t = time.perf_counter()
            out = ev()
            timers["eval"] += time.perf_counter() - t
            return out

        trainer._evaluate = timed_eval  # type: ignore[method-assign]
        t0 = time.perf_counter()
        trainer.run()
        wall = time.perf_counter() - t0 - timers["eval"]
        trainer.close()
    learn = timers["update"] + timers["sample"]
    env_time = wall - learn
    env_rate = trainer.env_steps / env_time
    upd_rate = trainer.updates / learn if learn else float("nan")
    per_step = 1.0 / env_rate + cfg.updates_per_step * n_agents / upd_rate
    return {
        "preset": name, "env_steps": trainer.env_steps, "updates": trainer.updates, "episodes": trainer.episode,
        "env_steps_per_s": env_rate, "updates_per_s": upd_rate, "sample_share": timers["sample"] / learn,
        "steps_per_s_training": 1.0 / per_step, "total_steps": cfg.total_steps or 0,
        "est_minutes": (cfg.total_steps or 0) * per_step / 60.0, "wall_s": wall, "threads": short.threads,
        "code": "old" if reference else "new", "num_envs": num_envs,
    }


def bench_presets(names: list[str], steps: int, threads: int | None = None,
                  reference: bool = False, num_envs: int = 1) -> list[dict[str, Any]]:
    """Every preset of ``names``; prints the table as it goes."""
    policy = os.environ.get("OMP_WAIT_POLICY", "default")
    which = f"{threads}" if threads is not None else "each preset's own"
    code = "old SAC update (_reference_update)" if reference else "current code"
    print(f"\n## Presets, {steps} environment steps each (torch threads: {which}; OMP_WAIT_POLICY {policy}; "
          f"{code}; {num_envs} environment(s) collecting)\n")
    print("| preset | env steps | updates | env steps/s | updates/s | training steps/s | budget (steps) | est. cost (min) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    rows = []
    for name in names:
        r = bench(name, steps, threads, reference, num_envs)
        rows.append(r)
        print(f"| {name} | {r['env_steps']} | {r['updates']} | {r['env_steps_per_s']:.0f} | {r['updates_per_s']:.1f} "
              f"| {r['steps_per_s_training']:.1f} | {r['total_steps']} | {r['est_minutes']:.0f} |", flush=True)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=("updates", "presets"), help="run one section only")
    parser.add_argument("--presets", nargs="*", help="presets of the presets section (default: every -cpu one)")
    parser.add_argument("--steps", type=int, default=300, help="environment steps measured per preset")
    parser.add_argument("--threads", type=int, help="torch threads of the presets section (default: each preset's)")
    parser.add_argument("--reference", action="store_true",
                        help="presets section: SAC learners run the old update (_reference_update)")
    parser.add_argument("--num-envs", type=int, default=1,
                        help="presets section: environments collecting at once (the num_envs setting)")
    parser.add_argument("--repeats", type=int, default=15, help="timed updates per configuration (old and new each)")
    parser.add_argument("--warmup", type=int, default=3, help="untimed updates first (old and new each)")
    parser.add_argument("--budget", type=float, default=90.0,
                        help="seconds per update configuration after which it stops at 5 repeats or more")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    parser.add_argument("--worker", type=int, metavar="THREADS", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        print(json.dumps(update_worker(args.worker, args.repeats, args.warmup, args.budget)))
        return 0
    from importlib.metadata import version

    print(f"# {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"torch {version('torch')}")
    out: dict[str, Any] = {}
    if args.only in (None, "updates"):
        out["updates"] = bench_updates(args.repeats, args.warmup, args.budget)
    if args.only in (None, "presets"):
        from drystone.train.presets import PRESETS

        names = args.presets or [n for n in PRESETS if n.endswith("-cpu")]
        out["presets"] = bench_presets(names, args.steps, args.threads, args.reference, args.num_envs)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
