"""``drystone check``: the structure-file format and the verdict of DESIGN.md §4.

Most tests call :func:`drystone.cli.main` in-process and read stdout/stderr with ``capsys``; one test
runs ``python -m drystone check --help`` in a subprocess.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import drystone
from drystone.cli import main
from drystone.sim import build, loads_structure, parse_structure, structure_to_dict, verdict

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXAMPLE_FILES = sorted(p.name for p in EXAMPLES.glob("*.json"))

VERDICT_KEYS = {"collision", "out_of_bounds", "stable", "connected", "robots", "failure_points"}
ROBOT_KEYS = {"robot", "block", "force", "torque"}
FAILURE_KINDS = {"tension", "friction", "robot_force", "robot_torque"}

# The hexagon of the examples, resting on the ground triangle (6, 0, 1), and one stacked up and right.
HEX = [[6, 0, 0], [6, 1, 1], [6, 1, 0], [5, 2, 1], [5, 1, 0], [5, 1, 1]]
HEX_UP = [[7, 1, 0], [7, 2, 1], [7, 2, 0], [6, 3, 1], [6, 2, 0], [6, 2, 1]]


def shifted(cells: list[list[int]], dx: int = 0, dy: int = 0) -> list[list[int]]:
    return [[x + dx, y + dy, r] for x, y, r in cells]


def valid_doc() -> dict[str, Any]:
    """A small well-formed file: one ground triangle, a hexagon on it, a second hexagon held by robot 0."""
    return {
        "format": "drystone.structure/1",
        "grid": [15, 10],
        "physics": {"friction": 0.5, "robots": 2},
        "grounds": [{"cells": [[6, 0, 1]]}],
        "blocks": [
            {"shape": "hexagon", "cells": copy.deepcopy(HEX)},
            {"shape": "hexagon", "cells": copy.deepcopy(HEX_UP), "held_by": 0},
        ],
    }


def write(tmp_path: Path, doc: Any, name: str = "s.json") -> str:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return str(path)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["check", *argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def check_json(capsys: pytest.CaptureFixture[str], path: str | Path, *flags: str) -> dict[str, Any]:
    """The one verdict of ``check PATH --json``, with failure points unless ``flags`` say otherwise."""
    code, out, err = run(capsys, str(path), "--json", *(flags or ("--failure-points",)))
    assert code == 0, err
    assert err == ""
    lines = out.splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def example(name: str) -> dict[str, Any]:
    return json.loads((EXAMPLES / name).read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- the example files


def test_examples_are_all_present() -> None:
    assert EXAMPLE_FILES == [
        "arch-hexagons-gap2.json", "arch-hexagons-gap3-held.json", "arch-links-gap3.json",
        "cantilever-held.json", "cantilever-released.json", "colliding-pair.json",
    ]


@pytest.mark.parametrize("name", ["arch-hexagons-gap2.json", "arch-links-gap3.json"])
def test_unheld_arches_are_stable_and_connected(capsys, name) -> None:
    v = check_json(capsys, EXAMPLES / name)
    assert v == {
        "collision": False, "out_of_bounds": False, "stable": True, "connected": True,
        "robots": [], "failure_points": [],
    }


def test_held_arch_reports_the_robot_force(capsys) -> None:
    v = check_json(capsys, EXAMPLES / "arch-hexagons-gap3-held.json")
    assert (v["collision"], v["out_of_bounds"], v["stable"], v["connected"]) == (False, False, True, True)
    assert v["failure_points"] == []
    [robot] = v["robots"]
    assert set(robot) == ROBOT_KEYS
    assert (robot["robot"], robot["block"], robot["torque"]) == (0, 2, 0)
    assert robot["force"] == pytest.approx([2.0466, 8.9003], abs=1e-3)


def test_held_cantilever_robot_carries_the_block_weight(capsys) -> None:
    v = check_json(capsys, EXAMPLES / "cantilever-held.json")
    assert v["stable"] is True and v["connected"] is True
    assert v["robots"] == [{"robot": 0, "block": 1, "force": pytest.approx([0.0, 6.0], abs=1e-6), "torque": 0}]
    assert v["failure_points"] == []


def test_released_cantilever_is_unstable_with_failure_points(capsys) -> None:
    v = check_json(capsys, EXAMPLES / "cantilever-released.json")
    assert (v["collision"], v["out_of_bounds"], v["stable"], v["connected"]) == (False, False, False, True)
    assert v["robots"] == []
    assert v["failure_points"], "an unstable structure names where it fails"
    for f in v["failure_points"]:
        assert {"block", "point", "kind"} <= set(f) <= {"block", "point", "kind", "amount"}
        assert f["block"] in (0, 1)
        assert len(f["point"]) == 2 and all(isinstance(c, float) for c in f["point"])
        assert f["kind"] in FAILURE_KINDS
        assert f["amount"] > 0
    assert {f["kind"] for f in v["failure_points"]} >= {"tension"}


def test_colliding_pair_is_a_collision_verdict(capsys) -> None:
    v = check_json(capsys, EXAMPLES / "colliding-pair.json")
    assert v == {
        "collision": True, "out_of_bounds": False, "stable": None, "connected": None,
        "robots": [], "failure_points": [],
    }


@pytest.mark.parametrize("name", EXAMPLE_FILES)
def test_example_verdict_has_exactly_the_design_keys(capsys, name) -> None:
    v = check_json(capsys, EXAMPLES / name)
    assert set(v) == VERDICT_KEYS
    assert "file" not in v
    assert isinstance(v["collision"], bool) and isinstance(v["out_of_bounds"], bool)
    for r in v["robots"]:
        assert set(r) == ROBOT_KEYS


@pytest.mark.parametrize("name", [n for n in EXAMPLE_FILES if n != "colliding-pair.json"])
def test_example_round_trips_through_structure_to_dict(name) -> None:
    spec = loads_structure((EXAMPLES / name).read_text(encoding="utf-8"))
    built = build(spec)
    assert built.structure is not None
    doc = structure_to_dict(built.structure)
    again = parse_structure(json.loads(json.dumps(doc)))  # through real JSON text
    assert verdict(again) == verdict(spec)
    assert doc["format"] == "drystone.structure/1"
    assert [b.get("held_by") for b in doc["blocks"]] == [b.held_by for b in spec.blocks]


# --------------------------------------------------------------------------- several files


def test_several_files_give_json_lines_in_order(capsys) -> None:
    names = ["cantilever-released.json", "arch-hexagons-gap2.json", "colliding-pair.json"]
    paths = [str(EXAMPLES / n) for n in names]
    code, out, err = run(capsys, *paths, "--json")
    assert code == 0 and err == ""
    lines = [json.loads(line) for line in out.splitlines()]
    assert [v["file"] for v in lines] == paths
    for v in lines:
        assert set(v) == VERDICT_KEYS | {"file"}
    assert [v["stable"] for v in lines] == [False, True, None]
    assert [v["collision"] for v in lines] == [False, False, True]


def test_several_files_with_a_malformed_one(capsys, tmp_path) -> None:
    bad = write(tmp_path, {"format": "drystone.structure/0"}, "bad.json")
    good = str(EXAMPLES / "cantilever-held.json")
    code, out, err = run(capsys, good, bad, good, "--json")
    assert code == 2
    assert err == ""
    first, middle, last = (json.loads(line) for line in out.splitlines())
    assert first["file"] == good and first["stable"] is True
    assert set(middle) == {"file", "error"}
    assert middle["file"] == bad and "format" in middle["error"]
    assert last == first


def test_several_files_human_output_with_a_malformed_one(capsys, tmp_path) -> None:
    bad = write(tmp_path, "{", "bad.json")
    good = str(EXAMPLES / "arch-hexagons-gap2.json")
    code, out, err = run(capsys, bad, good)
    assert code == 2
    assert len(err.splitlines()) == 1 and bad in err and "JSON" in err
    assert out == f"{good}: stable, connected\n"


def test_files_with_the_same_text_are_solved_once_and_each_gets_its_verdict(capsys, tmp_path, monkeypatch) -> None:
    """Same text, same verdict: ``check`` parses, builds and solves a repeated text once; every file
    still gets its own line (with its own name), and a file with other text is checked on its own."""
    from drystone.sim import fileio

    calls: list[int] = []
    real = fileio.build

    def counting(spec, *a, **k):
        calls.append(len(spec.blocks))
        return real(spec, *a, **k)

    monkeypatch.setattr(fileio, "build", counting)
    text = (EXAMPLES / "cantilever-released.json").read_text()
    a, b = write(tmp_path, text, "a.json"), write(tmp_path, text, "b.json")
    other = str(EXAMPLES / "arch-hexagons-gap2.json")
    code, out, err = run(capsys, a, other, b, a, "--json", "--failure-points")
    assert code == 0 and err == ""
    lines = [json.loads(line) for line in out.splitlines()]
    assert [v["file"] for v in lines] == [a, other, b, a]
    assert len(calls) == 2  # one verdict per distinct text
    alone = json.loads(run(capsys, b, "--json", "--failure-points")[1])
    for v in (lines[0], lines[2], lines[3]):
        assert {k: v[k] for k in VERDICT_KEYS} == alone
    assert lines[0]["stable"] is False and lines[0]["failure_points"]
    assert lines[1]["stable"] is True
    # the human-readable output repeats the verdict too
    code, out, _ = run(capsys, a, b, "--failure-points")
    first, second = out.split(f"{b}:")
    assert first.startswith(f"{a}: UNSTABLE") and "failure:" in first
    assert first[len(a) + 1 :] == second  # the same lines under each name


# --------------------------------------------------------------------------- malformed input


def _set(path: tuple, value: Any):
    def mutate(doc: dict[str, Any]) -> None:
        target = doc
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return mutate


def _delete(key: str):
    return lambda doc: doc.pop(key)


MALFORMED = [
    # (id, change to valid_doc() or raw text, a word the message must contain)
    ("bad-json", '{"format": "drystone.structure/1", "grid": [15, 10],', "JSON"),
    ("not-an-object", "[1, 2, 3]", "object"),
    ("wrong-format", _set(("format",), "drystone.structure/2"), "format"),
    ("missing-format", _delete("format"), "format"),
    ("grid-one-number", _set(("grid",), [15]), "grid"),
    ("grid-zero", _set(("grid",), [0, 10]), "grid"),
    ("grid-string", _set(("grid",), "15x10"), "grid"),
    ("grid-huge", _set(("grid",), [10**30, 10]), "grid"),
    ("unknown-top-key", _set(("extra",), 1), "'extra'"),
    ("unknown-physics-key", _set(("physics", "gravity"), 9.81), "'gravity'"),
    ("physics-friction-string", _set(("physics", "friction"), "0.5"), "physics.friction"),
    ("physics-robots-float", _set(("physics", "robots"), 2.5), "physics.robots"),
    ("physics-robots-negative", _set(("physics", "robots"), -1), "physics.robots"),
    ("physics-force-triple", _set(("physics", "robot_max_force"), [1, 2, 3]), "robot_max_force"),
    ("physics-force-negative", _set(("physics", "robot_max_force"), -1.0), "robot_max_force"),
    ("physics-kernel-too-big", _set(("physics", "kernel"), 1.0), "kernel"),
    ("physics-not-object", _set(("physics",), [0.5]), "physics"),
    ("unknown-shape", _set(("blocks", 0, "shape"), "pentagon"), "unknown shape"),
    ("cells-not-the-shape", _set(("blocks", 0, "shape"), "linkh"), "'linkh'"),
    ("cells-one-missing", _set(("blocks", 0, "cells"), HEX[:5]), "'hexagon'"),
    ("custom-not-connected", _set(("blocks", 0), {"cells": [[6, 0, 0], [8, 0, 0]]}), "edge-connected"),
    ("r-is-2", _set(("blocks", 0, "cells", 0), [6, 0, 2]), "r must be 0"),
    ("cell-not-a-triple", _set(("blocks", 0, "cells", 0), [6, 0]), "[x, y, r]"),
    ("cells-empty", _set(("blocks", 0, "cells"), []), "cells"),
    ("duplicate-cell", _set(("blocks", 0, "cells"), [*HEX, [6, 0, 0]]), "twice"),
    ("unknown-block-key", _set(("blocks", 0, "colour"), "red"), "'colour'"),
    ("block-friction-negative", _set(("blocks", 0, "friction"), -0.1), "friction"),
    ("held-by-out-of-range", _set(("blocks", 1, "held_by"), 2), "held_by=2"),
    ("held-by-negative", _set(("blocks", 1, "held_by"), -1), "held_by"),
    ("held-by-string", _set(("blocks", 1, "held_by"), "0"), "held_by"),
    ("held-by-float", _set(("blocks", 1, "held_by"), 0.0), "held_by"),
    ("held-by-bool", _set(("blocks", 1, "held_by"), True), "held_by"),
    ("held-by-no-robots", _set(("physics", "robots"), 0), "robots=0"),
    ("one-robot-two-blocks", _set(("blocks", 0, "held_by"), 0), "robot 0 already holds block 0"),
    ("blocks-not-a-list", _set(("blocks",), {"shape": "hexagon"}), "blocks"),
    ("ground-outside-grid", _set(("grounds",), [{"cells": [[15, 0, 1]]}]), "inside the 15x10 grid"),
    ("ground-negative-x", _set(("grounds",), [{"cells": [[-1, 0, 1]]}]), "grid"),
    ("overlapping-grounds", _set(("grounds",), [{"cells": [[6, 0, 1]]}, {"cells": [[6, 0, 1], [9, 0, 1]]}]),
     "also in ground 0"),
    ("empty-grounds", _set(("grounds",), []), "grounds"),
    ("missing-grounds", _delete("grounds"), "grounds"),
    ("ground-without-cells", _set(("grounds",), [{}]), "cells"),
    ("unknown-ground-key", _set(("grounds", 0, "height"), 1), "'height'"),
]


@pytest.mark.parametrize(("change", "word"), [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_malformed_file_exits_2_with_one_line(capsys, tmp_path, change, word) -> None:
    if isinstance(change, str):
        text = change
    else:
        doc = valid_doc()
        change(doc)
        text = json.dumps(doc)
    path = write(tmp_path, text)
    for argv in ([path], [path, "--json"]):
        code, out, err = run(capsys, *argv)
        assert code == 2
        assert out == ""
        assert err.endswith("\n") and len(err.splitlines()) == 1, err
        assert err.startswith(f"drystone check: {path}: ")
        assert word in err, err


def test_the_valid_doc_of_the_malformed_cases_is_well_formed(capsys, tmp_path) -> None:
    v = check_json(capsys, write(tmp_path, valid_doc()))
    assert v["stable"] is True
    assert v["robots"] == [{"robot": 0, "block": 1, "force": pytest.approx([0.0, 6.0], abs=1e-6), "torque": 0}]


def test_a_checked_physics_object_does_not_let_a_wrong_type_through(capsys, tmp_path) -> None:
    """Files of one setup share their physics object, whose validation is remembered: 2.0 robots (equal
    to 2 in Python) stays malformed after a file with 2 robots, and 1 and 1.0 give the same verdict."""
    assert check_json(capsys, write(tmp_path, valid_doc(), "a.json"))["stable"] is True
    doc = valid_doc()
    doc["physics"]["robots"] = 2.0
    code, _, err = run(capsys, write(tmp_path, doc, "b.json"))
    assert code == 2 and "physics.robots" in err
    one, one_f = valid_doc(), valid_doc()
    one["physics"]["friction"], one_f["physics"]["friction"] = 1, 1.0
    assert check_json(capsys, write(tmp_path, one, "c.json")) == check_json(capsys, write(tmp_path, one_f, "d.json"))


def test_missing_file(capsys, tmp_path) -> None:
    path = str(tmp_path / "nowhere.json")
    code, out, err = run(capsys, path, "--json")
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1
    assert path in err and "No such file" in err


def test_missing_file_among_several(capsys, tmp_path) -> None:
    path = str(tmp_path / "nowhere.json")
    good = str(EXAMPLES / "arch-links-gap3.json")
    code, out, err = run(capsys, path, good, "--json")
    assert code == 2 and err == ""
    missing, checked = (json.loads(line) for line in out.splitlines())
    assert missing == {"file": path, "error": missing["error"]} and "No such file" in missing["error"]
    assert checked["file"] == good and checked["stable"] is True


def test_not_utf8(capsys, tmp_path) -> None:
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"format": "\xff"}')
    code, out, err = run(capsys, str(path))
    assert code == 2 and out == "" and len(err.splitlines()) == 1


# --------------------------------------------------------------------------- verdicts of well-formed files


def test_block_out_of_bounds(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["blocks"][1]["cells"] = shifted(HEX_UP, dy=7)  # rows 8..10 in a grid of height 10
    v = check_json(capsys, write(tmp_path, doc))
    assert v == {
        "collision": False, "out_of_bounds": True, "stable": None, "connected": None,
        "robots": [], "failure_points": [],
    }


def test_block_left_of_the_grid(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["blocks"] = [{"shape": "triangle_up", "cells": [[-1, 0, 0]]}]
    v = check_json(capsys, write(tmp_path, doc))
    assert (v["out_of_bounds"], v["collision"], v["stable"]) == (True, False, None)


def test_block_on_a_ground_cell_is_a_collision(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["blocks"] = [{"shape": "triangle_down", "cells": [[6, 0, 1]]}]
    v = check_json(capsys, write(tmp_path, doc))
    assert (v["collision"], v["out_of_bounds"], v["stable"], v["connected"]) == (True, False, None, None)


def test_two_grounds_without_blocks_are_not_connected(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["grounds"] = [{"cells": [[1, 0, 1]]}, {"cells": [[9, 0, 1]]}]
    doc["blocks"] = []
    v = check_json(capsys, write(tmp_path, doc))
    assert (v["stable"], v["connected"]) == (True, False)


def test_physics_and_blocks_are_optional(capsys, tmp_path) -> None:
    doc = {"format": "drystone.structure/1", "grid": [15, 10], "grounds": [{"cells": [[6, 0, 1]]}]}
    v = check_json(capsys, write(tmp_path, doc))
    assert (v["collision"], v["stable"], v["connected"]) == (False, True, True)


def test_custom_block_and_null_hold(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["blocks"] = [{"cells": list(reversed(HEX)), "held_by": None}]  # no "shape": a custom block
    v = check_json(capsys, write(tmp_path, doc))
    assert (v["stable"], v["connected"], v["robots"]) == (True, True, [])


def test_catalogue_cells_in_any_order(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["blocks"][0]["cells"] = list(reversed(HEX))
    assert check_json(capsys, write(tmp_path, doc))["stable"] is True


def test_robot_max_force_pair_bounds_each_component(capsys, tmp_path) -> None:
    doc = example("cantilever-held.json")
    doc["physics"]["robot_max_force"] = [0.0, 6.0]  # enough to lift the weight 6 straight up
    v = check_json(capsys, write(tmp_path, doc, "a.json"))
    assert v["stable"] is True
    assert v["robots"][0]["force"] == pytest.approx([0.0, 6.0], abs=1e-6)

    doc["physics"]["robot_max_force"] = [6.0, 0.0]  # no vertical force: it must push sideways
    v = check_json(capsys, write(tmp_path, doc, "b.json"))
    fx, fy = v["robots"][0]["force"]
    assert fy == pytest.approx(0.0, abs=1e-9) and 0 < abs(fx) <= 6.0 + 1e-9

    doc["physics"]["robot_max_force"] = [0.0, 5.0]  # too weak
    v = check_json(capsys, write(tmp_path, doc, "c.json"))
    assert v["stable"] is False
    assert v["robots"] == [{"robot": 0, "block": 1, "force": None, "torque": None}]
    assert "robot_force" in {f["kind"] for f in v["failure_points"]}


def test_per_block_friction_overrides_the_default(capsys, tmp_path) -> None:
    doc = example("arch-hexagons-gap2.json")
    doc["physics"]["friction"] = 0.0
    assert check_json(capsys, write(tmp_path, doc, "a.json"))["stable"] is False
    for b in doc["blocks"]:
        b["friction"] = 0.5
    assert check_json(capsys, write(tmp_path, doc, "b.json"))["stable"] is True


def test_round_trip_keeps_pair_force_and_block_friction(tmp_path) -> None:
    doc = example("cantilever-held.json")
    doc["physics"]["robot_max_force"] = [3.0, 7.0]
    doc["blocks"][0]["friction"] = 0.8
    spec = parse_structure(doc)
    back = structure_to_dict(build(spec).structure)
    assert back["physics"]["robot_max_force"] == [3.0, 7.0]
    assert back["blocks"][0]["friction"] == 0.8
    assert verdict(parse_structure(back)) == verdict(spec)


# --------------------------------------------------------------------------- human-readable output


def test_human_output(capsys) -> None:
    names = ["arch-hexagons-gap3-held.json", "cantilever-released.json", "colliding-pair.json"]
    paths = [str(EXAMPLES / n) for n in names]
    code, out, err = run(capsys, *paths, "--failure-points")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == f"{paths[0]}: stable, connected"
    assert lines[1] == "  robot 0 holds block 2: force (2.047, 8.900), torque 0.000"
    assert lines[2] == f"{paths[1]}: UNSTABLE, connected"
    assert lines[3].startswith("  failure: block ")
    assert lines[-1] == f"{paths[2]}: invalid placement (collision); stability not checked"
    assert not any(line.lstrip().startswith("{") for line in lines)


def test_failure_points_are_asked_for(capsys, tmp_path) -> None:
    """Without --failure-points an unstable verdict has "failure_points": null (the soft LP is not
    solved) and the human-readable line says how to ask for them; the rest of the verdict is the same."""
    released = str(EXAMPLES / "cantilever-released.json")
    full = check_json(capsys, released)
    short = check_json(capsys, released, "--no-failure-points")
    assert full["failure_points"] and short["failure_points"] is None
    assert check_json(capsys, released, "--json") == short  # the default
    assert {**full, "failure_points": None} == short
    stable = str(EXAMPLES / "arch-hexagons-gap2.json")
    assert check_json(capsys, stable, "--json")["failure_points"] == []  # nothing to name
    code, out, err = run(capsys, released)
    assert code == 0 and err == ""
    assert out.splitlines() == [f"{released}: UNSTABLE, connected",
                                f"  (where it fails: drystone check --failure-points {released})"]
    with pytest.raises(SystemExit) as exc:
        main(["check", released, "--failure-points", "--no-failure-points"])
    assert exc.value.code == 2 and "not allowed with argument" in capsys.readouterr().err


def test_human_output_of_an_unstable_hold(capsys, tmp_path) -> None:
    doc = example("cantilever-held.json")
    doc["physics"]["robot_max_force"] = 1.0
    code, out, _ = run(capsys, write(tmp_path, doc), "--failure-points")
    assert code == 0
    assert ": UNSTABLE, connected\n  robot 0 holds block 1\n" in out
    assert "robot_force" in out


# --------------------------------------------------------------------------- help


def test_check_help_documents_the_format() -> None:
    src = str(Path(drystone.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [src, os.environ.get("PYTHONPATH")]))}
    proc = subprocess.run(
        [sys.executable, "-m", "drystone", "check", "--help"],
        capture_output=True, text=True, env=env, timeout=60, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    for needle in ("usage: drystone check", "--json", "drystone.structure/1", "held_by", "robot_max_force",
                   "robot_max_torque", "failure_points", "Exit status", "JSON Lines"):
        assert needle in proc.stdout, needle


# --------------------------------------------------------------------------- known bugs (see the report)


def test_unsupported_block_is_an_unstable_verdict(capsys, tmp_path) -> None:
    doc = valid_doc()
    doc["blocks"] = [{"shape": "hexagon", "cells": shifted(HEX, dy=4)}]  # floats in the air, not held
    v = check_json(capsys, write(tmp_path, doc))
    assert (v["collision"], v["out_of_bounds"], v["stable"]) == (False, False, False)
    assert [(f["block"], f["kind"]) for f in v["failure_points"]] == [(0, "unsupported")]


@pytest.mark.parametrize("change", [_set(("physics", "friction"), 10**400),
                                    _set(("blocks", 0, "cells", 0), [10**30, 0, 0])],
                         ids=["huge-friction", "huge-cell"])
def test_huge_integer_is_malformed(capsys, tmp_path, change) -> None:
    doc = valid_doc()
    change(doc)
    code, _, err = run(capsys, write(tmp_path, doc))
    assert code == 2 and len(err.splitlines()) == 1


def test_a_reader_that_goes_away_ends_the_command_quietly() -> None:
    # `drystone check --json *.json | head -1`: more lines than a pipe holds (so the writer must see the
    # closed pipe), the reader closes after the first; no traceback, the status of a SIGPIPE'd tool
    files = [str(EXAMPLES / name) for name in EXAMPLE_FILES] * 60
    proc = subprocess.Popen(
        [sys.executable, "-m", "drystone", "check", "--json", *files],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    first = json.loads(proc.stdout.readline())
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert first["file"] == files[0]
    assert "Traceback" not in err and "BrokenPipe" not in err, err


@pytest.mark.parametrize("command", [["train", "--preset", "quick-sac"], ["robustness"]])
def test_every_output_option_has_the_short_form_o(command) -> None:
    from drystone.cli import build_parser

    args, _ = build_parser().parse_known_args([*command, "-o", "somewhere"])
    assert args.out == "somewhere"


def test_an_episode_file_is_named_as_one_with_the_command_that_reads_it(capsys) -> None:
    path = str(EXAMPLES / "episodes" / "arch-gap3.json")
    code, out, err = run(capsys, path)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1
    assert "an episode (drystone.episode/1), not a structure" in err and f"drystone render {path}" in err
