"""Docstring and README examples are executed, so they cannot drift."""

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import drystone

ROOT = Path(__file__).resolve().parents[1]


def test_docstring_examples():
    failed = 0
    for mod in pkgutil.walk_packages(drystone.__path__, "drystone."):
        if mod.name.endswith("__main__"):
            continue
        failed += doctest.testmod(importlib.import_module(mod.name), raise_on_error=False).failed
    assert failed == 0


def test_readme_and_docs_python_blocks_run():
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for block in re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.DOTALL):
            exec(compile(block, str(path), "exec"), {})  # noqa: S102 - documented examples must run


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "benchmarks").glob("bench_*.py")))
def test_every_benchmark_imports_and_has_help(script: str) -> None:
    """A benchmark whose imports broke (an API moved) fails here, not when someone wants a number."""
    import subprocess
    import sys

    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--help"], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
