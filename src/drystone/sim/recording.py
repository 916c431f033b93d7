"""Recording episodes action by action (:class:`EpisodeRecorder`), or from a sequence of structures."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from drystone.sim.episode import Action, ActionKind, EpisodeSpec
from drystone.sim.shapes import Shape
from drystone.sim.structure import PlacementError, Structure

# ---------------------------------------------------------------------------------------- recording


class EpisodeRecorder:
    """Records an episode action by action, tracking the structure so that relative placements can
    be computed.  Nothing is checked while recording (a colliding placement is recorded and leaves the
    tracked structure unchanged); :func:`replay` validates.

    Args:
        setup: a structure whose grid, physics and grounds are the episode's setup (its blocks, if
            any, are not part of the setup: pass a structure without blocks).

    Raises:
        ValueError: ``setup`` has blocks.
    """

    def __init__(self, setup: Structure) -> None:
        if setup.n_blocks:
            raise ValueError("the setup of an episode has no blocks: record them as place actions")
        self._setup = setup.release_all()
        self.structure: Structure = self._setup
        """The structure after the recorded actions (placements applied, no stability checks)."""
        self.actions: list[Action] = []
        """The recorded actions."""

    def record(self, action: Action) -> EpisodeRecorder:
        """Append ``action`` and apply it to :attr:`structure` (without checks); returns ``self``.

        Raises:
            ValueError: the robot does not exist.
        """
        if not 0 <= action.robot < len(self.structure.holds):
            raise ValueError(f"robot {action.robot} does not exist ({len(self.structure.holds)} robots)")
        self.actions.append(action)
        s = self.structure
        if action.kind is ActionKind.RELEASE:
            self.structure = s.release(action.robot)
        elif action.kind is ActionKind.PLACE:
            assert action.placement is not None
            pl = action.placement
            released = s.release(action.robot)
            try:
                placed = released.place(
                    pl.shape, pl.offset, held_by=action.robot if action.hold else None, friction=pl.friction
                )
            except PlacementError:
                return self
            self.structure = placed.structure
        return self

    def place(
        self,
        robot: int,
        shape: Shape,
        offset: tuple[int, int],
        hold: bool = True,
        friction: float | None = None,
    ) -> EpisodeRecorder:
        """Record robot ``robot`` placing ``shape`` at ``offset``; returns ``self``."""
        return self.record(Action.place(robot, shape, offset, hold, friction))

    def place_relative(
        self,
        robot: int,
        support: int,
        support_side: int,
        shape: Shape,
        new_side: int,
        k: int,
        hold: bool = True,
    ) -> EpisodeRecorder:
        """Record a relative placement (see :meth:`Structure.relative_offset`) against element
        ``support`` of the current structure; returns ``self``."""
        offset = self.structure.relative_offset(support, support_side, shape, new_side, k)
        return self.place(robot, shape, offset, hold)

    def stay(self, robot: int) -> EpisodeRecorder:
        """Record robot ``robot`` staying; returns ``self``."""
        return self.record(Action.stay(robot))

    def release(self, robot: int) -> EpisodeRecorder:
        """Record robot ``robot`` letting go; returns ``self``."""
        return self.record(Action.release(robot))

    def spec(self, **meta: Any) -> EpisodeSpec:
        """The recorded episode (``meta`` keys such as ``title``, ``source``, ``gap``, ``outcome``)."""
        return episode_from_setup(self._setup, self.actions, meta)

    def __repr__(self) -> str:
        return f"EpisodeRecorder({len(self.actions)} actions)"


def episode_from_setup(
    setup: Structure, actions: Sequence[Action], meta: Mapping[str, Any] | None = None
) -> EpisodeSpec:
    """An episode on the grid, physics and grounds of ``setup`` (its blocks are ignored)."""
    grounds = tuple(tuple((int(x), int(y), int(r)) for x, y, r in g.cells.tolist()) for g in setup.grounds)
    return EpisodeSpec(
        setup.width,
        setup.height,
        setup.physics,
        grounds,
        tuple(g.friction for g in setup.grounds),
        tuple(actions),
        dict(meta or {}),
    )


def episode_from_structures(
    states: Sequence[Structure], robots: Sequence[int] | None = None, meta: Mapping[str, Any] | None = None
) -> EpisodeSpec:
    """Recover the actions between consecutive structures of a construction.

    ``states[0]`` is the setup (no blocks); each next state either has one more block (a ``place`` by
    ``robots[i]``, or by the robot holding the new block; ``hold`` is whether it holds it) or the same
    blocks with one robot's hold cleared (a ``release``) or no change (a ``stay`` by ``robots[i]``).
    A last state in which every robot let go (the automatic release of a success) is accepted after a
    place.

    Args:
        states: the structures, ``len(actions) + 1`` of them, each the parent's descendant.
        robots: the acting robot of each step (needed for ``stay`` and for an unheld ``place``).

    Raises:
        ValueError: two consecutive states are not one action apart, or the acting robot is unknown.
    """
    if not states:
        raise ValueError("give at least the setup structure")
    if states[0].n_blocks:
        raise ValueError("states[0] is the setup: it must have no blocks")
    actions: list[Action] = []
    for i in range(1, len(states)):
        prev, cur = states[i - 1], states[i]
        given = robots[i - 1] if robots is not None else None
        step = f"step {i}"
        if cur.n_blocks == prev.n_blocks + 1:
            b = cur.n_blocks - 1
            holder = cur.held_by(b)
            all_free = all(h < 0 for h in cur.holds) and i == len(states) - 1
            robot = given if given is not None else holder
            if robot is None or robot < 0:
                raise ValueError(f"{step}: nobody holds the new block: pass the acting robot in 'robots'")
            e = cur.block(b)
            actions.append(
                Action.place(robot, e.shape, e.offset, hold=holder == robot or all_free, friction=e.friction)
            )
        elif cur.n_blocks == prev.n_blocks:
            changed = [n for n, (a, c) in enumerate(zip(prev.holds, cur.holds)) if a != c]
            if not changed:
                if given is None:
                    raise ValueError(f"{step}: nothing changed (a stay): pass the acting robot in 'robots'")
                actions.append(Action.stay(given))
            elif len(changed) == 1 and cur.holds[changed[0]] < 0:
                actions.append(Action.release(changed[0]))
            else:
                raise ValueError(
                    f"{step}: the holds changed from {prev.holds} to {cur.holds}: not one release"
                )
        else:
            raise ValueError(f"{step}: {prev.n_blocks} → {cur.n_blocks} blocks: not one action apart")
    return episode_from_setup(states[0], actions, meta)
