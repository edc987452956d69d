"""OnnxRegionModel and NeuralHeuristic on real .onnx files built here with onnx.helper.

The test graph has the exported model's inputs and output and does a one-level PointNet++
feature propagation: it gathers the FPS centroids' ``dist_start`` feature and interpolates it back
to every point with ``interp_1`` / ``weight_1``; ``prob = sigmoid(sharpness * (radius - d))``.
So the region is a disc around the cloud's origin, BFS and re-inference have real work, and a
wrongly fed index array changes the output.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from plugin.guidance.features import FEATURE_SCHEMA_VERSION, NUM_FEATURES, featurise, sample_points
from plugin.guidance.heuristic import ModelError, NeuralHeuristic, OnnxRegionModel, resample_free
from plugin.world.occupancy import OccupancyMap
from plugin.guidance.pointnet_indices import compute_indices, index_names
from plugin.guidance.region import segments_free

TEST_LEVELS = [{"npoint": 256, "radius": 0.1, "nsample": 16}, {"npoint": 64, "radius": 0.25, "nsample": 8}]


def build_test_model(
    path: Path,
    *,
    num_points: int = 1024,
    map_size: int = 300,
    radius_px: float = 60.0,
    sharpness: float = 200.0,
    levels: list[dict[str, Any]] | None = None,
    threshold: float = 0.5,
    drop_keys: tuple[str, ...] = (),
    overrides: dict[str, str] | None = None,
    drop_inputs: tuple[str, ...] = (),
) -> Path:
    """Write a disc-region ONNX model with the exporter's input/output contract to ``path``."""
    levels = TEST_LEVELS if levels is None else levels
    names = index_names(len(levels))
    inputs = [helper.make_tensor_value_info("features", TensorProto.FLOAT, ["B", "N", NUM_FEATURES])]
    prev = "N"
    for level, spec in enumerate(levels, start=1):
        s = f"S{level}"
        inputs += [
            helper.make_tensor_value_info(f"fps_{level}", TensorProto.INT64, ["B", s]),
            helper.make_tensor_value_info(f"group_{level}", TensorProto.INT64, ["B", s, spec["nsample"]]),
            helper.make_tensor_value_info(f"interp_{level}", TensorProto.INT64, ["B", prev, 3]),
            helper.make_tensor_value_info(f"weight_{level}", TensorProto.FLOAT, ["B", prev, 3]),
        ]
        prev = s
    inputs = [item for item in inputs if item.name not in drop_inputs]
    scale = float(map_size)
    nodes = [
        helper.make_node("Unsqueeze", ["fps_1", "axis_last"], ["fps_idx"]),
        helper.make_node("GatherND", ["features", "fps_idx"], ["centroids"], batch_dims=1),  # (B, S1, F)
        helper.make_node("Unsqueeze", ["interp_1", "axis_last"], ["interp_idx"]),
        helper.make_node("GatherND", ["centroids", "interp_idx"], ["near"], batch_dims=1),  # (B, N, 3, F)
        helper.make_node("Unsqueeze", ["weight_1", "axis_last"], ["w"]),
        helper.make_node("Mul", ["near", "w"], ["weighted"]),
        helper.make_node("ReduceSum", ["weighted", "axis_2"], ["interp_feats"], keepdims=0),  # (B, N, F)
        helper.make_node("Gather", ["interp_feats", "col"], ["dist"], axis=2),  # (B, N)
        helper.make_node("Sub", ["radius", "dist"], ["margin"]),
        helper.make_node("Mul", ["margin", "sharp"], ["logit"]),
        helper.make_node("Sigmoid", ["logit"], ["prob"]),
    ]
    init = [
        helper.make_tensor("axis_last", TensorProto.INT64, [1], [-1]),
        helper.make_tensor("axis_2", TensorProto.INT64, [1], [2]),
        helper.make_tensor("col", TensorProto.INT64, [], [6]),  # dist_start
        helper.make_tensor("radius", TensorProto.FLOAT, [], [radius_px / scale]),
        helper.make_tensor("sharp", TensorProto.FLOAT, [], [sharpness]),
    ]
    graph = helper.make_graph(
        nodes, "disc_region", inputs, [helper.make_tensor_value_info("prob", TensorProto.FLOAT, ["B", "N"])], init
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    meta = {
        "feature_schema_version": str(FEATURE_SCHEMA_VERSION),
        "num_points": str(num_points),
        "map_size": str(map_size),
        "label_radius": "10",
        "threshold": str(threshold),
        "model_config": json.dumps({"levels": levels}),
        "metrics": json.dumps({}),
        "input_names": json.dumps(["features", *names]),
    }
    meta.update(overrides or {})
    for key in drop_keys:
        meta.pop(key)
    helper.set_model_props(model, meta)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def reference_probs(
    features: np.ndarray, radius_px: float = 60.0, sharpness: float = 200.0, scale: float = 300.0
) -> np.ndarray:
    """What the test graph computes, in numpy."""
    idx = compute_indices(features[:, :2], TEST_LEVELS)
    dist = features[idx["fps_1"], 6][idx["interp_1"]]  # (N, 3)
    d = (dist * idx["weight_1"]).sum(axis=1).astype(np.float64)
    return 1.0 / (1.0 + np.exp(np.clip(-sharpness * (radius_px / scale - d), -50, 50)))


@pytest.fixture(scope="module")
def model_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_model(tmp_path_factory.mktemp("onnx") / "disc.onnx")


@pytest.fixture(scope="module")
def model(model_path: Path) -> OnnxRegionModel:
    return OnnxRegionModel(model_path)


def cloud_features(free: np.ndarray, seed: int, start=(20, 150), goal=(280, 150), n: int = 1024) -> np.ndarray:
    pts = sample_points(free, n, start, goal, np.random.default_rng(seed))
    return featurise(free, pts, start, goal)


# ---------------------------------------------------------------------------- OnnxRegionModel


def test_model_reads_metadata(model: OnnxRegionModel) -> None:
    assert (model.num_points, model.map_size, model.threshold, model.label_radius) == (1024, 300, 0.5, 10.0)
    assert model.levels == TEST_LEVELS
    assert model.input_names == ["features", *index_names(2)]


def test_predict_feeds_the_plugin_indices(model: OnnxRegionModel) -> None:
    free = np.ones((300, 300), bool)
    feats = cloud_features(free, 0)
    probs = model.predict(feats)
    assert probs.shape == (1024,) and probs.dtype == np.float32
    np.testing.assert_allclose(probs, reference_probs(feats), atol=1e-5)
    assert 0.02 < np.mean(probs > 0.5) < 0.5  # a disc, not everything or nothing


def test_predict_batch_equals_per_cloud(model: OnnxRegionModel) -> None:
    free = np.ones((300, 300), bool)
    batch = np.stack([cloud_features(free, seed) for seed in range(3)])
    out = model.predict_batch(batch)
    assert out.shape == (3, 1024)
    for cloud, row in zip(batch, out):
        np.testing.assert_allclose(row, model.predict(cloud), atol=1e-6)
    with pytest.raises(ValueError, match="features"):
        model.predict(batch)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="not found"):
        OnnxRegionModel(tmp_path / "nope.onnx")


