"""Planner benchmark: every gap of exp 5.3 (1–19) and exp 5.1 (1–10) in "last block" mode.

For each gap: solved or not, blocks used, nodes expanded, LP solves, time to the first solution (the
median of ``--repeat`` runs, and their 90th percentile), the number of portfolio attempts and
backtracks, and — when no plan was found — why: the smallest free-air distance reached and the largest
robot force any viable state needed.  Beside each gap stand the numbers of the planner before the
issue-14 speed-ups (:data:`PREVIOUS`, measured on this project's 2-core machine with this command).

``--reference`` also runs a much longer search per gap — beam searches of growing width (24, 48, 96,
192; 12 children per node, backtracking) with the first and fourth portfolio weightings, for 10× the
planner's time to plan (at least 5 s) — and reports the fewest blocks any of them found, so that speed
is not bought with worse bridges.  With ``--ablation`` the beam search alone (first portfolio
heuristic) is rerun on a few gaps with each heuristic term switched off.

``--algorithm NAME`` benchmarks another registered search (``drystone.plan.SEARCHES``; default the
portfolio).

Usage: python benchmarks/bench_plan.py [--budget 60] [--setups exp5.3,exp5.1] [--algorithm portfolio]
       [--repeat 3] [--reference] [--ablation] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from dataclasses import replace

import drystone.envs as de
from drystone.plan import PORTFOLIO, BeamSearch, Plan, plan

GAPS = {"exp5.3": range(1, 20), "exp5.1": range(1, 11)}

PREVIOUS: dict[tuple[str, int], tuple[int, int, float]] = {
    ("exp5.3", g): v for g, v in enumerate([
        (2, 12, 0.01), (2, 9, 0.01), (3, 82, 0.06), (4, 186, 0.16), (5, 508, 0.44), (5, 513, 0.47),
        (6, 875, 0.78), (7, 1299, 1.14), (8, 1660, 1.53), (10, 2525, 2.44), (10, 2419, 2.33),
        (10, 2474, 2.37), (10, 22697, 22.17), (12, 25734, 25.79), (12, 25669, 25.74), (13, 3944, 4.06),
        (13, 3789, 3.94), (14, 4291, 4.53), (14, 4324, 4.65)], start=1)
} | {
    ("exp5.1", g): v for g, v in enumerate([
        (2, 12, 0.01), (2, 9, 0.01), (3, 82, 0.06), (4, 196, 0.16), (5, 570, 0.47), (6, 1008, 0.82),
        (7, 1286, 1.06), (7, 1262, 1.08), (16, 7500, 7.52), (17, 7904, 7.99)], start=1)
}
"""(blocks, LP solves, seconds to plan) per gap before the issue-14 speed-ups (commit 8e46ce4; this
command, budget 60 s, this project's 2-core machine, docs/results.md)."""


def row(setup: str, gap: int, budget: float, algorithm: str = "portfolio", repeat: int = 1) -> dict[str, object]:
    cfg = de.make_config(setup)
    task = cfg.layout.make(gap)
    times = []
    for _ in range(max(1, repeat)):
        r = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=budget,
                 algorithm=algorithm, max_blocks=cfg.max_blocks)
        times.append(r.seconds_to_solution if r.plan else r.seconds)
    times.sort()
    return {
        "setup": setup, "gap": gap, "solved": r.plan is not None,
        "blocks": r.plan.n_blocks if r.plan else None, "nodes": r.nodes, "lp": r.lp_solves,
        "seconds": statistics.median(times), "seconds_p90": times[min(len(times) - 1, int(0.9 * len(times)))],
        "attempts": len(r.attempts), "backtracks": sum(a.backtracks for a in r.attempts),
        "best_dstar": min(a.best_dstar for a in r.attempts),
        "max_force": max(a.max_robot_force for a in r.attempts),
    }


def reference(setup: str, gap: int, budget: float) -> int | None:
    """Fewest blocks found by beam searches of growing width with backtracking within ``budget`` s."""
    cfg = de.make_config(setup)
    task = cfg.layout.make(gap)
    t0 = time.perf_counter()
    best: int | None = None
    for width in (24, 48, 96, 192):
        for entry in (0, 3):
            left = budget - (time.perf_counter() - t0)
            if left <= 0:
                return best
            h = PORTFOLIO[entry][0]
            res = BeamSearch(cfg.block_shapes, "last", width, 12, cfg.max_blocks, h, 0, task.start_ground,
                             backtracks=64).search(task.structure, left)
            if isinstance(res, Plan) and (best is None or res.n_blocks < best):
                best = res.n_blocks
    return best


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
    ap.add_argument("--repeat", type=int, default=1, help="runs per gap for the time's median and p90")
    ap.add_argument("--reference", action="store_true", help="also the fewest blocks of a 10x longer search")
    ap.add_argument("--ablation", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    print(f"# drystone bench_plan: {args.algorithm}, last-block mode, budget {args.budget:.0f} s per gap, "
          f"{args.repeat} run(s) per gap, {platform.machine()}, python {platform.python_version()}")
    print(f"{'setup':<7} {'gap':>3} {'solved':>6} {'blocks':>6} {'ref':>4} {'nodes':>6} {'LP':>7} {'time s':>7} "
          f"{'p90 s':>6} {'tries':>5} {'backtr':>6} {'best d*':>7} {'max F':>7} | {'before: blocks':>14} {'LP':>6} {'s':>6}")
    rows = []
    for setup in args.setups.split(","):
        for gap in GAPS[setup]:
            r = row(setup, gap, args.budget, args.algorithm, args.repeat)
            if args.reference:
                r["reference_blocks"] = reference(setup, gap, max(5.0, 10 * float(r["seconds"])))  # type: ignore[arg-type]
            rows.append(r)
            pb, plp, ps = PREVIOUS.get((setup, gap), (None, None, None))
            print(f"{setup:<7} {gap:>3} {r['solved']!s:>6} {r['blocks']!s:>6} {r.get('reference_blocks', '-')!s:>4} "
                  f"{r['nodes']:>6} {r['lp']:>7} {r['seconds']:7.2f} {r['seconds_p90']:6.2f} {r['attempts']:>5} "
                  f"{r['backtracks']:>6} {r['best_dstar']:7.2f} {r['max_force']:7.1f} | {pb!s:>14} {plp!s:>6} {ps!s:>6}",
                  flush=True)
    secs = sorted(float(r["seconds"]) for r in rows)  # type: ignore[arg-type]
    if secs:
        print(f"# time to plan over the gaps: median {statistics.median(secs):.2f} s, "
              f"p90 {secs[min(len(secs) - 1, int(0.9 * len(secs)))]:.2f} s, max {secs[-1]:.2f} s")
    abl = ablation(min(args.budget, 30.0)) if args.ablation else []
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "ablation": abl}, fh, indent=1)


if __name__ == "__main__":
    main()
