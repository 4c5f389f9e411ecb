"""docs/architecture.md describes the package as it is: every file and folder its tables name
exists, every ``file: name`` it cites defines that name, every subpackage has its row, and no
file of the repository cites a file the repository does not contain."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "rollmatch"
DOC = ROOT / "docs" / "architecture.md"


def _rows():
    """(subpackage folder or None, backticked tokens) of every table row."""
    for line in DOC.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|") or set(line) <= set("|- "):
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        first = re.findall(r"`([^`]+)`", " ".join(cells[:2]))
        folder = next((PKG / t for t in first if t.endswith("/") and (PKG / t).is_dir()), None)
        yield folder, re.findall(r"`([^`]+)`", line)


def _resolve(token, folder):
    path = token.split(":")[0].strip()
    if not re.search(r"(\.py|\.md|\.toml|/)$", path):
        return None
    for base in (ROOT, PKG, folder, *(PKG.glob("*/"))):
        if base is not None and (base / path).exists():
            return base / path
    return False


def test_every_file_the_tables_name_exists():
    missing = []
    for folder, tokens in _rows():
        for t in tokens:
            found = _resolve(t, folder)
            if found is False:
                missing.append(t)
            elif found and ":" in t:
                name = t.split(":", 1)[1].strip()
                if not re.search(rf"\b{re.escape(name)}\b", found.read_text(encoding="utf-8")):
                    missing.append(t)
    assert not missing, f"docs/architecture.md names what does not exist: {missing}"


def test_the_resolver_sees_a_missing_file():
    assert _resolve("no_such_module.py", None) is False
    assert _resolve("physics/suspension.py", None) == PKG / "physics" / "suspension.py"


def test_every_subpackage_has_its_row():
    text = DOC.read_text(encoding="utf-8")
    subpackages = {p.name for p in PKG.iterdir() if (p / "__init__.py").is_file()}
    assert {s for s in subpackages if f"`{s}/`" not in text} == set()


#: names of files a clone does not contain (the developers' notes), spelled so that this file
#: does not cite them itself
ABSENT = ["INTERFACES" + ".md", "LAYOUT" + ".md", "the " + "contract", "NOTES" + " item",
          "../" + "shared/", "/work/" + "shared"]


@pytest.mark.parametrize("pattern", ABSENT)
def test_nothing_cites_files_the_repository_lacks(pattern):
    files = subprocess.run(["git", "ls-files", "src", "tests", "docs", "README.md", "benchmarks"],
                           cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    hits = [f for f in files if not f.endswith((".png", ".tir")) and (ROOT / f).is_file()
            and pattern in (ROOT / f).read_text(encoding="utf-8", errors="ignore")]
    assert not hits, f"{pattern!r} cited in {hits}"
