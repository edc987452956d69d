"""``region_bfs`` against a frozen copy of the BFS it replaced (every candidate link tested first,
then a BFS over the free ones): the lazy BFS, which tests a link only when it reaches it, must give
the same waypoints, path, reached point and visit count, connected or not."""

from __future__ import annotations

import numpy as np
import pytest

from plugin.guidance import region
from plugin.guidance.features import clearance_map, sample_points
from plugin.guidance.region import region_bfs, segments_free


def old_bfs_parents(num_nodes: int, src: np.ndarray, dst: np.ndarray, root: int, target: int) -> np.ndarray:
    both_src = np.concatenate([src, dst])
    nbr = np.concatenate([dst, src])[np.argsort(both_src, kind="stable")]
    indptr = np.zeros(num_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(both_src, minlength=num_nodes), out=indptr[1:])
    parent = np.full(num_nodes, -1, dtype=np.int64)
    parent[root] = root
    frontier = np.array([root], dtype=np.int64)
    while frontier.size and parent[target] < 0:
        starts = indptr[frontier]
        counts = indptr[frontier + 1] - starts
        total = int(counts.sum())
        if total == 0:
            break
        ends = np.cumsum(counts)
        cand = nbr[np.arange(total) + np.repeat(starts - ends + counts, counts)]
        from_node = np.repeat(frontier, counts)
        fresh = parent[cand] < 0
        cand, from_node = cand[fresh], from_node[fresh]
        parent[cand] = from_node
        frontier = np.flatnonzero(np.bincount(cand, minlength=num_nodes))
    return parent


def old_region_bfs(points, mask, start_idx, goal, free, link_radius_px, clearance):
    pts = np.asarray(points, dtype=np.float64)
    nodes_region = np.flatnonzero(mask)
    nodes = np.concatenate([[start_idx], nodes_region[nodes_region != start_idx]]).astype(np.int64)
    xy = np.vstack([pts[nodes], np.asarray(goal, float)[None, :]])
    goal_node = xy.shape[0] - 1
    src, dst = region._close_pairs(xy, float(link_radius_px))
    ok = segments_free(free, xy[src], xy[dst], clearance=clearance)
    parent = old_bfs_parents(xy.shape[0], src[ok], dst[ok], 0, goal_node)
    connected = bool(parent[goal_node] >= 0)
    if connected:
        end = int(parent[goal_node])
    else:
        reached = np.flatnonzero(parent[:goal_node] >= 0)
        end = int(reached[np.argmin(np.hypot(*(xy[reached] - goal).T))])
    chain = [end]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    path_idx = nodes[np.array(chain[::-1], dtype=np.int64)]
    waypoints = np.vstack([pts[path_idx[1:]], goal[None, :]]) if connected else goal[None, :].copy()
    return waypoints, connected, int(nodes[end]), path_idx, int(np.count_nonzero(parent[:goal_node] >= 0))


