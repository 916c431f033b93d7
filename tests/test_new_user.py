"""What a new user hit (issue 13): outputs into folders that do not exist yet, outputs checked before
the work, standard input and byte-order marks for ``check``, conflicting options, the Gymnasium ids
after ``import drystone``, and ``--list-keys`` that says what each key means."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from drystone.cli import main
from drystone.sim.atomic import write_atomic

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "arch-hexagons-gap2.json"


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


# ------------------------------------------------------------------------------------------- outputs
def test_plan_creates_the_output_folders(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new" / "deeper"
    code, stdout, err = cli(capsys, "plan", "--gap", "2", "--setup", "quick", "-o", str(out / "p.json"),
                            "--gif", str(tmp_path / "other" / "p.gif"))
    assert code == 0, err
    assert (out / "p.json").is_file() and (tmp_path / "other" / "p.gif").is_file()


def test_plan_checks_its_outputs_before_searching(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from drystone.plan import planner

    def no_search(*a: object, **k: object) -> None:
        raise AssertionError("the search ran although an output cannot be written")

    monkeypatch.setattr(planner, "plan_gap", no_search)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv, expect in (
        (("-o", str(blocker / "p.json")), "a file of that name is in the way"),
        (("-o", str(tmp_path / "ok.json"), "--gif", str(blocker / "p.gif")), "a file of that name is in the way"),
        (("-o", str(tmp_path / "p.txt")), "ending in .json"),
        (("-o", str(tmp_path)), "ending in .json"),
    ):
        code, _, err = cli(capsys, "plan", "--gap", "2", "--setup", "quick", *argv)
        assert code == 2 and expect in err, (argv, err)
        assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "ok.json").exists()  # nothing written when one output is bad


def test_plan_rejects_gap_and_gaps_together(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "plan", "--gaps", "1-2", "--gap", "2", "--setup", "quick", "-o", str(tmp_path))
    assert code == 2 and "not both" in err


def test_plan_gaps_needs_a_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "f").write_text("x")
    code, _, err = cli(capsys, "plan", "--gaps", "1-2", "--setup", "quick", "-o", str(tmp_path / "f"))
    assert code == 2 and "is a file; give a folder" in err


def test_a_failed_atomic_write_names_the_target_not_the_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "missing" / "x.gif"
    with pytest.raises(OSError) as info:
        write_atomic(target, b"data")
    assert info.value.filename == str(target)
    assert ".tmp" not in str(info.value)


def test_train_into_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("torch")
    (tmp_path / "f").write_text("x")
    code, _, err = cli(capsys, "train", "--preset", "quick-sac", "--out", str(tmp_path / "f" / "run"),
                       "--no-progress")
    assert code == 2
    assert err.strip().splitlines() == [err.strip()] and "a file of that name is in the way" in err
    assert "Errno" not in err


# --------------------------------------------------------------------------------------------- check
def test_check_reads_standard_input(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    data = EXAMPLE.read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data), encoding="utf-8"))
    code, out, err = cli(capsys, "check", "-", "--json")
    assert code == 0, err
    assert json.loads(out)["stable"] is True


def test_check_accepts_a_byte_order_mark(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf" + EXAMPLE.read_bytes())
    code, out, err = cli(capsys, "check", str(path))
    assert code == 0, err
    assert out.strip() == f"{path}: stable, connected"


def test_check_says_when_a_file_has_no_blocks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = {"format": "drystone.structure/1", "grid": [10, 8],
           "grounds": [{"cells": [[1, 0, 1]]}, {"cells": [[5, 0, 1]]}]}
    path = tmp_path / "grounds.json"
    path.write_text(json.dumps(doc))
    code, out, _ = cli(capsys, "check", str(path))
    assert code == 0 and "stable, not connected (no blocks" in out
    doc["block"] = []  # a typo is an error, not an empty structure
    path.write_text(json.dumps(doc))
    code, _, err = cli(capsys, "check", str(path))
    assert code == 2 and "unknown key 'block'" in err


# ------------------------------------------------------------------------------------ ids, list-keys
def test_gym_make_after_import_drystone() -> None:
    code = ("import gymnasium as gym\nimport drystone\nprint(gym.make('drystone/Exp53-v0').spec.id)\n"
            "print(gym.make('drystone:drystone/Quick-v0').spec.id)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["drystone/Exp53-v0", "drystone/Quick-v0"]


def test_module_prefix_alone_finds_the_ids() -> None:
    code = "import gymnasium as gym\nprint(gym.make('drystone:drystone/Exp52-v0').spec.id)\n"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "drystone/Exp52-v0"


def test_list_keys_describes_every_key(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("torch")
    from drystone.train.config import describe_key, known_keys

    missing = [f"{s}.{k}" if s else k for k, s in known_keys().items() if not describe_key(f"{s}.{k}" if s else k)]
    assert missing == []
    code, out, _ = cli(capsys, "train", "--list-keys")
    assert code == 0
    lines = out.splitlines()
    i = lines.index("learner.gamma = 0.99") if "learner.gamma = 0.99" in lines else next(
        n for n, line in enumerate(lines) if line.startswith("learner.gamma ="))
    assert lines[i + 1].startswith("    ") and "discount" in lines[i + 1].lower()
    assert "``" not in out and ":func:" not in out
