"""Atomic file writes: the one home of "write to a temporary file beside the target, then rename".

Every file drystone writes for a user (structure and episode files, pictures, animations, checkpoints,
experiment status and summaries) goes through :func:`write_atomic`, so that a reader never sees a
half-written file and an interrupted write leaves the old file in place.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path


def _discard(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, then ``os.replace``.

    A reader never sees a half-written file, and an interrupted write leaves the old file in place.
    The file keeps the permissions of the file it replaces (a new file: ``0o666`` less the umask, as
    ``open`` would give it, not the ``0o600`` of a temporary file).

    Raises:
        OSError: the folder does not exist or is not writable (its ``filename`` is ``path``, never the
            temporary file's name).
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mask = os.umask(0)
        os.umask(mask)
        mode = 0o666 & ~mask
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:  # name the file the caller asked for, not the temporary one
        raise OSError(exc.errno, exc.strerror, str(target)) from None
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        _discard(tmp)
        raise OSError(exc.errno, exc.strerror, str(target)) from None
    except BaseException:
        _discard(tmp)
        raise
    return target
