"""Benchmark of ``drystone check`` on many structure files (issue 14, "Speed where users wait").

Files: random thesis-setup episodes on the exp-5.3 layout (30×20 grid, wide ground + triangle, gaps
1–19, μ = 0.7, hexagons and links, robots alternating, "last block" mode): at every step the acting
robot lets go of its block (leave check: one LP) and a uniformly drawn fitting placement against the
last block is added and held by that robot; with a per-episode chance the robot first tries a few
draws for one after which the structure still stands (so episodes reach 1–15 blocks).  An episode ends
when a leave check fails (the file is the state that falls, or with some chance the state before it),
when the grounds are connected, when nothing fits, or at 30 blocks.  Each episode's last state is
written as a ``drystone.structure/1`` file (``structure_to_dict``) in a temporary folder; the files are
the same for the same seed (seed 0: 1000 files, 3827 blocks, 48 % unstable).

Timed, each ``--repeats`` times (median and 90th percentile of the repeats):
  check     — all files in one process through the ``drystone check --json`` command function
              (``cmd_check``, stdout to a null sink), after one untimed warm-up pass, without
              failure points (the default; ``--no-failure-points`` on trees that named them by
              default) and with ``--failure-points``;
  cli       — one ``drystone check --json FILE...`` subprocess over all files without failure
              points (what a user waits for, with the interpreter start and imports);
  phases    — read + JSON decode, ``parse_structure``, ``build``, the stability LP (with forces),
              the failure points of the unstable structures (soft LP), each summed over all files;
  place     — ``Structure.place`` of the 30th block on a 29-block structure (per call, ms), as an
              episode does it (the parent's LP arrays grow in place) and as a sibling (a search
              branching: the arrays are copied); ``fileio.build`` of a 30-block file, per block.

``--against SRC`` runs the same measurements on another source tree first (``PYTHONPATH=SRC``, e.g.
``git worktree add /tmp/base 8e46ce4`` and ``--against /tmp/base/src``) and prints both, with the ratio
old/new; the verdicts of both trees (with failure points) are compared line by line.  ``--cpu`` times the in-process parts
with the process's CPU time instead of the wall clock (steadier on a shared machine).

Usage: python benchmarks/bench_check.py [--files 1000] [--repeats 5] [--seed 0] [--against SRC] [--cpu]
           [--no-cli] [--json out.json]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from drystone.sim import Physics, StaticsSolver, Structure, catalogue, feasible_placements, fileio
from drystone.tasks.layouts import RandomGap

SHAPES = [catalogue(n) for n in ("hexagon", "linkr", "linkl", "linkh")]
LAYOUT = RandomGap(30, 20, (1, 19), Physics(friction=0.7))  # exp 5.3 (make_config("exp5.3").layout)
MAX_BLOCKS = 30
CLOCK = time.perf_counter
"""Clock of the in-process timings (``--cpu``: ``time.process_time``)."""
SKILL = 0.7
"""Largest chance per step that a robot tries (up to TRIES draws) for a placement that stands."""
TRIES = 6
FALLEN = 0.55
"""Chance that the file of an episode that fell is the state that falls (else the one before it)."""


def random_episode(rng: np.random.Generator, solver: StaticsSolver) -> Structure:
    """The last state of one random exp-5.3 episode (see the module docstring)."""
    task = LAYOUT.sample(rng)
    s = task.structure
    last = task.start_ground
    skill = SKILL * rng.random()  # how often the episode's robot avoids a placement that falls
    for step in range(MAX_BLOCKS):
        robot = step % 2
        released = s.release(robot)
        if s.holds[robot] >= 0 and not released.is_stable(solver):
            return released if rng.random() < FALLEN else s
        fp = feasible_placements(released, SHAPES, supports=[last])
        if len(fp) == 0:
            return s
        order = rng.permutation(len(fp))
        q = int(order[0])
        if rng.random() < skill:
            for cand in order[:TRIES].tolist():
                trial = released.place(SHAPES[int(fp.shape[cand])], tuple(int(v) for v in fp.offset[cand]), held_by=robot)
                if trial.structure.release(1 - robot).is_stable(solver):
                    q = cand
                    break
        off = (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
        s = released.place(SHAPES[int(fp.shape[q])], off, held_by=robot).structure
        last = len(s.elements) - 1
        if s.connected:
            return s
    return s


def grow(rng: np.random.Generator, n_blocks: int) -> tuple[Structure, list[tuple[int, tuple[int, int], int]]]:
    """A start structure and ``n_blocks`` random low placements (shape index, offset, robot) against
    any element, robots alternating (for timing ``place``; stability is not asked)."""
    start = LAYOUT.sample(rng).structure
    s = start
    steps = []
    for n in range(n_blocks):
        robot = n % 2
        fp = feasible_placements(s, SHAPES)
        q = int(np.argmin(fp.offset[:, 1] + 6.0 * rng.random(len(fp))))
        off = (int(fp.offset[q, 0]), int(fp.offset[q, 1]))
        steps.append((int(fp.shape[q]), off, robot))
        s = s.place(SHAPES[int(fp.shape[q])], off, held_by=robot).structure
    return start, steps


def generate(folder: Path, n_files: int, seed: int) -> tuple[list[str], dict[str, float]]:
    """Write ``n_files`` episode files into ``folder``; returns their paths and summary statistics."""
    rng = np.random.default_rng(seed)
    solver = StaticsSolver()
    paths, sizes, unstable = [], [], 0
    for i in range(n_files):
        s = random_episode(rng, solver)
        p = folder / f"{i:04d}.json"
        p.write_text(json.dumps(fileio.structure_to_dict(s)))
        paths.append(str(p))
        sizes.append(s.n_blocks)
        unstable += not s.is_stable(solver)
    return paths, {
        "files": n_files, "blocks": int(sum(sizes)), "max_blocks": int(max(sizes)),
        "unstable": unstable / n_files,
    }


def _check_namespace(paths: list[str], failure_points: bool) -> argparse.Namespace:
    # both spellings: this tree reads ``failure_points`` (off by default), older trees
    # ``no_failure_points`` (failure points named by default)
    return argparse.Namespace(files=paths, json=True, failure_points=failure_points,
                              no_failure_points=not failure_points)


def has_no_failure_points() -> bool:
    """Whether this tree's ``drystone check`` has ``--no-failure-points``."""
    import inspect

    return "failure_points" in inspect.signature(fileio.verdict).parameters


