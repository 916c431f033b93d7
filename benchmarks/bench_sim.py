"""Benchmark of the simulator's hot paths (issue: simulator core; DESIGN.md §6).

Episodes on the exp-5.3 grid (30×20, hexagons and links, wide ground + triangle) grow to 60 blocks:
at every step the acting robot releases its block (leave check: one LP), a new block is placed and
held by it, and connection is tested (plus the all-release LP when connected).  The placements are
chosen beforehand by a separate solver, preferring low ones after which the structure stands (as in
an episode that goes on), so the timed solver sees exactly the sequence an environment would.
"stable" is the fraction of timed leave checks that found the structure standing.

Reported per structure size n (blocks before the step), over all episodes:
  check  — `Structure.release(r).stability()` on a solver warm from the previous step;
  bare   — the HiGHS `run()` alone on the same, identically warm-started LP (a second solver);
  ratio  — check / bare (median of per-step ratios);
  step   — release + leave check + place + connection (+ success LP);
  mask   — the "any support" feasible-placement set of the four block types, colliding ones removed;
  linprog — (with --linprog, needs scipy) the same LP through scipy.optimize.linprog(method="highs"),
           the thesis code's route, from sparse matrices built beforehand (the call alone is timed).

Usage: python benchmarks/bench_sim.py [--episodes 40] [--linprog] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from drystone.sim import Physics, StaticsSolver, Structure, catalogue, feasible_placements

SIZES = (1, 5, 10, 20, 30, 60)
SHAPES = [catalogue(n) for n in ("hexagon", "linkr", "linkl", "linkh")]
WIDTH, HEIGHT = 30, 20


def layout(gap: int) -> Structure:
    s = Structure.empty(WIDTH, HEIGHT, Physics(friction=0.7))
    s = s.add_ground([(i, 0, 1) for i in range(WIDTH - gap - 1)])
    return s.add_ground([(WIDTH - 1, 0, 1)])


def plan_episode(rng: np.random.Generator, n_blocks: int) -> tuple[Structure, list[tuple[int, int, tuple[int, int]]]]:
    """Choose ``n_blocks`` placements (robot, shape index, offset) with a separate solver.

    Episodes that a learner would see only go on while every leave check passes, so the planner
    prefers low placements after which the structure stands on its own, then ones after which it
    stands with only the newest block held, and takes a random one when neither exists.
    """
    solver = StaticsSolver()
    start = layout(int(rng.integers(1, 20)))
    s = start
    steps = []
    for n in range(n_blocks):
        robot = n % 2
        released = s.release(robot)
        fp = feasible_placements(released, SHAPES)
        if len(fp) == 0:
            break
        order = np.argsort(fp.offset[:, 1] + 4.0 * rng.random(len(fp)))[:40]
        chosen, fallback = None, None
        for q in order.tolist():
            trial = released.place(SHAPES[int(fp.shape[q])], tuple(int(v) for v in fp.offset[q]), held_by=robot)
            if trial.structure.release_all().stability(solver).stable:
                chosen = q
                break
            if fallback is None and trial.structure.release(1 - robot).stability(solver).stable:
                fallback = q
        q = chosen if chosen is not None else fallback if fallback is not None else int(order[0])
        off = (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
        steps.append((robot, int(fp.shape[q]), off))
        s = released.place(SHAPES[int(fp.shape[q])], off, held_by=robot).structure
    return start, steps


def linprog_time(s: Structure) -> float:
    """Seconds of one scipy ``linprog(method="highs")`` call on the LP of ``s`` (matrices prebuilt)."""
    from scipy.optimize import linprog
    from scipy.sparse import csc_matrix

    from drystone.sim.physics import robot_bounds

    model = s.model
    start, index, value = model.full_matrix(s.holds)
    n = len(start)
    a = csc_matrix((value, index, np.append(start, len(index))), shape=(model.n_rows, n))
    eq = np.isfinite(model.row_lower)
    a_eq, a_ub = a[eq], a[~eq]
    b_eq, b_ub = model.row_lower[eq], model.row_upper[~eq]
    ub = np.concatenate([robot_bounds(s.holds, s.physics), np.full(model.n_cols, np.inf)])
    bounds = np.stack([np.zeros(n), ub], axis=1)
    t0 = time.perf_counter()
    linprog(np.ones(n), A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return time.perf_counter() - t0


def run(episodes: int, seed: int, with_linprog: bool = False) -> dict[int, dict[str, list[float]]]:
    rng = np.random.default_rng(seed)
    samples: dict[int, dict[str, list[float]]] = {
        n: {"check": [], "bare": [], "ratio": [], "step": [], "mask": [], "linprog": []} for n in SIZES
    }
    stable_count = {n: 0 for n in SIZES}
    plans = [plan_episode(rng, max(SIZES) + 1) for _ in range(episodes)]
    clock = time.perf_counter
    for start, steps in plans:
        timed, bare = StaticsSolver(), StaticsSolver()
        s = start
        for robot, t, off in steps:
            n = s.n_blocks
            released = s.release(robot)
            # bare warm-started solve on an identically warm second solver
            bare.load(released.model, released.holds, released.physics)
            t0 = clock()
            bare.run_loaded()
            t_bare = clock() - t0
            # the full step, with the leave check timed inside it
            t0 = clock()
            released = s.release(robot)
            t1 = clock()
            ok = released.stability(timed).stable
            t2 = clock()
            placed = released.place(SHAPES[t], off, held_by=robot).structure
            if placed.connected:
                placed.release_all().stability(timed)
            t3 = clock()
            if placed.connected:  # keep the bare solver in step (untimed)
                bare.load(placed.model, (-1,) * len(placed.holds), placed.physics)
                bare.run_loaded()
            if n in samples:
                d = samples[n]
                d["check"].append(t2 - t1)
                d["bare"].append(t_bare)
                d["ratio"].append((t2 - t1) / t_bare)
                d["step"].append(t3 - t0)
                stable_count[n] += ok
                if with_linprog:
                    d["linprog"].append(linprog_time(released))
                for _ in range(5):
                    t0 = clock()
                    feasible_placements(s, SHAPES)
                    d["mask"].append(clock() - t0)
            s = placed
    for n in SIZES:
        samples[n]["stable_fraction"] = [stable_count[n] / max(1, len(samples[n]["check"]))]
    return samples


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the table as JSON")
    ap.add_argument("--linprog", action="store_true", help="also time scipy's linprog on the same LPs")
    args = ap.parse_args()
    samples = run(args.episodes, args.seed, args.linprog)
    ms = 1e3
    header = (
        f"{'blocks':>6} | {'check med':>9} {'p90':>7} | {'bare med':>8} {'p90':>7} | {'ratio':>5} | "
        f"{'step med':>8} {'p90':>7} | {'mask med':>8} {'p90':>7} | {'n':>4} {'stable':>6}"
        + (f" | {'linprog':>7}" if args.linprog else "")
    )
    print(f"# drystone bench_sim: {args.episodes} episodes, 30x20, hexagons+links, "
          f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    print("# times in ms (median and 90th percentile); ratio = median of check/bare per step")
    print(header)
    print("-" * len(header))
    table = {}
    for n in SIZES:
        d = samples[n]
        if not d["check"]:
            continue
        row = {
            k: (float(np.median(v)) * ms, float(np.percentile(v, 90)) * ms)
            for k, v in d.items() if k not in ("ratio", "stable_fraction") and v
        }
        row["ratio"] = float(np.median(d["ratio"]))
        table[n] = row
        print(
            f"{n:>6} | {row['check'][0]:9.3f} {row['check'][1]:7.3f} | {row['bare'][0]:8.3f} {row['bare'][1]:7.3f} | "
            f"{row['ratio']:5.2f} | {row['step'][0]:8.3f} {row['step'][1]:7.3f} | {row['mask'][0]:8.3f} {row['mask'][1]:7.3f} | "
            f"{len(d['check']):>4} {d['stable_fraction'][0]:6.2f}"
            + (f" | {row['linprog'][0]:7.3f}" if args.linprog else "")
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({str(k): v for k, v in table.items()}, fh, indent=1)


if __name__ == "__main__":
    main()
