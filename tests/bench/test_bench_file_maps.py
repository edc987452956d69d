"""Maps of your own in the benchmark (``kind: file``): ROS map.yaml, an image with a resolution
and origin, a Moving AI .map with a .scen file; built-in crowds and the shortest-path bound on
them; config refusals before any work."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from bench import run_benchmark
from bench.config import bench_config_from_mapping
from bench.episodes import EpisodeFactory, Job
from bench.filemaps import file_scenario, load_map_file
from bench.scenarios import make_scenario
from plugin.world.occupancy import OccupancyMap

TINY = [
    "planners=[risk_rrt]",
    "runs=1",
    "max_time=3.0",
    "workers=1",
    "progress=false",
    "pictures.bars=false",
    "pictures.trajectories=false",
    "pictures.snapshots=false",
    "planner_configs.risk_rrt.iterations_per_cycle=20",
    "planner_configs.risk_rrt.initial_iterations=40",
]


def room(size: int = 100) -> np.ndarray:
    """``(size, size)`` bool: a 10 m room (at 0.1 m/px) with a block in the middle."""
    free = np.ones((size, size), dtype=bool)
    free[40:60, 35:65] = False
    return free


def write_png(path: Path) -> Path:
    cv2.imwrite(str(path), np.where(room(), 255, 0).astype(np.uint8))
    return path


def composed(conf_dir: Path, out_dir: Path, *overrides: str) -> dict:
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = compose(
            "bench", overrides=[*TINY, "+map@map_configs.mine=file", "maps=[mine]", f"out_dir={out_dir}", *overrides]
        )
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def test_a_png_map_runs_static_and_dynamic1_with_the_bound(conf_dir: Path, tmp_path: Path) -> None:
    png = write_png(tmp_path / "room.png")
    cfg = composed(
        conf_dir,
        tmp_path / "out",
        f"map_configs.mine.path={png}",
        "map_configs.mine.resolution=0.1",
        "map_configs.mine.origin=center",
        "map_configs.mine.start=[-4.0,-4.0,0.0]",
        "map_configs.mine.goal=[4.0,4.0]",
        "crowds=[static,dynamic1]",
        "sizes=[300,500]",
    )
    res = run_benchmark(cfg)
    recs = {r["crowd"]: r for r in res.records}
    assert sorted(r["key"] for r in res.records) == ["mine/300/dynamic1/risk_rrt/0", "mine/300/static/risk_rrt/0"]
    for rec in recs.values():
        assert rec["outcome"] != "setup_error", rec.get("message")
        assert rec["trajectory"][0][1:3] == [-4.0, -4.0]
        # around the block: longer than the straight line, and about its length on an open diagonal
        assert 8.0 * math.sqrt(2) < rec["shortest_path_m"] < 8.0 * math.sqrt(2) * 1.2
    factory = EpisodeFactory(bench_config_from_mapping(cfg))
    crowd = factory.crowd(Job("mine", 300, "dynamic1", 0, "risk_rrt"))
    people = crowd.positions(0.0)
    assert people.shape == (6, 3)
    occ = factory.scenario("mine", 300).map
    assert occ.origin == pytest.approx((-5.0, -5.0))
    assert occ.is_free_m(people[:, 1:], 0.3).all()  # anchors drawn in this map's free space
    assert factory.map_label("mine", 300) == "mine, 100 x 100 cells (10.0 x 10.0 m)"  # its own size, not 300 px
    assert "### mine, 100 x 100 cells (10.0 x 10.0 m), crowd static" in (tmp_path / "out" / "report.md").read_text()


def test_a_ros_yaml_map(conf_dir: Path, tmp_path: Path) -> None:
    OccupancyMap(room(), resolution=0.1, origin=(2.0, 3.0)).save_ros_yaml(tmp_path / "room.yaml")
    cfg = composed(
        conf_dir,
        tmp_path / "out",
        f"map_configs.mine.path={tmp_path / 'room.yaml'}",
        "map_configs.mine.start=[3.0,4.0]",
        "map_configs.mine.goal=[11.0,12.0]",
        "crowds=[static]",
    )
    (rec,) = run_benchmark(cfg).records
    assert rec["outcome"] != "setup_error", rec.get("message")
    start = rec["trajectory"][0]
    assert start[1:3] == [3.0, 4.0]
    assert rec["shortest_path_m"] > 8.0 * math.sqrt(2)


def test_a_movingai_map_with_scen_rows_per_run(conf_dir: Path, tmp_path: Path) -> None:
    rows = ["".join("." if ok else "@" for ok in line) for line in room()]
    (tmp_path / "room.map").write_text("type octile\nheight 100\nwidth 100\nmap\n" + "\n".join(rows) + "\n")
    (tmp_path / "room.map.scen").write_text(
        "version 1\n"
        "0\troom.map\t100\t100\t10\t10\t90\t10\t80\n"  # top row band, left to right
        "0\troom.map\t100\t100\t10\t90\t90\t90\t80\n"  # bottom band
    )
    cfg = composed(
        conf_dir,
        tmp_path / "out",
        f"map_configs.mine.path={tmp_path / 'room.map'}",
        "map_configs.mine.resolution=0.1",
        f"map_configs.mine.scen={tmp_path / 'room.map.scen'}",
        "map_configs.mine.scen_per_run=true",
        "crowds=[static]",
        "runs=2",
    )
    recs = sorted(run_benchmark(cfg).records, key=lambda r: r["run"])
    # Moving AI y is the row from the TOP: row 10 is near the top (world y = (100 - 10.5) * 0.1)
    assert [r["trajectory"][0][1:3] for r in recs] == [[1.05, 8.95], [1.05, 0.95]]
    for rec in recs:
        assert rec["outcome"] != "setup_error", rec.get("message")
        assert rec["shortest_path_m"] == pytest.approx(8.0, abs=0.05)
    one = composed(
        conf_dir,
        tmp_path / "one",
        f"map_configs.mine.path={tmp_path / 'room.map'}",
        "map_configs.mine.resolution=0.1",
        f"map_configs.mine.scen={tmp_path / 'room.map.scen'}",
        "map_configs.mine.scen_index=1",
    )
    factory = EpisodeFactory(bench_config_from_mapping(one))
    assert factory.scenario("mine", 300, 0).start_pose[:2] == pytest.approx([1.05, 0.95])


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            ["map_configs.mine.start=[1.0,1.0]", "map_configs.mine.goal=[9.0,9.0]"],
            "map_configs.mine.resolution must be given for an image map: metres per cell > 0, got None",
        ),
        (
            ["map_configs.mine.resolution=0.1", "map_configs.mine.goal=[9.0,9.0]"],
            "map_configs.mine.start must be given ([x, y, theta] (or [x, y]), metres / radians), or a scen file instead of start and goal",
        ),
        (
            [
                "map_configs.mine.resolution=0.1",
                "map_configs.mine.start=[1.0,1.0]",
                "map_configs.mine.goal=[9.0,9.0]",
                "map_configs.mine.scen=x.scen",
            ],
            "map_configs.mine: give start and goal, or scen, not both (start and scen)",
        ),
        (
            ["map_configs.mine.resolution=0.1", "map_configs.mine.start=[1.0]", "map_configs.mine.goal=[9.0,9.0]"],
            "map_configs.mine.start must be [x, y, theta] (or [x, y]) numbers (metres / radians), got [1.0]",
        ),
        (
            [
                "map_configs.mine.resolution=0.1",
                "map_configs.mine.origin=middle",
                "map_configs.mine.start=[1.0,1.0]",
                "map_configs.mine.goal=[9.0,9.0]",
            ],
            "map_configs.mine.origin must be [x, y] metres or 'center', got 'middle'",
        ),
        (
            [
                "map_configs.mine.resolution=0.1",
                "map_configs.mine.scen_index=2",
                "map_configs.mine.start=[1.0,1.0]",
                "map_configs.mine.goal=[9.0,9.0]",
            ],
            "map_configs.mine.scen_index needs scen (a Moving AI .scen file)",
        ),
        (
            [
                "map_configs.mine.resolution=0.1",
                "+map_configs.mine.colour=red",
                "map_configs.mine.start=[1.0,1.0]",
                "map_configs.mine.goal=[9.0,9.0]",
            ],
            "map_configs.mine has unknown key(s) ['colour']; valid keys: kind, path",
        ),
        (
            ["map_configs.mine.resolution=0.1", "map_configs.mine.start=[1.0,1.0]", "map_configs.mine.goal=[90.0,9.0]"],
            "map_configs.mine: goal (90, 9) m lies off the map (x 0 to 10 m, y 0 to 10 m)",
        ),
    ],
)
def test_bad_file_map_settings_fail_before_any_work(
    conf_dir: Path, tmp_path: Path, overrides: list[str], message: str
) -> None:
    png = write_png(tmp_path / "room.png")
    out = tmp_path / "never"
    with pytest.raises(ValueError) as info:
        run_benchmark(composed(conf_dir, out, f"map_configs.mine.path={png}", *overrides))
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not out.exists()


def test_map_file_refusals_name_the_field_and_file(conf_dir: Path, tmp_path: Path) -> None:
    OccupancyMap(room(), resolution=0.1).save_ros_yaml(tmp_path / "room.yaml")
    base = ["map_configs.mine.start=[1.0,1.0]", "map_configs.mine.goal=[9.0,9.0]"]
    with pytest.raises(ValueError, match=r"map_configs.mine.resolution: a ROS map YAML carries its own resolution"):
        run_benchmark(
            composed(
                conf_dir,
                tmp_path / "n",
                f"map_configs.mine.path={tmp_path / 'room.yaml'}",
                "map_configs.mine.resolution=0.1",
                *base,
            )
        )
    with pytest.raises(FileNotFoundError, match=r"map_configs.mine.path: map YAML not found: .*nope.yaml"):
        run_benchmark(composed(conf_dir, tmp_path / "n", f"map_configs.mine.path={tmp_path / 'nope.yaml'}", *base))
    (tmp_path / "room.map.scen").write_text("version 1\n0\troom.map\t100\t100\t10\t10\t90\t10\t80\n")
    write_png(tmp_path / "room.png")
    with pytest.raises(
        ValueError,
        match=r"map_configs.mine: row 1 of .*room.map.scen is needed \(scen_index 0, one row per run\) but the file holds 1 problems",
    ):
        run_benchmark(
            composed(
                conf_dir,
                tmp_path / "n",
                f"map_configs.mine.path={tmp_path / 'room.png'}",
                "map_configs.mine.resolution=0.1",
                f"map_configs.mine.scen={tmp_path / 'room.map.scen'}",
                "map_configs.mine.scen_per_run=true",
                "runs=2",
            )
        )
    assert not (tmp_path / "n").exists()


def test_script_helpers_give_map_start_and_goal_in_one_call(tmp_path: Path) -> None:
    occ, start, goal = make_scenario("map1").parts()
    assert isinstance(occ, OccupancyMap) and start.shape == (3,) and goal.shape == (2,)
    sc = file_scenario(load_map_file(write_png(tmp_path / "r.png"), resolution=0.1), start=[1.0, 1.0], goal=[9.0, 1.0])
    assert sc.start_pose == pytest.approx([1.0, 1.0, 0.0])  # [x, y] alone faces the goal
    assert sc.obstacles_m() == [] and sc.size == 100


def test_a_scen_made_for_another_map_is_refused(conf_dir: Path, tmp_path: Path) -> None:
    rows = ["".join("." if ok else "@" for ok in line) for line in room()]
    (tmp_path / "room.map").write_text("type octile\nheight 100\nwidth 100\nmap\n" + "\n".join(rows) + "\n")
    (tmp_path / "other.map.scen").write_text("version 1\n0\tmaps/other.map\t100\t100\t10\t10\t90\t10\t80\n")
    cfg = composed(
        conf_dir,
        tmp_path / "out",
        f"map_configs.mine.path={tmp_path / 'room.map'}",
        "map_configs.mine.resolution=0.1",
        f"map_configs.mine.scen={tmp_path / 'other.map.scen'}",
        "crowds=[static]",
    )
    with pytest.raises(
        Exception,
        match=r"map_configs.mine.scen: row 0 of .* was made for 'other.map', but map_configs.mine.path is 'room.map'",
    ):
        run_benchmark(cfg)
    assert not (tmp_path / "out" / "results.jsonl").exists()
