"""Recorded crowds ``recorded1/2/3``: windows of the ETH/UCY files of ``$NAMR_ETHUCY_DIR`` placed on
the map. Every file here is a small synthetic one written in ``tmp_path`` (the real recordings are
not shipped and never read by the tests)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from bench import run_benchmark
from bench.config import BenchSetupError, bench_config_from_mapping
from bench.episodes import EpisodeFactory, Job
from bench.placement import (
    DATA_DIR_ENV,
    RECORDED_CROWDS,
    RECORDED_DEFAULTS,
    RecordingSet,
    PlacedRecording,
    approach_map,
    lead_in,
    place_recorded_crowd,
)
from plugin.world.occupancy import OccupancyMap

from tests.bench.test_bench_file_maps import TINY  # one short Risk-RRT run, pictures off


def write_scene(path: Path, walkers: int = 30, seconds: float = 200.0, seed: int = 0, sep: str = "\t") -> Path:
    """``walkers`` people walking back and forth on straight lines across a 15 x 14 m area for
    ``seconds`` s, 1.0-1.4 m/s, one observation per 0.4 s (frame ids step 10), sorted by frame."""
    rng = np.random.default_rng(seed)
    frames = np.arange(0, int(round(seconds / 0.4)) + 1) * 10
    rows = []
    for pid in range(1, walkers + 1):
        a = rng.uniform([0.5, 0.5], [14.5, 13.5])
        b = rng.uniform([0.5, 0.5], [14.5, 13.5])
        length = float(np.hypot(*(b - a)))
        speed = rng.uniform(1.0, 1.4)
        phase = rng.uniform(0, 2 * length)
        s = (phase + speed * frames * 0.04) % (2 * length)
        s = np.where(s > length, 2 * length - s, s) / length  # ping-pong, 0..1
        xy = a + s[:, None] * (b - a)
        rows += [(int(f), pid, x, y) for f, (x, y) in zip(frames, xy)]
    rows.sort()
    path.write_text("".join(f"{f}{sep}{p}{sep}{x:.3f}{sep}{y:.3f}\n" for f, p, x, y in rows))
    return path


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder of two synthetic scenes (one tab-, one space-separated), named by $NAMR_ETHUCY_DIR."""
    folder = tmp_path / "ethucy"
    folder.mkdir()
    write_scene(folder / "scene_a.txt", seed=1)
    write_scene(folder / "scene_b.txt", walkers=40, seconds=150.0, seed=2, sep=" ")
    (folder / "README.md").write_text("not a recording\n")
    monkeypatch.setenv(DATA_DIR_ENV, str(folder))
    return folder


def factory_for(crowds: list[str], runs: int = 8, **extra: object) -> EpisodeFactory:
    return EpisodeFactory(bench_config_from_mapping({"crowds": crowds, "maps": ["map2"], "runs": runs, **extra}))


def mean_in_view(crowd: object, window: float) -> float:
    times = np.arange(0.0, window, 0.2)
    return float(crowd.positions_at(times)[1].sum(axis=0).mean())  # type: ignore[attr-defined]


def test_the_names_and_their_targets() -> None:
    assert RECORDED_CROWDS == {"recorded1": 6, "recorded2": 12, "recorded3": 20}
    cfg = bench_config_from_mapping({"crowds": ["recorded1", "recorded2", "recorded3"]})
    assert cfg.crowd_spec("recorded2")["kind"] == "recorded"
    assert cfg.crowd_spec("recorded2")["people"] == 12
    assert "recorded1" not in bench_config_from_mapping({}).crowds  # the data are not shipped


def test_the_yaml_files_hold_the_code_defaults(conf_dir: Path) -> None:
    for name, people in RECORDED_CROWDS.items():
        yaml = OmegaConf.to_container(OmegaConf.load(conf_dir / "crowd" / f"{name}.yaml"))
        assert yaml.pop("kind") == "recorded"
        assert yaml.pop("people") == people
        assert set(yaml) == set(RECORDED_DEFAULTS) - {"people"}  # every setting documented
        for key, value in yaml.items():
            if key == "time_scales":
                assert value == pytest.approx(RECORDED_DEFAULTS[key], rel=1e-6)
            else:
                assert value == RECORDED_DEFAULTS[key], key


