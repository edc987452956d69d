"""Every path a study builds from its own location names something that exists."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

MODULES = [
    "studies.bench_datagen",
    "studies.bench_netinfer",
    "studies.bench_planner_cycle",
    "studies.family_maps",
    "studies.world_maps",
]


@pytest.mark.parametrize("name", MODULES)
def test_module_level_paths_exist(name: str) -> None:
    module = importlib.import_module(name)
    paths = {k: v for k, v in vars(module).items() if isinstance(v, Path) and k.isupper()}
    assert paths, f"{name} has no module-level path"
    for key, path in paths.items():
        target = path if key != "DEFAULT_OUT" else path.parent
        assert target.exists(), f"{name}.{key} = {path} does not exist"
