"""The rules of the game: build state, action sets and masks, the one macro-action and simultaneous
round, and episode replay (and, for the layers above that may not import the tasks, the gap buckets
of :mod:`drystone.tasks.buckets`).

This layer sits between the simulator (:mod:`drystone.sim`) and the tasks (:mod:`drystone.tasks`)
below it and every consumer above it — the Gymnasium and PettingZoo environments, the encoders, the
learners, the planners and the pictures.  It imports only ``sim`` and ``tasks`` (never gymnasium or
torch), and a placement's outcome is decided in one place, :mod:`drystone.game.rules`.

Example (the arch of gap 3 decided by the rules, then replayed as an episode file would be)::

    >>> from drystone.game import apply, replay
    >>> from drystone.sim import Action, EpisodeRecorder, Structure, catalogue
    >>> s = Structure.empty(15, 10).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])
    >>> t = apply(s, Action.place(0, catalogue("linkh"), (8, 0)), lambda st: st.is_stable())
    >>> t.event, t.structure.holds
    ('placed', (0, -1))
    >>> rec = EpisodeRecorder(s).place(0, catalogue("linkh"), (8, 0)).place(1, catalogue("hexagon"), (7, 0))
    >>> replay(rec.place(0, catalogue("linkh"), (5, 0)).spec()).outcome.value
    'success'
"""

from drystone.game.actions import ActionSet, Decoded, Mode
from drystone.game.replay import EpisodeOutcome, Frame, Outcome, Replay, replay
from drystone.game.rules import (
    FAILURES,
    Event,
    Round,
    Stands,
    Transition,
    apply,
    finish,
    let_go,
    put,
    simultaneous_round,
)
from drystone.game.state import BuildState, decoded_action, next_robot, sequential_step, task_from_options, to_action
from drystone.game.verdicts import VerdictMemo, verdict_key
from drystone.tasks.buckets import GAP_BUCKETS, GapBucket, rates_by_bucket

__all__ = [
    "FAILURES", "GAP_BUCKETS", "ActionSet", "GapBucket", "rates_by_bucket", "BuildState", "Decoded", "EpisodeOutcome", "Event", "Frame", "Mode", "Outcome",
    "Replay", "Round", "Stands", "Transition", "apply", "decoded_action", "finish", "let_go", "next_robot", "put", "replay",
    "sequential_step", "simultaneous_round", "task_from_options", "to_action",
    "VerdictMemo",
    "verdict_key",
]