def time_check(paths: list[str], repeats: int, failure_points: bool) -> list[float]:
    """Seconds of ``cmd_check`` over all files, per repeat (after one warm-up pass)."""
    from drystone.commands.check import cmd_check

    out: list[float] = []
    for r in range(repeats + 1):
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
            t0 = CLOCK()
            cmd_check(_check_namespace(paths, failure_points))
            dt = CLOCK() - t0
        if r:
            out.append(dt)
    return out


def check_output(paths: list[str]) -> str:
    """The ``cmd_check`` JSON Lines of all files, file names relative to their folder (to compare
    verdicts between trees)."""
    from drystone.commands.check import cmd_check

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        cmd_check(_check_namespace(paths, failure_points=True))
    return buf.getvalue().replace(str(Path(paths[0]).parent) + os.sep, "") if paths else ""


def time_cli(paths: list[str], repeats: int) -> list[float]:
    """Seconds of one ``python -m drystone check --json --no-failure-points FILE...`` subprocess (what a
    user waits for by default since failure points are asked for; older trees named them unless
    told not to), per repeat."""
    flags = ["--no-failure-points"] if has_no_failure_points() else []
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "drystone", "check", "--json", *flags, *paths],
            check=True, stdout=subprocess.DEVNULL, env=os.environ.copy(),
        )
        out.append(time.perf_counter() - t0)
    return out


def time_phases(paths: list[str], repeats: int) -> dict[str, list[float]]:
    """Per repeat, seconds summed over all files of each phase of a check."""
    from drystone.commands.check import read_text
    from drystone.sim.structure import default_solver

    clock = CLOCK
    phases: dict[str, list[float]] = {"read+json": [], "parse": [], "build": [], "lp": [], "failure_points": []}
    for r in range(repeats + 1):
        acc = dict.fromkeys(phases, 0.0)
        solver = default_solver()
        for p in paths:
            t0 = clock()
            data = json.loads(read_text(p))
            t1 = clock()
            spec = fileio.parse_structure(data)
            t2 = clock()
            s = fileio.build(spec).structure
            t3 = clock()
            acc["read+json"] += t1 - t0
            acc["parse"] += t2 - t1
            acc["build"] += t3 - t2
            if s is None:
                continue
            res = s.stability(solver, forces=True)
            t4 = clock()
            acc["lp"] += t4 - t3
            if not res.stable:
                s.failure_points(solver)
                acc["failure_points"] += clock() - t4
        if r:
            for k, v in acc.items():
                phases[k].append(v)
    return phases


def time_place(seed: int, episodes: int, repeats: int) -> dict[str, list[float]]:
    """Per-call seconds of ``place`` of the 30th block on a 29-block structure, as an episode does it
    (the parent's LP arrays are extended in place) and as a search does it (a sibling of a placed
    child: the arrays are copied), and of ``fileio.build`` of a 30-block file per block."""
    rng = np.random.default_rng(seed + 1)
    clock = CLOCK
    place: list[float] = []
    sibling: list[float] = []
    build: list[float] = []
    for _ in range(episodes):
        start, steps = grow(rng, MAX_BLOCKS)
        t, off, robot = steps[-1]
        for _ in range(repeats):
            s = start
            for tt, o, r in steps[:-1]:
                s = s.place(SHAPES[tt], o, held_by=r).structure
            t0 = clock()
            full = s.place(SHAPES[t], off, held_by=robot).structure
            t1 = clock()
            s.place(SHAPES[t], off, held_by=robot)
            t2 = clock()
            place.append(t1 - t0)
            sibling.append(t2 - t1)
        spec = fileio.parse_structure(fileio.structure_to_dict(full))
        for _ in range(repeats):
            t0 = clock()
            fileio.build(spec)
            build.append((clock() - t0) / MAX_BLOCKS)
    return {"place": place, "place_sibling": sibling, "build_per_block": build}


