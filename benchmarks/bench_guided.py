"""Policy-guided search: what a trained policy and value add to the planner's MCTS (issue 6, part 2).

    python benchmarks/bench_guided.py --checkpoint runs/learning/exp5.3-sac-cpu+demos-both/seed0 \\
        --checkpoint runs/learning/exp5.3-sac-cpu/seed0 --gaps 3,5,7,9,11 --budget 20 --json out/guided.json

For every gap and checkpoint: the learner's greedy policy alone (one environment episode), and MCTS
(same seed, same budget) with the heuristic only, with the policy as prior, with the prior also
driving the rollouts, and with the prior and the critic as leaf value instead of rollouts; "ranked"
variants also let the policy order each node's candidates (the children expanded are the policy's
best three, not the heuristic's best six: what ``drystone plan --guide`` does).  Reported:
solved, blocks, MCTS iterations, LP solves, seconds to the plan, policy calls.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

VARIANTS = ("heuristic", "prior", "prior+rollouts", "prior+value", "ranked+rollouts", "ranked+value")


def run(checkpoint: str, gap: int, budget: float, seed: int) -> list[dict]:
    from drystone.plan import MCTS, Plan
    from drystone.sim.physics import StaticsSolver
    from drystone.train.guide import load_guide

    path = Path(checkpoint)
    if path.is_dir():
        path = path / "checkpoint.pt"
    rows = []
    guide = load_guide(path, gap=gap)
    env = guide.policy.env
    cfg = env.config
    task = guide.task
    # the policy alone: its greedy episode in the environment
    env.reset(options={"task": task})
    t0 = time.perf_counter()
    done, info, steps = False, {"event": ""}, 0
    while not done:
        a = guide.greedy_action(env.state.structure, env.state.robot)
        if a is None:
            break
        _, _, term, trunc, info = env.step(a)
        done, steps = term or trunc, steps + 1
    rows.append({"checkpoint": str(path.parent), "gap": gap, "variant": "policy alone",
                 "solved": info["event"] == "success", "blocks": steps, "iterations": "", "lp": "",
                 "seconds": round(time.perf_counter() - t0, 2), "calls": steps})
    for variant in VARIANTS:
        guide.prior_calls = guide.value_calls = guide.rank_calls = 0
        kw: dict = {}
        if variant != "heuristic":
            kw["prior"] = guide.prior
        if variant.endswith("+rollouts"):
            kw["rollout_policy"] = True
        if variant.endswith("+value"):
            kw["value"] = guide.value
        if variant.startswith("ranked"):  # the policy orders the candidates; 3 children per node
            from drystone.plan.registry import GUIDED_CHILDREN

            kw["rank"] = guide.rank
            kw["children_per_node"] = GUIDED_CHILDREN
        solver = StaticsSolver()
        t0 = time.perf_counter()
        found = MCTS(cfg.block_shapes, start_ground=task.start_ground, max_blocks=cfg.max_blocks, seed=seed,
                     **kw).search(task.structure, time_budget=budget, solver=solver)
        dt = time.perf_counter() - t0
        stats = found.stats if isinstance(found, Plan) else found
        rows.append({"checkpoint": str(path.parent), "gap": gap, "variant": variant,
                     "solved": isinstance(found, Plan), "blocks": len(found.moves) if isinstance(found, Plan) else "",
                     "iterations": stats.nodes, "lp": stats.lp_solves, "seconds": round(dt, 2),
                     "calls": guide.prior_calls + guide.value_calls + guide.rank_calls})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", action="append", required=True, help="checkpoint or run directory (repeatable)")
    ap.add_argument("--gaps", default="3,5,7,9,11")
    ap.add_argument("--budget", type=float, default=20.0, help="MCTS seconds per gap and variant")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the rows as JSON")
    args = ap.parse_args()
    rows = []
    print("| checkpoint | gap | variant | solved | blocks | iterations | LP | s | policy calls |")
    print("|---|---:|---|---|---:|---:|---:|---:|---:|")
    for ck in args.checkpoint:
        for gap in (int(g) for g in args.gaps.split(",")):
            for r in run(ck, gap, args.budget, args.seed):
                rows.append(r)
                print(f"| {Path(r['checkpoint']).parent.name}/{Path(r['checkpoint']).name} | {r['gap']} | "
                      f"{r['variant']} | {'yes' if r['solved'] else 'no'} | {r['blocks']} | {r['iterations']} | "
                      f"{r['lp']} | {r['seconds']} | {r['calls']} |", flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
