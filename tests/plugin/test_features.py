"""The shared sampler and featurisation (plugin.guidance.features)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from plugin.guidance import features
from plugin.guidance.features import (
    FEATURE_NAMES,
    GEODESIC_CELL_PX,
    GEODESIC_CLEARANCE_PX,
    GEODESIC_FEATURE_NAMES,
    GEODESIC_UNREACHED,
    GOAL_INDEX,
    NUM_FEATURES,
    START_INDEX,
    clearance_map,
    feature_names,
    featurise,
    geodesic_fields,
    num_features,
    sample_points,
)


def _random_free(rng: np.random.Generator, shape=(80, 100), density=0.03) -> np.ndarray:
    free = rng.random(shape) > density
    free[2, 3] = free[70, 90] = True
    return free


def test_clearance_map_is_exact_and_repeatable():
    rng = np.random.default_rng(1)
    for _ in range(10):
        free = _random_free(rng)
        dist = clearance_map(free)
        np.testing.assert_array_equal(dist, distance_transform_edt(free).astype(np.float32))
        np.testing.assert_array_equal(dist, clearance_map(free.copy(order="F")))


def test_clearance_map_without_obstacles_measures_to_the_border():
    dist = clearance_map(np.ones((5, 7), bool))
    assert dist[0, 0] == 1.0 and dist[2, 3] == 3.0


def test_sample_points_puts_start_and_goal_first_and_stays_in_free_space():
    rng = np.random.default_rng(0)
    free = _random_free(rng)
    pts = sample_points(free, 500, (3, 2), (90, 70), np.random.default_rng(5))
    assert pts.shape == (500, 2) and pts.dtype == np.int32
    assert tuple(pts[START_INDEX]) == (3, 2) and tuple(pts[GOAL_INDEX]) == (90, 70)
    assert free[pts[:, 1], pts[:, 0]].all()
    assert len({tuple(p) for p in pts}) == 500  # without replacement while free cells suffice
    again = sample_points(free, 500, (3, 2), (90, 70), np.random.default_rng(5))
    np.testing.assert_array_equal(pts, again)


def test_sample_points_rejects_blocked_start_and_tiny_clouds():
    free = np.ones((10, 10), bool)
    free[4, 4] = False
    with pytest.raises(ValueError, match="start"):
        sample_points(free, 10, (4, 4), (0, 0), np.random.default_rng(0))
    with pytest.raises(ValueError, match="goal"):
        sample_points(free, 10, (0, 0), (10, 3), np.random.default_rng(0))
    with pytest.raises(ValueError, match="num_points"):
        sample_points(free, 1, (0, 0), (9, 9), np.random.default_rng(0))


def test_featurise_columns_match_their_definition():
    free = np.ones((101, 101), bool)
    free[50, 50] = False
    pts = np.array([[0, 0], [100, 100], [50, 40]])
    feats = featurise(free, pts, (0, 0), (100, 100))
    assert feats.shape == (3, NUM_FEATURES) and feats.dtype == np.float32
    np.testing.assert_allclose(feats[:, :2], [[-1, -1], [1, 1], [0, -0.2]], atol=1e-6)
    scale = 101.0  # the larger map side
    np.testing.assert_allclose(feats[2, 2:6], np.array([-50, -40, 50, 60]) / scale, atol=1e-6)
    np.testing.assert_allclose(feats[2, 6:8], np.hypot([50, 50], [40, 60]) / scale, atol=1e-6)
    np.testing.assert_allclose(feats[2, 8], 10 / 101, atol=1e-6)  # 10 px above the obstacle


def _wall_with_door(size: int = 120, door: tuple[int, int] = (96, 106)) -> np.ndarray:
    """An open map split by a 2 px vertical wall at x 59-60 with one door (rows ``door``)."""
    free = np.ones((size, size), bool)
    free[:, 59:61] = False
    free[door[0] : door[1], 59:61] = True
    return free


def test_geodesic_set_appends_three_columns_to_the_paper_features():
    free = _wall_with_door()
    pts = np.array([[20, 20], [100, 20], [40, 60], [80, 100]])
    paper = featurise(free, pts, (20, 20), (100, 20))
    geo = featurise(free, pts, (20, 20), (100, 20), feature_set="geodesic")
    assert geo.shape == (4, len(GEODESIC_FEATURE_NAMES)) == (4, num_features("geodesic")) and geo.dtype == np.float32
    np.testing.assert_array_equal(geo[:, :NUM_FEATURES], paper)
    assert feature_names("paper") == FEATURE_NAMES


def test_geodesic_columns_go_through_the_door_not_the_wall():
    free = _wall_with_door()
    start, goal = (20, 20), (100, 20)
    pts = np.array([start, goal, [40, 60], [55, 20], [65, 20], [5, 5]])
    geo = featurise(free, pts, start, goal, feature_set="geodesic")
    scale = 120.0
    g_start, g_goal, detour = geo[:, 9] * scale, geo[:, 10] * scale, geo[:, 11] * scale
    # the start-goal path goes down to the door (rows 96-106) and back up: octile 2 x (39 sqrt 2 + 38) px
    direct = g_start[1]
    assert 180 < direct < 205 and abs(g_goal[0] - direct) <= 2 * GEODESIC_CELL_PX
    assert g_start[0] <= GEODESIC_CELL_PX and g_goal[1] <= GEODESIC_CELL_PX
    # 5 px left and right of the wall: close in a straight line, far apart through the map
    assert g_start[3] < 40 and g_start[4] > 150
    # a point on the way to the door has a small detour; one behind the start a large one
    assert detour[2] < 5 and detour[5] > 35
    assert (detour >= -2 * GEODESIC_CELL_PX).all()


def test_geodesic_columns_of_points_out_of_reach_are_flagged():
    free = _wall_with_door(door=(0, 0))  # no door: the goal side is unreachable
    pts = np.array([[20, 20], [100, 20], [30, 30], [90, 90]])
    geo = featurise(free, pts, (20, 20), (100, 20), feature_set="geodesic")
    assert geo[2, 9] < 1.0  # reached from the start
    np.testing.assert_array_equal(geo[3, [9, 11]], GEODESIC_UNREACHED)
    np.testing.assert_array_equal(geo[:, 11], GEODESIC_UNREACHED)  # no start-goal path: no detour anywhere


def test_coarse_geodesic_grid_keeps_narrow_doors_and_never_crosses_a_wall():
    free = _wall_with_door(door=(96, 103))  # 7 px: the narrowest door with a clearance-3 cell
    clearance = clearance_map(free)
    assert (clearance[96:103, 59:61] >= GEODESIC_CLEARANCE_PX).any()
    from_start, _, direct = geodesic_fields(free, (20, 20), (100, 20), clearance)
    assert np.isfinite(direct)
    thin = np.ones((120, 120), bool)
    thin[:, 60] = False  # a 1 px wall, no door
    from_start, _, direct = geodesic_fields(thin, (20, 20), (100, 20))
    assert not np.isfinite(direct) and not np.isfinite(from_start[:, 61 // GEODESIC_CELL_PX :]).any()


def test_coarse_grid_is_any_clearance_cell_of_each_block() -> None:
    """Block (r, c) is passable when any of its cells (the map padded with blocked cells) has the
    clearance: the 4-D ``any`` it replaced, on random shapes and block sizes."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        height, width = (int(v) for v in rng.integers(1, 90, 2))
        cell = int(rng.integers(1, 5))
        clearance = rng.random((height, width)) * 2.0 * GEODESIC_CLEARANCE_PX
        rows, cols = -(-height // cell), -(-width // cell)
        padded = np.zeros((rows * cell, cols * cell), bool)
        padded[:height, :width] = clearance >= GEODESIC_CLEARANCE_PX
        expect = padded.reshape(rows, cell, cols, cell).any(axis=(1, 3))
        np.testing.assert_array_equal(features._coarse_passable(clearance, cell), expect)


def test_unknown_feature_set_is_refused_naming_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown feature set 'geo'.*geodesic.*paper"):
        featurise(np.ones((10, 10), bool), np.array([[0, 0], [9, 9]]), (0, 0), (9, 9), feature_set="geo")


def test_a_door_narrower_than_the_clearance_is_passed_through_free_pixels():
    free = _wall_with_door(door=(98, 102))  # 4 px: no cell of clearance 3 in it
    assert not (clearance_map(free)[98:102, 59:61] >= GEODESIC_CLEARANCE_PX).any()
    from_start, to_goal, direct = geodesic_fields(free, (20, 20), (100, 20))
    # through the door (x 60, y 98-101) and back: about 2 * hypot(40, 80) px, never across the wall
    assert 170 < direct < 195
    assert np.isfinite(from_start).any() and np.isfinite(to_goal).any()
    assert from_start[20 // GEODESIC_CELL_PX, 100 // GEODESIC_CELL_PX] == pytest.approx(
        direct, abs=2 * GEODESIC_CELL_PX
    )
    # a wall one pixel thick with no door still parts the two sides
    thin = np.ones((120, 120), bool)
    thin[:, 60] = False
    assert not np.isfinite(geodesic_fields(thin, (20, 20), (100, 20))[2])
