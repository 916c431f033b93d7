"""Docstring and README examples are executed, so they cannot drift."""

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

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