def measure(files: int, repeats: int, seed: int, cli: bool) -> dict[str, Any]:
    """Every measurement, as a JSON-able dict (also run in a subprocess for ``--against``)."""
    with tempfile.TemporaryDirectory(prefix="bench_check_") as tmp:
        paths, stats = generate(Path(tmp), files, seed)
        result: dict[str, Any] = {"stats": stats, "times": {}}
        times = result["times"]
        times["check"] = time_check(paths, repeats, failure_points=True)
        if has_no_failure_points():
            times["check_no_fp"] = time_check(paths, repeats, failure_points=False)
        if cli:
            times["cli"] = time_cli(paths, max(1, repeats // 2))
        times.update(time_phases(paths, max(1, repeats // 2)))
        times.update(time_place(seed, 20, 10))
        result["verdicts"] = check_output(paths)
    import drystone

    result["source"] = str(Path(drystone.__file__).parent)
    return result


def _summary(v: list[float], scale: float) -> tuple[float, float]:
    return statistics.median(v) * scale, float(np.percentile(v, 90)) * scale


ROWS: tuple[tuple[str, str, float], ...] = (
    ("check_no_fp", "check --json, 1 process (s)", 1.0),
    ("check", "  with --failure-points (s)", 1.0),
    ("cli", "drystone check subprocess (s)", 1.0),
    ("read+json", "  read + JSON (s)", 1.0),
    ("parse", "  parse_structure (s)", 1.0),
    ("build", "  build (s)", 1.0),
    ("lp", "  stability LP (s)", 1.0),
    ("failure_points", "  failure points (s)", 1.0),
    ("place", "Structure.place, 30th block (ms)", 1e3),
    ("place_sibling", "  the same, as a sibling (ms)", 1e3),
    ("build_per_block", "build, 30 blocks, per block (ms)", 1e3),
)


def print_table(new: dict[str, Any], old: dict[str, Any] | None) -> None:
    st = new["stats"]
    print(
        f"# drystone bench_check: {st['files']} files, {st['blocks']} blocks (max {st['max_blocks']}), "
        f"{st['unstable']:.0%} unstable; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, python {platform.python_version()}"
    )
    if old is not None:
        same = old["verdicts"] == new["verdicts"]
        print(f"# old: {old['source']}; new: {new['source']}; verdicts identical: {same}")
        header = f"| {'measure':<34} | {'old med':>8} | {'old p90':>8} | {'new med':>8} | {'new p90':>8} | {'old/new':>7} |"
    else:
        header = f"| {'measure':<34} | {'median':>8} | {'p90':>8} |"
    print(header)
    print("|" + "|".join("-" * (len(c)) for c in header.split("|")[1:-1]) + "|")
    for key, label, scale in ROWS:
        if key not in new["times"]:
            continue
        med, p90 = _summary(new["times"][key], scale)
        if old is not None and key in old["times"]:
            omed, op90 = _summary(old["times"][key], scale)
            print(f"| {label:<34} | {omed:8.3f} | {op90:8.3f} | {med:8.3f} | {p90:8.3f} | {omed / med:7.2f} |")
        else:
            print(f"| {label:<34} | {med:8.3f} | {p90:8.3f} |")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", type=int, default=1000, help="number of structure files (default 1000)")
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats of the whole check (default 5)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the episodes (default 0)")
    ap.add_argument("--no-cli", action="store_true", help="skip the subprocess run of drystone check")
    ap.add_argument("--cpu", action="store_true", help="time the in-process parts in CPU seconds, not wall-clock")
    ap.add_argument("--against", metavar="SRC", help="also measure the source tree SRC (PYTHONPATH=SRC) first")
    ap.add_argument("--json", help="also write every sample as JSON")
    ap.add_argument("--raw", action="store_true", help=argparse.SUPPRESS)  # subprocess mode of --against
    args = ap.parse_args(argv)
    global CLOCK
    if args.cpu:
        CLOCK = time.process_time
    run: Callable[[], dict[str, Any]] = lambda: measure(args.files, args.repeats, args.seed, not args.no_cli)
    if args.raw:
        json.dump(run(), sys.stdout)
        return
    old = None
    if args.against:
        env = {**os.environ, "PYTHONPATH": os.path.abspath(args.against)}
        cmd = [sys.executable, os.path.abspath(__file__), "--raw", "--files", str(args.files),
               "--repeats", str(args.repeats), "--seed", str(args.seed)] + (["--no-cli"] if args.no_cli else []) + (
                   ["--cpu"] if args.cpu else [])
        old = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout)
    new = run()
    print_table(new, old)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"new": new, "old": old}, fh, indent=1)


if __name__ == "__main__":
    main()
