"""The shape of the planner's bridge for every gap of exp 5.3: how high it rises and how long it descends.

    python docs/figures/bridge_shapes.py [--setup exp5.3] [--budget 60] [--json out.json]

For each gap the portfolio planner (``drystone.plan.plan``, the planner that labels expert iteration's
states) plans from the empty task; the plan's blocks are read in placement order and the table gives:

* ``blocks`` — blocks in the plan;
* ``peak row`` — the highest lattice row any block reaches (its cells' largest ``y``);
* ``rise`` / ``descent`` — blocks before and after the first block that reaches it;
* ``peak → edge`` — columns from the peak block's nearest cell to the edge of the ground it lands on
  (the ground the plan does not start from), i.e. how far away the landing edge is when the descent
  begins;
* ``blocks`` as letters: ``h`` hexagon, ``r`` / ``l`` / ``n`` the links ``linkr`` / ``linkl`` / ``linkh``.

docs/results.md uses it to say what a policy trained on gaps 1–12 has never seen on gaps 13–19.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import drystone.envs as de
from drystone.plan import plan
from drystone.tasks.layouts import gap_range

LETTER = {"hexagon": "h", "linkr": "r", "linkl": "l", "linkh": "n"}


def shape_row(setup: str, gap: int, budget: float) -> dict[str, object]:
    """The plan of ``gap`` on ``setup`` and its shape (see the module docstring)."""
    cfg = de.make_config(setup)
    task = cfg.layout.make(gap)
    res = plan(task.structure, cfg.block_shapes, start_ground=task.start_ground, budget=budget,
               max_blocks=cfg.max_blocks)
    if res.plan is None:
        return {"gap": gap, "solved": False}
    s = res.plan.structure
    tops = [int(b.cells[:, 1].max()) for b in s.blocks]
    peak = int(np.argmax(tops))
    if s.n_grounds != 2:
        raise ValueError(f"{setup}: the table is for tasks with two grounds, not {s.n_grounds}")
    start_cells = s.grounds[task.start_ground % 2].cells
    land = s.grounds[1 - task.start_ground % 2].cells
    # the landing ground's edge: its cell nearest to the start ground, in columns
    towards = 1 if float(np.mean(start_cells[:, 0])) > float(np.mean(land[:, 0])) else -1
    edge = int(land[:, 0].max()) if towards > 0 else int(land[:, 0].min())
    px = s.blocks[peak].cells[:, 0]
    gap_to_edge = int(px.min()) - edge if towards > 0 else edge - int(px.max())
    return {
        "gap": gap, "solved": True, "blocks": len(tops), "peak_row": max(tops), "rise": peak,
        "descent": len(tops) - 1 - peak, "peak_to_edge": gap_to_edge,
        "letters": "".join(LETTER.get(b.shape.name, "?") for b in s.blocks), "tops": tops,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--setup", default="exp5.3")
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--json")
    args = ap.parse_args()
    gaps = gap_range(de.make_config(args.setup).layout)
    if gaps is None:
        raise SystemExit(f"bridge_shapes.py: {args.setup} has no gaps; use exp5.1, exp5.2, exp5.3 or quick")
    lo, hi = gaps
    rows = []
    print("| gap | blocks | peak row | rise | descent | peak → edge (columns) | blocks in order |")
    print("|---:|---:|---:|---:|---:|---:|---|")
    for gap in range(lo, hi + 1):
        r = shape_row(args.setup, gap, args.budget)
        rows.append(r)
        if not r["solved"]:
            print(f"| {gap} | no plan | | | | | |", flush=True)
            continue
        print(f"| {gap} | {r['blocks']} | {r['peak_row']} | {r['rise']} | {r['descent']} | {r['peak_to_edge']} | "
              f"`{r['letters']}` |", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
