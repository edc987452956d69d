"""Issue 14's input refusals in the plugin: pedestrian ids, map files and ONNX metadata.

Every refusal is one line naming what is wrong; a refused call changes no state, so the next
valid call works (``docs/refusals.md``, "Plugin inputs").
"""

from __future__ import annotations

import numpy as np
import pytest

import plugin
from plugin.interfaces import Status
from plugin.world.crowd import CrowdTracker, check_pedestrians
from plugin.world.occupancy import OccupancyMap

# ---------------------------------------------------------------------------- pedestrian ids


@pytest.mark.parametrize("bad_id", [1e30, -1e30, 2.0**63, -(2.0**64)])
def test_ids_outside_int64_are_refused_naming_the_field(bad_id: float) -> None:
    with pytest.raises(ValueError, match=r"pedestrians: ids \(column 0\) must be integers within int64") as info:
        check_pedestrians(np.array([[bad_id, 1.0, 1.0]]))
    assert "\n" not in str(info.value)


def test_int64_extremes_are_accepted() -> None:
    lo, hi = -(2.0**63), 2.0**62  # -2**63 is int64's minimum, exactly representable in float64
    tracker = CrowdTracker()
    tracker.update(0.0, np.array([[lo, 0.0, 0.0], [hi, 1.0, 1.0]]))
    assert tracker.ids.tolist() == [-(2**63), 2**62]


