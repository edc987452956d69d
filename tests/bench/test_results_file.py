"""results.jsonl on resume: a record is judged by parsing it, never by its newline; bad bytes are
one line with the line number."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.config import BenchSetupError
from bench.runner import load_results


def _lines(*keys: str) -> bytes:
    return b"".join(json.dumps({"key": k, "outcome": "reached"}).encode() + b"\n" for k in keys)


def test_a_complete_last_record_without_its_newline_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_bytes(_lines("a", "b").rstrip(b"\n"))
    assert [r["key"] for r in load_results(path)] == ["a", "b"]
    assert path.read_bytes() == _lines("a", "b")  # the newline is back, nothing cut
    assert [r["key"] for r in load_results(path)] == ["a", "b"]


def test_a_torn_last_record_is_cut(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_bytes(_lines("a") + b'{"key": "b", "outc')
    assert [r["key"] for r in load_results(path)] == ["a"]
    assert path.read_bytes() == _lines("a")


def test_bytes_that_are_not_utf8_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_bytes(_lines("a") + b'{"key": "\xff\xfe"}\n' + _lines("c"))
    with pytest.raises(BenchSetupError, match=r"results.jsonl:2: not UTF-8 text"):
        load_results(path)


def test_resume_refuses_a_map_file_changed_at_the_same_path(conf_dir: Path, tmp_path: Path) -> None:
    import cv2
    import numpy as np
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from bench import run_benchmark

    free = np.ones((60, 60), bool)
    png = tmp_path / "room.png"
    cv2.imwrite(str(png), np.where(free, 255, 0).astype(np.uint8))
    overrides = [
        "planners=[risk_rrt]",
        "runs=1",
        "max_time=2.0",
        "workers=1",
        "progress=false",
        "crowds=[static]",
        "pictures.bars=false",
        "pictures.trajectories=false",
        "pictures.snapshots=false",
        "+map@map_configs.room=file",
        f"map_configs.room.path={png}",
        "map_configs.room.resolution=0.1",
        "map_configs.room.start=[1.0,1.0,0.0]",
        "map_configs.room.goal=[5.0,5.0]",
        "maps=[room]",
        f"out_dir={tmp_path / 'out'}",
    ]
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = OmegaConf.to_container(compose("bench", overrides=overrides), resolve=True)
    assert run_benchmark(cfg).ran == 1  # type: ignore[arg-type]
    assert run_benchmark(cfg).ran == 0  # type: ignore[arg-type]  # the same file: resumed, nothing to do
    free[20:40, 20:40] = False
    cv2.imwrite(str(png), np.where(free, 255, 0).astype(np.uint8))  # another map at the same path
    with pytest.raises(BenchSetupError, match=r"other contents of the file\(s\) named by map_configs.room.path"):
        run_benchmark(cfg)  # type: ignore[arg-type]


def test_an_out_dir_inside_a_file_is_refused_before_any_run(tmp_path: Path) -> None:
    from bench import run_benchmark

    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(BenchSetupError, match=r"config field 'out_dir' = '.*file/out': Not a directory"):
        run_benchmark(
            {
                "planners": ["risk_rrt"],
                "maps": ["map1"],
                "crowds": ["static"],
                "runs": 1,
                "out_dir": str(blocker / "out"),
                "progress": False,
            }
        )
