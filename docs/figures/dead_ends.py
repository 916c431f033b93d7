"""Where a recorded episode went wrong: the last state from which the planner still finishes the bridge.

    drystone eval CHECKPOINT --gaps 13-19 --episodes 1 --record DIR     # the greedy episodes that failed
    python docs/figures/dead_ends.py DIR/*greedy*.json [--budget 20] [--json out.json]

For each episode file (``drystone.episode/1``, centralized, last-block mode) the episode is replayed
and the portfolio planner (``drystone.plan.plan``, the labeller of expert iteration) is run from the
state after each of its first k blocks, k = 0 … n − 1 (holds included; the robot whose turn it is acts
first; the start ground is the last ground, as in exp 5.1 and 5.3).  The table gives the blocks the episode laid (``h`` hexagon, ``r`` / ``l`` / ``n`` the links
``linkr`` / ``linkl`` / ``linkh``) with the highest lattice row each reaches, and per k whether a plan was
found (``+`` and the planner's continuation, ``·`` none within the budget).  The block after the last
``+`` is where the episode left every bridge the planner can find: the policy's mistake, which may lie
several blocks before the state that fell.  docs/results.md uses it for the generalisation probes.
"""

from __future__ import annotations

import argparse
import json
import time

import drystone.envs as de
from drystone.game.replay import replay
from drystone.plan import plan
from drystone.sim.episode_file import load_episode

LETTER = {"hexagon": "h", "linkr": "r", "linkl": "l", "linkh": "n"}


def _letters(blocks: object) -> str:
    return "".join(LETTER.get(b.shape.name, "?") for b in blocks)  # type: ignore[attr-defined]


def dead_end(path: str, setup: str, budget: float) -> dict[str, object]:
    """The episode in ``path`` and, for every prefix, the planner's continuation (see the docstring)."""
    cfg = de.make_config(setup)
    spec = load_episode(path)
    frames = replay(spec, strict=False).frames
    final = frames[-1].structure
    placed = [a.placement for a in spec.actions if a.placement is not None]  # the last may be the one that fell
    letters = "".join(LETTER.get(p.shape.name, "?") for p in placed)
    rows = [int(b.cells[:, 1].max()) for b in final.blocks] + [
        int(p.shape.cells[:, 1].max()) + p.offset[1] for p in placed[final.n_blocks:]]
    start_ground = final.n_grounds - 1
    prefixes: list[dict[str, object]] = []
    seen: set[int] = set()
    for fr in frames:
        s = fr.structure
        if s.n_blocks in seen:
            continue
        seen.add(s.n_blocks)
        t0 = time.perf_counter()
        res = plan(s, cfg.block_shapes, start_ground=start_ground, budget=budget, max_blocks=cfg.max_blocks,
                   robot=s.n_blocks % final.physics.robots)
        rest = res.plan.structure.blocks[s.n_blocks:] if res.plan is not None else []
        prefixes.append({"k": s.n_blocks, "plan": res.plan is not None, "continuation": _letters(rest),
                         "continuation_rows": [int(b.cells[:, 1].max()) for b in rest],
                         "seconds": round(time.perf_counter() - t0, 2)})
    viable = [p["k"] for p in prefixes if p["plan"]]
    return {"file": path, "gap": spec.meta.get("gap"), "outcome": spec.meta.get("outcome"), "blocks": letters,
            "rows": rows, "prefixes": prefixes, "last_viable": max(viable) if viable else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("episodes", nargs="+", help="episode files (drystone eval --record)")
    ap.add_argument("--setup", default="exp5.3", help="the setup the episodes were played on (its block types)")
    ap.add_argument("--budget", type=float, default=20.0, help="planner seconds per state (default 20)")
    ap.add_argument("--json")
    args = ap.parse_args()
    out = []
    print("| gap | outcome | blocks (rows) | plans from the state after k blocks | last state with a plan |")
    print("|---:|---|---|---|---:|")
    for path in args.episodes:
        r = dead_end(path, args.setup, args.budget)
        out.append(r)
        cells = " ".join(f"{p['k']}{'+' + p['continuation'] if p['plan'] else '·'}"
                         for p in r["prefixes"])  # type: ignore[union-attr]
        rows = ",".join(str(v) for v in r["rows"])  # type: ignore[union-attr]
        print(f"| {r['gap']} | {r['outcome']} | `{r['blocks']}` ({rows}) | {cells} | {r['last_viable']} |", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
