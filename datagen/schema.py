"""The on-disk layout of a dataset: names, dtypes and shapes shared by the writer and the reader.

See ``docs/INTERFACES.md`` ("Dataset") and ``docs/datagen.md``. S = samples, H = W = map size,
N = points per cloud, L = longest path in the file (shorter paths padded with -1).
"""

from __future__ import annotations

from typing import Final

import numpy as np

#: Value of the ``format`` file attribute of every dataset and shard file.
FORMAT: Final = "namr-rrt-dataset"
#: Bumped on any incompatible layout change; the reader refuses other versions.
FORMAT_VERSION: Final = 1
#: Bumped whenever the same config would generate different samples (a change in the map, start/
#: goal, A*, point or label code). Stored in every file; a resume refuses shards of another
#: version, so one dataset never mixes generator versions. Files without it are version 1.
GENERATOR_VERSION: Final = 1
#: Split names in the order of their codes in the ``split`` dataset (0 train, 1 val, 2 test).
SPLITS: Final = ("train", "val", "test")
#: Name of the merged file (virtual datasets over the shards) inside ``out_dir``.
MERGED_NAME: Final = "dataset.h5"
#: Units of every stored quantity, stored as the ``units`` attribute (JSON).
UNITS: Final = {
    "maps": "1 = free, 0 = obstacle",
    "points": "pixels (x, y) = (column, row)",
    "start": "pixels (x, y)",
    "goal": "pixels (x, y)",
    "path": "pixels (x, y), padded with -1",
    "cost": "pixels (octile length: 1 per straight step, sqrt(2) per diagonal step)",
    "label_radius": "pixels",
    "clearance": "pixels",
}
#: Fill value of ``path`` rows past ``path_len``.
PATH_PAD: Final = -1

#: name -> dtype of every per-sample dataset (first axis = sample).
DTYPES: Final[dict[str, np.dtype]] = {
    "maps": np.dtype(np.uint8),  # (S, H, W)
    "points": np.dtype(np.int16),  # (S, N, 2)
    "labels": np.dtype(np.uint8),  # (S, N)
    "start": np.dtype(np.int16),  # (S, 2)
    "goal": np.dtype(np.int16),  # (S, 2)
    "path": np.dtype(np.int16),  # (S, L, 2)
    "path_len": np.dtype(np.int32),  # (S,)
    "cost": np.dtype(np.float64),  # (S,)
    "split": np.dtype(np.uint8),  # (S,)
    "seed": np.dtype(np.int64),  # (S,)
    "index": np.dtype(np.int64),  # (S,)
    "family": np.dtype(np.uint8),  # (S,) code of the map family (datagen.families.FAMILY_NAMES)
}
FIELDS: Final = tuple(DTYPES)
#: Fields that files written before they existed lack; the reader fills them with these values
#: (files without ``family`` hold only the paper's random maps, code 0).
OPTIONAL_FIELDS: Final[dict[str, int]] = {"family": 0}


def shard_name(shard: int, num_shards: int) -> str:
    """File name of shard ``shard`` (0-based) of ``num_shards``, e.g. ``shard-00003-of-00010.h5``."""
    return f"shard-{shard:05d}-of-{num_shards:05d}.h5"


def shard_bounds(shard: int, num_shards: int, num_samples: int) -> tuple[int, int]:
    """Global sample indices ``[begin, end)`` held by one shard (sizes differ by at most one)."""
    return shard * num_samples // num_shards, (shard + 1) * num_samples // num_shards


def split_of(index: np.ndarray, num_samples: int, fractions: tuple[float, float, float]) -> np.ndarray:
    """Split code (0 train, 1 val, 2 test) of global sample indices: contiguous blocks by index.

    Samples are i.i.d. in their index, so the first ``round(train * S)`` samples are the training
    split, the next ``round((train + val) * S) - round(train * S)`` validation, the rest test. Blocks
    keep split reads contiguous on disk.

    Args:
        index: ``(n,)`` int global indices in ``[0, num_samples)``.
        num_samples: S, the dataset size.
        fractions: (train, val, test), summing to 1.

    Returns:
        ``(n,)`` uint8 split codes.
    """
    train_end = round(fractions[0] * num_samples)
    val_end = round((fractions[0] + fractions[1]) * num_samples)
    index = np.asarray(index)
    return ((index >= train_end).astype(np.uint8) + (index >= val_end).astype(np.uint8)).astype(np.uint8)
