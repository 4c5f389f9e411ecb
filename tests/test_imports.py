"""The package's import graph, built from the source (ast), has no cycle and no upward edge.

Every ``import``/``from … import`` counts, including those inside functions (lazy imports
are still dependencies). The layers are the subpackages of ``docs/architecture.md``: a module
may import only modules of its own subpackage or of lower layers. The vehicle dataclass
(``inputs``) sits above the physics, because it holds its tyre objects and checks the
roll-over limit of a loaded car at the boundary.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "rollmatch"
PKG = "rollmatch"

#: the layers, lowest first (docs/architecture.md): a module imports only from its own layer or
#: lower ones; a module's layer is that of its subpackage (its first name component)
LAYERS = {
    "core": 0, "presets": 0,  # data, errors, file I/O; packaged cars and tyres
    "_kernels": 1,  # compiled twins of numpy paths
    "physics": 2,  # suspension, kinematics, tyres
    "inputs": 3,  # the vehicle dataclasses and file schema
    "metrics": 4,  # the six metrics from a response
    "models": 5,  # linear, quasi-linear, nonlinear
    "manoeuvres": 6,  # steering inputs, swept/stepped sine, FRF estimation
    "analysis": 7,  # the public calls in file units
    "measured": 8,  # measured logs: reading, preparing, estimating, correlating
    "studies": 9,  # optimisation, decision, DOE, calibration, the study
    "output": 10,  # figures, files, the report
    "app": 11, "cli": 11,  # interfaces
    "__init__": 12,  # the public namespace
}


def layer(module: str) -> int:
    """The layer of a module named relative to the package (``physics.tires`` -> physics)."""
    return LAYERS[module.split(".")[0]]


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    if parts[-1] == "__init__" and len(parts) > 1:  # a subpackage is named by its folder
        parts = parts[:-1]
    return ".".join(parts)


@functools.cache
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
    missing = sorted(m for m in import_graph() if m.split(".")[0] not in LAYERS)
    assert not missing, f"modules outside the layers of LAYERS: {missing}"


def test_the_package_is_layered_in_subpackages():
    top = sorted(m for m in import_graph() if "." not in m)
    assert set(top) <= {"__init__", "analysis", "cli", "app"} | {"core", "_kernels", "physics",
        "inputs", "metrics", "models", "manoeuvres", "measured", "studies", "output", "presets"}, top


@pytest.mark.parametrize("mod", sorted(import_graph()))
def test_no_upward_import(mod):
    up = sorted(m for m in import_graph()[mod] if layer(m) > layer(mod))
    assert not up, f"{mod} (layer {layer(mod)}) imports higher layers: {up}"


def test_the_layer_check_sees_an_upward_edge():
    assert layer("physics.tires") < layer("models.linear") < layer("studies.study")


def test_report_does_not_import_cli():
    assert "cli" not in import_graph()["output.report"]