@pytest.mark.parametrize("name", ["recorded1", "recorded2", "recorded3"])
def test_the_mean_number_in_view_is_near_the_target(data_dir: Path, name: str) -> None:
    factory = factory_for([name], runs=3)
    target = RECORDED_CROWDS[name]
    for run in range(3):
        crowd = factory.crowd(Job("map2", 300, name, run, "risk_rrt"))
        info = crowd.info
        assert not info["short"]
        assert info["file"] in ("scene_a.txt", "scene_b.txt")
        assert abs(info["mean_in_view"] - target) <= 0.15 * target
        assert abs(mean_in_view(crowd, info["window_s"]) - target) <= 0.2 * target
        xy, present = crowd.positions_at(np.arange(0.0, info["window_s"], 0.4))
        occ = factory.scenario("map2", 300).map
        # nobody in an obstacle; off the map only people walking in, within 3 m of its edge
        assert approach_map(occ).is_free_m(xy[present], factory.pedestrian_radius - 1e-6).all()


def test_the_same_run_gives_the_same_crowd_and_runs_differ(data_dir: Path) -> None:
    a, b = factory_for(["recorded2"]), factory_for(["recorded2"])
    draws = []
    for run in range(8):
        ca = a.crowd(Job("map2", 300, "recorded2", run, "risk_rrt"))
        cb = b.crowd(Job("map2", 300, "recorded2", run, "namr_rrt"))  # another planner, another process
        assert a.crowd(Job("map2", 300, "recorded2", run, "nmr_rrt")) is ca  # shared by the planners of a run
        assert ca.info == cb.info
        np.testing.assert_array_equal(ca.ids, cb.ids)
        for (ta, xa), (tb, xb) in zip(ca.tracks(), cb.tracks()):
            np.testing.assert_array_equal(ta, tb)
            np.testing.assert_array_equal(xa, xb)
        i = ca.info
        draws.append((i["file"], i["window_start_s"], i["rotation_deg"], i["mirror"], tuple(i["offset"])))
    assert len(set(draws)) == len(draws)  # every run its own window and placement
    assert {d[0] for d in draws} == {"scene_a.txt", "scene_b.txt"}  # every file of the folder is used
    assert len({d[2] for d in draws}) > 1 and len({d[3] for d in draws}) == 2
    other_seed = factory_for(["recorded2"], seed=1).crowd(Job("map2", 300, "recorded2", 0, "risk_rrt"))
    assert other_seed.info != a.crowd(Job("map2", 300, "recorded2", 0, "risk_rrt")).info


def _crossing_scene(tmp_path: Path, obstacles: str) -> tuple[PlacedRecording, OccupancyMap]:
    """Walker 1 crosses a block; walker 2 stands on the robot's start at t = 0; walkers 3 and 4 stand
    at the corners of the walked area, which is the map's free box exactly (so the placement is fixed)."""
    rows = []
    for k in range(36):  # 0.4 s steps, 1 m/s from x = 1 to x = 14 at y = 7
        f = 10 * k
        rows += [(f, 1, min(1.0 + 0.4 * k, 14.0), 7.0), (f, 2, 3.0, 3.0), (f, 3, 0.5, 0.5), (f, 4, 14.5, 13.5)]
    path = tmp_path / "cross.txt"
    path.write_text("".join(f"{f}\t{p}\t{x:.2f}\t{y:.2f}\n" for f, p, x, y in rows))
    free = np.ones((130, 140), dtype=bool)  # 14 x 13 m at 0.1 m, origin (0.5, 0.5): [0.5, 14.5] x [0.5, 13.5]
    free[130 - 90 : 130 - 50, 60:80] = False  # block x 6.5..8.5 m, y 5.5..9.5 m
    occ = OccupancyMap(free, resolution=0.1, origin=(0.5, 0.5))
    recordings = RecordingSet(tmp_path, quantile=0.0)
    crowd = place_recorded_crowd(
        recordings,
        occ,
        people=100.0,
        seed=3,
        keep_clear=[[3.0, 3.0]],
        radius=0.3,
        window_s=20.0,
        duration=13.0,
        rotate=False,
        mirror=False,
        attempts=1,
        obstacles=obstacles,
    )
    return crowd, occ


