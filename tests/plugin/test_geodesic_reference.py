"""plugin.world.geodesic against frozen copies of the pure-Python implementation it replaced.

The banded Dijkstra (its numpy rounds and, where numba imports, its compiled kernel: every test
runs with both), the band-limited relaxation sweeps of ``GoalDistance`` and the flood fill of
``connected`` must give the very same values (bit for bit, infinities included) as the heap
Dijkstra, the full-map sweeps and ``cv2.connectedComponents`` they replaced (issue 13).
"""

from __future__ import annotations

import heapq

import cv2
import numpy as np
import pytest

from plugin.world import compiled, geodesic
from plugin.world.geodesic import GoalDistance, connected, cost_to_go, inflated_free, nearest_cell
from plugin.world.occupancy import OccupancyMap

# ----------------------------------------------------------------- the old implementation, frozen

_SQRT2 = float(np.sqrt(2.0))
_MOVES = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy]


def old_dijkstra(passable: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    h, w = passable.shape
    gx, gy = int(goal[0]), int(goal[1])
    if not (0 <= gx < w and 0 <= gy < h) or not passable[gy, gx]:
        raise ValueError(f"goal cell {goal} is not passable")
    dist = np.full((h, w), np.inf)
    flat = passable.ravel().tolist()
    dl = dist.ravel().tolist()
    start = gy * w + gx
    dl[start] = 0.0
    heap = [(0.0, start)]
    moves = [(dx, dy, _SQRT2 if dx and dy else 1.0) for dx, dy in _MOVES]
    while heap:
        d, i = heapq.heappop(heap)
        if d > dl[i]:
            continue
        y, x = divmod(i, w)
        for dx, dy, c in moves:
            nx, ny = x + dx, y + dy
            if nx < 0 or ny < 0 or nx >= w or ny >= h:
                continue
            j = ny * w + nx
            if not flat[j]:
                continue
            if dx and dy and not (flat[y * w + nx] and flat[ny * w + x]):
                continue
            nd = d + c
            if nd < dl[j]:
                dl[j] = nd
                heapq.heappush(heap, (nd, j))
    return np.asarray(dl).reshape(h, w)


def old_connected(occupancy_map: OccupancyMap, radius: float, a: np.ndarray, b: np.ndarray) -> bool:
    mask = inflated_free(occupancy_map, radius)
    _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    ca, cb = nearest_cell(mask, occupancy_map, a), nearest_cell(mask, occupancy_map, b)
    if ca is None or cb is None:
        return False
    return bool(labels[ca[1], ca[0]] == labels[cb[1], cb[0]])


def old_goal_distance(
    occupancy_map: OccupancyMap, radius: float, goal_xy: np.ndarray, start_xy: np.ndarray, fallback_radius: float
) -> tuple[float, np.ndarray]:
    """``(radius used, cost_m)`` of the old ``GoalDistance``."""
    cost = None
    for rad in (radius, fallback_radius):
        mask = inflated_free(occupancy_map, rad)
        goal = nearest_cell(mask, occupancy_map, goal_xy)
        start = nearest_cell(mask, occupancy_map, start_xy)
        if goal is None or start is None:
            continue
        cost = old_dijkstra(mask, goal)
        if np.isfinite(cost[start[1], start[0]]):
            break
    if cost is None:
        raise ValueError("no inflated-free cell nearby")
    free = occupancy_map.free
    for _ in range(3):
        pad = np.pad(cost, 1, constant_values=np.inf)
        h, w = cost.shape
        best = cost.copy()
        for dx, dy in _MOVES:
            step = _SQRT2 if dx and dy else 1.0
            best = np.minimum(best, pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] + step)
        cost = np.where(free, best, np.inf)
    return rad, cost * occupancy_map.resolution


# ----------------------------------------------------------------------------------- fixtures


