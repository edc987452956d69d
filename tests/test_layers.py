"""The layer rule of docs/ARCHITECTURE.md: who may import whom, read from the source."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: package -> top-level project packages it must never import
FORBIDDEN = {
    "plugin": {"bench", "datagen", "model", "executors", "studies", "namr_conf"},
    "executors": {"plugin", "bench", "datagen", "model", "studies"},
    "datagen": {"bench", "model", "studies"},
    "bench": {"model", "datagen", "studies"},
    "model": {"bench", "studies"},
}


def imported_packages(package: str) -> dict[str, set[str]]:
    """``{file: top-level names it imports}`` for every module of ``package``."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
        found[str(path.relative_to(ROOT))] = names
    return found


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_upward_or_study_imports(package: str) -> None:
    bad = {f: sorted(names & FORBIDDEN[package]) for f, names in imported_packages(package).items()}
    assert {f: n for f, n in bad.items() if n} == {}


def _module_imports(package: str) -> dict[str, set[str]]:
    """``{module: modules of package it imports}``, at any depth (TYPE_CHECKING blocks included; a
    submodule's implicit import of its parent packages is not counted)."""
    modules = {
        ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): path
        for path in sorted((ROOT / package).rglob("*.py"))
    }
    found: dict[str, set[str]] = {}
    for module, path in modules.items():
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {alias.name for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                for alias in node.names:  # `from pkg import sub` imports the module pkg.sub
                    sub = f"{node.module}.{alias.name}"
                    names.add(sub if sub in modules else node.module)
        found[module] = {n for n in names if n in modules and n != module}
    return found


@pytest.mark.parametrize("package", ["bench", "plugin", "datagen", "model", "executors"])
def test_no_import_cycle(package: str) -> None:
    graph = _module_imports(package)
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for nxt in sorted(graph[module]):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state and (cycle := visit(module)):
            pytest.fail(f"import cycle in {package}: {' -> '.join(cycle)}")


def test_the_plugin_imports_numba_only_in_its_kernels_module() -> None:
    """numba is optional for the plugin: one module holds the compiled kernels, and only
    ``plugin.world.compiled`` imports that module, inside a guarded function."""
    users = {f for f, names in imported_packages("plugin").items() if "numba" in names}
    assert users == {"plugin/world/kernels.py"}
    importers = {m for m, names in _module_imports("plugin").items() if "plugin.world.kernels" in names}
    assert importers == {"plugin.world.compiled"}
