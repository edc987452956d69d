"""The ONNX region model: an exported PointNet++ (``python -m model.export``) run by onnxruntime.

:class:`OnnxRegionModel` checks the file's metadata and graph inputs at load (one-line
:class:`ModelError` naming the file and the field) and predicts per-point region probabilities
for one featurised cloud, with the PointNet++ indices computed outside the graph
(:mod:`plugin.guidance.pointnet_indices`). :class:`plugin.guidance.heuristic.NeuralHeuristic`
turns it into a region heuristic on a map.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime as ort

from plugin.guidance.features import FEATURE_SCHEMA_VERSION, FEATURE_SETS, featurise, num_features, sample_points
from plugin.guidance.pointnet_indices import compute_indices, index_names, validate_levels

#: ``metadata_props`` keys an ONNX region model must carry.
REQUIRED_METADATA = ("feature_schema_version", "num_points", "map_size", "threshold", "model_config")


class ModelError(ValueError):
    """An ONNX file that is not a usable region model (unreadable, or foreign to this plugin)."""


def _expected_inputs(
    num_points: int, levels: list[dict[str, Any]], feature_set: str = "paper"
) -> dict[str, list[tuple[int, str, str]]]:
    """Per graph input, per axis after the batch axis: ``(size, what it counts, what sets it)``.

    The sizes follow from the metadata (``num_points``, ``model_config.levels``) as
    :func:`plugin.guidance.pointnet_indices.compute_indices` builds the index arrays, so a graph
    whose fixed dimensions disagree is refused at load instead of failing in onnxruntime later.
    """
    points = (num_points, "points", "metadata num_points")
    out: dict[str, list[tuple[int, str, str]]] = {
        "features": [points, (num_features(feature_set), "features", f"the {feature_set!r} feature set")]
    }
    nearest = (3, "nearest centroids", "three-nearest interpolation")
    for number, level in enumerate(levels, start=1):
        field = f"metadata model_config.levels[{number - 1}]"
        centroids = (int(level["npoint"]), "centroids", f"{field}.npoint")
        out[f"fps_{number}"] = [centroids]
        out[f"group_{number}"] = [centroids, (int(level["nsample"]), "neighbours", f"{field}.nsample")]
        out[f"interp_{number}"] = out[f"weight_{number}"] = [points, nearest]
        points = (centroids[0], "points", centroids[2])
    return out


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class OnnxRegionModel:
    """An exported PointNet++ region classifier run by onnxruntime (CPU execution provider).

    Args:
        path: the ``.onnx`` file written by ``python -m model.export``.
        threads: onnxruntime intra-op threads (>= 1; 1 keeps the planner's cores free).

    Raises:
        FileNotFoundError: ``path`` does not exist.
        ModelError: the file is not a readable ONNX model, or its metadata or inputs do not match
            this plugin (feature schema, feature count, missing keys, index inputs).
    """

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        if int(threads) != threads or threads < 1:
            raise ValueError(f"threads must be an integer >= 1, got {threads}")
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"ONNX model not found: {self.path}")
        options = ort.SessionOptions()
        options.intra_op_num_threads = int(threads)
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.log_severity_level = 3
        try:
            session = ort.InferenceSession(str(self.path), sess_options=options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own pybind types (InvalidProtobuf, Fail, ...)
            raise ModelError(f"{self.path}: not a readable ONNX model ({_first_line(exc)})") from None
        self._session = session
        self.metadata: dict[str, str] = dict(session.get_modelmeta().custom_metadata_map)
        self._parse_metadata()
        self._check_io()
        self._stats_lock = threading.Lock()
        self._stats = {"clouds": 0, "runs": 0, "indices_s": 0.0, "ort_s": 0.0}
        self._check_probe()
        self._stats = {"clouds": 0, "runs": 0, "indices_s": 0.0, "ort_s": 0.0}

    def _parse_metadata(self) -> None:
        meta = self.metadata
        missing = [key for key in REQUIRED_METADATA if key not in meta]
        if missing:
            raise ModelError(f"{self.path}: metadata_props lacks {missing} (was it written by model.export?)")
        try:
            version = int(meta["feature_schema_version"])
            self.num_points = int(meta["num_points"])
            self.map_size = int(meta["map_size"])
            self.threshold = float(meta["threshold"])
            self.model_config: dict[str, Any] = json.loads(meta["model_config"])
            self.label_radius: float | None = float(meta["label_radius"]) if "label_radius" in meta else None
            self.metrics: dict[str, Any] = json.loads(meta["metrics"]) if "metrics" in meta else {}
        except (ValueError, TypeError) as exc:
            raise ModelError(f"{self.path}: malformed metadata_props ({exc})") from None
        if version != FEATURE_SCHEMA_VERSION:
            raise ModelError(
                f"{self.path}: feature_schema_version {version} does not match this plugin's "
                f"{FEATURE_SCHEMA_VERSION}: re-export the model with the current features"
            )
        if self.num_points < 2 or self.map_size < 2 or not 0.0 <= self.threshold <= 1.0:
            raise ModelError(
                f"{self.path}: bad metadata num_points={self.num_points}, map_size={self.map_size}, "
                f"threshold={self.threshold}"
            )
        if not isinstance(self.model_config, dict) or "levels" not in self.model_config:
            raise ModelError(f"{self.path}: metadata model_config has no 'levels'")
        #: Input features the network was trained on (``model_config.features``; older files: paper).
        self.feature_set: str = str(self.model_config.get("features") or "paper")
        if self.feature_set not in FEATURE_SETS:
            raise ModelError(
                f"{self.path}: metadata model_config.features {self.feature_set!r} is not one of this "
                f"plugin's feature sets {sorted(FEATURE_SETS)}"
            )
        self.num_features = num_features(self.feature_set)
        try:
            self.levels = validate_levels(self.model_config["levels"], self.num_points)
        except (ValueError, TypeError) as exc:
            raise ModelError(f"{self.path}: metadata model_config.levels: {exc}") from None

    def _check_io(self) -> None:
        inputs = {item.name: item for item in self._session.get_inputs()}
        self.input_names = ["features", *index_names(len(self.levels))]
        if set(inputs) != set(self.input_names):
            raise ModelError(f"{self.path}: graph inputs {sorted(inputs)} do not match the expected {self.input_names}")
        for name, axes in _expected_inputs(self.num_points, self.levels, self.feature_set).items():
            shape = list(inputs[name].shape or [])
            if len(shape) != 1 + len(axes):
                expected = ", ".join(["B", *(str(size) for size, _, _ in axes)])
                raise ModelError(f"{self.path}: input '{name}' has shape {shape}, expected ({expected})")
            for axis, (dim, (size, what, field)) in enumerate(zip(shape[1:], axes), start=1):
                if isinstance(dim, int) and dim != size:  # a symbolic dimension takes any size
                    raise ModelError(
                        f"{self.path}: input '{name}' has {dim} {what} (axis {axis}), but {field} is {size}"
                    )
        outputs = [item.name for item in self._session.get_outputs()]
        if "prob" not in outputs:
            raise ModelError(f"{self.path}: graph has no output 'prob' (outputs: {outputs})")

    def _check_probe(self) -> None:
        """One pass on an open map of the training size: the probabilities must be finite and in
        [0, 1], so a broken export fails here, at load, not as a silently missing region later."""
        size = self.map_size
        free = np.ones((size, size), dtype=bool)
        start, goal = (2, 2), (size - 3, size - 3)
        points = sample_points(free, self.num_points, start, goal, np.random.default_rng(0))
        feats = featurise(free, points, start, goal, feature_set=self.feature_set)[None]
        prob = OnnxRegionModel.predict_batch(self, feats)[0]  # the graph itself, whatever a subclass overrides
        if not np.isfinite(prob).all():
            raise ModelError(
                f"{self.path}: output 'prob' is not finite on a probe cloud ({int((~np.isfinite(prob)).sum())} "
                f"of {prob.size} values NaN or inf)"
            )
        if prob.min() < 0.0 or prob.max() > 1.0:
            raise ModelError(
                f"{self.path}: output 'prob' leaves [0, 1] on a probe cloud "
                f"(min {float(prob.min()):.3g}, max {float(prob.max()):.3g})"
            )

    def predict(self, features: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        """Region-class probability of every point of one cloud.

        Args:
            features: ``(N, F)`` float32 (F = the model's feature set's columns) from :func:`plugin.guidance.features.featurise`.
            points: ``(N, 2)`` px of the cloud; unused (indices come from feature columns 0-1),
                accepted so the model is a :data:`plugin.guidance.region.Predictor`.

        Returns:
            ``(N,)`` float32 probabilities in [0, 1].
        """
        feats = np.asarray(features, dtype=np.float32)
        if feats.ndim != 2 or feats.shape[1] != self.num_features:
            raise ValueError(f"features must be (N, {self.num_features}), got shape {feats.shape}")
        if points is not None and np.shape(points) != (feats.shape[0], 2):
            raise ValueError(f"points must be ({feats.shape[0]}, 2), got shape {np.shape(points)}")
        return self.predict_batch(feats[None])[0]

    def predict_batch(self, features: np.ndarray) -> np.ndarray:
        """Probabilities of several clouds in one onnxruntime run.

        Args:
            features: ``(B, N, F)`` float32.

        Returns:
            ``(B, N)`` float32 probabilities.
        """
        feats = np.ascontiguousarray(features, dtype=np.float32)
        if feats.ndim != 3 or feats.shape[2] != self.num_features or feats.shape[0] < 1:
            raise ValueError(f"features must be (B, N, {self.num_features}) with B >= 1, got shape {feats.shape}")
        t0 = time.perf_counter()
        per_cloud = [compute_indices(cloud[:, :2], self.levels) for cloud in feats]
        feed: dict[str, np.ndarray] = {"features": feats}
        for name in self.input_names[1:]:
            # one cloud (every netInfer pass): a view with the batch axis, no copy
            feed[name] = (
                per_cloud[0][name][None] if len(per_cloud) == 1 else np.stack([item[name] for item in per_cloud])
            )
        t1 = time.perf_counter()
        (prob,) = self._session.run(["prob"], feed)
        t2 = time.perf_counter()
        with self._stats_lock:
            self._stats["clouds"] += feats.shape[0]
            self._stats["runs"] += 1
            self._stats["indices_s"] += t1 - t0
            self._stats["ort_s"] += t2 - t1
        prob = np.asarray(prob, dtype=np.float32)
        if prob.shape != feats.shape[:2]:
            raise ModelError(f"{self.path}: output 'prob' has shape {prob.shape}, expected {feats.shape[:2]}")
        return prob

    __call__ = predict

    def stats(self) -> dict[str, float]:
        """Totals since construction: ``clouds``, ``runs``, ``indices_s`` and ``ort_s`` seconds."""
        with self._stats_lock:
            return dict(self._stats)

    def __repr__(self) -> str:
        return f"OnnxRegionModel({str(self.path)!r}, num_points={self.num_points}, map_size={self.map_size})"
