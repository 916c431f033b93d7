"""Append-only flat arrays that branch cheaply (persistent vectors).

Many structures share the prefix of their LP arrays: a planner extends one state in several ways.
:class:`Flat` is a view ``(buffer, length)``; appending writes in place when this view is the longest
one on its buffer, and copies the prefix into a fresh buffer otherwise.  Written entries are never
changed, so every view stays valid and reading is zero-copy (``view.array`` is ``buffer[:length]``).

Every buffer carries a *lineage* token: views with the same token are prefixes of one sequence of
rows (:attr:`Flat.store_id`).  A branch (appending to a view that is not the longest) starts a new
lineage; growing past the capacity moves the rows into a larger buffer and keeps the lineage (the
old buffer is then closed: appending to one of its views branches).
"""

from __future__ import annotations

import itertools

import numpy as np
import numpy.typing as npt

_TOKENS = itertools.count()
_CLOSED = -1  # ``_Store.used`` of a buffer whose rows moved on: no view is its longest


class _Store:
    __slots__ = ("data", "token", "used")

    def __init__(self, data: npt.NDArray[np.generic], used: int, token: int | None = None) -> None:
        self.data = data
        self.used = used
        self.token = next(_TOKENS) if token is None else token


def _moved(store: _Store, n: int, end: int, branch: bool) -> _Store:
    """A new buffer of capacity for ``end`` rows holding the first ``n`` rows of ``store``; the same
    lineage (and ``store`` closed) unless ``branch``."""
    data = store.data
    cap = 2 * end if end > 8 else 16
    new = np.empty((cap, *data.shape[1:]), dtype=data.dtype)
    new[:n] = data[:n]
    if branch:
        return _Store(new, n)
    store.used = _CLOSED
    return _Store(new, n, store.token)


class Flat:
    """An immutable view on an append-only buffer of one dtype and row shape."""

    __slots__ = ("_store", "n")

    def __init__(self, store: _Store, n: int) -> None:
        self._store = store
        self.n = n

    @classmethod
    def empty(cls, dtype: npt.DTypeLike, row_shape: tuple[int, ...] = (), capacity: int = 64) -> Flat:
        """An empty array of rows of ``row_shape`` and ``dtype``."""
        return cls(_Store(np.empty((capacity, *row_shape), dtype=dtype), 0), 0)

    @property
    def array(self) -> npt.NDArray[np.generic]:
        """The ``[n, *row_shape]`` contents (a read-only view; do not write into it)."""
        return self._store.data[: self.n]

    @property
    def store_id(self) -> int:
        """The lineage: equal ids mean one view is a prefix of the other."""
        return self._store.token

    def extend(self, rows: npt.ArrayLike) -> Flat:
        """A new view with ``rows`` appended; this view is unchanged."""
        rows = np.asarray(rows, dtype=self._store.data.dtype)
        k = len(rows)
        store = self._store
        end = self.n + k
        if store.used != self.n or end > len(store.data):
            store = _moved(store, self.n, end, store.used != self.n)
        store.data[self.n : end] = rows
        store.used = end
        return Flat(store, end)

    def reserve(self, k: int) -> tuple[Flat, npt.NDArray[np.generic]]:
        """A new view with ``k`` more rows, and those rows (``[k, *row_shape]``, uninitialised) to
        fill in before the new view is read; this view is unchanged."""
        store = self._store
        n = self.n
        end = n + k
        if store.used != n or end > len(store.data):
            store = _moved(store, n, end, store.used != n)
        store.used = end
        return Flat(store, end), store.data[n:end]
