"""The README's examples, run as a new user would run them: every ``$ drystone ...`` line of its shell
blocks in a fresh folder holding only a copy of ``examples/`` (no ``out/``: the commands must create
their output folders), and its Python snippet.

Each command must exit 0, write every file it names (``-o``, ``--gif``, ``--html``) and print what the
README shows below it: every shown line (``...`` elides lines; timings ``N.NN s`` may differ), a
``--json`` verdict compared as JSON.  The Python snippet must print exactly its ``prints`` block.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.DOTALL | re.MULTILINE)


@dataclass(frozen=True)
class Example:
    command: str
    shown: tuple[str, ...]


def shell_examples(text: str) -> list[Example]:
    """Every ``$ `` command of ``text``'s fenced blocks with the lines shown below it."""
    out: list[Example] = []
    for _lang, body in FENCE.findall(text):
        current: list[str] | None = None
        command = ""
        for line in body.splitlines():
            if line.startswith("$ "):
                if current is not None:
                    out.append(Example(command, tuple(current)))
                command, current = line[2:].strip(), []
            elif current is not None:
                current.append(line)
        if current is not None:
            out.append(Example(command, tuple(current)))
    return out


EXAMPLES = shell_examples(README)


def test_the_readme_has_its_examples() -> None:
    commands = [e.command.split()[:2] for e in EXAMPLES]
    assert ["drystone", "plan"] in commands and ["drystone", "check"] in commands
    assert ["drystone", "render"] in commands
    assert len(EXAMPLES) >= 6


def _line_pattern(shown: str) -> re.Pattern[str]:
    parts = re.split(r"(\d+\.\d+ s\b)", shown)
    return re.compile("".join(r"[\d.]+ s" if i % 2 else re.escape(p) for i, p in enumerate(parts)) + "$")


def _outputs(command: str) -> list[str]:
    words = shlex.split(command)
    return [words[i + 1] for i, w in enumerate(words[:-1]) if w in ("-o", "--output", "--gif", "--html")]


def _rounded(value: object) -> object:
    if isinstance(value, float):
        return round(value, 3)
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    return value


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with a copy of the shipped examples and nothing else (no out/)."""
    where = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "examples", where / "examples")
    return where


@pytest.mark.parametrize("example", EXAMPLES, ids=[e.command[:60] for e in EXAMPLES])
def test_a_readme_command_does_what_the_readme_shows(example: Example, fresh: Path) -> None:
    assert example.command.startswith("drystone "), example.command
    cmd = f"{shlex.quote(sys.executable)} -m drystone {example.command[len('drystone '):]}"
    env = {**os.environ, "COLUMNS": "120"}
    run = subprocess.run(cmd, shell=True, cwd=fresh, capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 0, f"{example.command}\nexit {run.returncode}\n{run.stderr}"
    for name in _outputs(example.command):
        assert (fresh / name).is_file() and (fresh / name).stat().st_size > 0, f"{example.command}: no {name}"
    shown = [s for s in example.shown if s.strip()]
    if "--json" in example.command.split():
        assert _rounded(json.loads(run.stdout)) == _rounded(json.loads(" ".join(shown))), run.stdout
        return
    actual = run.stdout.splitlines()
    for line in shown:
        if line.strip() == "...":
            continue
        pattern = _line_pattern(line)
        assert any(pattern.match(a) for a in actual), (
            f"{example.command}: the README shows\n  {line}\nbut the command printed\n" + "\n".join(actual)
        )


def _python_snippet(text: str) -> tuple[str, str]:
    blocks = FENCE.findall(text)
    for i, (lang, body) in enumerate(blocks):
        if lang == "python" and i + 1 < len(blocks) and blocks[i + 1][0] == "text":
            return body, blocks[i + 1][1]
    raise AssertionError("the README has no ```python block followed by its ```text output")


def test_the_readme_python_snippet_prints_what_it_says(tmp_path: Path) -> None:
    code, expected = _python_snippet(README)
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == expected.strip()


def test_the_readme_install_lines_match_the_makefile() -> None:
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    extras = re.search(r"pip install --quiet -e '\.\[([^\]]+)\]'", makefile)
    assert extras is not None
    assert f".venv/bin/pip install -e '.[{extras.group(1)}]'" in README, (
        f"the README's install line must install what make test installs: .[{extras.group(1)}]"
    )


def test_the_readme_gym_make_line_works_as_written() -> None:
    line = re.search(r"`(import gymnasium as gym, drystone; gym\.make\(\"([^\"]+)\"\))`", README)
    assert line is not None, "the README's environment bullet lost its gym.make example"
    code = line.group(1).replace("gym.make(", "env = gym.make(") + "; print(env.spec.id)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == line.group(2)
