"""Learning throughput of the CPU presets: environment steps/s and gradient updates/s.

Each preset is run for a short budget (``--steps`` environment steps after the replay buffer holds one
batch) in a temporary directory, with the learners' ``update`` and the buffers' ``sample`` timed
separately from everything else (acting, the environment, encoding, storing), and evaluation excluded
(``eval_every=0``).  The preset's cost is extrapolated from the measured rates:
``total_steps × (1/env_rate + updates_per_step × n_agents / update_rate)``.

    python benchmarks/bench_train.py                      # every -cpu preset, 300 steps each
    python benchmarks/bench_train.py --presets exp5.1-oi-cpu --steps 1000 --json out/bench_train.json
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import torch

from drystone.train.loop import Trainer
from drystone.train.presets import PRESETS, get_preset


def bench(name: str, steps: int) -> dict[str, float | int | str]:
    """Measure one preset (see the module docstring)."""
    cfg = get_preset(name)
    n_agents = 1 if cfg.training == "central" else 2
    warm = cfg.warmup
    short = cfg.with_overrides([f"total_steps={warm + steps}", "eval_every=0", "eval_greedy_episodes=1",
                                "eval_episodes=0", "checkpoint_every=1000000", "log_every=1000000"])
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(short, Path(tmp), tensorboard=False)
        timers = {"update": 0.0, "sample": 0.0, "eval": 0.0}
        for ag in trainer.agents:
            learner, buffer = ag.learner, ag.buffer
            upd, smp = learner.update, buffer.sample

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
        "est_minutes": (cfg.total_steps or 0) * per_step / 60.0, "wall_s": wall,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presets", nargs="*", default=[n for n in PRESETS if n.endswith("-cpu")])
    parser.add_argument("--steps", type=int, default=300, help="environment steps measured per preset")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = parser.parse_args()
    rows = []
    print(f"# {platform.machine()}, Python {platform.python_version()}, torch {torch.__version__}, "
          f"{torch.get_num_threads()} threads")
    print("| preset | env steps | updates | env steps/s | updates/s | training steps/s | budget (steps) | est. cost (min) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in args.presets:
        r = bench(name, args.steps)
        rows.append(r)
        print(f"| {name} | {r['env_steps']} | {r['updates']} | {r['env_steps_per_s']:.0f} | {r['updates_per_s']:.1f} "
              f"| {r['steps_per_s_training']:.1f} | {r['total_steps']} | {r['est_minutes']:.0f} |", flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
