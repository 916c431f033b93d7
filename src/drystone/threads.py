"""How many CPU threads torch uses, and how its OpenMP threads wait.

This module imports nothing heavy (it lives outside :mod:`drystone.agents`, whose package imports
torch), so that :func:`configure_threads` can run *before* torch is imported — the only time the
OpenMP wait policy can be chosen.
"""

from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger(__name__)

THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that set the intra-op thread count of torch's OpenMP and MKL."""


def available_cores() -> int:
    """CPU cores this process may run on (its affinity mask; ``os.cpu_count()`` where unknown)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def configure_threads(n: int | None) -> int:
    """Use ``n`` torch threads (``None``: one per available core), their OpenMP workers sleeping
    when idle; returns the thread count in effect.

    Before torch is imported this sets ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` to ``n`` and
    ``OMP_WAIT_POLICY=PASSIVE`` (unless the variable is already set) in ``os.environ``, which
    torch's OpenMP runtime reads when it loads.  After the import it calls
    ``torch.set_num_threads(n)`` and, where torch still allows it, ``set_num_interop_threads(n)``;
    the wait policy can no longer change then (a message is logged if it is not passive).

    Why: torch's CPU wheel runs its intra-op work on libgomp threads that, by default, *spin* at the
    end of every parallel region for a while before sleeping.  Training steps are thousands of short
    operators, so on a machine whose cores are not all free the spinning workers compete with the
    process that holds a core — and starve it too.  On the project's 2-core machine with one other
    busy process, a forward + backward of a 3-layer 16-channel CNN on a batch of 64 exp-5.1 grids
    took 268 ms with torch's default 2 threads, 18 ms with 1 thread and 25 ms with 2 threads and
    ``OMP_WAIT_POLICY=PASSIVE``; an ``exp5.3-sac-cpu`` SAC update took 1.2 s, 0.23 s and 0.26 s
    there, and 6.2 s, 0.44 s and 0.67 s beside two busy processes (``benchmarks/bench_train.py``,
    docs/performance.md "SAC updates").  So: call this first, with ``n=1`` when other work shares the
    machine, ``None`` (all cores, passive) on a machine of one's own.

    Raises:
        ValueError: ``n < 1``.
    """
    if n is not None and n < 1:
        raise ValueError(f"the thread count must be >= 1, got {n}")
    count = available_cores() if n is None else int(n)
    torch = sys.modules.get("torch")
    if torch is None:
        for name in THREAD_VARIABLES:
            os.environ[name] = str(count)
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
        return count
    torch.set_num_threads(count)
    try:
        torch.set_num_interop_threads(count)
    except RuntimeError:  # only allowed once, before any inter-op parallel work
        pass
    if os.environ.get("OMP_WAIT_POLICY", "").upper() != "PASSIVE":
        log.info("torch was imported before configure_threads: its OpenMP threads keep the default "
                 "(spinning) wait policy; call configure_threads before importing torch")
    return int(torch.get_num_threads())


__all__ = ["THREAD_VARIABLES", "available_cores", "configure_threads"]
