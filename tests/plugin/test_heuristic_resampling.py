"""Issue 12 item 2: any map size without breaking passages (resampling to the network's input size)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_heuristic import build_test_model

from plugin.guidance.heuristic import NeuralHeuristic, OnnxRegionModel, resample_free
from plugin.guidance.region import segments_free
from plugin.world.occupancy import OccupancyMap

SIZES = [100, 256, 300, 512, 1000]


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> OnnxRegionModel:
    return OnnxRegionModel(build_test_model(tmp_path_factory.mktemp("onnx") / "disc.onnx"))


def random_map(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    free = np.ones((n, n), bool)
    for _ in range(25):
        x, y = rng.integers(0, n, 2)
        w, h = rng.integers(max(2, n // 40), max(3, n // 8), 2)
        free[y : y + h, x : x + w] = False
    return free


def rooms_map(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    free = np.ones((n, n), bool)
    wall, door = max(1, n // 100), max(2, n // 30)
    for k in (1, 2, 3):
        c = k * n // 4
        free[:, c : c + wall] = False
        free[c : c + wall, :] = False
    for k in (1, 2, 3):
        c = k * n // 4
        for j in range(4):
            lo = j * n // 4 + int(rng.integers(1, max(2, n // 4 - door - 1)))
            free[lo : lo + door, c : c + wall] = True
            free[c : c + wall, lo : lo + door] = True
    return free


def maze_map(n: int, seed: int) -> np.ndarray:
    free = np.ones((n, n), bool)
    wall, gap = max(1, n // 60), max(3, n // 25)
    for i, c in enumerate(range(n // 8, n - n // 16, n // 8)):
        free[:, c : c + wall] = False
        if i % 2:
            free[:gap, c : c + wall] = True
        else:
            free[-gap:, c : c + wall] = True
    return free


def far_free(free: np.ndarray, corner: tuple[int, int]) -> tuple[int, int]:
    ys, xs = np.nonzero(free)
    k = int(np.argmin((xs - corner[0]) ** 2 + (ys - corner[1]) ** 2))
    return int(xs[k]), int(ys[k])


def check_result(m: OccupancyMap, res, a: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    free = m.free
    cells = np.floor(m.world_to_grid(res.region) + 0.5).astype(int)
    assert free[cells[:, 1], cells[:, 0]].all(), "region point on an obstacle cell of the original map"
    wp = np.floor(m.world_to_grid(res.waypoints) + 0.5).astype(int)
    assert free[wp[:, 1], wp[:, 0]].all(), "waypoint on an obstacle cell of the original map"
    if res.connected:
        px = m.world_to_grid(np.vstack([a, res.waypoints]))
        for i in range(px.shape[0] - 1):  # one at a time: segments_free's spacing follows the batch
            assert segments_free(free, px[i : i + 1], px[i + 1 : i + 2])[0], "waypoint segment through an obstacle"
        assert res.reason == ""
    else:
        assert res.reason


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("kind", ["random", "rooms", "maze"])
def test_results_land_in_free_cells_of_the_original_map(model: OnnxRegionModel, n: int, kind: str) -> None:
    free = {"random": random_map, "rooms": rooms_map, "maze": maze_map}[kind](n, n)
    m = OccupancyMap(free, resolution=16.2 / n)
    h = NeuralHeuristic(model, m, max_iter=6, seed=0)
    a = m.grid_to_world(np.asarray(far_free(free, (0, n // 2)), float))
    b = m.grid_to_world(np.asarray(far_free(free, (n - 1, n // 2)), float))
    res = h.infer(a, b)
    check_result(m, res, a)
    h.close()


class AllRegion:
    """A scripted predictor: every cloud point is region, so BFS connects whenever the low-res map
    does, and the waypoint chain is long and crosses doors (exercises the mapping back)."""

    map_size, num_points, threshold = 300, 2048, 0.5

    def predict(self, features: np.ndarray, points: np.ndarray) -> np.ndarray:
        return np.ones(len(points), np.float32)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("kind", ["random", "rooms", "maze"])
def test_scripted_waypoints_stay_on_the_original_map(n: int, kind: str) -> None:
    free = {"random": random_map, "rooms": rooms_map, "maze": maze_map}[kind](n, n)
    m = OccupancyMap(free, resolution=16.2 / n)
    h = NeuralHeuristic(AllRegion(), m, max_iter=3, seed=0)  # type: ignore[arg-type]
    a = m.grid_to_world(np.asarray(far_free(free, (0, n // 2)), float))
    b = m.grid_to_world(np.asarray(far_free(free, (n - 1, n // 2)), float))
    res = h.infer(a, b)
    check_result(m, res, a)
    assert res.connected, res.reason  # the repair of blocked segments on the original map works
    h.close()


@pytest.mark.parametrize("n", [512, 1000, 700])
def test_a_corridor_one_pixel_narrower_than_the_factor_stays_connected(n: int) -> None:
    scale = n / 300
    width = max(1, int(np.ceil(scale)) - 1)
    free = np.zeros((n, n), bool)
    free[n // 2 : n // 2 + width, 5 : n - 5] = True  # horizontal corridor
    free[5 : n - 5, n // 3 : n // 3 + width] = True  # and a vertical one crossing it
    small, _ = resample_free(free, 300)
    import cv2

    count, labels = cv2.connectedComponents(small.astype(np.uint8), connectivity=8)
    assert count == 2  # background + one free component
    assert small.sum() >= 300


@pytest.mark.parametrize("n", [100, 256, 512, 1000])
def test_mapping_back_is_the_inverse_of_the_resampling(n: int) -> None:
    free = random_map(n, 3)
    small, scale = resample_free(free, 300)
    ys, xs = np.nonzero(small)
    src = np.floor((np.stack([xs, ys], 1) + 0.5) * scale - 0.5 + 0.5).astype(int)
    if n < 300:  # growing: the centre pixel is the sampled one
        assert free[src[:, 1], src[:, 0]].all()
    ys, xs = np.nonzero(free)
    small_px = np.floor((np.stack([xs, ys], 1) + 0.5) / scale - 0.5 + 0.5).astype(int)
    if n > 300:  # shrinking: a free source pixel never lands in a blocked small cell
        assert small[small_px[:, 1], small_px[:, 0]].all()


def test_reason_when_start_and_goal_are_apart(model: OnnxRegionModel) -> None:
    free = np.ones((300, 300), bool)
    free[:, 148:152] = False
    m = OccupancyMap(free, resolution=0.054)
    h = NeuralHeuristic(model, m, max_iter=2, seed=0)
    res = h.infer(m.grid_to_world(np.array([20.0, 150.0])), m.grid_to_world(np.array([280.0, 150.0])))
    assert not res.connected and res.reason == "start and goal are in different components of the map"
    free = np.ones((300, 300), bool)
    m = OccupancyMap(free, resolution=0.054)
    h1 = NeuralHeuristic(model, m, max_iter=1, seed=0)
    res = h1.infer(m.grid_to_world(np.array([20.0, 150.0])), m.grid_to_world(np.array([280.0, 150.0])))
    assert not res.connected and res.reason.startswith("netInfer passes exhausted")


SHIPPED = Path(__file__).resolve().parents[2] / "plugin" / "models" / "namr_pointnet2.onnx"


@pytest.mark.skipif(not SHIPPED.is_file(), reason="no shipped checkpoint")
@pytest.mark.parametrize("kind", ["random", "rooms", "maze"])
def test_shipped_checkpoint_on_a_512_px_map(kind: str) -> None:
    free = {"random": random_map, "rooms": rooms_map, "maze": maze_map}[kind](512, 512)
    m = OccupancyMap(free, resolution=16.2 / 512)
    h = NeuralHeuristic(OnnxRegionModel(SHIPPED), m, seed=0)
    a = m.grid_to_world(np.asarray(far_free(free, (0, 256)), float))
    b = m.grid_to_world(np.asarray(far_free(free, (511, 256)), float))
    res = h.infer(a, b)
    assert res.region.shape[0] > 100
    check_result(m, res, a)
    h.close()


GEODESIC = SHIPPED.with_name("namr_pointnet2_geodesic.onnx")


@pytest.mark.skipif(not GEODESIC.is_file(), reason="no shipped geodesic checkpoint")
@pytest.mark.parametrize("kind", ["rooms", "maze"])
def test_geodesic_checkpoint_finds_the_doors_of_a_512_px_map(kind: str) -> None:
    """The map-aware network (shortest-path features) connects rooms through their doors and a
    snake-shaped maze corner to corner, where the straight-line features do not (model card)."""
    free = {"rooms": rooms_map, "maze": maze_map}[kind](512, 512)
    m = OccupancyMap(free, resolution=16.2 / 512)
    model = OnnxRegionModel(GEODESIC)
    assert model.feature_set == "geodesic"
    a = m.grid_to_world(np.asarray(far_free(free, (0, 0)), float))
    b = m.grid_to_world(np.asarray(far_free(free, (511, 511)), float))
    with NeuralHeuristic(model, m, seed=0) as h:
        res = h.infer(a, b)
    assert res.connected, res.reason
    check_result(m, res, a)


def test_with_the_robots_radius_no_waypoint_leads_through_a_gap_it_cannot_pass() -> None:
    # a 10 x 10 m map split by a wall at x 5 m: a 0.5 m gap straight between start and goal
    # (y 4.75-5.25 m) and a 1.5 m door (y 1-2.5 m, grid rows 150-180 from the top); a robot of
    # radius 0.35 m fits only through the door
    res_m = 0.05
    free = np.ones((200, 200), bool)
    free[:, 98:102] = False
    free[95:105, 98:102] = True  # the gap
    free[150:180, 98:102] = True  # the door
    m = OccupancyMap(free, resolution=res_m)
    a, b = np.array([2.0, 5.0]), np.array([8.0, 5.0])
    plain = NeuralHeuristic(AllRegion(), m, max_iter=3, seed=0)  # type: ignore[arg-type]
    robot = NeuralHeuristic(AllRegion(), m, max_iter=3, seed=0, clearance_m=0.35)  # type: ignore[arg-type]
    for h, through_door in ((plain, False), (robot, True)):
        r = h.infer(a, b)
        assert r.connected, r.reason
        path = np.vstack([a, r.waypoints])
        ys = [0.5 * (p[1] + q[1]) for p, q in zip(path[:-1], path[1:]) if (p[0] - 5.0) * (q[0] - 5.0) <= 0]
        assert ys and all((y < 3.0) == through_door for y in ys), ys  # where the waypoint path crosses the wall
        h.close()
    # a goal 0.2 m from the map's edge, nearer than the radius: still reached (results are checked
    # on the map itself; the robot gets within its goal tolerance)
    near = NeuralHeuristic(AllRegion(), m, max_iter=3, seed=0, clearance_m=0.35)  # type: ignore[arg-type]
    r = near.infer(a, np.array([9.8, 5.0]))
    assert r.connected and np.allclose(r.waypoints[-1], [9.8, 5.0]) and near.occupancy_map is m
    near.close()
    with pytest.raises(ValueError, match="clearance_m"):
        NeuralHeuristic(AllRegion(), m, clearance_m=-1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no cell where a disc"):
        NeuralHeuristic(AllRegion(), m, clearance_m=50.0)  # type: ignore[arg-type]
