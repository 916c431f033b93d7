"""Run the expert-iteration experiments of docs/results.md on this machine, then draw them.

    python docs/figures/run_exit.py                   # the grid below, then exit-tables.md and the figure
    python docs/figures/run_exit.py --report-only     # redraw from docs/figures/exit-data.json

Every trial trains in ``ROOT/LABEL/seedN`` through ``drystone.train.experiments.run_trial`` (resumable:
stopping and running the command again continues every unfinished trial from its checkpoint and skips
the finished ones); ``--jobs`` trials run at once, one torch thread each.  At the end the runs are
condensed into ``exit-data.json`` (committed: a clean clone redraws without the runs), the per-bucket
table ``exit-tables.md`` and the figure ``learning-exit.png`` (stacked success bars per gap bucket, as
the thesis's Fig. 25/31).  With ``--only ROW`` only that row's results are replaced in
``exit-data.json``; the other rows keep theirs; with ``--only ROW --seeds 3,4`` only those seeds of the row are run
and replaced, its other seeds keep theirs.  The generalisation row trains on gaps 1–12 only (``train_gaps``) and is
evaluated, like every row, on every gap of its task.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "exit-data.json"
GRID: list[tuple[str, tuple[int, ...], tuple[str, ...], str]] = [
    # (preset, seeds, overrides, tag), in the order they are run
    # the preset's 384 episodes; these runs were begun with 288 (evaluations every 96 episodes, the preset
    # evaluates every 128: evaluations never change the course of training) and continued to 384
    ("exp5.3-exit", (0, 1, 2), ("episodes=384",), ""),
    ("exp5.1-exit", (0,), (), ""),
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12"), "gaps1-12"),
    # SAC after cloning, at the 1 500 steps of docs/results.md's demos=bc rows: the critics are fitted
    # for 500 updates before the actor moves, a cloning term that fades over 1 000 updates, and a target
    # entropy near the cloned policy's
    ("exp5.3-sac-cpu", (0,), ("total_steps=1500", "eval_every=0", "demos=bc", "critic_warmup=500",
                              "bc_weight=1", "bc_decay=1000", "target_entropy=0.5"), "demos-bc-warm"),
    # the cloning term kept (no decay), the demonstrations also in the replay buffer
    ("exp5.3-sac-cpu", (0, 1, 2), ("total_steps=1500", "eval_every=0", "demos=both", "critic_warmup=500",
                                   "bc_weight=5", "target_entropy=0.5"), "demos-both-bc5"),
    # a cloning term four times stronger
    ("exp5.3-sac-cpu", (0, 1, 2), ("total_steps=1500", "eval_every=0", "demos=both", "critic_warmup=500",
                                   "bc_weight=20", "target_entropy=0.5"), "demos-both-bc20"),
    # and half of every batch drawn from the demonstrations (symmetric sampling)
    ("exp5.3-sac-cpu", (0, 1, 2), ("total_steps=1500", "eval_every=0", "demos=both", "critic_warmup=500",
                                   "bc_weight=20", "target_entropy=0.5", "demo_share=0.5"), "demos-both-bc20-half"),
    # the preset of the row above (stop 32): its demonstrations planned by LP solves (demo_lp), not seconds
    ("exp5.3-sac-demos", (0, 1, 2), (), ""),
    ("exp5.2-exit", (0,), (), ""),
    # the thesis's failed experiment: decentralized robots, here trained on the planner's joint plans
    ("exp5.2-exit-decentral", (0, 1, 2), (), ""),
    # gap 3 of exp 5.2 needs a 15-block plan (29 s of planner): 30 s per labelled state lets the
    # labelling reach it from mid-episode states too
    ("exp5.2-exit-decentral", (0,), ("exit_label_budget=30",), "label30"),
    # exp 5.1's gaps 9-10 take the portfolio 7.5-8 s from the empty task; 10 s per labelled state
    ("exp5.1-exit", (0,), ("exit_label_budget=10",), "label10"),
    ("exp5.1-exit", (1, 2), (), ""),
    ("exp5.2-exit", (1, 2), (), ""),
    # generalisation with translated training tasks: gaps 1-12 only, each also shifted left by 0-7
    # cells (so the far ground's edge and the bridge appear at the places gaps 13-19 put them)
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "train_shift=7"), "gaps1-12-shift7"),
    # generalisation with the grid re-centred on the last block (what the policy's actions are relative to)
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "encoder=oi-tip"), "gaps1-12-tip"),
    # ... and cut to the 8 columns on each side of the last block ("oi-local"): a far ground farther
    # away is out of view, so a wide gap's first blocks look like those of the widest trained gaps
    ("exp5.3-exit", (0, 1, 2), ("episodes=288", "train_gaps=1,12", "encoder=oi-local"), "gaps1-12-local"),
    # ... with a fifth of the rollouts' actions drawn uniformly (the planner labels the states they lead to)
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "encoder=oi-local", "exit_explore=0.2"),
     "gaps1-12-local-explore"),
    # ... or the whole window with only 8 columns shown ahead of the last block ("oi-horizon"): the
    # structure behind stays in view
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "encoder=oi-horizon"), "gaps1-12-horizon"),
    # ... or narrower local windows (4 or 5 columns on each side): on gap 12 the far ground comes into view
    # only where the descent begins, so a wider gap's top looks like gap 12's until its own descent
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "encoder=oi-local5"), "gaps1-12-local5"),
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "encoder=oi-local4"), "gaps1-12-local4"),
    # ... or the graph network (thesis §4.1.1 graph: no grid, any size; absolute centroids)
    ("exp5.3-exit", (0,), ("episodes=288", "train_gaps=1,12", "encoder=graph"), "gaps1-12-graph"),
    # ... or the training gaps also with the start ground raised into the air (a ledge) or the landing
    # ground raised (a plateau) by 2, 4 or 6 rows: gaps 1-12 then ask for the long descents and climbs
    # that only gaps 14-19 need from the flat tasks (four times the episodes: seven variants of each gap;
    # begun with 576 episodes and continued)
    ("exp5.3-exit", (0,), ("episodes=1152", "train_gaps=1,12", "encoder=oi-local5", "train_lift=6"),
     "gaps1-12-local5-lift6"),
    ("exp5.3-exit", (0,), ("episodes=1152", "train_gaps=1,12", "encoder=oi-local", "train_lift=6"),
     "gaps1-12-local-lift6"),
    # ... with ledges and plateaus up to 8 rows (the height at which the planner's bridges of gaps 16-19
    # begin their descent; the raised wide ground of gap 12 is then the ground type of gap 16)
    # (seeds 0 and 1 begun with 576 episodes and continued, seed 2 run to 1 152 at once: only the
    # stopping point depends on ``episodes``; seeds 3 and 4, run with ``drystone train`` at stop 28, are
    # the live-greedy rows of the next one)
    ("exp5.3-exit", (0, 1, 2), ("episodes=1152", "train_gaps=1,12", "encoder=oi-local", "train_lift=8"),
     "gaps1-12-local-lift8"),
    # ... the same runs with weight averaging (an average over about the last 1 000 updates is evaluated;
    # the rollouts play the trained networks, so training is that of the row above, whose greedy
    # evaluation each evaluation also records as ``live-greedy``)
    ("exp5.3-exit", (3, 4), ("episodes=1152", "train_gaps=1,12", "encoder=oi-local", "train_lift=8",
                             "exit_average=0.999"), "gaps1-12-local-lift8-avg"),
    # ... with the span still to bridge, the span bridged and the far ground's height given as numbers
    # ("oi-local-span": three constant channels): a wider gap is then a larger value of the same inputs,
    # not a ground at window columns no training state showed
    ("exp5.3-exit", (0, 1), ("episodes=1152", "train_gaps=1,12", "encoder=oi-local-span", "train_lift=8"),
     "gaps1-12-span-lift8"),
    # ... or scale-free ("oi-local-progress": the share of the span bridged, the far ground's height over
    # the span, and the height): halfway across a wide gap gives the numbers of halfway across a narrow one
    ("exp5.3-exit", (0, 1), ("episodes=1152", "train_gaps=1,12", "encoder=oi-local-progress", "train_lift=8"),
     "gaps1-12-progress-lift8"),
    # ... and both without ledges and plateaus, at the 288 episodes of the first probes
    ("exp5.3-exit", (0, 1, 2), ("episodes=288", "train_gaps=1,12", "encoder=oi-local-span"),
     "gaps1-12-span"),
    ("exp5.3-exit", (0, 1, 2), ("episodes=288", "train_gaps=1,12", "encoder=oi-local-progress"),
     "gaps1-12-progress"),
    # interpolation against extrapolation: trained on gaps 1-15 (the same 24 episodes per gap), evaluated
    # on 16-19; gaps 13-15 put states after an arch's top with a long way down into the data
    ("exp5.3-exit", (0, 1, 2), ("episodes=360", "train_gaps=1,15", "encoder=oi-local-span"),
     "gaps1-15-span"),
    ("exp5.3-exit", (0, 1, 2), ("episodes=360", "train_gaps=1,15", "encoder=oi-local"), "gaps1-15-local"),
]
# The presets label by LP solves since stop 32 (exit_label_lp; the untagged rows above were rerun so); the
# probes (tagged rows) were run before, labelled by seconds: ``exit_label_lp=0`` keeps that configuration
# (the label10/label30 rows' seconds budgets switch to seconds by themselves). Their course depended on the
# machine's load, so a rerun of them is a new sample, not a repeat.
GRID = [(p, s, o if not t or "-exit" not in p or any(x.startswith("exit_label_budget=") for x in o)
         else (*o, "exit_label_lp=0"), t) for p, s, o, t in GRID]
FIGURE = ("learning-exit", "learning from search: final greedy policy")
FIGURE_ROWS = ("exp5.1-exit", "exp5.2-exit", "exp5.2-exit-decentral", "exp5.3-exit", "exp5.3-exit+gaps1-12-local",
               "exp5.3-exit+gaps1-12-local-lift8", "exp5.3-sac-demos")
"""The rows the figure shows: each setup's learner, the best generalisation probes (trained on gaps 1-12) and
SAC after cloning (the ``exp5.3-sac-demos`` preset); every row is in the tables."""


def _one(preset: str, seed: int, overrides: tuple[str, ...], root: str, tag: str) -> tuple[str, str, float]:
    from drystone.threads import configure_threads

    configure_threads(1)
    from drystone.train.experiments import Trial, run_trial

    t0 = time.perf_counter()
    out = run_trial(Trial(preset, seed, ("threads=1", *overrides), tag), root, tensorboard=False)
    return out.trial.name, out.status, time.perf_counter() - t0


def merge_runs(committed: list[dict], fresh: list[dict], label: str, seeds: set[int] | None) -> list[dict]:
    """The runs of exit-data.json after rerunning one row: every committed run except those of row
    ``label`` (with ``seeds``, only those seeds of it), which come from ``fresh`` (the runs found under
    ``--root``; runs of other rows or seeds there are ignored, so they need not be on this machine)."""

    def rerun(r: dict) -> bool:
        return r["label"] == label and (seeds is None or r["seed"] in seeds)

    return [r for r in committed if not rerun(r)] + [r for r in fresh if rerun(r)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2, help="trials at once (default 2)")
    ap.add_argument("--root", default="runs/exit")
    ap.add_argument("--only", metavar="LABEL", help="only the trials of one row (PRESET or PRESET+TAG)")
    ap.add_argument("--seeds", metavar="S,S", help="with --only: only these seeds of the row (comma-separated); "
                    "its other seeds keep their committed results")
    ap.add_argument("--report-only", action="store_true", help="redraw from exit-data.json, train nothing")
    args = ap.parse_args()
    from drystone.train.report import condense, draw, write_tables

    only_seeds: set[int] | None = None
    if args.seeds is not None:
        if args.only is None:
            ap.error("--seeds needs --only ROW (the row whose seeds to run)")
        try:
            only_seeds = {int(x) for x in args.seeds.split(",") if x.strip()}
        except ValueError:
            ap.error(f"--seeds takes comma-separated integers, e.g. 3,4; got {args.seeds!r}")
    labels = {f"{p}+{t}" if t else p for p, _, _, t in GRID}
    if args.only is not None and args.only not in labels:
        ap.error(f"--only {args.only!r} is not a row of GRID; the rows: {', '.join(sorted(labels))}")
    if not args.report_only:
        todo = [(p, s, o, args.root, t) for p, seeds, o, t in GRID for s in seeds
                if (args.only is None or (f"{p}+{t}" if t else p) == args.only)
                and (only_seeds is None or s in only_seeds)]
        if not todo:
            ap.error(f"row {args.only!r} has none of the seeds {args.seeds}")
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_one, *j) for j in todo]
            for i, fut in enumerate(as_completed(futures), 1):
                name, status, dt = fut.result()
                print(f"[{i}/{len(todo)}] {name}: {status}, {dt / 60:.1f} min "
                      f"(grid {(time.perf_counter() - t0) / 60:.1f} min)", flush=True)
        data = condense(Path(args.root))
        if args.only is not None and DATA.exists():
            committed = json.loads(DATA.read_text())["runs"]
            data["runs"] = merge_runs(committed, data["runs"], args.only, only_seeds)
        tmp = DATA.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(data, separators=(",", ":")) + "\n")
        os.replace(tmp, DATA)
    data = json.loads(DATA.read_text())
    labels = [lb for lb in FIGURE_ROWS if any(r["label"] == lb for r in data["runs"])]
    for p in draw(data, HERE, {FIGURE[0]: (FIGURE[1], labels)}, metrics_of=None):
        print(p)
    print(write_tables(data, HERE / "exit-tables.md"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