def test_truncated_and_foreign_files(tmp_path: Path, model_path: Path) -> None:
    data = model_path.read_bytes()
    (tmp_path / "cut.onnx").write_bytes(data[: len(data) // 2])
    (tmp_path / "text.onnx").write_text("definitely not a protobuf\n")
    for name in ("cut.onnx", "text.onnx"):
        with pytest.raises(ModelError, match="not a readable ONNX model") as info:
            OnnxRegionModel(tmp_path / name)
        assert info.value.__cause__ is None and info.value.__suppress_context__


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"overrides": {"feature_schema_version": str(FEATURE_SCHEMA_VERSION + 1)}}, "feature_schema_version"),
        ({"drop_keys": ("threshold",)}, r"lacks \['threshold'\]"),
        ({"overrides": {"model_config": "{}"}}, "levels"),
        ({"overrides": {"num_points": "many"}}, "malformed"),
        ({"drop_inputs": ("group_2",)}, "graph inputs"),
        (
            {"overrides": {"model_config": json.dumps({"levels": TEST_LEVELS, "features": "topology"})}},
            r"model_config.features 'topology' is not one of this plugin's feature sets \['geodesic', 'paper'\]",
        ),
        # a 9-column graph that claims the 12-column geodesic features
        (
            {"overrides": {"model_config": json.dumps({"levels": TEST_LEVELS, "features": "geodesic"})}},
            r"input 'features' has 9 features \(axis 2\), but the 'geodesic' feature set is 12",
        ),
    ],
)
def test_foreign_models_are_rejected(tmp_path: Path, kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ModelError, match=match):
        OnnxRegionModel(build_test_model(tmp_path / "bad.onnx", **kwargs))


