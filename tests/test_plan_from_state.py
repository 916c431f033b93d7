"""The planner starts from any state of an episode (blocks and holds included), as expert iteration
needs: the plan it finds there completes the episode, and the replay of prefix + plan is a success."""

from __future__ import annotations

import pytest

from drystone.envs import make_config
from drystone.game import replay
from drystone.plan import MCTS, BeamSearch, Plan
from drystone.sim import EpisodeRecorder


@pytest.mark.parametrize("algo", ["beam", "mcts"])
def test_plan_from_a_mid_episode_state_with_holds(algo: str) -> None:
    cfg = make_config("exp5.3")
    task = cfg.layout.make(6)
    beam = BeamSearch(cfg.block_shapes, start_ground=task.start_ground, max_blocks=cfg.max_blocks)
    full = beam.search(task.structure, time_budget=30)
    assert isinstance(full, Plan)
    prefix = full.moves[:3]
    rec = EpisodeRecorder(task.structure)
    for m in prefix:
        rec.place(m.robot, cfg.block_shapes[m.shape], m.offset)
    mid = replay(rec.spec()).final.structure
    assert mid.n_blocks == 3 and any(h >= 0 for h in mid.holds)  # robots hold blocks here
    robot = (prefix[-1].robot + 1) % 2
    search = beam if algo == "beam" else MCTS(cfg.block_shapes, start_ground=task.start_ground, seed=1)
    rest = search.search(mid, time_budget=30, robot=robot)
    assert isinstance(rest, Plan)
    assert rest.moves[0].robot == robot
    for m in rest.moves:
        rec.place(m.robot, cfg.block_shapes[m.shape], m.offset)
    assert replay(rec.spec()).success


def test_no_plan_when_the_acting_robot_cannot_let_go() -> None:
    """A state in which the acting robot's release makes the structure fall has no children."""
    cfg = make_config("exp5.3")
    task = cfg.layout.make(6)
    beam = BeamSearch(cfg.block_shapes, start_ground=task.start_ground, max_blocks=cfg.max_blocks)
    s = task.structure.place(cfg.block_shapes[0], (3, 4), held_by=0).structure  # floating, held by robot 0
    assert not s.release(0).is_stable()
    result = beam.search(s, time_budget=5, robot=0)
    assert not isinstance(result, Plan) and result.generated == 0
