"""Planner benchmark: every gap of exp 5.3 (1–19) and exp 5.1 (1–10) in "last block" mode.

For each gap: solved or not, blocks used, nodes expanded, LP solves, time to the first solution, the
number of portfolio attempts, and — when no plan was found — why: the smallest free-air distance
reached and the largest robot force any viable state needed.  With ``--ablation`` the beam search alone
(first portfolio heuristic) is rerun on a few gaps with each heuristic term switched off.

``--algorithm NAME`` benchmarks another registered search (``drystone.plan.SEARCHES``; default the
portfolio).

Usage: python benchmarks/bench_plan.py [--budget 60] [--setups exp5.3,exp5.1] [--algorithm portfolio]
       [--ablation] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
from dataclasses import replace

import drystone.envs as de
from drystone.plan import PORTFOLIO, BeamSearch, Plan, plan

GAPS = {"exp5.3": range(1, 20), "exp5.1": range(1, 11)}


def row(setup: str, gap: int, budget: float, algorithm: str = "portfolio") -> dict[str, object]:
    cfg = de.make_config(setup)
    task = cfg.layout.make(gap)
    r = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=budget,
             algorithm=algorithm, max_blocks=cfg.max_blocks)
    return {
        "setup": setup, "gap": gap, "solved": r.plan is not None,
        "blocks": r.plan.n_blocks if r.plan else None, "nodes": r.nodes, "lp": r.lp_solves,
        "seconds": r.seconds_to_solution if r.plan else r.seconds, "attempts": len(r.attempts),
        "best_dstar": min(a.best_dstar for a in r.attempts),
        "max_force": max(a.max_robot_force for a in r.attempts),
    }


def ablation(budget: float) -> list[dict[str, object]]:
    cfg = de.make_config("exp5.3")
    base = PORTFOLIO[0][0]
    variants = {"full": base, "no d*": replace(base, dstar=0.0), "no force": replace(base, force=0.0),
                "no sides": replace(base, sides=0.0), "no height": replace(base, height=0.0)}
    out = []
    for name, h in variants.items():
        for gap in (4, 8, 10, 12):
            task = cfg.layout.make(gap)
            res = BeamSearch(cfg.block_shapes, heuristic=h, start_ground=task.start_ground).search(task.structure, budget)
            st = res.stats if isinstance(res, Plan) else res
            out.append({"variant": name, "gap": gap, "solved": st.solved, "blocks": res.n_blocks if isinstance(res, Plan) else None,
                        "nodes": st.nodes, "lp": st.lp_solves, "seconds": st.seconds})
            print(f"{name:<10} gap {gap:>2}: solved={st.solved!s:<5} blocks={out[-1]['blocks']!s:>4} "
                  f"nodes={st.nodes:>5} lp={st.lp_solves:>6} {st.seconds:6.2f} s", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--setups", default="exp5.3,exp5.1")
    ap.add_argument("--algorithm", default="portfolio", help="a registered search (default portfolio)")
    ap.add_argument("--ablation", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    print(f"# drystone bench_plan: {args.algorithm}, last-block mode, budget {args.budget:.0f} s per gap, "
          f"{platform.machine()}, python {platform.python_version()}")
    print(f"{'setup':<7} {'gap':>3} {'solved':>6} {'blocks':>6} {'nodes':>6} {'LP':>7} {'time s':>7} {'tries':>5} "
          f"{'best d*':>7} {'max F':>7}")
    rows = []
    for setup in args.setups.split(","):
        for gap in GAPS[setup]:
            r = row(setup, gap, args.budget, args.algorithm)
            rows.append(r)
            print(f"{setup:<7} {gap:>3} {r['solved']!s:>6} {r['blocks']!s:>6} {r['nodes']:>6} {r['lp']:>7} "
                  f"{r['seconds']:7.2f} {r['attempts']:>5} {r['best_dstar']:7.2f} {r['max_force']:7.1f}", flush=True)
    abl = ablation(min(args.budget, 30.0)) if args.ablation else []
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "ablation": abl}, fh, indent=1)


if __name__ == "__main__":
    main()
