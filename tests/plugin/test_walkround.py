"""The walk-round predictor (``model: walk_round``): straight on in the open, round a block in the way."""

from __future__ import annotations

import numpy as np

from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.occupancy import OccupancyMap
from plugin.world.walkround import WalkRound
from tests.plugin.test_crowd import _walker  # one person tracked for 1 s at a constant velocity


def _block_room() -> OccupancyMap:
    """20 x 10 m (0.05 m cells) with a 2 x 3 m block, x in [9, 11], y in [3.5, 6.5] m."""
    free = np.ones((200, 400), dtype=bool)
    free[70:130, 180:220] = False  # rows count from the top: y = 10 - 0.05 * row
    return OccupancyMap(free, resolution=0.05)


def test_a_person_heading_for_a_block_is_predicted_round_it_and_back_on_their_line() -> None:
    occ = _block_room()
    tr = CrowdTracker(CrowdConfig(model="walk_round"), occ)
    _walker(tr, (4.0, 5.0), (1.0, 0.0))  # straight at the block's middle
    times = 1.0 + np.arange(0.0, 12.01, 0.2)
    means, _ = tr.predict(times)
    path = means[0]
    assert occ.is_free_m(path, 0.3).all()  # never through the block, a person's radius off it
    off_line = np.abs(path[:, 1] - 5.0)
    beside = (path[:, 0] > 9.0) & (path[:, 0] < 11.0)
    assert beside.any() and off_line[beside].min() > 1.5 + 0.3 - 0.05  # passes the block beside it
    assert path[-1, 1] == 5.0 or abs(path[-1, 1] - 5.0) < 0.05  # back on their line behind it
    steps = np.hypot(*np.diff(path, axis=0).T) / 0.2
    assert steps.max() <= 1.0 + 1e-6 and np.median(steps) > 0.99  # at their own speed
    assert path[-1, 0] > 11.5 and path[-1, 0] < 4.0 + 1.0 * 12.2  # the way round costs them time


def test_walk_round_is_constant_velocity_where_nothing_is_in_the_way() -> None:
    occ = _block_room()
    wr = CrowdTracker(CrowdConfig(model="walk_round"), occ)
    cv = CrowdTracker(CrowdConfig(model="constant_velocity"))
    for tr in (wr, cv):
        _walker(tr, (2.0, 1.0), (1.2, 0.1))  # below the block, then off the map's right edge
    times = 1.0 + np.arange(0.0, 15.01, 0.5)
    np.testing.assert_allclose(wr.predict(times)[0], cv.predict(times)[0], atol=1e-12)
    slow = CrowdTracker(CrowdConfig(model="walk_round", stop_speed=0.1), occ)
    _walker(slow, (4.0, 5.0), (0.05, 0.0))
    means, _ = slow.predict(times)
    np.testing.assert_allclose(means[0], np.repeat(slow.positions, times.size, axis=0), atol=1e-12)


def test_a_block_without_a_far_side_in_reach_leaves_the_person_at_constant_velocity() -> None:
    free = np.ones((200, 400), dtype=bool)
    free[:, 180:] = False  # a wall across the room at x = 9 m: nothing behind it
    occ = OccupancyMap(free, resolution=0.05)
    start, vel = np.array([[4.0, 5.0]]), np.array([[1.0, 0.0]])
    ahead = np.arange(0.0, 6.01, 0.2)[None, :]
    means, covered = WalkRound(occ, 0.3).predict(start, vel, ahead)
    assert not covered[0]
    np.testing.assert_allclose(means[0], start + vel * ahead[0, :, None], atol=1e-12)


def test_routes_are_memoised_per_node_pair() -> None:
    occ = _block_room()
    wr = WalkRound(occ, 0.3)
    a, b = np.array([8.25, 5.1]), np.array([11.75, 5.1])  # inside one node cell each (0.4 m grid)
    first = wr.around(a, b)
    again = wr.around(a + 0.02, b - 0.02)
    assert first is not None and again is not None and len(wr._routes) == 1
    length = float(np.hypot(*np.diff(first, axis=0).T).sum())
    assert 3.5 < length < 3.5 * 3.0 + 4.0


def test_fields_are_memoised_per_target_node_and_give_the_same_routes() -> None:
    occ = _block_room()
    wr = WalkRound(occ, 0.3)
    b = np.array([11.75, 5.1])
    routes = [wr.around(a, b) for a in (np.array([8.25, 5.1]), np.array([8.25, 4.3]), np.array([7.45, 5.1]))]
    assert len(wr._routes) == 3 and len(wr._fields) == 1  # three node pairs, one target node
    fresh = [
        WalkRound(occ, 0.3).around(a, b) for a in (np.array([8.25, 5.1]), np.array([8.25, 4.3]), np.array([7.45, 5.1]))
    ]
    for r, f in zip(routes, fresh):
        assert r is not None and f is not None
        np.testing.assert_array_equal(r, f)
    wr.forget_routes()
    assert not wr._routes and not wr._fields


def test_shortcut_tests_every_row_at_once_with_the_samples_of_row_by_row(monkeypatch) -> None:
    """The batched sight test keeps exactly the points of the row-by-row walk (segment by segment)."""
    from plugin.world import geodesic

    rng = np.random.default_rng(7)
    free = np.ones((200, 400), dtype=bool)
    for _ in range(25):  # scattered blocks, so that many segments graze or cross one
        r, c = rng.integers(0, 190), rng.integers(0, 390)
        free[r : r + rng.integers(3, 30), c : c + rng.integers(3, 30)] = False
    occ = OccupancyMap(free, resolution=0.05)
    routes = [np.cumsum(rng.normal(0.0, 0.5, size=(rng.integers(2, 40), 2)), axis=0) + [10.0, 5.0] for _ in range(60)]
    cases = [(pts, window, step) for pts in routes for window in (None, 1, 3, 48) for step in (0.2, 1.5)]
    batched = [geodesic.shortcut(occ, pts, 0.3, step, window) for pts, window, step in cases]
    monkeypatch.setattr(geodesic, "SHORTCUT_BATCH_SAMPLES", 0)  # every row on its own
    single = [geodesic.shortcut(occ, pts, 0.3, step, window) for pts, window, step in cases]
    assert sum(len(b) < len(pts) for b, (pts, _, _) in zip(batched, cases)) > 50  # many were shortened
    assert sum(len(b) > 2 for b in batched) > 50  # and many kept corners
    for b, s in zip(batched, single):
        np.testing.assert_array_equal(b, s)


def test_shortcut_keeps_the_ends_and_only_the_corners_it_needs() -> None:
    from plugin.world.geodesic import shortcut

    occ = _block_room()
    straight = np.stack([np.linspace(1.0, 6.0, 11), np.full(11, 1.0)], axis=1)  # clear of the block
    np.testing.assert_array_equal(shortcut(occ, straight, 0.3, 0.2), straight[[0, -1]])
    np.testing.assert_array_equal(shortcut(occ, straight, 0.3, 0.2, window=4), straight[[0, 4, 8, 10]])
    round_block = np.array([[8.0, 5.0], [8.5, 7.2], [10.0, 7.2], [11.5, 7.2], [12.0, 5.0]])
    kept = shortcut(occ, round_block, 0.3, 0.2)
    assert kept[0].tolist() == [8.0, 5.0] and kept[-1].tolist() == [12.0, 5.0]
    assert 3 <= len(kept) < len(round_block)  # the block's far corner stays, the middle point goes
    assert occ.segment_free_m(kept[:-1], kept[1:], 0.3, step=0.2).all()
