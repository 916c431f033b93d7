"""``drystone playground``: build by hand in a browser and see the forces live (a local web server)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

PLAYGROUND_HELP = """\
Start the playground: a local web page to build block structures by hand and watch the simulator's
verdict, the loads, the force arrows, the robots' forces and the failure points change after every
placement.  The page is served from this machine only (loopback) and works offline.

  drystone playground                          a gap of the default setup (exp5.3, gap 3)
  drystone playground --setup exp5.2 --gap 5   a gap of a named setup
  drystone playground examples/episodes/arch-gap3.json   open a structure or an episode file

On the page: pick a block in the palette and a robot, then click a side of a ground or block (the
thesis's relative placement: the new block's side goes against it) or a free cell; [ and ] (or the
mouse wheel) cycle through the ways the block fits there.  Release and stay are robot actions too.
Undo/redo (Ctrl+Z / Ctrl+Y) and the step buttons walk the history; an opened episode is stepped
through frame by frame.  "Finish this bridge" asks the planner to complete the current state within
a small budget and animates the plan; "mask" shows the legal actions of the robot to act.

Files: the page opens and saves drystone.structure/1 and drystone.episode/1 files under --dir only
(default: FILE's folder, else the current folder); paths that lead out of it are refused.  The JSON
API is documented in docs/playground.md.  Ctrl-C stops the server.
"""


def cmd_playground(args: argparse.Namespace) -> int:
    """``drystone playground [FILE]``: serve the page until interrupted; returns the exit status."""
    from drystone.commands.playground_server import Start, is_loopback, serve
    from drystone.envs.registration import SETUPS

    def fail(msg: str) -> int:
        print(f"drystone playground: {msg}", file=sys.stderr)
        return 2

    if args.setup not in SETUPS:
        return fail(f"--setup {args.setup}: unknown setup; known: {', '.join(SETUPS)}")
    if not 0 <= args.port <= 65535:
        return fail(f"--port must be in 0..65535 (0 picks a free port), got {args.port}")
    root = args.dir if args.dir is not None else (args.file.parent if args.file is not None else Path("."))
    if not root.is_dir():
        return fail(f"--dir {root}: not a folder")
    start = Start(setup=args.setup, gap=args.gap)
    if args.file is not None:
        full, base = args.file.resolve(), root.resolve()
        if not full.is_file():
            return fail(f"{args.file}: no such file")
        if not full.is_relative_to(base):
            return fail(f"{args.file} is outside the folder {root}; give --dir a folder that holds it")
        start = Start(path=full.relative_to(base).as_posix(), setup=args.setup, gap=args.gap)
    try:
        server = serve(args.host, args.port, root, start)
    except OSError as exc:
        hint = " (choose another with --port; 0 picks a free one)" if args.port else ""
        return fail(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}{hint}")
    print(f"drystone playground: {server.url} (files under {server.sandbox.root}; Ctrl-C stops)", flush=True)
    if not is_loopback(args.host):
        print(f"drystone playground: warning: --host {args.host} lets other machines open and save files "
              f"under {server.sandbox.root}", file=sys.stderr, flush=True)
    try:
        server.serve_forever(poll_interval=0.25)
    except KeyboardInterrupt:
        print("drystone playground: stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0


def add_commands(subparsers: Any) -> None:
    """Register ``playground`` on the ``drystone`` parser's subcommands (an ``argparse`` subparsers object)."""
    p = subparsers.add_parser(
        "playground", help="build by hand in a browser and see the forces live (a local web server)",
        description=PLAYGROUND_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", nargs="?", type=Path, metavar="FILE",
                   help="a drystone.structure/1 or drystone.episode/1 file to open first")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--dir", type=Path, metavar="DIR",
                   help="the folder whose files the page may open and save (default: FILE's folder, else .)")
    p.add_argument("--setup", default="exp5.3", help="named setup of a new page: quick, exp5.1, exp5.2, exp5.3 "
                                                     "(default exp5.3)")
    p.add_argument("--gap", type=int, help="its gap (default 3, or the setup's smallest)")
    p.set_defaults(func=cmd_playground)


__all__ = ["PLAYGROUND_HELP", "add_commands", "cmd_playground"]
