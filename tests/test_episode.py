"""The ``drystone.episode/1`` format: parsing, validation with the step named, replay, recording, writing."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from drystone.game import EpisodeOutcome, Outcome, replay
from drystone.sim import (
    Action,
    EpisodeFileError,
    EpisodeRecorder,
    Physics,
    StaticsSolver,
    Structure,
    catalogue,
    dumps_episode,
    episode_from_structures,
    episode_to_dict,
    load_episode,
    loads_episode,
    parse_episode,
    write_episode,
)

EPISODES = Path(__file__).resolve().parents[1] / "examples" / "episodes"
HEX, LINKH = catalogue("hexagon"), catalogue("linkh")

# The arch of examples/arch-links-gap3.json, block by block (offsets of the shapes' anchors).
ARCH = [("linkh", (8, 0)), ("hexagon", (7, 0)), ("linkh", (5, 0))]


def gap3(physics: Physics | None = None) -> Structure:
    return Structure.empty(15, 10, physics).add_ground([(5, 0, 1)]).add_ground([(9, 0, 1)])


def cells_of(name: str, offset: tuple[int, int]) -> list[list[int]]:
    return [[int(x) + offset[0], int(y) + offset[1], int(r)] for x, y, r in catalogue(name).cells]


def doc(actions: list[dict[str, Any]], **setup: Any) -> dict[str, Any]:
    """An episode on the gap-3 layout of the examples with the given actions."""
    return {
        "format": "drystone.episode/1",
        "setup": {
            "grid": [15, 10],
            "physics": {"robots": 2},
            "grounds": [{"cells": [[5, 0, 1]]}, {"cells": [[9, 0, 1]]}],
            **setup,
        },
        "actions": actions,
    }


def place(robot: int, name: str, offset: tuple[int, int], **extra: Any) -> dict[str, Any]:
    return {"robot": robot, "place": {"shape": name, "cells": cells_of(name, offset)}, **extra}


def arch_actions() -> list[dict[str, Any]]:
    return [place(i % 2, name, off) for i, (name, off) in enumerate(ARCH)]


# --------------------------------------------------------------------------- the shipped episodes


def test_shipped_arch_episode_ends_in_success() -> None:
    spec = load_episode(EPISODES / "arch-gap3.json")
    rep = replay(spec)
    assert rep.success and rep.outcome is EpisodeOutcome.SUCCESS and rep.message == ""
    assert [f.index for f in rep.frames] == [0, 1, 2, 3]
    assert [f.outcome for f in rep.frames] == [Outcome.OK, Outcome.OK, Outcome.OK, Outcome.SUCCESS]
    assert [a.robot for a in spec.actions] == [0, 1, 0]  # two robots alternating
    final = rep.final.structure
    assert final.connected and final.holds == (-1, -1) and final.n_blocks == 3
    assert all(f.stable for f in rep.frames)
    # the last-block macro-action: each block after the first is placed against the other robot's block
    for k in (2, 3):
        before = rep.frames[k - 1].structure
        action = spec.actions[k - 1]
        other = before.holds[1 - action.robot]
        assert other >= 0 and action.placement is not None
        placed = before.release(action.robot).place(action.placement.shape, action.placement.offset)
        assert before.n_grounds + other in placed.touching
    assert spec.meta["outcome"] == "success" and spec.meta["gap"] == 3


def test_shipped_cantilever_episode_fails_at_its_last_step() -> None:
    spec = load_episode(EPISODES / "cantilever-fails.json")
    n = len(spec.actions)
    with pytest.raises(
        EpisodeFileError, match=rf"^step {n}: robot 1 cannot let go of block 1: the structure falls$"
    ):
        replay(spec)
    rep = replay(spec, strict=False)
    assert rep.outcome is EpisodeOutcome.FAILURE and rep.message.startswith(f"step {n}: ")
    assert len(rep.frames) == n + 1
    last = rep.final
    assert last.outcome is Outcome.FAILURE and not last.stable
    assert last.structure.holds[1] == -1  # the robot already let go in the state shown
    assert last.failure_points and last.attempt is not None
    assert spec.meta["outcome"] == "failure"


@pytest.mark.parametrize("name", ["arch-gap3.json", "cantilever-fails.json"])
def test_shipped_episodes_round_trip(name: str) -> None:
    text = (EPISODES / name).read_text(encoding="utf-8")
    spec = loads_episode(text)
    assert parse_episode(episode_to_dict(spec)) == spec
    assert loads_episode(dumps_episode(spec)) == spec
    assert dumps_episode(spec) == text  # the shipped file is exactly what the writer produces


# --------------------------------------------------------------------------- replay semantics


def test_every_frame_carries_its_lp_with_forces() -> None:
    rep = replay(parse_episode(doc(arch_actions())))
    for f in rep.frames:
        assert f.result.holds == f.structure.holds
        assert f.result.robot_values is not None  # solved with forces
        assert f.failure_points == ()
    assert rep.frames[1].structure.holds == (0, -1)
    assert rep.frames[2].structure.holds == (0, 1)
    assert rep.frames[2].result.robot_force(1)[1] > 0  # robot 1 carries part of its hexagon


def test_place_lets_go_first_and_keeps_the_new_block_held() -> None:
    rep = replay(parse_episode(doc(arch_actions()[:2] + [place(0, "hexagon", (8, 2))])))
    # robot 0 let go of its link (block 0) and holds the new hexagon (block 2) on top of it
    assert rep.final.structure.holds == (2, 1)
    assert rep.outcome is EpisodeOutcome.INCOMPLETE


def test_hold_false_places_an_unheld_block() -> None:
    actions = [place(0, "hexagon", (9, 0), hold=False)]
    rep = replay(parse_episode(doc(actions)))
    assert rep.final.structure.holds == (-1, -1) and rep.final.outcome is Outcome.OK


def test_unheld_block_that_cannot_stand_is_a_failure() -> None:
    # a hexagon hanging up and to the right of the pillar, not held: it falls
    actions = [place(0, "hexagon", (9, 0), hold=False), place(1, "hexagon", (10, 1), hold=False)]
    with pytest.raises(
        EpisodeFileError, match=r"^step 2: the structure falls when robot 1 lets go of the new hexagon$"
    ):
        replay(parse_episode(doc(actions)))


def test_stay_changes_nothing_and_release_must_stand() -> None:
    actions = [
        place(0, "hexagon", (9, 0)),
        place(1, "hexagon", (10, 1)),
        {"robot": 0, "stay": True},
        {"robot": 0, "release": True},
        {"robot": 1, "release": True},
    ]
    rep = replay(parse_episode(doc(actions)), strict=False)
    assert rep.frames[3].structure is rep.frames[2].structure
    assert rep.frames[3].result is rep.frames[2].result  # a stay solves nothing
    assert rep.frames[4].structure.holds == (-1, 1)  # the pillar stands on its own
    assert rep.final.outcome is Outcome.FAILURE and rep.final.index == 5
    assert rep.message == "step 5: robot 1 cannot let go of block 1: the structure falls"
    kinds = {fp.kind for fp in rep.final.failure_points}
    assert "tension" in kinds


def test_release_of_a_robot_holding_nothing_is_a_no_op() -> None:
    rep = replay(parse_episode(doc([{"robot": 1, "release": True}])))
    assert rep.final.outcome is Outcome.OK and rep.final.structure.n_blocks == 0


def test_collision_is_rejected_with_the_step_and_what_it_hits() -> None:
    actions = arch_actions()[:2] + [place(0, "hexagon", (7, 0))]
    with pytest.raises(EpisodeFileError, match=r"^step 3: the hexagon at \(7, 0\) collides with block 1$"):
        replay(parse_episode(doc(actions)))
    rep = replay(parse_episode(doc(actions)), strict=False)
    assert rep.final.outcome is Outcome.FAILURE and rep.final.attempt is not None
    assert rep.final.structure.n_blocks == 2 and rep.final.structure.holds == (-1, 1)


def test_block_on_a_ground_cell_collides_with_the_ground() -> None:
    with pytest.raises(EpisodeFileError, match=r"^step 1: .* collides with ground 1$"):
        replay(parse_episode(doc([{"robot": 0, "place": {"cells": [[9, 0, 1]]}}])))


def test_out_of_bounds_is_rejected_with_the_step() -> None:
    with pytest.raises(
        EpisodeFileError, match=r"^step 1: the hexagon at \(14, 8\) lies outside the 15x10 grid$"
    ):
        replay(parse_episode(doc([place(0, "hexagon", (14, 8))])))


def test_actions_after_a_success_are_an_error() -> None:
    actions = arch_actions() + [{"robot": 1, "stay": True}]
    with pytest.raises(EpisodeFileError, match=r"^step 4: the episode already ended in success at step 3"):
        replay(parse_episode(doc(actions)))
    rep = replay(parse_episode(doc(actions)), strict=False)
    assert rep.success and len(rep.frames) == 4 and rep.message.startswith("step 4: ")


def test_connected_but_not_standing_keeps_the_robots_holding() -> None:
    # the thesis's 3-hexagon arch across gap 3: connected, but it stands only while robot 0 holds block 2
    s = gap3()
    rec = EpisodeRecorder(s)
    rec.place_relative(0, 1, 0, HEX, 0, 0).place_relative(1, 2, 0, HEX, 0, 5).place_relative(
        0, 3, 0, HEX, 0, 1
    )
    rep = replay(rec.spec())
    assert rep.final.structure.connected
    assert rep.final.outcome is Outcome.OK and rep.outcome is EpisodeOutcome.INCOMPLETE
    assert rep.final.structure.holds[0] == 2


def test_replay_uses_one_lp_per_state() -> None:
    solver = StaticsSolver()
    replay(parse_episode(doc(arch_actions())), solver=solver)
    # setup: no blocks, nothing to solve; steps 1 and 2: the new state; step 3: the release check and
    # the all-release check of the connected structure (the held state before it is not a frame)
    assert solver.solves == 4


# --------------------------------------------------------------------------- validation


BAD: list[tuple[str, Any, str]] = [
    ("not an object", [], r"^an episode file must hold a JSON object$"),
    ("format", {"format": "drystone.structure/1"}, r"^'format' must be 'drystone.episode/1'"),
    ("unknown top key", {**doc([]), "extra": 1}, r"^episode: unknown key 'extra'"),
    ("no setup", {"format": "drystone.episode/1", "actions": []}, r"^an episode needs a 'setup'"),
    ("setup grid", doc([], grid=[0, 3]), r"^setup: 'grid' must be \[W, H\]"),
    ("setup key", doc([], blocks=[]), r"^setup: unknown key 'blocks'"),
    ("setup physics", doc([], physics={"friction": "high"}), r"^setup: physics.friction must be a number"),
    ("setup ground", doc([], grounds=[{"cells": [[99, 0, 1]]}]), r"^setup: ground 0: cells must lie inside"),
    ("actions not a list", {**doc([]), "actions": {}}, r"^'actions' must be a list"),
    (
        "robot range",
        doc([{"robot": 2, "stay": True}]),
        r"^step 1: robot 2 does not exist \(physics.robots = 2\)$",
    ),
    ("robot type", doc([{"robot": True, "stay": True}]), r"^step 1: 'robot' must be a robot index"),
    ("two kinds", doc([{"robot": 0, "stay": True, "release": True}]), r"^step 1: give exactly one of"),
    ("no kind", doc([{"robot": 0}]), r"^step 1: give exactly one of"),
    ("stay false", doc([{"robot": 0, "stay": False}]), r"^step 1: 'stay' must be true"),
    (
        "hold with stay",
        doc([{"robot": 0, "stay": True, "hold": True}]),
        r"^step 1: 'hold' is only allowed with 'place'$",
    ),
    ("hold type", doc([place(0, "hexagon", (9, 0), hold="yes")]), r"^step 1: 'hold' must be true or false"),
    ("unknown action key", doc([{"robot": 0, "stay": True, "why": 1}]), r"^step 1: unknown key 'why'"),
    (
        "unknown shape",
        doc([{"robot": 0, "place": {"shape": "cube", "cells": [[1, 1, 0]]}}]),
        r"^step 1: unknown shape \"cube\"",
    ),
    (
        "wrong cells",
        doc([{"robot": 0, "place": {"shape": "hexagon", "cells": [[1, 1, 0]]}}]),
        r"^step 1: cells do not form a 'hexagon'",
    ),
    ("bad cell", doc([{"robot": 0, "place": {"cells": [[1, 1, 2]]}}]), r"^step 1: cell \[1, 1, 2\] has r=2"),
    ("disconnected custom", doc([{"robot": 0, "place": {"cells": [[1, 1, 0], [5, 5, 0]]}}]), r"^step 1: "),
    (
        "place key",
        doc([{"robot": 0, "place": {"cells": [[1, 1, 0]], "held_by": 0}}]),
        r"^step 1: unknown key 'held_by' in 'place'",
    ),
    ("meta type", {**doc([]), "meta": []}, r"^'meta' must be an object$"),
    ("meta outcome", {**doc([]), "meta": {"outcome": "won"}}, r"^meta.outcome must be one of"),
    ("meta gap", {**doc([]), "meta": {"gap": "3"}}, r"^meta.gap must be an integer"),
]


@pytest.mark.parametrize(("what", "data", "pattern"), BAD, ids=[b[0] for b in BAD])
def test_malformed_episodes_are_rejected_with_one_line(what: str, data: Any, pattern: str) -> None:
    with pytest.raises(EpisodeFileError, match=pattern) as info:
        parse_episode(data)
    assert "\n" not in str(info.value)


def test_the_step_of_a_malformed_action_is_counted_from_one() -> None:
    actions = arch_actions()
    actions[2] = {"robot": 7, "stay": True}
    with pytest.raises(EpisodeFileError, match=r"^step 3: robot 7 does not exist"):
        parse_episode(doc(actions))


def test_bad_json_text() -> None:
    with pytest.raises(EpisodeFileError, match=r"^not valid JSON: "):
        loads_episode("{")


def test_custom_blocks_and_shape_names_in_any_cell_order() -> None:
    cells = cells_of("hexagon", (9, 0))
    data = doc(
        [
            {"robot": 0, "place": {"shape": "hexagon", "cells": cells[::-1]}},
            {"robot": 1, "place": {"cells": [[8, 2, 0]], "friction": 0.9}},
        ]
    )
    spec = parse_episode(data)
    assert spec.actions[0].placement is not None and spec.actions[0].placement.offset == (9, 0)
    custom = spec.actions[1].placement
    assert custom is not None and custom.shape.name == "custom" and custom.friction == 0.9
    assert parse_episode(episode_to_dict(spec)) == spec
    assert replay(spec).final.structure.n_blocks == 2


# --------------------------------------------------------------------------- recording and writing


def test_recorder_matches_the_shipped_arch() -> None:
    rec = EpisodeRecorder(gap3())
    for i, (name, off) in enumerate(ARCH):
        rec.place(i % 2, catalogue(name), off)
    shipped = load_episode(EPISODES / "arch-gap3.json")
    assert rec.spec(**dict(shipped.meta)) == shipped
    assert rec.structure.n_blocks == 3 and rec.structure.holds == (2, 1)


def test_recorder_rejects_a_setup_with_blocks_and_unknown_robots() -> None:
    s = gap3().place(HEX, (9, 0)).structure
    with pytest.raises(ValueError, match="no blocks"):
        EpisodeRecorder(s)
    with pytest.raises(ValueError, match="robot 3 does not exist"):
        EpisodeRecorder(gap3()).stay(3)


def test_recorder_records_a_colliding_placement_for_replay_to_reject() -> None:
    rec = EpisodeRecorder(gap3()).place(0, HEX, (9, 0)).place(1, HEX, (9, 0))
    assert rec.structure.n_blocks == 1 and len(rec.actions) == 2
    with pytest.raises(EpisodeFileError, match=r"^step 2: .* collides with block 0$"):
        replay(rec.spec())


def test_episode_from_structures_recovers_the_actions() -> None:
    s0 = gap3()
    s1 = s0.place(LINKH, (8, 0), held_by=0).structure
    s2 = s1.place(HEX, (7, 0), held_by=1).structure
    s3 = s2.release(0).place(LINKH, (5, 0), held_by=0).structure
    spec = episode_from_structures([s0, s1, s2, s2, s3], robots=[0, 1, 1, 0])
    assert [a.kind.value for a in spec.actions] == ["place", "place", "stay", "place"]
    assert [a.robot for a in spec.actions] == [0, 1, 1, 0]
    assert replay(spec).success
    auto = episode_from_structures([s0, s1, s2])  # the robots are the holders of the new blocks
    assert [a.robot for a in auto.actions] == [0, 1]
    unheld = s2.release(0).place(LINKH, (5, 0)).structure
    with pytest.raises(ValueError, match="step 3: nobody holds the new block"):
        episode_from_structures([s0, s1, s2, unheld])
    done = episode_from_structures([s0, s1, s2, s3.release_all()], robots=[0, 1, 0])
    assert done.actions[2].hold and replay(done).success  # the automatic release of a success
    rel = episode_from_structures([s0, s1, s1.release(0)])
    assert rel.actions[1] == Action.release(0)
    with pytest.raises(ValueError, match="not one action apart"):
        episode_from_structures([s0, s2])


def test_write_episode_is_atomic_and_readable(tmp_path: Path) -> None:
    spec = load_episode(EPISODES / "arch-gap3.json")
    target = tmp_path / "e.json"
    target.write_text("old", encoding="utf-8")
    target.chmod(0o644)
    write_episode(spec, target)
    assert load_episode(target) == spec
    assert target.stat().st_mode & 0o777 == 0o644  # the replaced file's permissions, not mkstemp's 0o600
    fresh = write_episode(spec, tmp_path / "new.json")
    assert fresh.stat().st_mode & 0o044  # readable by others unless the umask forbids it (not 0o600)
    fresh.unlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.json"]  # no temporary file left behind
    with pytest.raises(OSError):
        write_episode(spec, tmp_path / "missing" / "e.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.json"]


def test_with_meta_and_equality() -> None:
    spec = parse_episode(doc(arch_actions()))
    other = spec.with_meta(title="t")
    assert other.meta == {"title": "t"} and other != spec and other.actions == spec.actions
    d = episode_to_dict(other)
    assert d["meta"] == {"title": "t"} and json.loads(json.dumps(d)) == d
    changed = copy.deepcopy(doc(arch_actions()))
    changed["actions"][0]["hold"] = False
    assert parse_episode(changed) != spec
