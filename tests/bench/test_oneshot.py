"""One-shot planning: grow the tree at a standing start until it first reaches the goal region."""

from __future__ import annotations

import numpy as np
import pytest

import plugin
from bench.oneshot import ONESHOT_LIMITS, oneshot_config, plan_once


def room() -> plugin.OccupancyMap:
    """A 6 x 4 m room (0.05 m cells) with a wall across the middle, open at the top."""
    free = np.ones((80, 120), bool)
    free[20:, 58:62] = False
    return plugin.OccupancyMap(free, 0.05)


@pytest.mark.parametrize("name", ["risk_rrt", "multi_risk_rrt", "namr_rrt"])
def test_a_plan_around_the_wall_is_found_and_measured(name: str) -> None:
    m = room()
    h = plugin.ShortestPathHeuristic(m, plugin.RobotModel().radius) if name == "namr_rrt" else None
    planner = plugin.make_planner(name, m, heuristic=h, config=oneshot_config(name), rng=0)
    res = plan_once(planner, np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.0]), max_iterations=20000)
    assert res.solved and res.status == "running"
    assert 0 < res.iterations <= 20000 and res.nodes > 1 and res.planning_time_s > 0
    assert (
        res.trajectory_length_m is not None and res.trajectory_length_m > 6.0
    )  # over the wall: >= 2 x 3 m, not 4 m straight
    assert planner.config.horizon_steps == ONESHOT_LIMITS["horizon_steps"]


def test_a_budget_too_small_is_unsolved_and_an_enclosed_goal_is_a_status() -> None:
    m = room()
    planner = plugin.make_planner("risk_rrt", m, config=oneshot_config("risk_rrt"), rng=0)
    res = plan_once(planner, np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.0]), max_iterations=10)
    assert not res.solved and res.iterations <= 50 and res.trajectory_length_m is None
    free = np.ones((80, 120), bool)
    free[:, 58:62] = False  # no way across
    shut = plugin.make_planner("risk_rrt", plugin.OccupancyMap(free, 0.05), config=oneshot_config("risk_rrt"), rng=0)
    res = plan_once(shut, np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.0]), max_iterations=1000)
    assert not res.solved and res.status == "goal_unreachable" and res.iterations == 0
    with pytest.raises(ValueError, match="max_iterations"):
        plan_once(shut, np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.0]), max_iterations=0)


def test_oneshot_config_keeps_the_sweeps_settings_but_raises_the_limits() -> None:
    cfg = oneshot_config("namr_rrt", {"bias_decay": 0.9, "horizon_steps": 30, "iterations_per_cycle": 150})
    assert cfg["bias_decay"] == 0.9 and cfg["horizon_steps"] == 1000 and cfg["iterations_per_cycle"] == 50
    assert "bias_decay" not in oneshot_config("risk_rrt", {"bias_decay": 0.9})


def _room_sweep(conf_dir, tmp_path, *overrides: str) -> dict:
    """``python -m bench mode=oneshot`` on :func:`room` saved as a ROS map file, as a config mapping."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    room().save_ros_yaml(tmp_path / "room.yaml")
    base = [
        "mode=oneshot",
        "heuristic.kind=standin",
        "workers=1",
        "progress=false",
        "+map@map_configs.room=file",
        f"map_configs.room.path={tmp_path / 'room.yaml'}",
        "maps=[room]",
        "map_configs.room.start=[1.0,1.0,0.0]",
        "map_configs.room.goal=[5.0,1.0]",
        f"out_dir={tmp_path / 'out'}",
    ]
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = OmegaConf.to_container(compose("bench", overrides=base + list(overrides)), resolve=True)
    assert isinstance(cfg, dict)
    return cfg


def test_python_m_bench_mode_oneshot_records_and_reports(conf_dir, tmp_path) -> None:
    import json

    from bench import run_benchmark

    cfg = _room_sweep(conf_dir, tmp_path, "planners=[risk_rrt,namr_rrt]", "runs=2")
    res = run_benchmark(cfg)
    assert len(res.records) == 4 and {r["crowd"] for r in res.records} == {"static"}  # crowds ignored: no people
    for rec in res.records:
        assert rec["mode"] == "oneshot" and rec["outcome"] == "solved" and rec["iterations"] > 0
        assert rec["trajectory_length_m"] >= rec["shortest_path_m"] * 0.95
    lines = (tmp_path / "out" / "results.jsonl").read_text().splitlines()
    assert [json.loads(x)["key"] for x in lines] == [r["key"] for r in res.records]
    report = (tmp_path / "out" / "report.md").read_text()
    assert (
        "## room, 120 x 80 cells (6.0 x 4.0 m)" in report
        and "| risk_rrt | 2/2 |" in report
        and "Paired with namr_rrt" in report
    )


def test_an_unsolved_oneshot_run_is_drawn_and_listed_in_the_report(conf_dir, tmp_path) -> None:
    import cv2

    from bench import run_benchmark
    from bench.oneshot import unsolved_picture_name

    # far too few iterations to get round the wall
    cfg = _room_sweep(conf_dir, tmp_path, "oneshot_iterations=50", "planners=[namr_rrt]", "runs=1")
    res = run_benchmark(cfg)
    (rec,) = res.records
    assert rec["outcome"] == "unsolved"
    name = unsolved_picture_name("namr_rrt", "room", rec["size"], 0)
    img = cv2.imread(str(tmp_path / "out" / "pictures" / name))
    assert img is not None and img.shape[0] > 80 and img.shape[1] >= 240  # the map at 2 px a cell, the legend
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Unsolved runs" in report and f"[picture](pictures/{name})" in report

    cfg["pictures"]["snapshots"] = False
    cfg["out_dir"] = str(tmp_path / "quiet")
    run_benchmark(cfg)
    assert not (tmp_path / "quiet" / "pictures").exists()
    assert "| namr_rrt | room |" in (tmp_path / "quiet" / "report.md").read_text()  # listed, no picture


def test_an_unwritable_picture_keeps_the_unsolved_run(conf_dir, tmp_path) -> None:
    from bench import run_benchmark

    cfg = _room_sweep(conf_dir, tmp_path, "oneshot_iterations=50", "planners=[namr_rrt]", "runs=1")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "pictures").write_text("a file where the pictures folder would go")
    with pytest.warns(UserWarning, match="picture was not written"):
        res = run_benchmark(cfg)
    assert [r["outcome"] for r in res.records] == ["unsolved"]
    assert "| namr_rrt | room |" in (tmp_path / "out" / "report.md").read_text()