def test_bad_threads(model_path: Path) -> None:
    with pytest.raises(ValueError, match="threads"):
        OnnxRegionModel(model_path, threads=0)


# ---------------------------------------------------------------------------- resampling


def test_resample_keeps_passages_and_walls_as_thick_as_the_scale() -> None:
    free = np.ones((700, 700), bool)
    free[:, 350:354] = False  # 4 px wall (> 700 / 300 px) with a 1 px door
    free[320, 350:354] = True
    small, scale = resample_free(free, 300)
    assert small.shape == (300, 300) and scale == pytest.approx(700 / 300)
    blocked_cols = np.flatnonzero(~small[0])
    assert blocked_cols.size >= 1  # the wall survives
    col = blocked_cols[0]
    assert small[137, col] and not small[:120, col].any()  # the 1 px door (row 320 -> 137) stays open
    # a small cell is free only when some source pixel under it is free
    ys, xs = np.nonzero(small)
    for y, x in zip(ys[::97], xs[::97]):
        assert free[
            int(y * scale) : int(np.ceil((y + 1) * scale)), int(x * scale) : int(np.ceil((x + 1) * scale))
        ].any()


def test_resample_pads_non_square_maps() -> None:
    free = np.ones((300, 450), bool)
    small, scale = resample_free(free, 300)
    assert scale == pytest.approx(1.5)
    assert small[:190].all() and not small[210:].any()  # 300 of 450 rows are map, the rest padding


# ---------------------------------------------------------------------------- NeuralHeuristic


def open_world(size: int = 300, resolution: float = 0.054) -> OccupancyMap:
    return OccupancyMap(np.ones((size, size), bool), resolution=resolution, origin=(-1.0, 2.0))


def world(m: OccupancyMap, px: tuple[float, float]) -> np.ndarray:
    return m.grid_to_world(np.asarray(px, dtype=float))


def test_infer_connects_by_re_inference_in_world_metres(model: OnnxRegionModel) -> None:
    m = open_world()
    # the paper's Algorithm 3: no relaxed retry, 15 px links
    h = NeuralHeuristic(model, m, max_iter=10, seed=1, relaxed_threshold=None, link_radius_px=15.0)
    a, b = world(m, (20, 150)), world(m, (280, 150))
    res = h.infer(a, b)
    assert res.connected and 3 <= res.iterations <= 10  # a 60 px disc needs several inferences
    np.testing.assert_array_equal(res.waypoints[-1], b)
    np.testing.assert_array_equal(res.from_xy, a)
    assert res.region.shape[1] == 2 and res.probabilities.shape == (res.region.shape[0],)
    assert np.sum(res.probabilities < 0.5) <= res.iterations  # only cloud origins may be below
    steps = np.hypot(*np.diff(np.vstack([a, res.waypoints]), axis=0).T)
    assert np.all(steps <= 15 * m.resolution + 1e-9)
    s = h.stats()
    assert s["infer_calls"] == 1 and s["network_passes"] == res.iterations and s["predict_s"] > 0
    one = NeuralHeuristic(model, m, max_iter=1, seed=1, relaxed_threshold=None).infer(a, b)
    assert not one.connected and one.iterations == 1
    np.testing.assert_array_equal(one.waypoints, b[None])
    h.close()


def test_infer_on_a_larger_map_goes_through_the_door(model: OnnxRegionModel) -> None:
    free = np.ones((600, 600), bool)
    free[:, 298:302] = False
    free[420:480, 298:302] = True  # door near the bottom
    m = OccupancyMap(free, resolution=0.027)
    h = NeuralHeuristic(model, m, max_iter=12, seed=0)
    a, b = world(m, (100, 450)), world(m, (500, 450))
    res = h.infer(a, b)
    assert res.connected
    cells = np.rint(m.world_to_grid(res.region)).astype(int)
    assert free[cells[:, 1], cells[:, 0]].all()  # region points are free cells of the real map
    px = m.world_to_grid(np.vstack([a, res.waypoints]))
    assert segments_free(free, px[:-1], px[1:]).all()  # waypoint chain is collision-free at full size
    h.close()