def test_a_walker_through_an_obstacle_walks_round_it(tmp_path: Path) -> None:
    crowd, occ = _crossing_scene(tmp_path, "detour")
    info = crowd.info
    assert info["detours"] == 1 and info["detours_failed"] == 0
    assert info["walkers_cut"] == 2 and info["walkers_left_out"] == 2  # the two at the map's edge only
    tracks = crowd.tracks()
    assert len(tracks) == 1 and crowd.ids.size == 1  # the crossing walker, one person all the way
    t, xy = tracks[0]
    assert t[0] == 0.0 and xy[0, 0] == pytest.approx(1.0)
    steps = np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)
    assert steps.max() <= 1.0 + 1e-6  # never faster than their recorded 1 m/s
    below = 7.0 - xy[:, 1].min()  # the block spans y 5.5..9.5: its near end is 1.5 m below the walker
    assert 1.5 + 0.3 <= below <= 1.5 + 1.0 and xy[:, 1].max() <= 7.0 + 1e-9  # round that end, close to it
    after = t[xy[:, 0] > 8.5 + 0.3]
    assert after.size and after[0] > (8.8 - 1.0) / 1.0  # later than the straight walk: the detour takes time
    for tt in np.arange(0.0, 13.0, 0.05):  # nobody inside the block (with a person's radius) at any time
        people = crowd.positions(float(tt))
        assert occ.is_free_m(people[:, 1:], 0.3 - 1e-6).all()


def test_a_walker_through_an_obstacle_is_left_out_for_that_stretch(tmp_path: Path) -> None:
    crowd, occ = _crossing_scene(tmp_path, "cut")
    info = crowd.info
    assert info["offset"] == [0.0, 0.0] and info["scale"] == 1.0
    assert info["walkers"] == 4
    assert info["walkers_cut"] == 3  # the crossing walker and the two at the map's edge
    assert info["walkers_left_out"] == 2  # the two at the edge, entirely
    assert info["stretches_left_out"] == 3
    assert info["dropped_start_goal"] == 1  # the one standing on the start
    assert info["short"]  # 100 people cannot be reached: used as it is
    tracks = crowd.tracks()
    assert len(tracks) == 2  # the crossing walker, before and after the block, as two people
    (t0, x0), (t1, x1) = sorted(tracks, key=lambda tr: tr[0][0])
    assert x0[:, 0].max() <= 6.5 - 0.3 + 1e-9 and x1[:, 0].min() >= 8.5 + 0.3 - 1e-9
    assert t0[0] == 0.0 and t0[-1] < t1[0]
    assert len(set(crowd.ids.tolist())) == 2
    for t in np.arange(0.0, 13.0, 0.1):  # nobody inside the block (with a person's radius) at any time
        people = crowd.positions(float(t))
        assert occ.is_free_m(people[:, 1:], 0.3 - 1e-6).all()
        assert not (np.hypot(people[:, 1] - 3.0, people[:, 2] - 3.0) < 1.0).any()


def test_missing_inputs_are_one_line_errors_before_any_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    cfg = {
        "planners": ["risk_rrt"],
        "maps": ["map2"],
        "crowds": ["recorded1"],
        "runs": 1,
        "workers": 1,
        "progress": False,
        "out_dir": str(out),
    }
    monkeypatch.delenv(DATA_DIR_ENV, raising=False)
    with pytest.raises(BenchSetupError) as err:
        run_benchmark(cfg)
    assert DATA_DIR_ENV in str(err.value) and "not set" in str(err.value) and "\n" not in str(err.value)
    missing = tmp_path / "nowhere"
    monkeypatch.setenv(DATA_DIR_ENV, str(missing))
    with pytest.raises(BenchSetupError, match="does not exist") as err:
        run_benchmark(cfg)
    assert str(missing) in str(err.value) and DATA_DIR_ENV in str(err.value) and "\n" not in str(err.value)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.md").write_text("nothing\n")
    monkeypatch.setenv(DATA_DIR_ENV, str(empty))
    with pytest.raises(BenchSetupError, match=r"holds no usable ETH/UCY \*\.txt recording \(no \*\.txt file\)") as err:
        run_benchmark(cfg)
    assert str(empty) in str(err.value) and "\n" not in str(err.value)
    (empty / "bad.txt").write_text("0 1 2\n")
    with pytest.raises(BenchSetupError, match=r"none readable \(bad.txt: .*expected 4 columns") as err:
        run_benchmark(cfg)
    assert "\n" not in str(err.value)
    assert not (out / "results.jsonl").exists()
    # data_dir overrides the variable (here unset)
    monkeypatch.delenv(DATA_DIR_ENV)
    write_scene(empty / "scene.txt")
    factory = EpisodeFactory(
        bench_config_from_mapping({**cfg, "crowd_configs": {"recorded1": {"data_dir": str(empty)}}})
    )
    recordings = factory.recordings("recorded1")
    assert [r.name for r in recordings.recordings] == ["scene.txt"]
    assert recordings.skipped and recordings.skipped[0].startswith("bad.txt:")


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"window_s": -1.0}, "crowd_configs.recorded1.window_s must be a number"),
        ({"rotate": "yes"}, "crowd_configs.recorded1.rotate must be true or false"),
        ({"windw_s": 60.0}, "crowd_configs.recorded1 has unknown key(s) ['windw_s']"),
        ({"attempts": 0}, "crowd_configs.recorded1.attempts must be an integer"),
    ],
)
def test_bad_settings_are_refused(entry: dict, message: str) -> None:
    with pytest.raises(
        ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")
    ):
        bench_config_from_mapping({"crowds": ["recorded1"], "crowd_configs": {"recorded1": entry}})


