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
