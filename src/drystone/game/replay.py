"""Episode replay: every action of a ``drystone.episode/1`` episode decided by the one rules layer
(:func:`drystone.game.rules.apply`), one :class:`Frame` per state with its LP solved once.

Example (the linkh–hexagon–linkh arch across gap 3, built by two robots in turn)::

    >>> from drystone.sim import EpisodeRecorder, Structure, catalogue, episode_to_dict, parse_episode
    >>> setup = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    >>> rec = EpisodeRecorder(setup)
    >>> rec.place(0, catalogue("linkh"), (8, 0)).place(1, catalogue("hexagon"), (7, 0))
    EpisodeRecorder(2 actions)
    >>> _ = rec.place(0, catalogue("linkh"), (5, 0))
    >>> r = replay(rec.spec())
    >>> [f.outcome.value for f in r.frames], r.outcome.value
    (['ok', 'ok', 'ok', 'success'], 'success')
    >>> parse_episode(episode_to_dict(rec.spec())) == rec.spec()
    True
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from drystone.game.rules import Transition, apply
from drystone.sim.episode import Action, EpisodeFileError, EpisodeSpec, Placement
from drystone.sim.physics import FailurePoint, StaticsResult, StaticsSolver, Status
from drystone.sim.structure import Structure, default_solver

# ---------------------------------------------------------------------------------------- replay


class Outcome(str, enum.Enum):
    """Outcome of one step (frame 0, the setup, is ``OK``)."""

    OK = "ok"
    FAILURE = "failure"
    SUCCESS = "success"


class EpisodeOutcome(str, enum.Enum):
    """Outcome of a whole replay."""

    SUCCESS = "success"
    FAILURE = "failure"
    INCOMPLETE = "incomplete"
    """The actions ran out before the grounds were connected by a structure that stands unheld."""


@dataclass(frozen=True)
class Frame:
    """One state of a replayed episode.

    Attributes:
        index: frame number; 0 is the setup, ``k`` the state after step ``k``.
        structure: the state shown.  After a failed step: the state in which it failed (the robot
            already let go, for "cannot let go"; without the block, for a collision).  After a success:
            the structure with every robot let go.
        action: the step's action (``None`` for frame 0).
        outcome: :class:`Outcome` of the step.
        message: why the step failed (``""`` otherwise), without the ``"step k: "`` prefix.
        result: the equilibrium LP of ``structure`` with its holds, solved once, with forces when it
            stands.
        failure_points: soft-LP failure points when ``result`` is not stable (empty otherwise).
        attempt: a placement that was attempted and is not in ``structure`` (a failed ``place``).
    """

    index: int
    structure: Structure
    action: Action | None
    outcome: Outcome
    message: str
    result: StaticsResult = field(repr=False)
    failure_points: tuple[FailurePoint, ...] = ()
    attempt: Placement | None = None

    @property
    def stable(self) -> bool:
        """Whether the frame's structure stands with its holds."""
        return self.result.stable

    def caption(self) -> str:
        """One line: ``"step 3: robot 0 places linkh at (5, 0) and holds it — success"``."""
        if self.action is None:
            s = self.structure
            return f"setup: {s.n_grounds} grounds, {len(s.holds)} robots"
        text = f"step {self.index}: {self.action.describe()}"
        if self.outcome is Outcome.FAILURE:
            return f"{text} — failure: {self.message}"
        if self.outcome is Outcome.SUCCESS:
            return f"{text} — success: the structure stands on its own"
        return text


@dataclass(frozen=True)
class Replay:
    """A replayed episode: one frame per state.

    Attributes:
        spec: the episode.
        frames: frame 0 (the setup) and one frame per replayed step.
        outcome: :class:`EpisodeOutcome`.
        message: ``"step k: ..."`` for a failed step, or for actions after a success (which were not
            replayed); ``""`` otherwise.
    """

    spec: EpisodeSpec
    frames: tuple[Frame, ...]
    outcome: EpisodeOutcome
    message: str = ""

    @property
    def final(self) -> Frame:
        """The last frame."""
        return self.frames[-1]

    @property
    def success(self) -> bool:
        """True when the episode ended in a success."""
        return self.outcome is EpisodeOutcome.SUCCESS


