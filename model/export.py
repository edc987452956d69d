"""Export a checkpoint to ONNX: ``python -m model.export checkpoint=... out=...`` (``conf/export.yaml``).

The network is rebuilt from the checkpoint alone (its stored config). The graph takes
``features (B, N, F)`` float32 and every ``compute_indices`` array batched as ``(B, ...)`` under its
own name, and outputs ``prob (B, N)`` float32, the region-class probability; the batch dimension is
dynamic. What is exported is the inference form :class:`model.deploy.DeployGraph` (BatchNorm folded
into the linear layers, the interpolation as three gathers, a sigmoid of the logit difference):
the same function with fewer and cheaper onnxruntime nodes; the parity check compares it with the
training module itself. ``metadata_props`` carry what the planner plugin needs (``docs/INTERFACES.md``, "ONNX
model"). Every export ends with a parity check: onnxruntime vs PyTorch on real dataset samples.
The graph is written to ``<out>.tmp`` in the same folder and renamed onto ``out`` only once it
passed, so a failed export never replaces a good file.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import onnx
import onnxruntime as ort
import torch
from omegaconf import DictConfig, OmegaConf
from torch import Tensor, nn

from datagen.cli import CONF_DIR, check_config_keys, run_stage, writable_dir
from model.checkpoint import checkpoint_json, code_version, load_checkpoint, model_from_checkpoint
from model.data import open_checked, prepare_split
from model.deploy import DeployGraph
from model.pointnet2 import PointNet2Config, PointNet2Seg
from plugin.filelock import FileLock, LockHeldError
from plugin.guidance.features import FEATURE_SCHEMA_VERSION
from plugin.params import param, settings_from_config, validate

#: Largest |p_onnx - p_torch| the parity check accepts.
PARITY_ATOL = 1e-4


class ParityError(RuntimeError):
    """onnxruntime and PyTorch disagree beyond :data:`PARITY_ATOL` or flip a label."""


class ProbGraph(nn.Module):
    """``(features, fps_1, group_1, interp_1, weight_1, ...) -> prob (B, N)``: the exported signature
    on the training module itself (what export wrote before :class:`model.deploy.DeployGraph`)."""

    def __init__(self, model: PointNet2Seg) -> None:
        super().__init__()
        self.model = model
        self.names = model.config.index_names()

    def forward(self, features: Tensor, *indices: Tensor) -> Tensor:
        return self.model.region_prob(features, dict(zip(self.names, indices)))


#: Oldest ONNX opset accepted: the one the shipped networks were exported and tested with.
MIN_OPSET = 18


@dataclass(frozen=True)
class ExportSettings:
    """The scalar settings of ``conf/export.yaml`` (errors name the key: ``opset must be >= 18``);
    the upper bound of ``opset`` (the installed onnx's newest) is checked by :func:`_check_settings`."""

    parity_samples: int = param(16, 2, None, "clouds compared between onnxruntime and PyTorch")
    threshold: float | None = param(None, above=0.0, below=1.0, doc="region threshold (null: the checkpoint's)")
    opset: int = param(MIN_OPSET, MIN_OPSET, None, "ONNX opset of the export")

    def __post_init__(self) -> None:
        validate(self, "")


def _check_settings(cfg: DictConfig) -> ExportSettings:
    """The keys (:func:`datagen.cli.check_config_keys`) and scalar values of ``cfg``, before any work."""
    check_config_keys(cfg, "export")
    settings = settings_from_config(ExportSettings, OmegaConf.to_container(cfg, resolve=True))  # type: ignore[arg-type]
    newest = onnx.defs.onnx_opset_version()
    if settings.opset > newest:
        raise ValueError(f"opset must be <= {newest} (the newest of this onnx), got {settings.opset!r}")
    return settings


def parity_samples(
    dataset: str, config: PointNet2Config, num_points: int, count: int, split: str = "test"
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Features ``(n, N, F)`` and int64/float32 indices of the first ``count`` clouds of ``split``."""
    ds = open_checked(dataset, num_points)
    try:
        arrays = ds.load_split(split, in_memory=False)
        count = min(count, len(arrays["points"]))
        if count == 0:
            raise ValueError(f"dataset {dataset!r} has no {split!r} samples for the parity check")
        small = {name: np.asarray(arrays[name][:count]) for name in ("points", "labels", "start", "goal")}
        small["maps"] = arrays["maps"]
        data = prepare_split(small, config.index_levels(), progress=False, feature_set=config.features)
    finally:
        ds.close()
    feats, idx, _ = data.batch(np.arange(len(data)))
    return feats.numpy(), {name: value.numpy() for name, value in idx.items()}


def check_parity(
    session: ort.InferenceSession,
    model: PointNet2Seg,
    features: np.ndarray,
    indices: dict[str, np.ndarray],
    threshold: float,
) -> dict[str, float]:
    """Run both engines on the same clouds (in one batch and one cloud alone).

    Returns:
        ``max_abs_diff``, ``label_flips`` (points on different sides of ``threshold`` while the
        PyTorch probability is more than :data:`PARITY_ATOL` away from it), ``clouds``.

    Raises:
        ParityError: beyond tolerance, or any such flip.
    """
    names = model.config.index_names()
    feed = {"features": features, **{name: indices[name] for name in names}}
    (onnx_prob,) = session.run(["prob"], feed)
    (single,) = session.run(["prob"], {name: value[:1] for name, value in feed.items()})
    with torch.no_grad():
        torch_prob = model.region_prob(
            torch.from_numpy(features), {k: torch.from_numpy(v) for k, v in indices.items()}
        ).numpy()
    diff = float(np.abs(onnx_prob - torch_prob).max())
    diff = max(diff, float(np.abs(single - torch_prob[:1]).max()))
    clear = np.abs(torch_prob - threshold) > PARITY_ATOL
    flips = int((((onnx_prob >= threshold) != (torch_prob >= threshold)) & clear).sum())
    result = {"max_abs_diff": diff, "label_flips": flips, "clouds": int(features.shape[0])}
    if diff > PARITY_ATOL or flips:
        raise ParityError(f"onnxruntime vs PyTorch: max |dp| {diff:.3g} (limit {PARITY_ATOL}), {flips} label flips")
    return result


def export(cfg: DictConfig) -> dict[str, Any]:
    """:func:`export_unlocked` while holding ``<out>.lock`` beside ``out`` (the file a link names):
    a second export to the same file is refused in one line instead of racing the first.

    Raises:
        ValueError: another export holds the lock (its pid named), and as :func:`export_unlocked`.
    """
    _check_settings(cfg)
    out = Path(str(cfg.get("out") or ""))
    if not str(out) or str(out) == ".":
        return export_unlocked(cfg)  # the config check names the missing field
    target = out.resolve() if out.is_symlink() else out
    if target.parent.is_dir():
        try:
            lock = FileLock(target.with_name(target.name + ".lock")).acquire()
        except LockHeldError as err:
            raise ValueError(
                f"config field 'out' = {str(cfg.out)!r} is being written by another export ({err.holder}); "
                "wait for it or choose another out"
            ) from None
        try:
            return export_unlocked(cfg)
        finally:
            lock.release()
    return export_unlocked(cfg)


def export_unlocked(cfg: DictConfig) -> dict[str, Any]:
    """Write ``cfg.out`` from ``cfg.checkpoint`` and check parity; returns a summary.

    Config fields: ``checkpoint`` (path), ``out`` (``.onnx`` path), ``dataset`` (for parity
    samples; null = the dataset recorded in the checkpoint), ``parity_samples`` (clouds),
    ``threshold`` (null = the checkpoint's), ``opset``.

    Raises:
        CheckpointError: unusable checkpoint; DataError: unusable parity dataset;
        ValueError: a bad config field (named; unknown fields too), e.g. ``out`` a directory;
        ParityError: the exported graph disagrees with PyTorch (``out`` is left as it was).
    """
    settings = _check_settings(cfg)
    out = Path(cfg.out)
    if out.is_symlink():  # checkpoints/*.onnx link to plugin/models: write the shipped file, keep the link
        out = out.resolve()
    if out.exists() and Path(cfg.checkpoint).exists() and out.resolve() == Path(cfg.checkpoint).resolve():
        raise ValueError(f"config field 'out' = {cfg.out!r} is the checkpoint being exported; give another .onnx path")
    if out.is_dir():
        raise ValueError(
            f"config field 'out' = {str(out)!r} is a directory; give the .onnx file to write, e.g. out={out / 'model.onnx'}"
        )
    writable_dir(out.parent, "out")
    for noisy in ("onnx_ir", "onnxscript", "torch.onnx", "torch.export"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    ckpt = load_checkpoint(cfg.checkpoint)
    model, config = model_from_checkpoint(ckpt)
    info = checkpoint_json(ckpt, "dataset")
    threshold = float(ckpt["threshold"] if cfg.get("threshold") is None else cfg.threshold)
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"threshold must be in (0, 1), got {threshold} (the checkpoint's)")
    dataset = cfg.get("dataset") or info["path"]
    features, indices = parity_samples(dataset, config, int(info["num_points"]), int(cfg.parity_samples))
    if features.shape[0] < 2:
        raise ValueError("the parity dataset needs at least 2 test clouds (batch-2 export example)")
    names = config.index_names()
    graph = DeployGraph(model).eval()
    example = (torch.from_numpy(features[:2]), *(torch.from_numpy(indices[name][:2]) for name in names))
    batch = torch.export.Dim("batch", min=1, max=4096)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        # one shared batch Dim for every input: the exporter notes that it renames nothing
        warnings.filterwarnings("ignore", message=".*axis name: batch will not be used.*")
        warnings.filterwarnings("ignore", category=FutureWarning)
        program = torch.onnx.export(
            graph,
            example,
            dynamo=True,
            input_names=["features", *names],
            output_names=["prob"],
            dynamic_shapes=({0: batch}, tuple({0: batch} for _ in names)),  # (features, *indices)
            opset_version=int(cfg.opset),
            optimize=True,
        )
    if program is None:
        raise RuntimeError("torch.onnx.export returned no program")
    proto = program.model_proto
    written = next((o.version for o in proto.opset_import if o.domain in ("", "ai.onnx")), None)
    if written != settings.opset:
        raise ValueError(f"opset = {settings.opset}: the exporter wrote opset {written}; choose an opset it supports")
    best = checkpoint_json(ckpt, "best_metrics") or checkpoint_json(ckpt, "metrics")
    metadata = {
        "feature_schema_version": str(FEATURE_SCHEMA_VERSION),
        "num_points": str(int(info["num_points"])),
        "map_size": str(int(info["map_size"])),
        "label_radius": str(float(info["label_radius"])),
        "threshold": str(threshold),
        "model_config": json.dumps(config.to_dict()),
        "metrics": json.dumps(best),
        "input_names": json.dumps(["features", *names]),
        "output_names": json.dumps(["prob"]),
        "export_graph": "model.deploy.DeployGraph",
        "checkpoint_epoch": str(int(ckpt["epoch"])),
        "train_code_version": str(ckpt["code_version"]),
        "export_code_version": code_version(),
    }
    del proto.metadata_props[:]
    for key, value in metadata.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(proto)
    # a name of this run's own: two exports to one ``out`` never write the same temporary file
    handle, tmp_name = tempfile.mkstemp(prefix=out.name + ".", suffix=".tmp", dir=out.parent)
    os.close(handle)
    tmp = Path(tmp_name)
    try:
        onnx.save(proto, str(tmp))
        export_s = time.perf_counter() - t0
        session = ort.InferenceSession(str(tmp), providers=["CPUExecutionProvider"])
        parity = check_parity(session, model, features, indices, threshold)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    summary: dict[str, Any] = {
        "out": str(out),
        "export_s": export_s,
        "size_bytes": out.stat().st_size,
        "parity": parity,
        "metadata": metadata,
    }
    print(
        f"exported {cfg.checkpoint} -> {out} ({summary['size_bytes'] / 1024:.0f} KiB) in {export_s:.1f} s; "
        f"parity on {parity['clouds']} clouds: max |dp| {parity['max_abs_diff']:.2e}, {parity['label_flips']} flips",
        flush=True,
    )
    return summary


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="export")
def main(cfg: DictConfig) -> None:
    """``python -m model.export checkpoint=... out=...``; a user error is one line ``model.export: error: ...``, exit 1."""
    run_stage("model.export", export, cfg, (ValueError, ParityError))


if __name__ == "__main__":
    main()
