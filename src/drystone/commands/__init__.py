"""The ``drystone`` subcommands: each module parses its command's arguments, calls the library below
(:mod:`drystone.sim`, :mod:`drystone.render`, :mod:`drystone.plan`, :mod:`drystone.train`,
:mod:`drystone.scale`) and prints; nothing below imports this package.

Each module has ``add_commands(subparsers)``, which registers its command(s) with ``set_defaults(func=...)``;
a command returns the exit status.  Modules import nothing heavy at the top: a library is imported when
its command runs, so building the parser (and ``drystone check``) never loads torch, matplotlib or Ray.

* :mod:`~drystone.commands.check` — ``check``;
* :mod:`~drystone.commands.render` — ``render``;
* :mod:`~drystone.commands.plan` — ``plan``;
* :mod:`~drystone.commands.train` — ``train`` and ``eval``;
* :mod:`~drystone.commands.sweep` — ``sweep``;
* :mod:`~drystone.commands.robustness` — ``robustness``.
"""

from __future__ import annotations

from typing import Any

from drystone.commands import check, plan, playground, render, robustness, sweep, train, workshop

MODULES = (check, render, plan, train, sweep, robustness, workshop, playground)
"""The command modules, in the order their commands appear in ``drystone --help``."""


def add_commands(subparsers: Any) -> None:
    """Register every ``drystone`` subcommand on an ``argparse`` subparsers object."""
    for module in MODULES:
        module.add_commands(subparsers)


__all__ = ["MODULES", "add_commands"]
