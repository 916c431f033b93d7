"""What an environment remembers of the first states of its episodes: :class:`ShallowMemo`.

Every episode starts from one of the layout's tasks (a few dozen: one per gap), and the placements open
to its first robots are few (exp 5.3 in "last block" mode: about three per task at the first step,
thirteen at the second), so the first transitions of an episode are the same over and over: random
"last block" episodes with collision removal on exp 5.3 (4.4 steps long) spend about a fifth of their
time in the reset and the first step.  A :class:`ShallowMemo` keeps, for the states with at most
``max_blocks`` blocks, the transition of each action taken there (the next structure and what
happened) and each state's observation and legal actions; an episode that
comes back to one of those states gets them without placing, solving or encoding again.

Everything remembered is a function of what it is keyed by: structures and tasks are immutable, the
rules (:func:`drystone.game.state.sequential_step`) and the encoders are deterministic, and a key holds
references to its objects, so an identity in a key is never another object's while the key lives.
The memo is per environment (one configuration, one encoder, one action set) and not thread-safe.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import TypeVar, cast

import numpy as np

from drystone.game import BuildState
from drystone.game.verdicts import Bounded

MEMO_BLOCKS = 1
"""States with at most this many blocks are remembered (0: only the tasks' empty states)."""

TRANSITIONS = 2048
"""Transitions a :class:`ShallowMemo` keeps (the oldest are forgotten first); each holds its next
structure, a few kB for one or two blocks."""

VIEW_BYTES = 32 * 2**20
"""Bytes of observations a :class:`ShallowMemo` keeps at most (at least 64 observations)."""

T = TypeVar("T")


class ShallowMemo:
    """Transitions, observations and legal actions of the states with at most ``max_blocks`` blocks.

    Args:
        max_blocks: the deepest states remembered, in blocks (negative: nothing is remembered).
        transitions: transitions kept at most.
        view_bytes: bytes of observations kept at most.
    """

    def __init__(self, max_blocks: int = MEMO_BLOCKS, transitions: int = TRANSITIONS,
                 view_bytes: int = VIEW_BYTES) -> None:
        self.max_blocks = max_blocks
        self.view_bytes = view_bytes
        self._transitions: Bounded[tuple[object, object, object]] = Bounded(transitions)
        self._views: Bounded[tuple[object, object, np.ndarray, np.ndarray]] | None = None
        self.hits = 0
        """Transitions and views answered from the memo (diagnostics)."""
        self.misses = 0
        """Transitions and views of shallow states that had to be computed (diagnostics)."""

    def __len__(self) -> int:
        return len(self._transitions.data) + (len(self._views.data) if self._views is not None else 0)

    def clear(self) -> None:
        """Forget everything."""
        self._transitions.data.clear()
        if self._views is not None:
            self._views.data.clear()

    def remembers(self, state: BuildState) -> bool:
        """Whether ``state`` is shallow enough to be remembered."""
        return state.structure.n_blocks <= self.max_blocks

    def transition(self, state: BuildState, action: Hashable, compute: Callable[[], T]) -> T:
        """What ``compute()`` gives for ``action`` in ``state`` (computed the first time only): a
        :class:`~drystone.game.rules.Transition` of one flat action in the centralized game, a
        :class:`~drystone.game.rules.Round` of the agents' actions (a tuple) in the simultaneous one."""
        if not self.remembers(state):
            return compute()
        s, task = state.structure, state.task
        key = (id(s), id(task), state.robot, action)
        hit = self._transitions.get(key)
        if hit is not None and hit[0] is s and hit[1] is task:
            self.hits += 1
            return cast(T, hit[2])
        self.misses += 1
        result = compute()
        self._transitions.put(key, (s, task, result))
        return result

    def view(self, state: BuildState, terminal: bool,
             compute: Callable[[], tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """``(observation, legal actions)`` of ``state`` (``compute()`` the first time).

        Both are fresh arrays on every call (a caller may keep them; Gymnasium's checker asks that no two
        calls share an object); the legal actions are read-only, as ``compute`` gives them.
        """
        if not self.remembers(state):
            return compute()
        s, task = state.structure, state.task
        key = (id(s), id(task), state.robot, state.steps, terminal)
        views = self._views
        hit = views.get(key) if views is not None else None
        if hit is not None and hit[0] is s and hit[1] is task:
            self.hits += 1
            legal = hit[3].copy()
            legal.setflags(write=False)
            return hit[2].copy(), legal
        self.misses += 1
        obs, legal = compute()
        if views is None:
            views = self._views = Bounded(max(64, self.view_bytes // max(obs.nbytes, 1)))
        views.put(key, (s, task, obs.copy(), legal))
        return obs, legal


__all__ = ["MEMO_BLOCKS", "TRANSITIONS", "VIEW_BYTES", "ShallowMemo"]
