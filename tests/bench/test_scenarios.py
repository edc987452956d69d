"""Benchmark maps (structure, clearance, scaling) and the built-in synthetic crowds."""

from __future__ import annotations

import math
from functools import lru_cache

import cv2
import numpy as np
import pytest

from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel
from bench.crowds import CROWD_SIZES, make_crowd
from bench.replay import CrowdSpec, synthetic_crowd
from bench.routes import clear_route_cache, route_network
from bench.scenarios import MAP_SIZES, SCENARIO_MAPS, Scenario, make_scenario, make_scenario_map
from bench.recorded import TrajectoryCrowd

ROBOT = RobotModel()
MARGIN = 0.3  # metres of clearance beyond the robot's disc that every passage must leave


@lru_cache(maxsize=None)
def _crowd(name: str, kind: str, seed: int) -> TrajectoryCrowd:
    return make_crowd(kind, make_scenario(name), seed=seed, duration=120.0)


@pytest.mark.parametrize("name", SCENARIO_MAPS)
@pytest.mark.parametrize("size", MAP_SIZES)
def test_scenario_geometry(name: str, size: int) -> None:
    sc = make_scenario(name, size)
    m = sc.map
    assert m.shape == (size, size) and m.resolution == 0.054
    assert m.width_m == pytest.approx(size * 0.054)
    start, goal = sc.start_pose[:2], sc.goal_xy
    # opposite corners: start lower-left, goal upper-right, heading towards the goal
    assert start[0] < 0.1 * m.width_m and start[1] < 0.1 * m.height_m
    assert goal[0] > 0.9 * m.width_m and goal[1] > 0.9 * m.height_m
    assert sc.start_pose[2] == pytest.approx(math.atan2(goal[1] - start[1], goal[0] - start[0]))
    assert m.is_free_m(np.stack([start, goal]), ROBOT.radius + MARGIN).all()
    # start and goal are connected for the robot's disc with margin
    wide = (m.distance_field_m >= ROBOT.radius + MARGIN).astype(np.uint8)
    _, labels = cv2.connectedComponents(wide, connectivity=8)
    (sc_, sr), (gc, gr) = m.world_to_cell(start), m.world_to_cell(goal)
    assert labels[sr, sc_] == labels[gr, gc] != 0


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_every_passage_is_wider_than_the_robot(name: str) -> None:
    """Inflating obstacles (and the border) by the robot radius + margin merges none of them."""
    m = make_scenario_map(name)
    blocked = np.pad(~m.free, 1, constant_values=True).astype(np.uint8)
    inflated = np.pad(m.distance_field_m < ROBOT.radius + MARGIN, 1, constant_values=True).astype(np.uint8)
    n_obstacles, _ = cv2.connectedComponents(blocked, connectivity=8)
    n_inflated, _ = cv2.connectedComponents(inflated, connectivity=8)
    assert n_inflated == n_obstacles > 2
    # and a wider disc does close some passage: the check has teeth
    tight = np.pad(m.distance_field_m < ROBOT.radius + 1.0, 1, constant_values=True).astype(np.uint8)
    assert cv2.connectedComponents(tight, connectivity=8)[0] < n_obstacles


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_structure_is_kept_across_sizes(name: str) -> None:
    base = make_scenario_map(name, 300).free
    for size in (500, 600, 700):
        big = make_scenario_map(name, size).free.astype(np.float32)
        down = cv2.resize(big, (300, 300), interpolation=cv2.INTER_AREA) > 0.5
        assert (down == base).mean() > 0.99


def test_maps_differ_and_names_are_normalised() -> None:
    grids = [make_scenario_map(n).free for n in SCENARIO_MAPS]
    assert not np.array_equal(grids[0], grids[1]) and not np.array_equal(grids[1], grids[2])
    np.testing.assert_array_equal(make_scenario_map("Map-2").free, grids[1])
    with pytest.raises(ValueError, match="map1, map2, map3"):
        make_scenario("map4")
    with pytest.raises(ValueError, match="size"):
        make_scenario("map1", 4)


