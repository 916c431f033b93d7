"""Output paths of the commands, checked before any work is done.

A command that will write a file (``plan -o``, ``--gif``, ``--html``, ``render -o``, ``train --out``)
calls :func:`prepare_output` first: the parent folder is created when it is missing (as users expect
from such tools) and a file that cannot be written there is reported at once, in one line, instead of
after a search or a training run has spent its budget.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path


def prepare_output(path: str | os.PathLike[str], *, folder: bool = False) -> str | None:
    """Make ``path`` ready to be written: create its parent folder(s) (``folder=True``: ``path``
    itself is a folder and is created); ``None`` when fine, else a one-line message naming the problem.

    Nothing is written besides the folders: a file that already exists is left as it is (the command
    replaces it atomically when it is done).
    """
    target = Path(path)
    where = target if folder else (target.parent if str(target.parent) else Path("."))
    if not folder and target.is_dir():
        return f"{target} is a folder; give a file name"
    if folder and target.exists() and not target.is_dir():
        return f"{target} is a file; give a folder"
    blocker = next((p for p in (where, *where.parents) if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        return f"cannot create the folder {where}: {blocker} is a file, not a folder (a file of that name is in the way)"
    try:
        where.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create the folder {where}: {exc.strerror or exc}"
    if not os.access(where, os.W_OK | os.X_OK):
        return f"cannot write in the folder {where}: {os.strerror(errno.EACCES)}"
    return None


__all__ = ["prepare_output"]
