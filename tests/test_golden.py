"""Every number the command line prints equals the one recorded before the last refactoring.

A regression guard, not a physics check (see ``tests/_golden.py``): the commands' JSON outputs,
``tables.csv`` and ``pareto.csv`` of ``rollmatch run`` against ``tests/data/golden.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

from _golden import capture, differences

GOLDEN = Path(__file__).with_name("data") / "golden.json"


def test_differences_sees_a_moved_number():
    want = {"a": [1.0, {"b": 2.0}], "c": "x"}
    assert differences(want, want) == []
    assert differences({"a": [1.0, {"b": 2.0 + 1e-6}], "c": "x"}, want) == ["/a[1]/b: 2.000001 != 2.0"]
    assert differences({"a": [1.0], "c": "y"}, want) == ["/a: length 1 != 2", "/c: 'y' != 'x'"]


def test_cli_outputs_equal_the_recorded_ones(tmp_path):
    want = json.loads(GOLDEN.read_text(encoding="utf-8"))
    got = json.loads(json.dumps(capture(tmp_path)))  # the same JSON round trip as the file
    diffs = differences(got, want)
    assert not diffs, f"{len(diffs)} numbers moved, the first: " + "; ".join(diffs[:10])
