"""Importing Ray on demand, and one local-or-cluster Ray session."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

log = logging.getLogger(__name__)

RAY_HINT = "pip install 'drystone[ray]'"
"""What to run when Ray is missing."""

MAX_TEMP_DIR = 60
"""Longest Ray temporary folder accepted (characters): Ray puts unix sockets about 47 characters below
it and a socket path may have at most 107."""


class RayNotInstalled(ImportError):
    """Ray (or RLlib) is not installed: ``pip install 'drystone[ray]'``."""


def require_ray(what: str = "ray") -> ModuleType:
    """The ``ray`` module (``what="rllib"``: also check that RLlib imports).

    Raises:
        RayNotInstalled: Ray is not importable; the message says how to install it.
    """
    try:
        import ray

        if what == "rllib":
            import ray.rllib
        elif what == "tune":
            import ray.tune
    except ImportError as exc:
        raise RayNotInstalled(f"{exc.name or 'ray'} is not installed; install Ray with {RAY_HINT}") from exc
    return ray


@contextlib.contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None,
                temp_dir: Path | str | None = None) -> Iterator[ModuleType]:
    """A Ray session for the ``with`` block: the one already running, else a new one, shut down after.

    Args:
        address: a cluster's address (``"auto"``, ``"ray://host:10001"``, ``"host:6379"``); ``None``
            starts a local Ray with ``num_cpus`` cores.
        num_cpus: cores of a local Ray (default: all of this machine's); ignored with ``address``.
        temp_dir: Ray's temporary folder for a local Ray (default Ray's, ``/tmp/ray``; ``RAY_TMPDIR``
            is honoured too).  Absolute after resolving; at most :data:`MAX_TEMP_DIR` characters.

    Yields:
        the ``ray`` module.

    Raises:
        RayNotInstalled: no Ray.
        ValueError: ``temp_dir`` is too long for Ray's unix sockets.
    """
    ray = require_ray()
    if ray.is_initialized():
        yield ray
        return
    kwargs: dict[str, object] = {"include_dashboard": False, "configure_logging": False}
    if address is None:
        kwargs["num_cpus"] = num_cpus or os.cpu_count() or 1
        if temp_dir is not None:
            tmp = str(Path(temp_dir).resolve())
            if len(tmp) > MAX_TEMP_DIR:
                raise ValueError(f"Ray's temporary folder {tmp} is {len(tmp)} characters long; Ray's unix sockets "
                                 f"need one of at most {MAX_TEMP_DIR} (e.g. /tmp/ray-mine)")
            Path(tmp).mkdir(parents=True, exist_ok=True)
            kwargs["_temp_dir"] = tmp
    log.info("starting Ray (%s)", address or f"local, {kwargs.get('num_cpus')} CPUs")
    ray.init(address=address, **kwargs)
    try:
        yield ray
    finally:
        ray.shutdown()