def test_obstacles_in_metres_match_the_grid() -> None:
    for name in SCENARIO_MAPS:
        sc = make_scenario(name)
        shapes = sc.obstacles_m()
        assert len(shapes) == len(sc.obstacles) > 0
        for s in shapes:
            if s["kind"] == "rect":
                inside = [(s["x_min"] + s["x_max"]) / 2, (s["y_min"] + s["y_max"]) / 2]
                outside = [s["x_min"] - 0.1, (s["y_min"] + s["y_max"]) / 2]
            else:
                inside = [s["x"], s["y"]]
                outside = [s["x"] - s["r"] - 0.1, s["y"]]
            assert not sc.map.is_free_m(inside) and sc.map.is_free_m(outside)


def test_crowd_kinds_and_counts() -> None:
    sc = make_scenario("map1")
    assert len(make_crowd("static", sc)) == 0
    assert make_crowd("static", sc).positions(3.0).shape == (0, 3)
    for kind in ("dynamic1", "dynamic3"):
        crowd = _crowd("map1", kind, 0)
        assert len(crowd) == CROWD_SIZES[kind]
        rows = crowd.positions(10.0)
        assert rows.shape == (CROWD_SIZES[kind], 3)
        assert rows[:, 0].tolist() == list(range(CROWD_SIZES[kind]))
    assert CROWD_SIZES["dynamic1"] < CROWD_SIZES["dynamic2"] < CROWD_SIZES["dynamic3"]
    with pytest.raises(ValueError, match="static, dynamic1, dynamic2, dynamic3"):
        make_crowd("dynamic4", sc)
    with pytest.raises(ValueError, match="num_people"):
        make_crowd("dynamic1", sc, num_people=3)
    with pytest.raises(ValueError, match="speed_rnage.*valid: .*speed_range"):
        make_crowd("dynamic1", sc, speed_rnage=(0.5, 1.0))


def test_crowd_is_deterministic_per_seed_and_nested_by_density() -> None:
    times = np.linspace(0.0, 120.0, 241)
    a = _crowd("map1", "replay3", 0).positions_at(times)[0]
    again = make_crowd("replay3", make_scenario("map1"), seed=0, duration=120.0).positions_at(times)[0]
    np.testing.assert_array_equal(a, again)
    other = _crowd("map1", "replay3", 1).positions_at(times)[0]
    assert np.abs(a - other).max() > 1.0
    light = _crowd("map1", "replay1", 0).positions_at(times)[0]
    np.testing.assert_array_equal(light, a[: CROWD_SIZES["replay1"]])


def test_route_network_is_shared_and_changes_no_result() -> None:
    sc = make_scenario("map3")
    spec = CrowdSpec(num_people=4, duration=60.0)
    keep = np.stack([sc.start_pose[:2], sc.goal_xy])
    net = route_network(sc.map, spec, keep)
    assert route_network(make_scenario("map3").map, CrowdSpec(num_people=9), keep) is net  # same map
    assert route_network(sc.map, CrowdSpec(num_people=4, clearance=0.5), keep) is not net
    times = np.linspace(0.0, 60.0, 121)
    warm = synthetic_crowd(sc.map, spec, 3, keep).positions_at(times)[0]
    clear_route_cache()
    cold = synthetic_crowd(sc.map, spec, 3, keep).positions_at(times)[0]
    np.testing.assert_array_equal(warm, cold)
    assert net.anchors.shape == (spec.num_anchors, 2)
    assert sc.map.is_free_m(net.anchors, spec.clearance).all()


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_crowd_walks_collision_free_at_human_speeds(name: str) -> None:
    sc = make_scenario(name)
    crowd = _crowd(name, "replay3", 0)
    times = np.arange(0.0, 120.0, 0.05)
    xy, present = crowd.positions_at(times)
    assert present.all()
    assert sc.map.is_free_m(xy, radius=0.3).all()  # a person's disc never touches an obstacle
    speed = np.hypot(*np.diff(xy, axis=1).transpose(2, 0, 1)) / 0.05
    assert speed.max() <= 1.4 + 1e-6
    for t, pts in crowd.tracks():
        seg = np.hypot(*np.diff(pts, axis=0).T)
        dt = np.diff(t)
        moving = seg > 1e-9
        v = seg[moving] / dt[moving]
        assert np.ptp(v) < 1e-6 and 0.5 - 1e-9 <= v[0] <= 1.4 + 1e-9  # one constant human speed
    # nobody stands on the robot's start or goal at t = 0
    p0 = crowd.positions(0.0)[:, 1:]
    for xy0 in (sc.start_pose[:2], sc.goal_xy):
        assert np.hypot(*(p0 - xy0).T).min() > 1.5
    # movement really happens: people cross the map
    assert np.hypot(*(xy[:, -1] - xy[:, 0]).T).max() > 3.0


