"""The datagen config declares its fields with ``plugin.params.param``: a wrong value of any field
fails at construction, before any work, in one line that starts with the field's dotted name."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from datagen.config import ConfigError, DatagenConfig, MapsConfig, SplitsConfig


def _param_fields(cls: type) -> list[dataclasses.Field[Any]]:
    return [f for f in dataclasses.fields(cls) if "doc" in f.metadata]


def _wrong_type(f: dataclasses.Field[Any]) -> Any:
    return 3 if isinstance(f.default, str) else "x"


def test_every_datagen_field_with_a_range_is_a_param() -> None:
    names = {
        f"{prefix}{f.name}"
        for cls, prefix in ((DatagenConfig, ""), (MapsConfig, "maps."), (SplitsConfig, "splits."))
        for f in _param_fields(cls)
    }
    hand_checked = {"maps", "splits", "families", "shard"}  # nested groups, a name -> weight mapping, a shard list
    assert names | hand_checked == {f.name for f in dataclasses.fields(DatagenConfig)} | {
        f"maps.{f.name}" for f in dataclasses.fields(MapsConfig)
    } | {f"splits.{f.name}" for f in dataclasses.fields(SplitsConfig)}


@pytest.mark.parametrize(("cls", "prefix"), [(DatagenConfig, ""), (MapsConfig, "maps."), (SplitsConfig, "splits.")])
def test_a_value_of_the_wrong_type_names_the_field(cls: type, prefix: str) -> None:
    for f in _param_fields(cls):
        with pytest.raises(ConfigError, match=rf"^{re.escape(prefix + f.name)} must be ") as info:
            cls(**{f.name: _wrong_type(f)})
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"num_maps": 0}, "num_maps must be >= 1, got 0"),
        ({"map_size": 40000}, "map_size must be in [4, 32767], got 40000"),
        ({"workers": 2.5}, "workers must be an integer, got 2.5"),
        ({"workers": 0}, "workers must be >= 1, got 0"),
        ({"compression_level": 10}, "compression_level must be in [0, 9], got 10"),
        ({"merge": "yes"}, "merge must be true or false, got 'yes'"),
        (
            {"maps": {"num_rects": [1.5, 3]}},
            "maps.num_rects must be a (low, high) pair of integers with low <= high, got (1.5, 3)",
        ),
        ({"maps": {"rect_side": [0, 3]}}, "maps.rect_side must be >= 1 at both ends, got (0, 3)"),
        ({"maps": {"max_draws": 0}}, "maps.max_draws must be >= 1, got 0"),
        ({"splits": {"val": 2}}, "splits.val must be in [0, 1], got 2"),
        ({"num_shards": 20, "num_maps": 12}, "num_shards = 20 exceeds num_maps = 12"),
        ({"clearance": 150}, "clearance = 150 px leaves no passable cell in a 300 px map (must be < map_size / 2)"),
        ({"out_dir": ""}, "out_dir must be a non-empty path, got ''"),
        ({"shard": [3], "num_shards": 2}, "shard must be null, an int or a list of ints in [0, num_shards=2), got [3]"),
    ],
)
def test_a_wrong_value_is_one_line_naming_the_field(values: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        DatagenConfig.from_dict(values)
    assert str(info.value) == message


def test_the_cli_refuses_a_wrong_value_in_one_line_before_any_work(repo_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "never"
    done = subprocess.run(
        [sys.executable, "-m", "datagen", f"out_dir={out}", "num_maps=12", "workers=0", "progress=false"],
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode != 0
    assert done.stderr.strip().splitlines() == ["datagen: error: workers must be >= 1, got 0"]
    assert not out.exists()