def test_a_huge_id_does_not_poison_the_tracker() -> None:
    tracker = CrowdTracker()
    tracker.update(0.0, np.array([[1, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="int64"):
        tracker.update(0.1, np.array([[1e30, 0.0, 0.0]]))
    tracker.update(0.2, np.array([[1, 0.2, 0.0]]))
    assert tracker.ids.tolist() == [1] and tracker.now == 0.2


def test_planner_refuses_a_huge_id_then_steps_normally() -> None:
    occ = OccupancyMap(np.ones((60, 60), dtype=bool), resolution=0.1)
    planner = plugin.make_planner("risk_rrt", occ, rng=0)
    pose = np.array([1.0, 1.0, 0.0])
    assert planner.reset(pose, np.array([5.0, 5.0])) is Status.RUNNING
    planner.step(0.0, pose, np.array([[3, 4.0, 4.0]]))
    with pytest.raises(ValueError, match=r"pedestrians: ids \(column 0\) must be integers within int64"):
        planner.step(0.2, pose, np.array([[1e30, 4.0, 4.0]]))
    for k in (2, 3):  # later valid steps work (before the fix they raised OverflowError for good)
        res = planner.step(0.2 * k, pose, np.array([[3, 4.0, 4.0 - 0.1 * k]]))
        assert res.status is Status.RUNNING


def test_non_numeric_observations_are_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"pedestrians must be an \(M, 3\) array of numbers"):
        check_pedestrians([["a", 1.0, 1.0]])


# ---------------------------------------------------------------------------- Moving AI maps


def _one_line(exc: pytest.ExceptionInfo[BaseException]) -> str:
    text = str(exc.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize(
    ("grid", "expected"),
    [
        ("height 2\nwidth 3\nmap\n...\n...\n...\n", "header says height 2 rows but the grid has 3 rows"),
        ("height 3\nwidth 3\nmap\n...\n...\n", "header says height 3 rows but the grid has 2 rows"),
        ("height 2\nwidth 3\nmap\n...\n....\n", ":6: header says width 3 columns but row 1 has 4 columns"),
        ("height 2\nwidth 3\nmap\n..\n...\n", ":5: header says width 3 columns but row 0 has 2 columns"),
    ],
)
def test_movingai_size_mismatch_is_refused_naming_file_and_field(tmp_path, grid: str, expected: str) -> None:
    path = tmp_path / "small.map"
    path.write_text("type octile\n" + grid)
    with pytest.raises(ValueError) as info:
        OccupancyMap.from_movingai(path)
    assert _one_line(info) == f"{path}{'' if expected.startswith(':') else ': '}{expected}"


def test_movingai_trailing_blank_lines_are_not_rows(tmp_path) -> None:
    path = tmp_path / "ok.map"
    path.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n\n\n")
    assert OccupancyMap.from_movingai(path).shape == (2, 3)


# ---------------------------------------------------------------------------- ROS map YAML


def _ros_map(tmp_path, text: str) -> object:
    import cv2

    cv2.imwrite(str(tmp_path / "scan.png"), np.full((3, 4), 254, np.uint8))
    path = tmp_path / "m.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        ("resolution: abc\norigin: [0, 0, 0]\n", "resolution must be a number, got 'abc'"),
        ("resolution: 0.1\norigin: [0, 0, 0]\nnegate: maybe\n", "negate must be 0 or 1, got 'maybe'"),
        ("resolution: 0.1\norigin: [0, zero, 0]\n", "origin must be [x, y, yaw] numbers, got [0, 'zero', 0]"),
        ("resolution: 0.1\norigin: [0, 0, 0]\nfree_thresh: low\n", "free_thresh must be a number, got 'low'"),
        ("resolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: [1]\n", "occupied_thresh must be a number, got [1]"),
    ],
)
def test_ros_yaml_bad_values_name_file_and_key(tmp_path, extra: str, expected: str) -> None:
    path = _ros_map(tmp_path, "image: scan.png\n" + extra)
    with pytest.raises(ValueError) as info:
        OccupancyMap.from_ros_yaml(path)
    assert _one_line(info) == f"{path}: {expected}"


def test_ros_yaml_negate_accepts_map_server_values(tmp_path) -> None:
    for value, free in (("0", True), ("1", False), ("true", False), ("false", True)):
        path = _ros_map(tmp_path, f"image: scan.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: {value}\n")
        assert bool(OccupancyMap.from_ros_yaml(path).free.all()) is free


@pytest.mark.parametrize("image", ["../../etc/shadow", "missing.pgm", "not_an_image.txt", "."])
def test_ros_yaml_unreadable_image_says_no_more_than_cannot_read(tmp_path, image: str) -> None:
    from plugin.world.occupancy import MapImageError

    (tmp_path / "not_an_image.txt").write_text("secret: 42\n")
    path = _ros_map(tmp_path, f"image: {image}\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(MapImageError) as info:
        OccupancyMap.from_ros_yaml(path)
    assert _one_line(info) == f"{path}: cannot read map image {tmp_path / image}"
    assert info.value.__cause__ is None and info.value.__context__ is None  # no inner reason shown
    assert isinstance(info.value, ValueError) and isinstance(info.value, FileNotFoundError)


def test_ros_yaml_image_is_relative_to_the_yaml_folder(tmp_path, monkeypatch) -> None:
    sub = tmp_path / "maps"
    sub.mkdir()
    path = _ros_map(sub, "image: scan.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    monkeypatch.chdir(tmp_path)  # not where the YAML is
    assert OccupancyMap.from_ros_yaml(path.relative_to(tmp_path)).shape == (3, 4)
    absolute = _ros_map(tmp_path, f"image: {sub / 'scan.png'}\nresolution: 0.1\norigin: [0, 0, 0]\n")
    assert OccupancyMap.from_ros_yaml(absolute).shape == (3, 4)  # an absolute path is used as given


# ---------------------------------------------------------------------------- ONNX metadata


def _fix_input_dim(src, dst, input_name: str, axis: int, value: int):
    import onnx

    model = onnx.load(str(src))
    (item,) = [i for i in model.graph.input if i.name == input_name]
    item.type.tensor_type.shape.dim[axis].dim_value = value
    onnx.save(model, str(dst))
    return dst


@pytest.mark.parametrize(
    ("input_name", "axis", "value", "field"),
    [
        ("features", 1, 2048, "input 'features' has 2048 points"),
        ("interp_1", 1, 512, "input 'interp_1' has 512 points"),
        ("fps_1", 1, 128, "input 'fps_1' has 128 centroids"),
        ("group_2", 2, 4, "input 'group_2' has 4 neighbours"),
    ],
)
def test_onnx_metadata_disagreeing_with_the_graph_is_refused_at_load(
    tmp_path, input_name: str, axis: int, value: int, field: str
) -> None:
    from test_heuristic import build_test_model  # noqa: E402 (tests/plugin is on sys.path)

    from plugin.guidance.heuristic import ModelError, OnnxRegionModel

    src = build_test_model(tmp_path / "ok.onnx", num_points=1024)  # levels: 256 x 16, 64 x 8
    bad = _fix_input_dim(src, tmp_path / "bad.onnx", input_name, axis, value)
    with pytest.raises(ModelError) as info:
        OnnxRegionModel(bad)
    text = _one_line(info)
    assert text.startswith(f"{bad}: ") and field in text
    fixed = _fix_input_dim(src, tmp_path / "fixed.onnx", "features", 1, 1024)  # agreeing fixed sizes load
    assert OnnxRegionModel(fixed).num_points == 1024


# ---------------------------------------------------------------------------- image placement


def test_origin_center_puts_the_image_centre_at_the_world_origin(tmp_path) -> None:
    import cv2

    cv2.imwrite(str(tmp_path / "r.png"), np.full((4, 6), 255, np.uint8))
    m = OccupancyMap.from_image(tmp_path / "r.png", resolution=0.1, origin="center")
    assert m.origin == pytest.approx((-0.3, -0.2))
    assert m.bounds_m == pytest.approx((-0.3, 0.3, -0.2, 0.2))
    (tmp_path / "a.map").write_text("type octile\nheight 3\nwidth 5\nmap\n.....\n.....\n.....\n")
    assert OccupancyMap.from_movingai(tmp_path / "a.map", resolution=0.2, origin="center").origin == pytest.approx(
        (-0.5, -0.3)
    )
    with pytest.raises(ValueError, match="origin must be"):
        OccupancyMap.from_image(tmp_path / "r.png", origin="middle")


def test_from_image_trinary_thresholds_as_documented(tmp_path) -> None:
    import cv2

    # p = (255 - v) / 255: v 205 -> p 0.196 (not < 0.196: unknown, blocked), v 206 free, v 0 occupied
    cv2.imwrite(str(tmp_path / "t.png"), np.array([[206, 205, 0, 254]], np.uint8))
    assert OccupancyMap.from_image(tmp_path / "t.png").free.tolist() == [[True, False, False, True]]
    # negate: p = v / 255, so dark is free
    assert OccupancyMap.from_image(tmp_path / "t.png", negate=True).free.tolist() == [[False, False, True, False]]
    # free_thresh 0.5: v > 127.5 free
    assert OccupancyMap.from_image(tmp_path / "t.png", free_thresh=0.5).free.tolist() == [[True, True, False, True]]