def test_bad_queries_and_maps(model: OnnxRegionModel) -> None:
    m = open_world()
    h = NeuralHeuristic(model, m)
    inside = world(m, (10, 10))
    with pytest.raises(ValueError, match="from_xy .* outside the map"):
        h.infer(np.array([-5.0, 0.0]), inside)
    with pytest.raises(ValueError, match="goal_xy"):
        h.request(inside, np.array([np.nan, 1.0]))
    assert h.stats()["requests"] == 0
    with pytest.raises(ValueError, match="no free cell"):
        NeuralHeuristic(model, OccupancyMap(np.zeros((50, 50), bool)))
    with pytest.raises(ValueError, match="max_iter"):
        NeuralHeuristic(model, m, max_iter=0)
    h.close()


class GatedModel(OnnxRegionModel):
    """The real ONNX model, holding every prediction until ``gate`` is set."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        self.gate = threading.Event()
        self.entered = threading.Event()

    def predict(self, features: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        self.entered.set()
        assert self.gate.wait(timeout=20)
        return super().predict(features, points)


def wait_until(cond, timeout: float = 20.0) -> None:
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout
        time.sleep(0.005)


def test_request_returns_at_once_and_newer_request_supersedes(model_path: Path) -> None:
    gated = GatedModel(model_path)
    m = open_world()
    h = NeuralHeuristic(gated, m, deterministic=False, max_iter=2)
    a = world(m, (20, 150))
    goals = [world(m, (100 + 20 * k, 150)) for k in range(3)]
    t0 = time.perf_counter()
    h.request(a, goals[0])
    assert gated.entered.wait(timeout=20)  # the worker runs request 0 (blocked in the model)
    h.request(a, goals[1])
    h.request(a, goals[2])
    assert time.perf_counter() - t0 < 0.5  # request never waits for the network
    assert h.poll() is None  # caller keeps its previous region
    assert h.stats()["superseded"] == 1  # goal 1 replaced by goal 2 before it started
    gated.gate.set()
    wait_until(lambda: h.stats()["completed"] == 2)
    newest = h.poll()
    assert newest is not None
    np.testing.assert_array_equal(newest.goal_xy, goals[2])
    assert h.poll() is None
    h.close()


def test_deterministic_poll_waits_and_runs_repeat(model: OnnxRegionModel) -> None:
    m = open_world()
    a, b, c = world(m, (20, 150)), world(m, (280, 150)), world(m, (150, 20))

    def run() -> list[Any]:
        with NeuralHeuristic(model, m, seed=7, max_iter=3) as h:
            h.request(a, b)
            first = h.poll()
            assert first is not None  # applied at the next cycle
            assert h.poll() is None
            h.request(a, c)
            h.request(b, c)  # may supersede the previous one
            second = h.poll()
            return [first, second]

    one, two = run(), run()
    for r1, r2 in zip(one, two):
        np.testing.assert_array_equal(r1.region, r2.region)
        np.testing.assert_array_equal(r1.waypoints, r2.waypoints)
    np.testing.assert_array_equal(one[1].goal_xy, c)
    np.testing.assert_array_equal(one[1].from_xy, b)
    # query k draws from SeedSequence([seed, k]) whatever the call: infer of query 0 == request 0
    with NeuralHeuristic(model, m, seed=7, max_iter=3) as h:
        np.testing.assert_array_equal(h.infer(a, b).region, one[0].region)


def test_close_joins_the_worker_and_later_calls_raise(model: OnnxRegionModel) -> None:
    before = set(threading.enumerate())
    m = open_world()
    h = NeuralHeuristic(model, m, deterministic=False)
    h.request(world(m, (20, 150)), world(m, (280, 150)))
    assert len(set(threading.enumerate()) - before) == 1
    h.close()
    assert set(threading.enumerate()) - before == set()
    h.close()  # idempotent
    for call in (
        lambda: h.request(world(m, (1, 1)), world(m, (2, 2))),
        h.poll,
        lambda: h.infer(world(m, (1, 1)), world(m, (2, 2))),
    ):
        with pytest.raises(RuntimeError, match="closed"):
            call()


class FailingModel(OnnxRegionModel):
    def predict(self, features: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        raise ValueError("boom")


def test_background_errors_surface_in_poll(model_path: Path) -> None:
    m = open_world()
    with NeuralHeuristic(FailingModel(model_path), m) as h:
        h.request(world(m, (20, 150)), world(m, (280, 150)))
        with pytest.raises(RuntimeError, match="boom"):
            h.poll()
        assert h.poll() is None
