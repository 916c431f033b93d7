"""No package imports one above it (DESIGN.md §1): every ``import`` in src/drystone, at module level or
inside a function, is checked against the layer table below."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "drystone"

# part -> the parts it may import (besides itself).  The table of DESIGN.md §1.
ALLOWED: dict[str, set[str]] = {
    "threads": set(),  # drystone.threads: thread settings before torch is imported; imports nothing
    "sim": set(),
    "tasks": {"sim"},
    "game": {"sim", "tasks"},
    "render": {"sim", "game"},
    "encoders": {"game", "sim"},
    "envs": {"game", "tasks", "sim", "encoders", "render"},
    "agents": {"encoders", "game", "sim"},
    "plan": {"game", "sim", "tasks", "agents", "envs"},
    "train": {"agents", "envs", "encoders", "plan", "game", "render", "sim", "tasks"},
    "scale": {"train", "plan", "envs", "agents", "sim", "game", "tasks", "encoders"},
    "face": {"train", "plan", "render", "sim", "scale", "game", "envs", "tasks", "agents", "encoders"},
}


def part_of(module: str) -> str | None:
    """The layer of a ``drystone...`` module name (None: the package root, which only names the version)."""
    parts = module.split(".")
    if parts[0] != "drystone" or len(parts) == 1 or parts[1] == "__init__":
        return None
    head = parts[1]
    if head in ("cli", "commands", "__main__"):
        return "face"
    return head


def imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every drystone import in a file (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    rel = path.relative_to(SRC.parent).with_suffix("")
    pkg = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
    return [(n, m) for n, m in out if m.split(".")[0] == "drystone"]


BASE = {"threads"}
"""Parts every layer may import (they import nothing of drystone)."""


def violations() -> list[str]:
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        here = part_of(".".join(path.relative_to(SRC.parent).with_suffix("").parts))
        if here is None:
            continue
        for line, mod in imports(path):
            there = part_of(mod)
            if there is None or there == here or there in BASE:
                continue
            if there not in ALLOWED.get(here, set()):
                bad.append(f"{path.relative_to(SRC.parent)}:{line}: {here} imports {mod} ({there})")
    return bad


def test_every_file_belongs_to_a_layer() -> None:
    parts = {part_of(".".join(p.relative_to(SRC.parent).with_suffix("").parts)) for p in SRC.rglob("*.py")}
    assert parts - {None} <= set(ALLOWED), f"files outside the layer table: {parts - set(ALLOWED)}"


def test_no_import_runs_upward() -> None:
    bad = violations()
    assert not bad, "imports against the layers of DESIGN.md §1:\n" + "\n".join(bad)


def test_the_checker_catches_an_upward_import(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The walk would see an upward import (here: the simulator importing the environments)."""
    fake = tmp_path / "drystone" / "sim"
    fake.mkdir(parents=True)
    (fake / "bad.py").write_text("def f():\n    from drystone.envs import AssemblyEnv\n")
    monkeypatch.setattr(__import__(__name__), "SRC", tmp_path / "drystone")
    assert violations() == ["drystone/sim/bad.py:2: sim imports drystone.envs (envs)"]
