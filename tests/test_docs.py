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


def test_readme_python_blocks_run():
    text = (ROOT / "README.md").read_text()
    for block in re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL):
        exec(compile(block, "README.md", "exec"), {})  # noqa: S102 - README examples must run