def _element_name(s: Structure, eid: int) -> str:
    return f"ground {eid}" if eid < s.n_grounds else f"block {eid - s.n_grounds}"


class SolvedStates:
    """Solves each state's LP once (forces, and failure points when it does not stand); its call is
    the rules' ``stands`` verdict, and :meth:`of` returns what was solved for a state."""

    def __init__(self, solver: StaticsSolver) -> None:
        self.solver = solver
        self._done: dict[int, tuple[Structure, StaticsResult, tuple[FailurePoint, ...]]] = {}

    def of(self, s: Structure) -> tuple[StaticsResult, tuple[FailurePoint, ...]]:
        """The LP result and failure points of ``s`` (solved on first use)."""
        got = self._done.get(id(s))
        if got is None:
            res = s.stability(self.solver, forces=True)
            if res.status is Status.ERROR:
                raise RuntimeError(f"the LP solver failed: {res.message}")
            fps: tuple[FailurePoint, ...] = ()
            if not res.stable:
                fps = tuple(s.failure_points(self.solver))
            got = (s, res, fps)  # the structure is kept so that its id is not reused
            self._done[id(s)] = got
        return got[1], got[2]

    def __call__(self, s: Structure) -> bool:
        return self.of(s)[0].stable


def failure_reason(t: Transition, before: Structure) -> str:
    """The one-line reason of a failed transition from ``before``, without the ``"step k: "`` prefix
    (what the replay, the animations and the playground say)."""
    a = t.action
    robot = a.robot
    if t.event == "unstable_release":
        return f"robot {robot} cannot let go of block {before.holds[robot]}: the structure falls"
    assert a.placement is not None
    pl = a.placement
    if t.event == "out_of_bounds":
        return f"the {pl.describe()} lies outside the {before.width}x{before.height} grid"
    if t.event == "collision":
        return f"the {pl.describe()} collides with {_element_name(t.structure, t.hit)}"
    return f"the structure falls when robot {robot} lets go of the new {pl.shape.name}"


def replay(spec: EpisodeSpec, strict: bool = True, solver: StaticsSolver | None = None) -> Replay:
    """Replay ``spec`` action by action with the rules of :mod:`drystone.game.rules`.

    Args:
        strict: raise on the first failing step (or an action after a success); otherwise keep the
            failing frame and stop there.
        solver: the LP solver (default: the thread's shared one).

    Returns:
        The :class:`Replay`: frame 0 is the setup, frame ``k`` the state after step ``k``.

    Raises:
        EpisodeFileError: (``strict`` only) ``"step k: <why>"`` for a failing step or an action after
            a success.
        RuntimeError: the LP solver failed.
    """
    solve = SolvedStates(solver or default_solver())
    s = spec.initial_structure()
    res, fps = solve.of(s)
    frames = [Frame(0, s, None, Outcome.OK, "", res, fps)]
    for k, action in enumerate(spec.actions, start=1):
        prev = frames[-1]
        if prev.outcome is Outcome.SUCCESS:
            why = (
                f"step {k}: the episode already ended in success at step {prev.index}; "
                "remove the actions after it"
            )
            if strict:
                raise EpisodeFileError(why)
            return Replay(spec, tuple(frames), EpisodeOutcome.SUCCESS, why)
        t = apply(s, action, solve)
        res, fps = solve.of(t.structure)
        if t.failure:
            why = failure_reason(t, s)
            if strict:
                raise EpisodeFileError(f"step {k}: {why}")
            attempt = action.placement if t.event in ("unstable_release", "out_of_bounds", "collision") else None
            frames.append(Frame(k, t.structure, action, Outcome.FAILURE, why, res, fps, attempt))
            return Replay(spec, tuple(frames), EpisodeOutcome.FAILURE, f"step {k}: {why}")
        frames.append(Frame(k, t.structure, action, Outcome.SUCCESS if t.success else Outcome.OK, "", res, fps))
        s = t.structure
    outcome = EpisodeOutcome.SUCCESS if frames[-1].outcome is Outcome.SUCCESS else EpisodeOutcome.INCOMPLETE
    return Replay(spec, tuple(frames), outcome)


__all__ = ["EpisodeOutcome", "Frame", "Outcome", "Replay", "SolvedStates", "failure_reason", "replay"]