@pytest.mark.parametrize("react", [False, True])
def test_a_short_benchmark_runs_with_a_recorded_crowd(
    conf_dir: Path, tmp_path: Path, data_dir: Path, react: bool
) -> None:
    out = tmp_path / "out"
    sees = ["+crowd@crowd_configs.recorded1=recorded1", "crowd_configs.recorded1.react_to_robot=true"] if react else []
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = compose("bench", overrides=[*TINY, "maps=[map2]", "crowds=[recorded1]", f"out_dir={out}", *sees])
    res = run_benchmark(OmegaConf.to_container(cfg, resolve=True))  # type: ignore[arg-type]
    (rec,) = res.records
    assert ("walker_wait_s" in rec) is react  # walkers who see the robot: how long they waited for it
    assert rec["key"] == "map2/300/recorded1/risk_rrt/0"
    assert rec["outcome"] != "setup_error", rec.get("message")
    info = rec["recorded_crowd"]
    assert info["file"] in ("scene_a.txt", "scene_b.txt") and math.isfinite(info["mean_in_view"])
    for key in ("walkers_cut", "walkers_left_out", "stretches_left_out", "dropped_start_goal"):
        assert isinstance(info[key], int)
    report = (out / "report.md").read_text()
    assert "recorded crowd recorded1: 1 run crowd(s) from" in report and "left out (obstacle, map edge)" in report


def test_a_walker_who_appears_on_open_floor_walks_in() -> None:
    free = np.ones((100, 100), dtype=bool)  # 10 x 10 m at 0.1 m
    free[:, 60:] = False  # a wall from x = 6 m
    occ = OccupancyMap(free, resolution=0.1)
    t = np.array([5.0, 5.4, 5.8, 6.2])
    xy = np.array([[3.0, 5.0], [3.4, 5.0], [3.8, 5.0], [4.2, 5.0]])  # 1 m/s along +x from (3, 5)
    t2, xy2, added = lead_in(t, xy, occ, 0.3, 2.0)
    assert added == pytest.approx(2.0) and t2[0] == pytest.approx(3.0)
    assert xy2[0] == pytest.approx([1.0, 5.0])  # 2 s behind them at their first speed
    assert np.array_equal(t2[1:], t) and np.array_equal(xy2[1:], xy)
    # walking away from the wall: the lead-in ends where their disc would touch it (x <= 5.7 m)
    away = lead_in(t, np.array([[5.2, 5.0], [4.8, 5.0], [4.4, 5.0], [4.0, 5.0]]), occ, 0.3, 2.0)
    assert 0.3 <= away[2] <= 0.5 and occ.is_free_m(away[1][:1], 0.3).all()
    assert away[1][0, 0] == pytest.approx(5.2 + away[2])
    assert lead_in(t - 5.0, xy, occ, 0.3, 2.0)[2] == 0.0  # present at t = 0: already there
    assert lead_in(t - 4.0, xy, occ, 0.3, 2.0)[2] == pytest.approx(1.0)  # never before t = 0
    assert lead_in(t, xy, occ, 0.3, 0.0)[2] == 0.0  # off
    # at the map's edge: on the map itself nothing; on its approach map, from up to 3 m beyond it
    edge = np.array([[0.4, 5.0], [0.8, 5.0], [1.2, 5.0], [1.6, 5.0]])
    assert lead_in(t, edge, occ, 0.3, 2.0)[2] == pytest.approx(0.1, abs=0.11)
    wide = approach_map(occ)
    assert wide.bounds_m == (-3.0, 13.0, -3.0, 13.0) and not wide.is_free_m(np.array([7.0, 5.0]))
    t3, xy3, added3 = lead_in(t, edge, wide, 0.3, 5.0)
    assert 2.9 <= added3 <= 3.1 and xy3[0, 0] == pytest.approx(0.4 - added3)  # about 0.3 m inside its edge
