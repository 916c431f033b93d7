"""Run the robustness experiments of docs/robustness.md on this machine, then draw them.

    python docs/figures/run_robustness.py                # train what is missing, sweep, tables and plots
    python docs/figures/run_robustness.py --report-only  # redraw from docs/figures/robustness-*.json

The agents (3 training seeds each):

* exp 5.3 — ``exit``: expert iteration (``runs/exit/exp5.3-exit/seedN``, from ``run_exit.py``);
  ``cloned``: the planner's demonstrations cloned into the SAC actor, before any RL (``demos=bc``,
  ``total_steps=0``); ``sac+cloning``: the cloned actor fine-tuned by SAC for 1 500 steps
  (``run_exit.py``'s SAC-after-cloning row, when present); and the closed-loop planner;
* quick — ``sac`` and ``a2c`` (``quick-sac``, ``quick-a2c``; the thesis's §5.3 claim is about SAC
  against A2C, and at these CPU budgets only the quick task is learnt by both) and ``exit``.

Every sweep is :func:`drystone.train.robustness.sweep` (``drystone robustness``): greedy policies,
``--episodes`` per gap and level, common random numbers.  Training runs resume and finished ones are
skipped (:func:`drystone.train.experiments.run_trial`); sweeps resume from their ``results.json``.
Each sweep's results are copied to ``docs/figures/robustness-NAME.json`` (committed: a clean clone
redraws without the runs); ``robustness-tables.md`` and ``robustness-NAME.png`` are drawn from them.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = Path("runs/robustness")
EXIT_ROOT = Path("runs/exit")
SEEDS = (0, 1, 2)

TRAIN = [
    # (preset, overrides, tag)
    ("exp5.3-sac-cpu", ("demos=bc", "total_steps=0", "eval_every=0"), "cloned"),
    ("quick-sac", ("eval_every=0",), ""),
    ("quick-a2c", ("eval_every=0",), ""),
    ("quick-exit", ("eval_every=0",), ""),
]

SWEEPS = {
    # name: (setup, kind, levels, gaps, episodes, agents, planner)
    "exp53-forced": ("exp5.3", "forced", (0, 1, 2, 3), "1-10", 10, ("exit", "cloned", "sac+cloning"), False),
    "exp53-noise": ("exp5.3", "noise", (0, 0.05, 0.1, 0.2), "1-10", 10, ("exit", "cloned", "sac+cloning"), False),
    "exp53-robots": ("exp5.3", "robot_force", (1000, 20, 10, 5), "1-10", 10, ("exit", "cloned", "sac+cloning"), False),
    "exp53-planner-forced": ("exp5.3", "forced", (0, 1, 2, 3), "1-10", 5, (), True),
    "exp53-planner-noise": ("exp5.3", "noise", (0, 0.05, 0.1, 0.2), "1-10", 5, (), True),
    "exp53-planner-robots": ("exp5.3", "robot_force", (1000, 20, 10, 5), "1-10", 1, (), True),
    "quick-forced": ("quick", "forced", (0, 1, 2), "1-2", 20, ("sac", "a2c", "exit"), False),
    "quick-noise": ("quick", "noise", (0, 0.1, 0.2, 0.4), "1-2", 20, ("sac", "a2c", "exit"), False),
}


def _runs(agent: str, setup: str) -> list[str]:
    if setup == "exp5.3":
        where = {"exit": EXIT_ROOT / "exp5.3-exit", "cloned": ROOT / "exp5.3-sac-cpu+cloned",
                 "sac+cloning": EXIT_ROOT / "exp5.3-sac-cpu+demos-both-bc5"}[agent]
    else:
        where = ROOT / f"quick-{agent}"
    return [str(where / f"seed{s}") for s in SEEDS if (where / f"seed{s}" / "checkpoint.pt").exists()]


def pictures() -> None:
    """The thesis's Fig. 43 (a forced different start, then a completed bridge) and Fig. 44 (a bridge
    completed by weaker robots), from fresh, seeded episodes:

    * Fig. 43: the expert-iteration policy (seed 0) on exp 5.3 gap 10 after two random first placements
      (the first successful episode of the forced-start evaluation, ``--forced 2``);
    * Fig. 44: the closed-loop planner on exp 5.3 gap 6 with robots bounded by |F| <= 10 (the setups'
      robots hold 1000; the planner plans for the robots it has).
    """
    from drystone.envs import AssemblyEnv, make_config
    from drystone.game import replay
    from drystone.game.perturb import Perturbation, recorded_episode
    from drystone.plan.closed_loop import closed_loop
    from drystone.render import RenderOptions, frame_picture
    from drystone.sim.episode_file import write_episode
    from drystone.train.robustness import evaluate_checkpoint

    opts = RenderOptions(size=(900, 420), forces=True)
    tmp = ROOT / "pictures"
    cell = evaluate_checkpoint(EXIT_ROOT / "exp5.3-exit" / "seed0", Perturbation(forced=2), [10], 10, record="all",
                               record_dir=tmp, agent="exit-seed0")
    wins = sorted(p for p in cell.recorded if p.endswith("success.json"))
    if wins:
        from drystone.sim.episode_file import load_episode

        ep = load_episode(wins[0])
        rep = replay(ep)
        ep = ep.with_meta(title="exp 5.3, gap 10: two random first placements, then the "
                                "expert-iteration policy completes the bridge")
        write_episode(ep, HERE / "robustness-fig43.json")
        frame_picture(rep.frames[-1], opts).save(HERE / "robustness-fig43.png")
        print(HERE / "robustness-fig43.png", f"({len(wins)} of 10 episodes succeeded)")
    env = AssemblyEnv(make_config("exp5.3").with_(layout=Perturbation(robot_force=10.0).layout(make_config("exp5.3").layout)))
    weak = Perturbation(robot_force=10.0)
    r = closed_loop(env, env.config.layout.make(6), weak, 0, budget=30.0)
    if r.success:
        ep = recorded_episode(env.action_set, r.steps, weak, 0, "success", "planner (closed loop)")
        rep = replay(ep)
        write_episode(ep, HERE / "robustness-fig44.json")
        frame_picture(rep.frames[-2] if len(rep.frames) > 1 else rep.frames[-1], opts).save(HERE / "robustness-fig44.png")
        print(HERE / "robustness-fig44.png", f"({r.length} blocks, robots |F| <= 10)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--report-only", action="store_true", help="redraw from docs/figures/robustness-*.json")
    ap.add_argument("--only", metavar="NAME", help="one sweep (a key of SWEEPS)")
    ap.add_argument("--pictures", action="store_true", help="(re)draw the Fig. 43 / Fig. 44 pictures")
    args = ap.parse_args()
    from drystone.threads import configure_threads

    configure_threads(1)
    from drystone.train.experiments import Trial, parse_seeds, run_trial
    from drystone.train.robustness import Agent, plot, sweep, table

    names = [args.only] if args.only else list(SWEEPS)
    if not args.report_only:
        for preset, overrides, tag in TRAIN:
            for s in SEEDS:
                t0 = time.perf_counter()
                out = run_trial(Trial(preset, s, ("threads=1", *overrides), tag), ROOT, tensorboard=False)
                print(f"{out.trial.name}: {out.status} ({(time.perf_counter() - t0) / 60:.1f} min)", flush=True)
        for name in names:
            setup, kind, levels, gaps, episodes, agents, planner = SWEEPS[name]
            lines = [Agent(a, tuple(_runs(a, setup))) for a in agents if _runs(a, setup)]
            if planner:
                lines.append(Agent("planner (closed loop)", planner=True))
            t0 = time.perf_counter()
            doc = sweep(lines, kind, levels, ROOT / "sweeps" / name, setup=setup, gaps=parse_seeds(gaps),
                        episodes=episodes, planner_budget=5.0,
                        on_cell=lambda a, r, lv, c: print(f"  {name} {a} {Path(r).name} {lv:g}: {100 * c.mean:.0f} %",
                                                          flush=True))
            shutil.copyfile(ROOT / "sweeps" / name / "results.json", HERE / f"robustness-{name}.json")
            print(f"{name}: {len(doc['cells'])} cells ({(time.perf_counter() - t0) / 60:.1f} min)", flush=True)
    if not args.report_only and args.only is None or args.pictures:
        pictures()
    parts = ["<!-- written by docs/figures/run_robustness.py; do not edit -->"]
    for name in SWEEPS:
        path = HERE / f"robustness-{name}.json"
        if not path.exists():
            continue
        doc = json.loads(path.read_text())
        parts += ["", f"### {name}: {doc['label']} ({doc['setup']}, gaps {doc['gaps'][0]}–{doc['gaps'][-1]}, "
                      f"{doc['episodes']} greedy episodes per gap and level)", "", table(doc)]
        print(plot(doc, HERE / f"robustness-{name}.png"))
    for kind in ("forced", "noise", "robots"):  # learners and the planner in one plot
        a, b = HERE / f"robustness-exp53-{kind}.json", HERE / f"robustness-exp53-planner-{kind}.json"
        if a.exists() and b.exists():
            doc = json.loads(a.read_text())
            planner = json.loads(b.read_text())
            doc = {**doc, "cells": doc["cells"] + planner["cells"]}
            title = (f"exp 5.3, gaps 1–10: learners {doc['episodes']}, planner {planner['episodes']} "
                     "episodes per gap")
            print(plot(doc, HERE / f"robustness-exp53-{kind}-all.png", title))
    (HERE / "robustness-tables.md").write_text("\n".join(parts) + "\n")
    print(HERE / "robustness-tables.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
