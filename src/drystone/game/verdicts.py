"""Stability verdicts that remember: :class:`VerdictMemo`, the environments' ``stands``.

A structure's verdict (does it stand with its holds?) is a function of its grounds, its blocks (shape,
offset and friction, in placement order) and its holds: the LP is built from nothing else.  Episodes
of one task revisit the same states (every episode starts from the same grounds; a policy that has
settled repeats its first placements), so the environments keep the verdicts they have paid for and
ask the LP only for a structure they have not seen.  Random "last block" episodes with collision
removal on exp 5.3 repeat 14 % of their stability checks within 2 000 steps and 46 % within 20 000; a
policy that has settled repeats more.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Generic, TypeVar

from drystone.sim.physics import StaticsSolver
from drystone.sim.structure import Structure

DEFAULT_CAPACITY = 8192
"""Verdicts a :class:`VerdictMemo` keeps (the oldest are forgotten first): about 1 kB each for
structures of a few blocks, so a few MB per environment."""


V = TypeVar("V")


class Bounded(Generic[V]):
    """A dictionary of at most ``capacity`` entries that forgets its oldest entry first (the
    environments' memos); ``capacity`` 0 keeps nothing.

    Raises:
        ValueError: a negative ``capacity``.
    """

    __slots__ = ("capacity", "data")

    def __init__(self, capacity: int) -> None:
        if capacity < 0:
            raise ValueError(f"capacity must be >= 0, got {capacity}")
        self.capacity = capacity
        self.data: dict[Hashable, V] = {}

    def __len__(self) -> int:
        return len(self.data)

    def get(self, key: Hashable) -> V | None:
        """The value kept for ``key``, or None."""
        return self.data.get(key)

    def put(self, key: Hashable, value: V) -> None:
        """Keep ``value`` for ``key`` (forgetting the oldest entry when full)."""
        if self.capacity == 0:
            return
        if len(self.data) >= self.capacity:
            del self.data[next(iter(self.data))]
        self.data[key] = value

    def clear(self) -> None:
        """Forget everything."""
        self.data.clear()


def verdict_key(structure: Structure) -> Hashable:
    """What a structure's verdict depends on: its physics (by identity), its ground elements (the
    objects: tasks are cached, so the grounds of one task are the same objects in every episode), every
    block's ``(shape, offset, friction)`` in placement order (the shape by identity, as an environment's
    shapes are fixed) and the holds."""
    ng = structure.n_grounds
    elements = structure.elements
    return (id(structure.physics), elements[:ng],
            tuple([(id(e.shape), e.offset, e.friction) for e in elements[ng:]]), structure.holds)


class VerdictMemo:
    """``stands(structure) -> bool`` with the LP of ``solver``, remembering the last ``capacity`` verdicts.

    The memo keeps references to the physics, shapes and ground elements of its keys, so an identity in
    a key is never reused for another object while the key lives.  Not thread-safe (one per environment, like
    its solver).

    Raises (when called):
        RuntimeError: the LP solver failed (as :meth:`Structure.is_stable`); nothing is remembered.
    """

    def __init__(self, solver: StaticsSolver, capacity: int = DEFAULT_CAPACITY) -> None:
        self.solver = solver
        self.capacity = capacity
        self._seen: Bounded[tuple[bool, tuple[object, ...]]] = Bounded(capacity)
        self.hits = 0
        """Verdicts answered from the memo (diagnostics)."""
        self.misses = 0
        """Verdicts that needed the LP (diagnostics)."""

    def __len__(self) -> int:
        return len(self._seen)

    def clear(self) -> None:
        """Forget every verdict."""
        self._seen.clear()

    def __call__(self, structure: Structure) -> bool:
        key = verdict_key(structure)
        hit = self._seen.get(key)
        if hit is not None:
            self.hits += 1
            return hit[0]
        self.misses += 1
        stands = structure.is_stable(self.solver)
        # the physics and the shapes stay referenced, so their ids in the key stay theirs
        self._seen.put(key, (stands, (structure.physics, *(e.shape for e in structure.blocks))))
        return stands


__all__ = ["DEFAULT_CAPACITY", "Bounded", "VerdictMemo", "verdict_key"]
