"""Inputs that would fail deep inside numpy or silently later are refused at the door with one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import helper, numpy_helper

from plugin.guidance.onnx_model import ModelError, OnnxRegionModel
from plugin.models import PAPER_MODEL
from plugin.world.crowd import check_pedestrians
from plugin.world.occupancy import OccupancyMap


@pytest.mark.parametrize("resolution", [1e300, 5000.0])
def test_an_absurd_resolution_is_refused(resolution: float) -> None:
    with pytest.raises(ValueError, match="resolution must be at most 1000 m per cell"):
        OccupancyMap(np.ones((10, 10), bool), resolution=resolution)


def test_an_absurd_origin_is_refused() -> None:
    with pytest.raises(ValueError, match="origin must lie within"):
        OccupancyMap(np.ones((10, 10), bool), resolution=0.05, origin=(1e300, 0.0))


def test_complex_pedestrians_are_refused_not_cast() -> None:
    with pytest.raises(ValueError, match="complex"):
        check_pedestrians(np.array([[1.0, 2.0 + 1.0j, 3.0]]))
    assert check_pedestrians(np.array([[1.0, 2.0, 3.0]])).shape == (1, 3)


def _with_output(tmp_path: Path, name: str, op: str, value: float) -> Path:
    """The shipped model with its ``prob`` passed through ``op(prob, value)``."""
    model = onnx.load(str(PAPER_MODEL))
    graph = model.graph
    for node in graph.node:
        node.output[:] = ["prob_raw" if o == "prob" else o for o in node.output]
    graph.initializer.append(numpy_helper.from_array(np.array(value, np.float32), "probe_const"))
    graph.node.append(helper.make_node(op, ["prob_raw", "probe_const"], ["prob"]))
    path = tmp_path / name
    onnx.save(model, str(path))
    return path


def test_a_model_with_nan_output_fails_at_load(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="not finite on a probe cloud"):
        OnnxRegionModel(_with_output(tmp_path, "nan.onnx", "Mul", float("nan")))


def test_a_model_with_output_outside_0_1_fails_at_load(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"leaves \[0, 1\] on a probe cloud"):
        OnnxRegionModel(_with_output(tmp_path, "big.onnx", "Add", 2.0))


def test_the_shipped_model_passes_the_probe_and_starts_with_clean_stats() -> None:
    model = OnnxRegionModel(PAPER_MODEL)
    assert model.stats()["runs"] == 0
