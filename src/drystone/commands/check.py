"""``drystone check``: the verdict of structure files (collision, bounds, stability, connection)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TextIO

from drystone.threads import available_cores

CHECK_HELP = """\
Check structure files: collision, bounds, static stability (the equilibrium LP) and connection.

File format (drystone.structure/1, JSON):

  {"format": "drystone.structure/1",
   "grid": [W, H],
   "physics": {"friction": 0.5, "kernel": 0.2, "density": 1.0, "robots": 2,
               "robot_max_force": 1000.0, "robot_max_torque": 0.0},   (every key optional)
   "grounds": [{"cells": [[x, y, r], ...]}, ...],                      (order = region id)
   "blocks":  [{"shape": "hexagon", "cells": [[x, y, r], ...], "held_by": 0}, ...]}   (optional)

  A cell is [x, y, r]: r = 0 an up triangle, r = 1 a down triangle hanging below lattice line y;
  the grid holds 0 <= x < W, 0 <= y < H.  Blocks are listed in placement order.  "shape" is one of
  hexagon, linkr, linkl, linkh, triangle_up, triangle_down (the cells must be that shape, translated,
  in any order) or absent for a custom block (any edge-connected set of cells).  A ground is any
  non-empty set of cells.  "held_by" is a robot index below "robots"; each robot holds at most one
  block.  A block may carry its own "friction".  "robot_max_force" is one number (the bound on |Fx|
  and |Fy|) or a pair [Fx_max, Fy_max]; "robot_max_torque" bounds |M|.  Without "blocks" (or with
  "blocks": []) the file describes the grounds alone: a verdict like any other ("stable, not
  connected" for two grounds; the human-readable line says "no blocks"), not an error.  A key that is
  not in the format (a typo such as "block") is an error.

  FILE may be - for standard input.  Files are UTF-8, with or without a byte-order mark.

Verdict (--json prints one object per file; several files give JSON Lines with a "file" key):

  {"collision": bool, "out_of_bounds": bool,
   "stable": bool | null,      (LP feasible with the holds in the file; null on collision/out of bounds)
   "connected": bool | null,   (all grounds joined through blocks; corner contact counts)
   "robots": [{"robot": n, "block": i, "force": [fx, fy], "torque": m}, ...],
   "failure_points": [{"block": i, "point": [x, y], "kind": "tension|friction|robot_force|robot_torque|unsupported",
                       "amount": a}, ...]}   (soft LP, only for an unstable structure
                                            checked with --failure-points; null without it)

Exit status: 0 when every file is well-formed (an unstable or colliding structure is a verdict,
not an error); 2 when a file is malformed (bad JSON, unknown shape, cells that do not match the
shape, a robot index out of range, two blocks held by one robot, ...), with a one-line message; with
several files a malformed one gets {"file": ..., "error": "..."} and the others are still checked;
1 when the LP solver fails.
"""


def read_text(name: str) -> str:
    """The text of file ``name`` (``-``: standard input), UTF-8 with or without a byte-order mark.

    Raises:
        OSError: the file cannot be read.
        UnicodeDecodeError: the file is not UTF-8.
    """
    if name == "-":
        return sys.stdin.buffer.read().decode("utf-8-sig")
    with open(name, encoding="utf-8-sig") as fh:
        return fh.read()


def read_json(name: str) -> Any:
    """The JSON value of file ``name`` (``-``: standard input; UTF-8, a byte-order mark allowed).

    Raises:
        ValueError: the file cannot be read or is not JSON, with a one-line message that starts with
            ``name``.
    """
    try:
        return json.loads(read_text(name))
    except (OSError, UnicodeDecodeError) as exc:
        msg = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ValueError(f"{name}: {msg}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise ValueError(f"{name}: not valid input: the JSON is nested too deeply") from None


def _human(name: str, v: dict[str, Any], out: TextIO, n_blocks: int) -> None:
    if v["collision"] or v["out_of_bounds"]:
        what = " and ".join(
            w for w, flag in (("collision", v["collision"]), ("out of bounds", v["out_of_bounds"])) if flag
        )
        out.write(f"{name}: invalid placement ({what}); stability not checked\n")
        return
    if v.get("error"):
        out.write(f"{name}: {v['error']}\n")
        return
    state = "stable" if v["stable"] else "UNSTABLE"
    conn = "connected" if v["connected"] else "not connected"
    out.write(f"{name}: {state}, {conn}" + (" (no blocks: the grounds alone)" if n_blocks == 0 else "") + "\n")
    for r in v["robots"]:
        if r["force"] is None:
            out.write(f"  robot {r['robot']} holds block {r['block']}\n")
        else:
            fx, fy = r["force"]
            out.write(
                f"  robot {r['robot']} holds block {r['block']}: force ({fx:.3f}, {fy:.3f}), "
                f"torque {r['torque']:.3f}\n"
            )
    if not v["stable"] and v["failure_points"] is None:
        again = "-" if name == "<stdin>" else shlex.quote(name)
        out.write(f"  (where it fails: drystone check --failure-points {again})\n")
    for f in v["failure_points"] or ():
        x, y = f["point"]
        out.write(f"  failure: block {f['block']} {f['kind']} at ({x:.3f}, {y:.3f}), {f['amount']:.3f}\n")


def _episode_message(text: str, shown: str) -> str | None:
    """What to tell a user who gave ``check`` the episode file ``shown`` (``None``: ``text`` is not one)."""
    from drystone.sim.episode import EPISODE_FORMAT

    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        return None
    if not (isinstance(data, dict) and data.get("format") == EPISODE_FORMAT):
        return None
    return (f"an episode ({EPISODE_FORMAT}), not a structure: `drystone render {shown} -o OUT.png` "
            "replays it, checking every step, and draws its last state")


_SEEN_MAX = 4096
"""Most distinct file texts whose verdicts one ``drystone check`` keeps for files with the same text."""

_AHEAD = 64
"""Most files read and built ahead of the one whose verdict is printed next (two threads)."""


_Queued = tuple[Future[dict[str, Any]], int] | str
"""A file waiting to be printed: its verdict (to come) and number of blocks, or its error message."""


def _ready(item: _Queued) -> bool:
    """Whether a queued file's line can be printed now (an error, or a verdict already solved)."""
    return isinstance(item, str) or item[0].done()


def cmd_check(args: argparse.Namespace) -> int:
    """``drystone check FILE...``: print each file's verdict; returns the exit status (0; 1 the solver
    failed; 2 a file is malformed).

    With several files and more than one core, the files are read, parsed and built in this thread
    while a second thread solves their LPs (HiGHS runs without the interpreter lock), at most
    :data:`_AHEAD` files ahead; the output is the same, in the same order.
    """
    from drystone.sim.fileio import StructureFileError, build, judge, loads_structure

    several = len(args.files) > 1
    fp = bool(getattr(args, "failure_points", False))
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="drystone-check") if several and available_cores() > 1 else None
    # A verdict is a function of the file's text: files with the same text (episode logs repeat
    # states) are parsed, built and solved once.
    seen: dict[str, _Queued] = {}
    queue: deque[tuple[str, _Queued]] = deque()  # what is still to print, in file order
    status = 0

    def emit() -> None:
        nonlocal status
        shown, item = queue.popleft()
        if isinstance(item, str):
            status = 2
            if args.json and several:
                print(json.dumps({"file": shown, "error": item}))
            else:
                print(f"drystone check: {shown}: {item}", file=sys.stderr)
            return
        v, n_blocks = item[0].result(), item[1]
        if "error" in v:
            status = max(status, 1)
        if args.json:
            print(json.dumps({"file": shown, **v} if several else v))
        else:
            _human(shown, v, sys.stdout, n_blocks=n_blocks)

    try:
        for name in args.files:
            shown = "<stdin>" if name == "-" else name
            text = ""
            try:
                text = read_text(name)
                hit = seen.get(text)
                if hit is None:
                    spec = loads_structure(text)
            except (OSError, UnicodeDecodeError, StructureFileError) as exc:
                msg = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
                if isinstance(exc, StructureFileError):
                    msg = _episode_message(text, shown) or msg
                queue.append((shown, msg))
            else:
                if hit is None:
                    built = build(spec)
                    job: Future[dict[str, Any]]
                    if pool is not None:
                        job = pool.submit(judge, built, None, fp)
                    else:  # one thread: solved now, handed on as a finished future
                        job = Future()
                        job.set_result(judge(built, None, fp))
                    hit = (job, len(spec.blocks))
                    if len(seen) >= _SEEN_MAX:
                        del seen[next(iter(seen))]
                    seen[text] = hit
                queue.append((shown, hit))
            # print what is ready (streaming, in order); wait only when the window is full
            while queue and (len(queue) > _AHEAD or _ready(queue[0][1])):
                emit()
        while queue:
            emit()
    except KeyboardInterrupt:
        # the files read before the interruption are printed, in order (their LPs are submitted and
        # take milliseconds), before it is reported
        while queue:
            emit()
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return status


def add_commands(subparsers: Any) -> None:
    """Register ``check`` on the ``drystone`` parser's subcommands (an ``argparse`` subparsers object)."""
    check = subparsers.add_parser(
        "check", help="check structure files (stability, collision, connection)",
        description=CHECK_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    check.add_argument("files", nargs="+", metavar="FILE", help="drystone.structure/1 JSON files (- for standard input)")
    check.add_argument("--json", action="store_true", help="print the verdict as JSON (JSON Lines for several files)")
    fp = check.add_mutually_exclusive_group()
    fp.add_argument(
        "--failure-points", action="store_true",
        help="name where each unstable structure fails (the soft LP of the thesis, section 2.2.8: about half "
        "the time of checking an unstable structure); without it \"failure_points\" is null for them",
    )
    fp.add_argument(
        "--no-failure-points", action="store_false", dest="failure_points",
        help="the default: no failure points (kept for scripts written when they were named by default)",
    )
    check.set_defaults(func=cmd_check)


__all__ = ["CHECK_HELP", "add_commands", "cmd_check"]