def test_crowd_ends_after_duration() -> None:
    crowd = _crowd("map2", "dynamic1", 0)
    assert crowd.time_span == pytest.approx((0.0, 120.0))
    assert crowd.positions(120.0).shape == (6, 3)
    assert crowd.positions(120.5).shape == (0, 3)


def test_synthetic_crowd_on_any_map_and_spec_validation() -> None:
    free = np.ones((80, 80), dtype=bool)
    free[:, 39:41] = False
    free[30:50, 39:41] = True  # a wall with a 2 m door in the middle
    m = OccupancyMap(free, resolution=0.1)
    crowd = synthetic_crowd(m, CrowdSpec(num_people=3, duration=60.0, num_anchors=6), seed=4)
    xy, _ = crowd.positions_at(np.arange(0.0, 60.0, 0.05))
    assert m.is_free_m(xy, radius=0.3).all()
    sides = np.sign(xy[..., 0] - 4.0)
    assert (np.abs(np.diff(sides, axis=1)) > 0).any()  # someone goes through the door
    for kwargs, field in [
        ({"num_people": -1}, "num_people"),
        ({"num_people": 1, "speed_range": (0.0, 1.0)}, "speed_range"),
        ({"num_people": 1, "pause_range": (2.0, 1.0)}, "pause_range"),
        ({"num_people": 1, "duration": 0.0}, "duration"),
        ({"num_people": 1, "num_anchors": 1}, "num_anchors"),
        ({"num_people": 1, "spacing": 0.0}, "spacing"),
        ({"num_people": 1, "speed_range": 1.0}, "speed_range"),
        ({"num_people": 1, "anchor_seed": -1}, "anchor_seed"),
    ]:
        with pytest.raises(ValueError, match=f"CrowdSpec.{field}"):
            CrowdSpec(**kwargs)  # type: ignore[arg-type]


def test_crowd_spec_accepts_yaml_lists() -> None:
    spec = CrowdSpec(num_people=2, speed_range=[0.6, 0.9])  # type: ignore[arg-type]
    assert spec.speed_range == (0.6, 0.9)


def test_scenario_is_frozen() -> None:
    sc = make_scenario("map3")
    assert isinstance(sc, Scenario)
    with pytest.raises(AttributeError):
        sc.size = 500  # type: ignore[misc]


def test_crowd_does_not_depend_on_what_was_built_before():
    from bench.crowds import make_crowd
    from bench.routes import clear_route_cache
    from bench.scenarios import make_scenario

    scenario = make_scenario("map1", 300)
    clear_route_cache()
    alone = make_crowd("dynamic3", scenario, seed=1).positions_at(np.linspace(0, 120, 25))
    clear_route_cache()
    make_crowd("dynamic3", scenario, seed=0)
    after = make_crowd("dynamic3", scenario, seed=1).positions_at(np.linspace(0, 120, 25))
    for a, b in zip(alone, after):
        np.testing.assert_array_equal(a, b)