def _maps(rng: np.random.Generator):
    for k in range(24):
        size = int(rng.integers(60, 200))
        free = np.ones((size, size), bool)
        for _ in range(int(rng.integers(0, 25))):
            x, y = rng.integers(0, size, 2)
            w, h = rng.integers(2, max(3, size // 4), 2)
            free[y : y + h, x : x + w] = False
        if k % 4 == 0:  # a wall with a narrow door: many links tested and refused
            free[:, size // 2] = False
            door = int(rng.integers(5, size - 10))
            free[door : door + int(rng.integers(1, 6)), size // 2] = True
        yield free


@pytest.mark.parametrize("share", [0.05, 0.3, 1.0])
@pytest.mark.usefixtures("kernel_backend")
def test_lazy_bfs_gives_what_testing_every_link_first_gave(share: float) -> None:
    rng = np.random.default_rng(11)
    cases = connected = 0
    for free in _maps(rng):
        ys, xs = np.nonzero(free)
        if xs.size < 10:
            continue
        a, b = rng.integers(xs.size, size=2)
        start, goal = (int(xs[a]), int(ys[a])), (int(xs[b]), int(ys[b]))
        cloud = sample_points(free, 600, start, goal, rng)
        mask = rng.random(cloud.shape[0]) < share
        clearance = clearance_map(free)
        for radius in (4.0, 12.0):
            for clr in (clearance, None):
                got = region_bfs(cloud, mask, 0, cloud[1], free, radius, clr)
                want = old_region_bfs(cloud, mask, 0, cloud[1].astype(float), free, radius, clr)
                np.testing.assert_array_equal(got.waypoints, want[0])
                assert (got.connected, got.reached_idx, got.num_visited) == (want[1], want[2], want[4])
                np.testing.assert_array_equal(got.path_idx, want[3])
                cases += 1
                connected += int(got.connected)
    assert cases > 80 and 0 < connected < cases  # both outcomes exercised


def test_compiled_segment_samples_equal_numpy_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    """``_SegmentPlan.sample`` compiled (each segment up to its first blocked sample) and in numpy
    (every sample): the same answers, on segments whose samples fall on half-pixels too."""
    from plugin.world import compiled

    if compiled.kernels() is None:
        pytest.skip("numba is not installed (or NAMR_NUMBA=0)")
    rng = np.random.default_rng(4)
    for free in _maps(rng):
        h, w = free.shape
        a = rng.uniform(-1, [w, h], (400, 2))
        b = a + rng.normal(0, 8, (400, 2))
        a[:50] = np.round(a[:50] * 2) / 2  # half-pixel ends: rint's ties
        plan = region._SegmentPlan(free, a, b, region.SEGMENT_STEP_PX, clearance_map(free))
        got = plan.sample(plan.todo)
        monkeypatch.setattr(compiled, "_module", None)
        np.testing.assert_array_equal(got, plan.sample(plan.todo))
        monkeypatch.undo()


def test_compiled_close_pairs_equal_numpy_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    """The candidate links, compiled and in numpy: the same pairs in the same order (the order of a
    node's links decides the BFS's parents)."""
    from plugin.world import compiled

    if compiled.kernels() is None:
        pytest.skip("numba is not installed (or NAMR_NUMBA=0)")
    rng = np.random.default_rng(8)
    for k in range(40):
        n = int(rng.integers(1, 1500))
        xy = rng.uniform(0, rng.uniform(5, 300), (n, 2))
        if k % 3 == 0:
            xy = np.round(xy)  # integer pixels: pairs at exactly the radius
        radius = float(rng.choice([1.0, 4.0, 7.5, 12.0]))
        got = region._close_pairs(xy, radius)
        monkeypatch.setattr(compiled, "_module", None)
        want = region._close_pairs(xy, radius)
        monkeypatch.undo()
        for g, w in zip(got, want):
            assert g.dtype == w.dtype
            np.testing.assert_array_equal(g, w)


def test_compiled_segment_plan_and_answers_equal_numpy_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    """``segments_free`` compiled (the plan's decisions and the samples) and in numpy: the same
    answers, with and without the clearance discs, ends off the map and on half-pixels included."""
    from plugin.world import compiled

    if compiled.kernels() is None:
        pytest.skip("numba is not installed (or NAMR_NUMBA=0)")
    rng = np.random.default_rng(6)
    for free in _maps(rng):
        h, w = free.shape
        a = rng.uniform(-3, [w + 2, h + 2], (500, 2))
        b = a + rng.normal(0, 10, (500, 2))
        a[:80] = np.round(a[:80] * 2) / 2
        clearance = clearance_map(free)
        for clr in (clearance, None):
            plan = region._SegmentPlan(free, a, b, region.SEGMENT_STEP_PX, clr)
            got = (plan.out.copy(), plan.todo.copy(), plan.t.copy(), segments_free(free, a, b, clearance=clr))
            monkeypatch.setattr(compiled, "_module", None)
            plan = region._SegmentPlan(free, a, b, region.SEGMENT_STEP_PX, clr)
            want = (plan.out, plan.todo, plan.t, segments_free(free, a, b, clearance=clr))
            monkeypatch.undo()
            for g, x in zip(got, want):
                np.testing.assert_array_equal(g, x)
