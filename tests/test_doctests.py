"""The examples in the package's docstrings run (every module whose docstrings hold ``>>>``)."""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "rollmatch"
MODULES = sorted(
    ".".join(("rollmatch", *p.relative_to(PKG).with_suffix("").parts)).removesuffix(".__init__")
    for p in PKG.rglob("*.py") if ">>>" in p.read_text(encoding="utf-8")
)


def test_there_are_doctests():
    assert "rollmatch" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0, result
