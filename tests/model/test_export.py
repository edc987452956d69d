"""model.export: ONNX signature, metadata, dynamic batch, parity with PyTorch, plugin loading."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch
from hydra import compose, initialize_config_dir

from model.checkpoint import CheckpointError, load_checkpoint, model_from_checkpoint, save_atomic
from model.export import ParityError, check_parity, export, parity_samples
from plugin.guidance.features import FEATURE_SCHEMA_VERSION
from plugin.guidance.heuristic import OnnxRegionModel


def _cfg(conf_dir: Path, *overrides: str):
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        return compose("export", overrides=list(overrides))


@pytest.fixture(scope="module")
def exported(conf_dir: Path, tiny_checkpoint: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("onnx") / "tiny.onnx"
    summary = export(_cfg(conf_dir, f"checkpoint={tiny_checkpoint}", f"out={out}", "parity_samples=5"))
    return out, summary


def test_signature_metadata_and_parity(exported: tuple[Path, dict], tiny_checkpoint: Path) -> None:
    out, summary = exported
    assert summary["size_bytes"] == out.stat().st_size > 0 and summary["export_s"] > 0
    assert summary["parity"]["max_abs_diff"] <= 1e-4 and summary["parity"]["label_flips"] == 0
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    ckpt = load_checkpoint(tiny_checkpoint)
    _, config = model_from_checkpoint(ckpt)
    names = ["features", *config.index_names()]
    assert [i.name for i in session.get_inputs()] == names
    assert all(isinstance(i.shape[0], str) for i in session.get_inputs()), "batch dimension must be dynamic"
    assert [o.name for o in session.get_outputs()] == ["prob"]
    meta = session.get_modelmeta().custom_metadata_map
    assert int(meta["feature_schema_version"]) == FEATURE_SCHEMA_VERSION
    assert int(meta["num_points"]) == 256 and int(meta["map_size"]) == 64
    assert float(meta["label_radius"]) == 10.0 and float(meta["threshold"]) == 0.5
    assert json.loads(meta["model_config"]) == config.to_dict()
    assert json.loads(meta["input_names"]) == names
    assert "val_iou" in json.loads(meta["metrics"])


def test_exported_graph_is_the_folded_inference_form(exported: tuple[Path, dict]) -> None:
    out, summary = exported
    import onnx

    ops = {node.op_type for node in onnx.load(str(out)).graph.node}
    assert not ops & {"BatchNormalization", "Softmax", "ReduceSum", "GatherND"}, ops
    assert {"Gather", "MatMul", "Sigmoid", "ReduceMax"} <= ops
    assert summary["metadata"]["export_graph"] == "model.deploy.DeployGraph"


def test_dynamic_batch_and_plugin_model_agree_with_torch(
    exported: tuple[Path, dict], tiny_checkpoint: Path, tiny_dataset: Path
) -> None:
    out, _ = exported
    model, config = model_from_checkpoint(load_checkpoint(tiny_checkpoint))
    feats, idx = parity_samples(str(tiny_dataset), config, 256, 3, split="val")
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    for batch in (1, 3):
        feed = {"features": feats[:batch], **{k: v[:batch] for k, v in idx.items()}}
        (prob,) = session.run(["prob"], feed)
        with torch.no_grad():
            ref = model.region_prob(
                torch.from_numpy(feats[:batch]), {k: torch.from_numpy(v[:batch]) for k, v in idx.items()}
            )
        assert prob.shape == (batch, 256)
        np.testing.assert_allclose(prob, ref.numpy(), atol=1e-4)
    plugin_model = OnnxRegionModel(out)
    np.testing.assert_allclose(
        plugin_model.predict(feats[0]),
        session.run(["prob"], {"features": feats[:1], **{k: v[:1] for k, v in idx.items()}})[0][0],
        atol=1e-6,
    )


def test_parity_check_detects_a_different_network(
    exported: tuple[Path, dict], tiny_checkpoint: Path, tiny_dataset: Path
) -> None:
    out, _ = exported
    model, config = model_from_checkpoint(load_checkpoint(tiny_checkpoint))
    with torch.no_grad():
        model.classifier.bias += torch.tensor([0.0, 0.5])
    feats, idx = parity_samples(str(tiny_dataset), config, 256, 3)
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    with pytest.raises(ParityError, match="max"):
        check_parity(session, model, feats, idx, 0.5)


def test_bad_checkpoints_fail_before_export(conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(2)}, foreign)
    with pytest.raises(CheckpointError, match="not a 'namr-rrt-checkpoint'"):
        export(_cfg(conf_dir, f"checkpoint={foreign}", f"out={tmp_path / 'a.onnx'}"))
    ckpt = load_checkpoint(tiny_checkpoint)
    cfg = json.loads(ckpt["model_config"])
    cfg["head_width"] = 16
    ckpt["model_config"] = json.dumps(cfg)
    save_atomic(ckpt, tmp_path / "other_config.pt")
    with pytest.raises(CheckpointError, match="do not match its model_config"):
        export(_cfg(conf_dir, f"checkpoint={tmp_path / 'other_config.pt'}", f"out={tmp_path / 'b.onnx'}"))
    assert not (tmp_path / "a.onnx").exists() and not (tmp_path / "b.onnx").exists()


def test_export_refuses_to_overwrite_its_checkpoint(conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    ckpt = tmp_path / "best.pt"
    ckpt.write_bytes(tiny_checkpoint.read_bytes())
    before = ckpt.read_bytes()
    with pytest.raises(ValueError, match="'out' = .* is the checkpoint being exported"):
        export(_cfg(conf_dir, f"checkpoint={ckpt}", f"out={ckpt}"))
    assert ckpt.read_bytes() == before


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("parity_samples=-3", "^parity_samples must be >= 2, got -3$"),
        ("parity_samples=0", "^parity_samples must be >= 2, got 0$"),
        ("parity_samples=2.5", "^parity_samples must be an integer, got 2.5$"),
        ("opset=99", r"^opset must be <= \d+ \(the newest of this onnx\), got 99$"),
        ("opset=7", "^opset must be >= 18, got 7$"),
        ("threshold=1.0", r"^threshold must be < 1, got 1\.0$"),
    ],
)
def test_bad_export_settings_fail_before_export(
    conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path, override: str, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        export(_cfg(conf_dir, f"checkpoint={tiny_checkpoint}", f"out={tmp_path / 'm.onnx'}", override))
    assert list(tmp_path.iterdir()) == []  # nothing written: no .onnx, no .tmp, no lock


def test_export_through_a_link_writes_the_linked_file(conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    target = tmp_path / "models" / "net.onnx"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "net.onnx"
    link.symlink_to(target)
    export(_cfg(conf_dir, f"checkpoint={tiny_checkpoint}", f"out={link}", "parity_samples=2"))
    assert link.is_symlink() and link.resolve() == target.resolve()  # the link is kept ...
    assert OnnxRegionModel(target).num_points > 0  # ... and the file it names is the new network
    assert not list(tmp_path.glob("*.tmp")) and not list(target.parent.glob("*.tmp"))


def test_a_second_export_to_the_same_file_is_refused(conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    from plugin.filelock import FileLock

    out = tmp_path / "m.onnx"
    with FileLock(tmp_path / "m.onnx.lock"):  # as a first export holds it while it writes
        with pytest.raises(ValueError, match=r"'out' = .*m.onnx' is being written by another export \(pid \d+\)"):
            export(_cfg(conf_dir, f"checkpoint={tiny_checkpoint}", f"out={out}", "parity_samples=2"))
    assert not out.exists()
