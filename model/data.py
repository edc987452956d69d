"""Training data: a dataset split as features + PointNet++ indices + labels, ready to batch.

Features come from :func:`plugin.guidance.features.featurise` and indices from
:func:`plugin.guidance.pointnet_indices.compute_indices`, the functions the planner runs at inference, so
training and inference see the same inputs. Both depend only on the stored sample, so they are
computed once per cloud (a pre-pass, optionally in worker processes) and kept in memory; index
arrays are stored in the smallest integer type that holds them and widened to int64 per batch.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

import datagen
from plugin.guidance.features import FEATURE_NAMES, FEATURE_SCHEMA_VERSION, NUM_FEATURES, featurise
from plugin.guidance.pointnet_indices import compute_indices, index_names

#: Dataset fields the training pipeline reads.
_FIELDS = ("maps", "points", "labels", "start", "goal")


class DataError(ValueError):
    """A dataset that cannot feed this model: format version, feature schema, split, sizes."""


def open_checked(path: str, num_points: int | None = None) -> datagen.Dataset:
    """Open a dataset with ``datagen.open_dataset`` and check it fits this code.

    Args:
        path: dataset directory, ``dataset.h5`` or a shard file.
        num_points: when given, the cloud size the model expects.

    Raises:
        DataError: missing/foreign file, another format version (reported by datagen), another
            feature schema version, or another cloud size.
    """
    try:
        ds = datagen.open_dataset(path)
    except datagen.DatasetError as err:
        raise DataError(f"dataset {path!r}: {err}") from err
    if ds.feature_schema_version != FEATURE_SCHEMA_VERSION:
        ds.close()
        raise DataError(
            f"dataset {path!r} has feature_schema_version {ds.feature_schema_version}, this code "
            f"featurises with version {FEATURE_SCHEMA_VERSION}: regenerate it"
        )
    if num_points is not None and ds.num_points != num_points:
        ds.close()
        raise DataError(f"dataset {path!r} has {ds.num_points} points per cloud, the model expects {num_points}")
    return ds


def dataset_info(ds: datagen.Dataset) -> dict[str, Any]:
    """Plain-JSON description of a dataset for checkpoints and reports."""
    return {
        "path": str(ds.path),
        "format_version": int(ds.attrs.get("format_version", -1)),
        "feature_schema_version": ds.feature_schema_version,
        "num_samples": ds.num_samples,
        "num_points": ds.num_points,
        "map_size": ds.map_size,
        "label_radius": float(ds.config.get("label_radius", float("nan"))),
        "clearance": float(ds.config.get("clearance", float("nan"))),
        "seed": ds.config.get("seed"),
        "splits": {split: int(ds.indices(split).size) for split in ("train", "val", "test")},
    }


def _compact(values: np.ndarray) -> np.ndarray:
    """Smallest signed integer type that holds ``values`` (int16 for clouds up to 32767 points)."""
    top = int(values.max(initial=0))
    dtype = np.int16 if top < np.iinfo(np.int16).max else np.int32
    return values.astype(dtype)


def _prepare_one(
    args: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]], str],
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    free, points, start, goal, levels, feature_set = args
    feats = featurise(
        free.astype(bool), points, (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1])), feature_set=feature_set
    )
    idx = compute_indices(feats[:, :2], levels)
    return feats, {name: (value if value.dtype.kind == "f" else _compact(value)) for name, value in idx.items()}


@dataclass
class CloudSet:
    """One split in memory: features ``(n, N, F)`` float32, labels ``(n, N)`` uint8, index arrays
    ``(n, ...)`` (compact ints / float32 weights) named as by ``compute_indices``, and the
    dataset rows they came from."""

    features: np.ndarray
    labels: np.ndarray
    indices: dict[str, np.ndarray]
    rows: np.ndarray

    def __len__(self) -> int:
        return int(self.features.shape[0])

    def batch(
        self, select: np.ndarray, device: torch.device | str = "cpu"
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor], torch.Tensor]:
        """Stack the clouds ``select`` (``(b,)`` positions) into tensors.

        Returns:
            ``features (b, N, F)`` float32, indices by name (int64 / float32 ``(b, ...)``) and
            ``labels (b, N)`` int64, on ``device``.
        """
        # torch-owned (64-byte aligned) copies: vectorised CPU reductions round differently on
        # numpy's 16-byte aligned buffers, which would break bit-for-bit reproducibility
        feats = torch.tensor(self.features[select], device=device)
        labels = torch.tensor(self.labels[select], dtype=torch.int64, device=device)
        idx = {}
        for name, value in self.indices.items():
            rows = value[select]
            idx[name] = torch.tensor(
                rows, dtype=torch.float32 if rows.dtype.kind == "f" else torch.int64, device=device
            )
        return feats, idx, labels


def prepare_split(
    arrays: Mapping[str, Any],
    levels: Sequence[Mapping[str, Any]],
    positions: np.ndarray | None = None,
    workers: int = 0,
    desc: str = "prepare",
    progress: bool = True,
    feature_set: str = "paper",
) -> CloudSet:
    """Featurise and index the clouds of one split (``datagen`` ``load_split`` arrays).

    Args:
        arrays: ``maps (n, H, W)``, ``points (n, N, 2)``, ``labels (n, N)``, ``start``/``goal``
            ``(n, 2)`` (in-memory arrays or ``LazyRows``).
        levels: ``PointNet2Config.index_levels()``.
        positions: which of the n rows to take (default: all), e.g. one DDP rank's share.
        workers: processes for the pre-pass (0 = this process).
        desc, progress: tqdm label and switch.
        feature_set: the model's ``PointNet2Config.features``.

    Returns:
        A :class:`CloudSet` whose ``rows`` are ``positions``.
    """
    missing = [name for name in _FIELDS if name not in arrays]
    if missing:
        raise DataError(f"split arrays lack {missing}")
    total = len(arrays["points"])
    positions = np.arange(total) if positions is None else np.asarray(positions, dtype=np.int64)
    plain: list[dict[str, Any]] = [dict(level) for level in levels]
    jobs = (
        (arrays["maps"][p], arrays["points"][p], arrays["start"][p], arrays["goal"][p], plain, feature_set)
        for p in positions
    )
    bar = dict(total=len(positions), desc=desc, disable=not progress, unit="cloud", leave=False)
    if workers > 0 and len(positions) > 1:
        with mp.get_context("spawn").Pool(workers) as pool:
            results = list(tqdm(pool.imap(_prepare_one, jobs, chunksize=16), **bar))
    else:
        results = [_prepare_one(job) for job in tqdm(jobs, **bar)]
    if not results:
        raise DataError("the split has no samples")
    names = index_names(len(plain))
    return CloudSet(
        features=np.stack([r[0] for r in results]),
        labels=np.asarray(arrays["labels"][positions], dtype=np.uint8),
        indices={name: np.stack([r[1][name] for r in results]) for name in names},
        rows=positions,
    )


def save_cloudset(data: CloudSet, path: Path) -> None:
    """Write a :class:`CloudSet` to ``path`` (``.npz``, atomically: temp file + rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    arrays = {"features": data.features, "labels": data.labels, "rows": data.rows}
    arrays.update({f"idx_{name}": value for name, value in data.indices.items()})
    with open(tmp, "wb") as handle:
        np.savez(handle, **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)


def load_cloudset(path: Path) -> CloudSet:
    """Read a :func:`save_cloudset` file.

    Raises:
        DataError: naming the file, when it is unreadable (truncated, corrupt, or not one of ours).
    """
    try:
        with np.load(path) as npz:
            return CloudSet(
                features=npz["features"],
                labels=npz["labels"],
                indices={name[4:]: npz[name] for name in npz.files if name.startswith("idx_")},
                rows=npz["rows"],
            )
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as err:
        raise DataError(f"cache file {path} is unreadable ({type(err).__name__}: {err})") from err


def cache_key(**parts: Any) -> str:
    """Stable short hash of JSON-able parts (dataset identity, levels, split, share)."""
    text = json.dumps({"schema": FEATURE_SCHEMA_VERSION, **parts}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


#: Feature columns that change sign when the x (y) axis is mirrored, and the x/y column pairs
#: swapped by a transpose; derived from ``plugin.guidance.features.FEATURE_NAMES``.
_X_COLS = [FEATURE_NAMES.index(n) for n in ("x", "dx_start", "dx_goal")]
_Y_COLS = [FEATURE_NAMES.index(n) for n in ("y", "dy_start", "dy_goal")]
assert len(FEATURE_NAMES) == NUM_FEATURES


def augment_dihedral(features: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """Random mirror / transpose of every cloud (the 8 symmetries of a square map).

    Pairwise distances are unchanged, so the PointNet++ indices of a cloud stay valid (up to
    distance ties); the features are transformed as :func:`plugin.guidance.features.featurise` would
    compute them on the mirrored or transposed (square) map.

    Args:
        features: ``(B, N, F)`` float32 (not modified).
        generator: CPU torch generator to draw the ``(B, 3)`` coin flips from.

    Returns:
        ``(B, N, F)`` transformed copy.
    """
    batch, width = features.shape[0], features.shape[-1]
    flips = torch.randint(0, 2, (batch, 3), generator=generator).bool().to(features.device)
    out = features.clone()
    swap = flips[:, 2].nonzero().flatten()
    if swap.numel():
        moved = features[swap]
        moved[..., _X_COLS + _Y_COLS] = features[swap][..., _Y_COLS + _X_COLS]
        out[swap] = moved
    sign = torch.ones(batch, width, dtype=features.dtype, device=features.device)
    sign[:, _X_COLS] = torch.where(flips[:, :1], -1.0, 1.0).to(features.dtype)
    sign[:, _Y_COLS] = torch.where(flips[:, 1:2], -1.0, 1.0).to(features.dtype)
    return out * sign[:, None, :]
