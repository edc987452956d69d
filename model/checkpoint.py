"""Checkpoints: atomic save, safe load (``torch.load(weights_only=True)``), model rebuild.

A checkpoint is a dict of tensors, numbers and strings only (structured parts are JSON strings),
so it loads with ``weights_only=True``:

``format``, ``version``, ``model`` (state dict), ``model_config`` (JSON of
:meth:`PointNet2Config.to_dict`), ``feature_schema_version``, ``train_config`` (JSON),
``dataset`` (JSON of :func:`model.data.dataset_info`), ``metrics`` (JSON: last epoch),
``best_metrics`` (JSON), ``epoch``, ``best_iou``, ``threshold``, ``code_version``, and for
resuming ``optimizer``, ``scheduler``, ``scaler``, ``rng_torch`` (ByteTensor), ``rng_cuda``.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

import torch

from datagen.writer import is_no_space

from model.pointnet2 import PointNet2Config, PointNet2Seg
from plugin.guidance.features import FEATURE_SCHEMA_VERSION

CHECKPOINT_FORMAT = "namr-rrt-checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, foreign or incompatible with this code/config."""


def code_version() -> str:
    """``git describe``-style commit of the working tree (``<sha>[-dirty]``), or ``"unknown"``."""
    root = Path(__file__).resolve().parents[1]
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "model", "plugin"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{sha}-dirty" if dirty else sha


def save_atomic(payload: dict[str, Any], path: str | Path) -> Path:
    """``torch.save`` to ``<path>.tmp``, fsync, then ``os.replace`` onto ``path`` (never a torn file).

    Raises:
        CheckpointError: the write failed (a full disk, a read-only folder): the temporary file is
            removed and ``path`` keeps its previous content, so ``resume=true`` continues from it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as handle:
            torch.save(payload, handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except (OSError, RuntimeError) as err:  # torch reports a failed write as a RuntimeError
        tmp.unlink(missing_ok=True)
        reason = (
            "no space left on device"
            if is_no_space(err)
            else str(err).splitlines()[0]
            if str(err)
            else type(err).__name__
        )
        kept = f"the previous {path.name} is kept" if path.exists() else f"no {path.name} was written"
        raise CheckpointError(f"could not write {path} ({reason}); {kept}") from None
    return path


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Load and check a checkpoint written by ``model.train``.

    Raises:
        CheckpointError: missing file, not loadable with ``weights_only=True``, not a checkpoint of
            this format/version, or written for another feature schema version.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # torch raises several types for foreign/truncated files
        raise CheckpointError(f"checkpoint {path} is not loadable (truncated or foreign?): {err}") from err
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a {CHECKPOINT_FORMAT!r} file")
    if ckpt.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {ckpt.get('version')!r}, this code reads {CHECKPOINT_VERSION}"
        )
    if ckpt.get("feature_schema_version") != FEATURE_SCHEMA_VERSION:
        raise CheckpointError(
            f"{path} was trained on feature_schema_version {ckpt.get('feature_schema_version')!r}; "
            f"this code featurises with {FEATURE_SCHEMA_VERSION}"
        )
    return ckpt


def checkpoint_json(ckpt: dict[str, Any], key: str) -> Any:
    """Decode one JSON string field of a checkpoint (``model_config``, ``dataset``, ``metrics``...)."""
    return json.loads(ckpt[key])


def model_from_checkpoint(ckpt: dict[str, Any]) -> tuple[PointNet2Seg, PointNet2Config]:
    """Rebuild the network from the checkpoint alone (its stored config) and load the weights.

    Returns:
        ``(model, config)``, the model in eval mode on the CPU.

    Raises:
        CheckpointError: the stored config is invalid or the weights do not fit it.
    """
    try:
        config = PointNet2Config.from_dict(checkpoint_json(ckpt, "model_config"))
    except (KeyError, ValueError, TypeError) as err:
        raise CheckpointError(f"checkpoint model_config is unusable: {err}") from err
    model = PointNet2Seg(config)
    try:
        model.load_state_dict(ckpt["model"])
    except RuntimeError as err:
        raise CheckpointError(f"checkpoint weights do not match its model_config: {err}") from err
    model.eval()
    return model, config


def config_difference(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted names of the fields where two plain config dicts differ (for error messages)."""
    out: list[str] = []
    for key in sorted(set(a) | set(b)):
        name = f"{prefix}{key}"
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += config_difference(va, vb, name + ".")
        elif va != vb:
            out.append(f"{name} ({va!r} vs {vb!r})")
    return out
