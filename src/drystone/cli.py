"""The ``drystone`` command line: the parser and :func:`main`; the subcommands (parsing and printing)
are in :mod:`drystone.commands`."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``drystone`` command (every subcommand of :mod:`drystone.commands`)."""
    from drystone import __version__
    from drystone.commands import add_commands

    parser = argparse.ArgumentParser(
        prog="drystone", description="Robots that learn and plan mortar-free block structures."
    )
    parser.add_argument("--version", action="version", version=f"drystone {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = build_parser().parse_args(argv)
    # before any command imports torch: one OpenMP thread per core, sleeping when idle (spinning workers
    # starved a busy 2-core machine: 268 ms against 25 ms a CNN step; drystone.threads); a run's own
    # ``threads`` setting then sets the count
    from drystone.threads import configure_threads

    configure_threads(None)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("drystone: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (``drystone check --json *.json | head``): stop quietly, as
        # other Unix tools do, with 128 + SIGPIPE; stdout is pointed at /dev/null so that Python's own
        # flush at exit does not raise (and print a traceback) again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
