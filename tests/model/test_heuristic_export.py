"""End to end: a tiny-trained checkpoint exported by ``model.export`` runs in the plugin.

The plugin path (``plugin.guidance.features.featurise`` + ``plugin.guidance.pointnet_indices.compute_indices`` +
onnxruntime inside :class:`OnnxRegionModel`) must give the probabilities that PyTorch gives on the
features and indices of the model's own data pipeline (``model.data.prepare_split``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
export_mod = pytest.importorskip("model.export")

from hydra import compose, initialize_config_dir  # noqa: E402

import datagen  # noqa: E402
from model.checkpoint import load_checkpoint, model_from_checkpoint  # noqa: E402
from model.data import prepare_split  # noqa: E402
from model.train import train  # noqa: E402
from plugin.guidance.features import featurise  # noqa: E402
from plugin.guidance.heuristic import NeuralHeuristic, OnnxRegionModel  # noqa: E402
from plugin.world.occupancy import OccupancyMap  # noqa: E402
from plugin.guidance.pointnet_indices import compute_indices  # noqa: E402


@pytest.fixture(scope="module", params=["paper", "geodesic"])
def exported(
    request: pytest.FixtureRequest, conf_dir: Path, tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, Path]:
    """``(onnx_path, checkpoint_path)`` of a one-epoch tiny model, once per feature set."""
    out = tmp_path_factory.mktemp(f"export_{request.param}")
    run, onnx_path = out / "run", out / "tiny.onnx"
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        train_cfg = compose(
            "train",
            overrides=[
                "experiment=tiny",
                f"dataset={tiny_dataset}",
                f"out_dir={run}",
                "epochs=1",
                f"model.features={request.param}",
            ],
        )
        export_cfg = compose(
            "export",
            overrides=[
                f"checkpoint={run / 'last.pt'}",
                f"out={onnx_path}",
                f"dataset={tiny_dataset}",
                "parity_samples=2",
            ],
        )
    train(train_cfg)
    export_mod.export(export_cfg)
    return onnx_path, run / "last.pt"


def test_exported_metadata_matches_the_checkpoint(exported: tuple[Path, Path], tiny_dataset: Path) -> None:
    onnx_path, ckpt_path = exported
    model = OnnxRegionModel(onnx_path)
    _, config = model_from_checkpoint(load_checkpoint(ckpt_path))
    assert model.levels == config.index_levels()
    assert model.feature_set == config.features and model.num_features == config.in_features
    ds = datagen.open_dataset(tiny_dataset)
    try:
        assert (model.num_points, model.map_size) == (ds.config["num_points"], ds.config["map_size"])
    finally:
        ds.close()


def test_plugin_probabilities_equal_pytorch_on_the_model_pipeline(
    exported: tuple[Path, Path], tiny_dataset: Path
) -> None:
    onnx_path, ckpt_path = exported
    plugin_model = OnnxRegionModel(onnx_path)
    torch_model, config = model_from_checkpoint(load_checkpoint(ckpt_path))
    ds = datagen.open_dataset(tiny_dataset)
    try:
        rows = ds.indices("test")[:4]
        samples = [ds.sample(int(i)) for i in rows]
    finally:
        ds.close()
    arrays = {
        "maps": np.stack([s.map for s in samples]).astype(np.uint8),
        "points": np.stack([s.points for s in samples]),
        "labels": np.stack([s.labels for s in samples]),
        "start": np.array([s.start for s in samples]),
        "goal": np.array([s.goal for s in samples]),
    }
    cloudset = prepare_split(arrays, config.index_levels(), progress=False, feature_set=config.features)
    feats_t, idx_t, _ = cloudset.batch(np.arange(len(samples)))
    with torch.no_grad():
        torch_prob = torch_model.region_prob(feats_t, idx_t).numpy()

    plugin_feats = []
    for k, s in enumerate(samples):
        feats = featurise(s.map, s.points, s.start, s.goal, feature_set=plugin_model.feature_set)
        # one featurisation; the clearance column may differ by an ulp or two because
        # cv2.distanceTransform(DIST_MASK_PRECISE) rounds differently with buffer alignment
        np.testing.assert_array_equal(feats[:, :8], feats_t[k].numpy()[:, :8])
        np.testing.assert_allclose(feats[:, 8:], feats_t[k].numpy()[:, 8:], rtol=1e-6, atol=0)
        ours = compute_indices(feats[:, :2], plugin_model.levels)
        for name, value in ours.items():  # the indices the network was trained with
            np.testing.assert_array_equal(value, idx_t[name][k].numpy().astype(value.dtype), err_msg=name)
        np.testing.assert_allclose(plugin_model.predict(feats, s.points), torch_prob[k], atol=1e-4, rtol=0)
        plugin_feats.append(feats)
    np.testing.assert_allclose(plugin_model.predict_batch(np.stack(plugin_feats)), torch_prob, atol=1e-4, rtol=0)


def test_neural_heuristic_runs_the_exported_model(exported: tuple[Path, Path], tiny_dataset: Path) -> None:
    ds = datagen.open_dataset(tiny_dataset)
    try:
        sample = ds.sample(int(ds.indices("test")[0]))
    finally:
        ds.close()
    occ = OccupancyMap(sample.map, resolution=0.05)
    model = OnnxRegionModel(exported[0])
    a, b = (occ.grid_to_world(np.asarray(p, dtype=float)) for p in (sample.start, sample.goal))
    with NeuralHeuristic(model, occ, max_iter=3, seed=0) as heuristic:
        result = heuristic.infer(a, b)
        heuristic.request(a, b)
        again = heuristic.poll()
    assert 1 <= result.iterations <= 3 and again is not None
    np.testing.assert_array_equal(result.waypoints[-1], b)
    assert result.probabilities is not None and result.probabilities.shape == (result.region.shape[0],)
