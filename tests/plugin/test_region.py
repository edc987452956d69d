"""BFS over region points and netInfer (plugin.guidance.region) on small hand-made maps."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from plugin.guidance.features import NUM_FEATURES, clearance_map
from plugin.guidance.region import net_infer, region_bfs, segments_free


def open_map(size: int = 100) -> np.ndarray:
    return np.ones((size, size), dtype=bool)


def wall_map(size: int = 100, gap: tuple[int, int] | None = None) -> np.ndarray:
    """A one-pixel vertical wall at x = size // 2, with an optional open rows range ``gap``."""
    free = open_map(size)
    free[:, size // 2] = False
    if gap is not None:
        free[gap[0] : gap[1], size // 2] = True
    return free


def test_segments_free_wall_and_border() -> None:
    free = wall_map(20)
    a = np.array([[2.0, 5.0], [2.0, 5.0], [12.0, 0.0], [3.0, 3.0], [0.0, 0.0]])
    b = np.array([[8.0, 5.0], [15.0, 5.0], [18.0, 19.0], [3.0, 3.0], [-1.0, 0.0]])
    np.testing.assert_array_equal(segments_free(free, a, b), [True, False, True, True, False])


def test_segments_free_thin_diagonal_wall() -> None:
    free = open_map(20)
    idx = np.arange(20)
    free[idx, idx] = False  # one-pixel diagonal wall
    assert not segments_free(free, np.array([[15.0, 2.0]]), np.array([[2.0, 15.0]]))[0]


@pytest.mark.parametrize("seed", range(4))
def test_segments_free_clearance_shortcut_changes_nothing(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = np.ones((80, 80), bool)
    for x, y, w, h in rng.integers(0, 70, size=(12, 4)):
        free[y : y + h % 9 + 1, x : x + w % 9 + 1] = False
    a = rng.uniform(-1, 80, size=(4000, 2))
    b = a + rng.normal(0, 12, size=a.shape)
    if seed % 2:  # integer endpoints, as cloud points are
        a, b = np.rint(a), np.rint(b)
    plain = segments_free(free, a, b)
    np.testing.assert_array_equal(segments_free(free, a, b, clearance=clearance_map(free)), plain)
    assert 0.1 < plain.mean() < 0.9


def line_cloud(xs: np.ndarray, y: int) -> np.ndarray:
    return np.stack([xs, np.full_like(xs, y)], axis=1)


def test_bfs_connects_a_chain_and_waypoints_are_valid_links() -> None:
    free = open_map(100)
    pts = line_cloud(np.arange(5, 96, 7), 50)  # spacing 7 px
    goal = pts[-1].astype(float)
    res = region_bfs(pts, np.ones(len(pts), bool), 0, goal, free, link_radius_px=10.0)
    assert res.connected
    np.testing.assert_array_equal(res.waypoints[-1], goal)
    chain = np.vstack([pts[0], res.waypoints])
    assert np.all(np.hypot(*np.diff(chain, axis=0).T) <= 10.0)
    assert res.path_idx[0] == 0 and res.num_visited == len(pts)


def test_bfs_stops_at_wall_and_reports_the_point_closest_to_goal() -> None:
    free = wall_map(100)
    pts = line_cloud(np.arange(5, 96, 5), 50)
    res = region_bfs(pts, np.ones(len(pts), bool), 0, (95.0, 50.0), free, link_radius_px=12.0)
    assert not res.connected
    np.testing.assert_array_equal(res.waypoints, [[95.0, 50.0]])
    assert tuple(pts[res.reached_idx]) == (45, 50)  # last point before the wall at x = 50
    assert res.num_visited == int(np.sum(pts[:, 0] < 50))


def test_bfs_gap_in_mask_disconnects_and_start_is_always_a_node() -> None:
    free = open_map(100)
    pts = line_cloud(np.arange(5, 96, 5), 50)
    mask = np.ones(len(pts), bool)
    mask[0] = False  # the start is a node anyway
    assert region_bfs(pts, mask, 0, (95.0, 50.0), free, 6.0).connected
    mask[8:10] = False  # a 15 px hole > link radius
    res = region_bfs(pts, mask, 0, (95.0, 50.0), free, 6.0)
    assert not res.connected and tuple(pts[res.reached_idx]) == (40, 50)


def reference_hops(pts: np.ndarray, mask: np.ndarray, goal: np.ndarray, free: np.ndarray, r: float) -> int | None:
    """Plain-Python BFS: links on the path from point 0 to the goal, or None."""
    nodes = [0] + [i for i in np.flatnonzero(mask) if i != 0]
    xy = np.vstack([pts[nodes].astype(float), goal[None]])
    n = len(xy)
    dist = {0: 0}
    queue = deque([0])
    while queue:
        u = queue.popleft()
        for v in range(n):
            if v in dist or np.hypot(*(xy[u] - xy[v])) > r:
                continue
            if segments_free(free, xy[u : u + 1], xy[v : v + 1])[0]:
                dist[v] = dist[u] + 1
                queue.append(v)
    return dist.get(n - 1)


@pytest.mark.parametrize("seed", range(6))
def test_bfs_finds_fewest_links_like_a_reference_bfs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = wall_map(60, gap=(20, 30))
    free[45:50, 10:40] = False
    pts = rng.integers(0, 60, size=(120, 2))
    pts = pts[free[pts[:, 1], pts[:, 0]]]
    mask = rng.random(len(pts)) < 0.8
    goal = pts[1].astype(float)
    res = region_bfs(pts, mask, 0, goal, free, 12.0)
    hops = reference_hops(pts, mask, goal, free, 12.0)
    assert res.connected == (hops is not None)
    if hops is not None:
        assert len(res.waypoints) == hops
        chain = np.vstack([pts[0], res.waypoints])
        assert segments_free(free, chain[:-1], chain[1:]).all()


def test_bfs_rejects_bad_input() -> None:
    free = open_map(10)
    pts = np.zeros((3, 2))
    with pytest.raises(ValueError, match="mask"):
        region_bfs(pts, np.ones(2, bool), 0, (1, 1), free, 3.0)
    with pytest.raises(ValueError, match="start_idx"):
        region_bfs(pts, np.ones(3, bool), 3, (1, 1), free, 3.0)
    with pytest.raises(ValueError, match="link_radius_px"):
        region_bfs(pts, np.ones(3, bool), 0, (1, 1), free, 0.0)


def disc_predictor(radius_px: float, map_size: int):
    """Region = points within ``radius_px`` of the cloud's origin (feature column 6)."""

    def predict(features: np.ndarray, points: np.ndarray) -> np.ndarray:
        assert features.shape == (points.shape[0], NUM_FEATURES) and features.dtype == np.float32
        return (features[:, 6] * map_size <= radius_px).astype(np.float32)

    return predict


def test_net_infer_iterates_until_connected() -> None:
    free = open_map(300)
    kwargs = dict(num_points=1024, threshold=0.5, link_radius_px=15.0)
    out = net_infer(
        disc_predictor(60, 300), free, (20, 150), (280, 150), max_iter=20, rng=np.random.default_rng(0), **kwargs
    )
    assert out.connected and 4 <= out.iterations < 20
    assert out.points.shape == (out.iterations * 1024, 2) and out.mask.shape == out.probs.shape
    np.testing.assert_array_equal(out.waypoints[-1], (280, 150))
    chain = np.vstack([[20, 150], out.waypoints])
    assert np.all(np.hypot(*np.diff(chain, axis=0).T) <= 15.0)
    # every later cloud starts where BFS stopped, closer to the goal each time
    origins = out.points[::1024]
    assert np.all(np.diff(np.hypot(*(origins - [280, 150]).T)) < 0)

    short = net_infer(
        disc_predictor(60, 300), free, (20, 150), (280, 150), max_iter=2, rng=np.random.default_rng(0), **kwargs
    )
    assert not short.connected and short.iterations == 2
    np.testing.assert_array_equal(short.waypoints, [[280, 150]])


def test_net_infer_is_a_function_of_the_rng_seed() -> None:
    free = wall_map(120, gap=(10, 20))
    args = (disc_predictor(40, 120), free, (10, 100), (110, 100))
    kw = dict(num_points=512, threshold=0.5, max_iter=6, link_radius_px=12.0)
    a = net_infer(*args, rng=np.random.default_rng(3), **kw)
    b = net_infer(*args, rng=np.random.default_rng(3), **kw)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    chain = np.vstack([[10, 100], a.waypoints])
    assert segments_free(free, chain[:-1], chain[1:]).all() or not a.connected


def test_net_infer_rejects_bad_input() -> None:
    free = wall_map(50)
    pred = disc_predictor(10, 50)
    kw = dict(num_points=64, threshold=0.5, max_iter=2, link_radius_px=5.0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="from_px"):
        net_infer(pred, free, (25, 3), (40, 40), **kw)  # on the wall
    with pytest.raises(ValueError, match="goal_px"):
        net_infer(pred, free, (3, 3), (60, 40), **kw)  # off the map
    with pytest.raises(ValueError, match="threshold"):
        net_infer(pred, free, (3, 3), (40, 40), **{**kw, "threshold": 1.5})
    with pytest.raises(ValueError, match="predict returned"):
        net_infer(lambda f, p: np.zeros(3), free, (3, 3), (40, 40), **kw)


def _graded_predictor(radius_px: float, map_size: int):
    """1.0 within ``radius_px`` of the origin, 0.4 within twice that, else 0 (feature column 6)."""

    def predict(features: np.ndarray, points: np.ndarray) -> np.ndarray:
        d = features[:, 6] * map_size
        return np.where(d <= radius_px, 1.0, np.where(d <= 2 * radius_px, 0.4, 0.0)).astype(np.float32)

    return predict


def test_relaxed_threshold_connects_without_another_inference() -> None:
    free = open_map(300)
    kw = dict(num_points=1024, threshold=0.5, link_radius_px=15.0, max_iter=20)
    args = (_graded_predictor(60, 300), free, (100, 150), (200, 150))  # goal 100 px away: in the 0.4 ring
    strict = net_infer(*args, rng=np.random.default_rng(0), **kw)
    relaxed = net_infer(*args, rng=np.random.default_rng(0), relaxed_threshold=0.3, **kw)
    assert strict.connected and strict.iterations >= 2
    assert relaxed.connected and relaxed.iterations == 1  # connected by the retry, no second pass
    # the region is what connected: the points above 0.3 (and the pass's start point)
    assert np.all(relaxed.probs[relaxed.mask][1:] >= 0.3) and (relaxed.probs[relaxed.mask] < 0.5).any()
    chain = np.vstack([[100, 150], relaxed.waypoints])
    assert np.all(np.hypot(*np.diff(chain, axis=0).T) <= 15.0)
    with pytest.raises(ValueError, match="relaxed_threshold"):
        net_infer(*args, rng=np.random.default_rng(0), relaxed_threshold=0.6, **kw)