def _rect_map(h: int, w: int, rng: np.random.Generator, rects: int) -> np.ndarray:
    free = np.ones((h, w), bool)
    for _ in range(rects):
        x, y = rng.integers(0, w), rng.integers(0, h)
        free[y : y + rng.integers(1, max(2, h // 3)), x : x + rng.integers(1, max(2, w // 3))] = False
    return free


def _random_grids(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for k in range(count):
        h, w = (int(v) for v in rng.integers(1, 40, 2))
        if k % 3 == 0:
            grid = rng.random((h, w)) < rng.uniform(0.3, 1.0)  # salt and pepper: many cut corners
        else:
            grid = _rect_map(h, w, rng, int(rng.integers(0, 12)))
        ys, xs = np.nonzero(grid)
        if xs.size:
            k_goal = int(rng.integers(xs.size))
            yield grid, (int(xs[k_goal]), int(ys[k_goal]))


pytestmark = pytest.mark.usefixtures("kernel_backend")  # every test compiled and in numpy


@pytest.fixture(autouse=True)
def _fresh_cache():
    geodesic._cost_cache.clear()
    yield
    geodesic._cost_cache.clear()


# -------------------------------------------------------------------------------------- tests


def test_cost_to_go_is_bit_identical_to_the_heap_dijkstra() -> None:
    grids = 0
    for grid, goal in _random_grids(240, 0):
        expect = old_dijkstra(grid, goal)
        got = cost_to_go(grid, goal)
        assert got.shape == expect.shape and got.dtype == np.float64
        np.testing.assert_array_equal(got, expect)  # same floats, same infinities
        assert np.array_equal(np.isinf(got), np.isinf(expect))
        grids += 1
    assert grids > 200


def test_cost_to_go_bit_identical_on_a_bigger_cluttered_map() -> None:
    rng = np.random.default_rng(1)
    grid = _rect_map(150, 170, rng, 60)
    ys, xs = np.nonzero(grid)
    for k in (0, xs.size // 2, xs.size - 1):
        goal = (int(xs[k]), int(ys[k]))
        np.testing.assert_array_equal(cost_to_go(grid, goal), old_dijkstra(grid, goal))


def test_cost_to_go_pair_is_two_heap_dijkstras_and_memoises_the_second() -> None:
    pairs = 0
    rng = np.random.default_rng(5)
    for grid, a in _random_grids(120, 3):
        ys, xs = np.nonzero(grid)
        k = int(rng.integers(xs.size))
        b = (int(xs[k]), int(ys[k]))
        from_a, to_b = geodesic.cost_to_go_pair(grid, a, b)  # not memoised yet: one search for both
        np.testing.assert_array_equal(from_a, old_dijkstra(grid, a))
        np.testing.assert_array_equal(to_b, old_dijkstra(grid, b))
        assert cost_to_go(grid, b) is to_b  # the memo now holds b's field
        again_a, again_b = geodesic.cost_to_go_pair(grid, a, b)  # memoised: a's field alone
        np.testing.assert_array_equal(again_a, from_a)
        assert again_b is to_b
        pairs += 1
    assert pairs > 100


def test_cost_to_go_rejects_a_blocked_goal_like_before() -> None:
    grid = np.ones((4, 5), bool)
    grid[1, 2] = False
    for goal in ((2, 1), (5, 0), (-1, 0)):
        with pytest.raises(ValueError, match="not passable"):
            cost_to_go(grid, goal)


def _occupancy_maps(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        h, w = (int(v) for v in rng.integers(20, 70, 2))
        yield OccupancyMap(_rect_map(h, w, rng, int(rng.integers(2, 15))), resolution=0.05), rng


def test_goal_distance_is_bit_identical_to_the_old_one() -> None:
    cases = fallbacks = 0
    for occ, rng in _occupancy_maps(60, 2):
        free_xy = occ.grid_to_world(np.argwhere(occ.free)[:, ::-1].astype(float))
        for _ in range(3):
            goal, start = free_xy[rng.integers(len(free_xy), size=2)]
            radius = float(rng.uniform(0.05, 0.4))
            fallback = float(rng.uniform(0.0, radius))
            try:
                rad, cost_m = old_goal_distance(occ, radius, goal, start, fallback)
            except ValueError:
                with pytest.raises(ValueError, match="no inflated-free cell"):
                    GoalDistance(occ, radius, goal, start, fallback)
                continue
            new = GoalDistance(occ, radius, goal, start, fallback)
            assert new.radius == rad
            np.testing.assert_array_equal(new.cost_m, cost_m)
            pts = rng.uniform([-0.2, -0.2], [occ.width_m + 0.2, occ.height_m + 0.2], (200, 2))
            cells = occ.world_to_cell(pts)
            h, w = occ.shape
            inside = (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
            expect = np.where(inside, cost_m[np.clip(cells[:, 1], 0, h - 1), np.clip(cells[:, 0], 0, w - 1)], np.inf)
            np.testing.assert_array_equal(new(pts), expect)
            again = GoalDistance(occ, radius, goal, start, fallback)  # the memo: same field, same radius
            assert again.radius == rad and np.array_equal(again.cost_m, cost_m)
            cases += 1
            fallbacks += rad == fallback
    assert cases > 100 and fallbacks > 0


def test_goal_distance_memo_is_per_map_and_goal() -> None:
    free = np.ones((40, 60), bool)
    free[5:35, 30] = False
    a = OccupancyMap(free, resolution=0.1)
    opened = free.copy()
    opened[5:35, 30] = True
    b = OccupancyMap(opened, resolution=0.1)
    goal, start = np.array([0.55, 2.05]), np.array([5.55, 2.05])
    da, db = GoalDistance(a, 0.1, goal, start, 0.0), GoalDistance(b, 0.1, goal, start, 0.0)
    assert db(start[None])[0] < da(start[None])[0]
    other_goal = np.array([1.55, 2.05])
    dc = GoalDistance(a, 0.1, other_goal, start, 0.0)
    assert dc(start[None])[0] != da(start[None])[0]
    np.testing.assert_array_equal(dc.cost_m, old_goal_distance(a, 0.1, other_goal, start, 0.0)[1])
    np.testing.assert_array_equal(GoalDistance(a, 0.1, goal, start, 0.0).cost_m, da.cost_m)


def test_connected_matches_connected_components() -> None:
    checks = split = 0
    for occ, rng in _occupancy_maps(60, 3):
        for _ in range(6):
            a, b = rng.uniform([0, 0], [occ.width_m, occ.height_m], (2, 2))
            radius = float(rng.uniform(0.0, 0.3))
            expect = old_connected(occ, radius, a, b)
            assert connected(occ, radius, a, b) == expect
            checks += 1
            split += not expect
    assert checks == 360 and 0 < split < checks


def test_cache_keeps_the_latest_field_within_its_byte_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(geodesic, "COST_CACHE_BYTES", 1)  # nothing but the latest fits
    grid = np.ones((30, 30), bool)
    first = cost_to_go(grid, (0, 0))
    assert cost_to_go(grid, (0, 0)) is first
    second = cost_to_go(grid, (5, 5))
    assert len(geodesic._cost_cache) == 1 and cost_to_go(grid, (5, 5)) is second
    np.testing.assert_array_equal(cost_to_go(grid, (0, 0)), first)


def test_goal_distance_start_reached_only_by_the_sweeps_falls_back_like_before() -> None:
    free = np.ones((6, 8), bool)
    free[3, :] = False
    free[4:, 3] = False
    free[3, 4] = True  # a pocket (4, 3) touching the upper part only through a cut corner ...
    free[2, 4] = False  # ... with (4, 2) blocked: (3, 2) -> (4, 3) is diagonal across two walls
    free[3, 3] = False
    occ = OccupancyMap(free, resolution=0.1)
    start, goal = occ.grid_to_world(np.array([[4.0, 3.0], [0.0, 0.0]]))
    rad, cost_m = old_goal_distance(occ, 0.01, goal, start, 0.0)
    assert rad == 0.0 and np.isfinite(cost_m[3, 4])  # unreachable in the Dijkstra, reached by a sweep
    new = GoalDistance(occ, 0.01, goal, start, 0.0)
    assert new.radius == rad
    np.testing.assert_array_equal(new.cost_m, cost_m)


def test_goal_distance_bit_identical_on_noisy_maps_full_of_cut_corners() -> None:
    rng = np.random.default_rng(4)
    cases = 0
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(8, 50, 2))
        occ = OccupancyMap(rng.random((h, w)) < rng.uniform(0.6, 0.95), resolution=0.05)
        cells = np.argwhere(occ.free)[:, ::-1].astype(float)
        if len(cells) < 2:
            continue
        goal, start = occ.grid_to_world(cells[rng.integers(len(cells), size=2)])
        radius = float(rng.choice([0.01, 0.03, 0.06, 0.08]))
        try:
            rad, cost_m = old_goal_distance(occ, radius, goal, start, 0.0)
        except ValueError:
            continue
        new = GoalDistance(occ, radius, goal, start, 0.0)
        assert new.radius == rad
        np.testing.assert_array_equal(new.cost_m, cost_m)
        cases += 1
    assert cases > 25


# ------------------------------------------------- the parts the faster reset rewrote (issue 13)


def old_allowed_moves(padded: np.ndarray) -> np.ndarray:
    """The numpy move bits the OpenCV filter + table replaced (frozen)."""
    hp, wp = padded.shape
    bits = np.zeros((hp, wp), np.uint8)
    here = padded[1:-1, 1:-1]
    out = bits[1:-1, 1:-1]
    for k, (dx, dy) in enumerate(_MOVES):
        ok = here & padded[1 + dy : hp - 1 + dy, 1 + dx : wp - 1 + dx]
        if dx and dy:
            ok &= padded[1 : hp - 1, 1 + dx : wp - 1 + dx] & padded[1 + dy : hp - 1 + dy, 1 : wp - 1]
        out |= ok.view(np.uint8) << np.uint8(k)
    return bits


def test_allowed_moves_match_the_numpy_ones() -> None:
    rng = np.random.default_rng(5)
    shapes = [(1, 1), (1, 7), (9, 1), (2, 2)] + [tuple(int(v) for v in rng.integers(1, 70, 2)) for _ in range(300)]
    for k, (h, w) in enumerate(shapes):
        density = (0.0, 1.0)[k % 2] if k < 8 else rng.uniform(0.1, 1.0)
        padded = np.zeros((h + 2, w + 2), bool)
        padded[1:-1, 1:-1] = rng.random((h, w)) < density
        got = geodesic._allowed_moves(padded)
        assert got.dtype == np.uint8 and got.shape == padded.shape
        np.testing.assert_array_equal(got, old_allowed_moves(padded))


def _swept_inflated(occupancy_map: OccupancyMap, radius: float, goal_xy: np.ndarray) -> np.ndarray:
    """Flat padded indices of the inflated cells the old sweeps made finite (the Dijkstra did not)."""
    mask = inflated_free(occupancy_map, radius)
    goal = nearest_cell(mask, occupancy_map, goal_xy)
    assert goal is not None
    cost = old_dijkstra(mask, goal)
    _, swept = old_goal_distance(occupancy_map, radius, goal_xy, goal_xy, radius)
    made = mask & np.isinf(cost) & np.isfinite(swept)
    rows, cols = np.nonzero(made)
    return (rows + 1) * (mask.shape[1] + 2) + cols + 1


@pytest.mark.parametrize("chunk", [1, 3, 64])
def test_sweeps_in_small_chunks_give_the_same_fields(monkeypatch: pytest.MonkeyPatch, chunk: int) -> None:
    """The sweeps push from their sources a chunk at a time (4096 on big maps): any chunk size gives
    the full-map sweeps' values and the same set of inflated cells only the sweeps reached."""
    monkeypatch.setattr(geodesic, "_SWEEP_CHUNK", chunk)
    rng = np.random.default_rng(6)
    cases = swept = 0
    for k in range(30):
        h, w = (int(v) for v in rng.integers(8, 45, 2))
        grid = rng.random((h, w)) < rng.uniform(0.6, 0.95) if k % 2 else _rect_map(h, w, rng, 8)
        occ = OccupancyMap(grid, resolution=0.05)
        cells = np.argwhere(occ.free)[:, ::-1].astype(float)
        if len(cells) < 2:
            continue
        goal = occ.grid_to_world(cells[rng.integers(len(cells))])
        radius = float(rng.choice([0.01, 0.03, 0.06]))
        if nearest_cell(inflated_free(occ, radius), occ, goal) is None:
            continue
        geodesic._cost_cache.clear()
        new = GoalDistance(occ, radius, goal, goal, radius)
        np.testing.assert_array_equal(new.cost_m, old_goal_distance(occ, radius, goal, goal, radius)[1])
        ((field, gained),) = geodesic._cost_cache.values()
        assert gained is not None
        np.testing.assert_array_equal(gained, _swept_inflated(occ, radius, goal))
        cases += 1
        swept += gained.size > 0
    assert cases > 20 and swept > 0


def test_numba_off_by_environment_means_the_numpy_rounds(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(compiled, "_module", compiled._UNSET)
    monkeypatch.setenv("NAMR_NUMBA", "0")
    assert geodesic.compiled_search() is None
    grid, goal = next(_random_grids(1, 7))
    np.testing.assert_array_equal(cost_to_go(grid, goal, memo=False), old_dijkstra(grid, goal))


def test_the_development_environment_has_the_compiled_rounds(monkeypatch: pytest.MonkeyPatch) -> None:
    """The lock installs numba (``[full]``): there the searches must run compiled."""
    pytest.importorskip("numba")
    monkeypatch.setattr(compiled, "_module", compiled._UNSET)
    monkeypatch.delenv("NAMR_NUMBA", raising=False)
    assert geodesic.compiled_search() is not None
