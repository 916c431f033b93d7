"""Append-only flat arrays that branch cheaply (persistent vectors).

Many structures share the prefix of their LP arrays: a planner extends one state in several ways.
:class:`Flat` is a view ``(buffer, length)``; appending writes in place when this view is the longest
one on its buffer, and copies the prefix into a fresh buffer otherwise.  Written entries are never
changed, so every view stays valid and reading is zero-copy (``view.array`` is ``buffer[:length]``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


class _Store:
    __slots__ = ("data", "used")

    def __init__(self, data: npt.NDArray[np.generic], used: int) -> None:
        self.data = data
        self.used = used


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
        """Identity of the underlying buffer: equal ids mean one view is a prefix of the other."""
        return id(self._store)

    def extend(self, rows: npt.ArrayLike) -> Flat:
        """A new view with ``rows`` appended; this view is unchanged."""
        rows = np.asarray(rows, dtype=self._store.data.dtype)
        k = len(rows)
        store = self._store
        end = self.n + k
        if store.used != self.n or end > len(store.data):
            cap = max(2 * end, 16)
            data = np.empty((cap, *store.data.shape[1:]), dtype=store.data.dtype)
            data[: self.n] = store.data[: self.n]
            store = _Store(data, self.n)
        store.data[self.n : end] = rows
        store.used = end
        return Flat(store, end)

    def reserve(self, k: int) -> tuple[Flat, npt.NDArray[np.generic]]:
        """A new view with ``k`` more rows, and those rows (``[k, *row_shape]``, uninitialised) to
        fill in before the new view is read; this view is unchanged."""
        store = self._store
        n = self.n
        end = n + k
        data = store.data
        if store.used != n or end > len(data):
            cap = 2 * end if end > 8 else 16
            new = np.empty((cap, *data.shape[1:]), dtype=data.dtype)
            new[:n] = data[:n]
            store = _Store(new, n)
            data = new
        store.used = end
        return Flat(store, end), data[n:end]
