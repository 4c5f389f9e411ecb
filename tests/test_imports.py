"""The package's import graph, built from the source (ast), has no cycle and no upward edge.

Every ``import``/``from … import`` counts, including those inside functions (lazy imports
are still dependencies). Layers follow ``LAYOUT.md``: a module may import only modules of its
own layer or of lower layers. One deliberate difference: the vehicle dataclass (inputs) sits
above the physics, because it holds its tyre objects and checks the roll-over limit of a
loaded car at the boundary.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "rollmatch"
PKG = "rollmatch"

#: lower number = lower layer; a module imports only from its layer or lower ones
LAYERS = {
    # leaf: data, no physics
    "results": 0, "polynomials": 0, "errors": 0, "presets": 0, "_compiled": 0,
    # physics: pure batched functions
    "_vmath": 1, "tires": 1, "suspension": 1, "kinematics": 1, "_kinematics_numba": 1, "_tires_numba": 1,
    "_linear_numba": 1,
    "_nonlinear_numba": 1, "_quasilinear_numba": 1, "_metrics_numba": 1, "_spectral_numba": 1,
    # inputs: files, the vehicle dataclass, provenance
    "io": 2, "vehicle": 2,
    # models
    "linear": 3, "quasilinear": 3, "nonlinear": 3, "maneuvers": 3, "spectral": 3, "metrics": 3,
    "sweep": 3.5,
    # entry points
    "analysis": 4,
    # studies
    "optimization": 5, "decision": 5, "exploration": 5, "calibration": 5, "backends": 5,
    "study": 5.5,
    # presentation
    "plots": 6, "report": 6,
    # interfaces
    "cli": 7, "app": 7, "app.core": 7, "app.page": 7, "__init__": 8,
}  # fmt: skip


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    if parts[-1] == "__init__" and len(parts) > 1:  # a subpackage is named by its folder
        parts = parts[:-1]
    return ".".join(parts)


def import_graph() -> dict[str, set[str]]:
    """{module: modules of the package it imports}, module names relative to the package."""
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph = {m: set() for m in modules}
    for mod, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        # the package that relative imports start from
        pkg_parts = [] if mod == "__init__" else mod.split(".")[:-1]
        if path.name == "__init__.py" and mod != "__init__":
            pkg_parts = mod.split(".")
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg_parts[: len(pkg_parts) - node.level + 1]
                    stem = ".".join(base + ([node.module] if node.module else []))
                else:
                    if not (node.module or "").startswith(PKG):
                        continue
                    stem = node.module[len(PKG) + 1 :] if node.module != PKG else ""
                # "from . import x" / "from .pkg import x": x may itself be a module
                for a in node.names:
                    cand = f"{stem}.{a.name}".strip(".")
                    targets.append(f"{PKG}.{cand}" if cand in modules else f"{PKG}.{stem}")
            for t in targets:
                if not t.startswith(PKG + ".") and t != PKG:
                    continue
                name = t[len(PKG) + 1 :] if t != PKG else "__init__"
                name = name or "__init__"
                while name and name not in modules:
                    name = name.rpartition(".")[0]
                if name and name != mod:
                    graph[mod].add(name)
    return graph


def find_cycle(graph):
    """One cycle as a list of modules, or None."""
    state = {}

    def visit(n, stack):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return stack[stack.index(m) :] + [m]
            if m not in state:
                c = visit(m, stack)
                if c:
                    return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            c = visit(n, [])
            if c:
                return c
    return None


def test_cycle_detector_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_graph_sees_function_level_imports():
    graph = import_graph()
    # cli imports the analysis layer only inside its command functions
    assert "analysis" in graph["cli"]


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_every_module_has_a_layer():
    missing = sorted(set(import_graph()) - set(LAYERS))
    assert not missing, f"modules without a layer in LAYERS: {missing}"


@pytest.mark.parametrize("mod", sorted(LAYERS))
def test_no_upward_import(mod):
    graph = import_graph()
    if mod not in graph:
        pytest.skip(f"{mod} does not exist")
    up = sorted(m for m in graph[mod] if LAYERS.get(m, 99) > LAYERS[mod])
    assert not up, f"{mod} (layer {LAYERS[mod]}) imports higher layers: {up}"


def test_report_does_not_import_cli():
    assert "cli" not in import_graph()["report"]
