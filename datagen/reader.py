"""Read a dataset written by ``python -m datagen``: ``open_dataset`` -> :class:`Dataset`.

Accepts the output directory, its ``dataset.h5`` (virtual datasets over the shards) or a single
shard file. Layout in ``docs/INTERFACES.md`` ("Dataset") and :mod:`datagen.schema`.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from datagen.families import FAMILY_NAMES
from datagen.schema import DTYPES, FIELDS, FORMAT, FORMAT_VERSION, MERGED_NAME, OPTIONAL_FIELDS, SPLITS
from plugin.guidance.features import featurise


class DatasetError(Exception):
    """A dataset path is missing, unreadable (truncated, foreign) or of an unsupported format."""


@dataclass(frozen=True)
class Sample:
    """One stored sample.

    Attributes:
        index: global sample index i (the sample is a pure function of ``(seed, i)``).
        map: ``(H, W)`` bool, True = free.
        points: ``(N, 2)`` int32 ``(x, y)`` pixels; point 0 = start, point 1 = goal.
        labels: ``(N,)`` uint8, 1 = within ``label_radius`` px of the A* path.
        start, goal: ``(x, y)`` pixels.
        path: ``(K, 2)`` int32 A* cells ``(x, y)`` from start to goal.
        cost: A* path cost in pixels (octile length).
        split: "train", "val" or "test".
        seed: dataset seed; ``numpy.random.SeedSequence([seed, index])`` regenerates the sample.
        family: the map family (:data:`datagen.families.FAMILY_NAMES`), "random" in files
            written before families existed.
    """

    index: int
    map: np.ndarray
    points: np.ndarray
    labels: np.ndarray
    start: tuple[int, int]
    goal: tuple[int, int]
    path: np.ndarray
    cost: float
    split: str
    seed: int
    family: str = "random"

    def features(self) -> np.ndarray:
        """Network input features of this sample, ``(N, NUM_FEATURES)`` float32.

        The same :func:`plugin.guidance.features.featurise` the planner calls at inference.
        """
        return featurise(self.map, self.points, self.start, self.goal)


def open_dataset(path: str | Path) -> Dataset:
    """Open a dataset for reading and check its format.

    Args:
        path: an output directory (its ``dataset.h5`` is opened), a ``dataset.h5`` or a shard file.

    Raises:
        DatasetError: the path is missing, not a readable HDF5 file (truncated or foreign), not a
            dataset of this format or version, or a shard behind ``dataset.h5`` is missing/broken.
    """
    return Dataset(path)


def _open_h5(path: Path) -> h5py.File:
    if not path.is_file():
        raise DatasetError(f"dataset file {path} does not exist")
    try:
        return h5py.File(path, "r")
    except OSError as err:
        raise DatasetError(f"{path} is not a readable HDF5 file (truncated or foreign?): {err}") from err


def _check_attrs(path: Path, handle: h5py.File) -> None:
    fmt = handle.attrs.get("format")
    if fmt != FORMAT:
        raise DatasetError(f"{path} is not a {FORMAT!r} file (format attribute {fmt!r})")
    version = handle.attrs.get("format_version")
    if version != FORMAT_VERSION:
        raise DatasetError(f"{path} has format_version {version!r}; this reader reads {FORMAT_VERSION}")
    num = int(handle.attrs.get("num_samples", -1))
    for name in FIELDS:
        if name not in handle and name in OPTIONAL_FIELDS:
            continue
        if name not in handle:
            raise DatasetError(f"{path} lacks the dataset {name!r} (incomplete or foreign file)")
        if handle[name].shape[0] != num or handle[name].dtype != DTYPES[name]:
            raise DatasetError(
                f"{path}: dataset {name!r} has shape {handle[name].shape} dtype {handle[name].dtype}, "
                f"expected {num} rows of {DTYPES[name]}"
            )


class Dataset:
    """An open dataset file; rows ``0 .. len(ds) - 1`` of every array belong to one sample.

    In ``dataset.h5`` row r is global sample r; in a shard file row r is global sample
    ``index[r]``. Picklable (it reopens the file by path), so it can cross into loader workers.
    """

    def __init__(self, path: str | Path) -> None:
        p = Path(path)
        if p.is_dir():
            merged = p / MERGED_NAME
            if not merged.is_file():
                shards = sorted(q.name for q in p.glob("shard-*-of-*.h5"))
                raise DatasetError(
                    f"{p} has no {MERGED_NAME} ({len(shards)} shard files present); finish the run "
                    f"or merge with `python -m datagen merge=true out_dir={p}`"
                )
            p = merged
        self.path: Path = p.resolve()
        self._file: h5py.File | None = None
        self._open()

    def _open(self) -> None:
        handle = _open_h5(self.path)
        try:
            _check_attrs(self.path, handle)
            self._check_sources(handle)
            self.attrs: dict[str, Any] = {k: _plain(v) for k, v in handle.attrs.items()}
            self.config: dict[str, Any] = json.loads(self.attrs["config"])
            self._split = handle["split"][()]
            self._index = handle["index"][()]
            # opening a (virtual) dataset by name costs ~1 ms; open each once
            self._data: dict[str, h5py.Dataset] = {name: handle[name] for name in FIELDS if name in handle}
            self._filled: dict[str, np.ndarray] = {
                name: np.full(len(self._split), value, dtype=DTYPES[name])
                for name, value in OPTIONAL_FIELDS.items()
                if name not in handle
            }
        except DatasetError:
            handle.close()
            raise
        except (OSError, KeyError, ValueError) as err:
            handle.close()
            raise DatasetError(f"{self.path} is damaged or not a dataset file: {err}") from err
        self._file = handle

    def _check_sources(self, handle: h5py.File) -> None:
        """A virtual dataset silently reads fill values from a missing shard: check them all."""
        names = json.loads(handle.attrs.get("shard_files", "[]"))
        for name in names:
            shard_path = self.path.parent / name
            with _open_h5(shard_path) as shard:
                _check_attrs(shard_path, shard)

    # -- metadata -------------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self._split.shape[0])

    @property
    def num_samples(self) -> int:
        """Number of rows (samples) in this file."""
        return len(self)

    @property
    def map_size(self) -> int:
        """Map side H = W in pixels."""
        return int(self.config["map_size"])

    @property
    def num_points(self) -> int:
        """Points per cloud N."""
        return int(self.config["num_points"])

    @property
    def feature_schema_version(self) -> int:
        """``plugin.guidance.features.FEATURE_SCHEMA_VERSION`` the data was written for."""
        return int(self.attrs["feature_schema_version"])

    @property
    def h5(self) -> h5py.File:
        """The open h5py file (read only)."""
        if self._file is None:
            raise DatasetError(f"{self.path} is closed")
        return self._file

    def _datasets(self) -> dict[str, h5py.Dataset]:
        if self._file is None:
            raise DatasetError(f"{self.path} is closed")
        return self._data

    @property
    def family_codes(self) -> np.ndarray:
        """``(S,)`` uint8 family code of every row (index into :data:`FAMILY_NAMES`)."""
        if "family" in self._filled:
            return self._filled["family"]
        return self._datasets()["family"][()]

    def indices(self, split: str) -> np.ndarray:
        """Rows of one split, ``(n,)`` int64 ascending; split is "train", "val" or "test"."""
        return np.flatnonzero(self._split == _split_code(split)).astype(np.int64)

    # -- data -----------------------------------------------------------------------------------
    def sample(self, row: int) -> Sample:
        """One sample by row (``0 <= row < len(self)``)."""
        n = len(self)
        if not -n <= row < n:
            raise IndexError(f"row {row} out of range for {n} samples")
        row = int(row) % n
        f = self._datasets()
        try:
            length = int(f["path_len"][row])
            start = f["start"][row]
            goal = f["goal"][row]
            return Sample(
                index=int(self._index[row]),
                map=f["maps"][row].astype(bool),
                points=f["points"][row].astype(np.int32),
                labels=f["labels"][row],
                start=(int(start[0]), int(start[1])),
                goal=(int(goal[0]), int(goal[1])),
                path=f["path"][row, :length].astype(np.int32),
                cost=float(f["cost"][row]),
                split=SPLITS[int(self._split[row])],
                seed=int(f["seed"][row]),
                family=FAMILY_NAMES[int(self.family_codes[row])],
            )
        except OSError as err:
            raise DatasetError(f"{self.path}: cannot read row {row}: {err}") from err

    def __iter__(self) -> Iterator[Sample]:
        return (self.sample(r) for r in range(len(self)))

    def load_split(self, split: str, in_memory: bool = True) -> dict[str, Any]:
        """The arrays of one split (names and dtypes of ``docs/INTERFACES.md``), its rows only.

        Args:
            split: "train", "val" or "test".
            in_memory: True reads everything now (``dict[str, np.ndarray]``, e.g. ``maps`` is
                ``(n, H, W)`` uint8). False returns :class:`LazyRows` array-likes with the same
                shapes that read from disk when indexed (``arrays["maps"][j]`` -> one map).
        """
        rows = self.indices(split)
        if not in_memory:
            return {name: LazyRows(self, name, rows) for name in FIELDS}
        return {name: self._read_rows(name, rows) for name in FIELDS}

    def _read_rows(self, name: str, rows: np.ndarray) -> np.ndarray:
        if name in self._filled:
            return self._filled[name][rows]
        data = self._datasets()[name]
        try:
            if rows.size == 0:
                return np.empty((0, *data.shape[1:]), dtype=data.dtype)
            if rows[-1] - rows[0] + 1 == rows.size and np.all(np.diff(rows) == 1):
                return data[int(rows[0]) : int(rows[-1]) + 1]
            order = np.argsort(rows, kind="stable")
            uniq, inverse = np.unique(rows[order], return_inverse=True)
            block = data[uniq]
            out = np.empty((rows.size, *data.shape[1:]), dtype=data.dtype)
            out[order] = block[inverse]
            return out
        except OSError as err:
            raise DatasetError(f"{self.path}: cannot read {name!r}: {err}") from err

    # -- lifetime -------------------------------------------------------------------------------
    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._file is not None:
            self._data = {}
            self._file.close()
            self._file = None

    def __enter__(self) -> Dataset:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __getstate__(self) -> dict[str, Any]:
        return {"path": self.path}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.path = state["path"]
        self._file = None
        self._open()

    def __repr__(self) -> str:
        return f"Dataset({str(self.path)!r}, samples={len(self)}, map_size={self.map_size})"


class LazyRows:
    """Array-like over the rows of one split of one dataset; reads from disk when indexed.

    ``len``, ``shape`` and ``dtype`` behave as for the in-memory array; ``x[j]`` (int), ``x[a:b]``
    and ``x[[j, k]]`` return numpy arrays; ``np.asarray(x)`` reads everything.
    """

    def __init__(self, dataset: Dataset, name: str, rows: np.ndarray) -> None:
        self.dataset = dataset
        self.name = name
        self.rows = rows
        self.dtype: np.dtype = DTYPES[name]
        inner = () if name in dataset._filled else dataset._datasets()[name].shape[1:]
        self.shape: tuple[int, ...] = (rows.size, *inner)

    def __len__(self) -> int:
        return int(self.rows.size)

    def __getitem__(self, key: int | slice | np.ndarray | list[int]) -> np.ndarray:
        if isinstance(key, (int, np.integer)):
            n = len(self)
            if not -n <= key < n:
                raise IndexError(f"index {key} out of range for {n} rows")
            return self.dataset._read_rows(self.name, self.rows[[int(key) % n]])[0]
        return self.dataset._read_rows(self.name, self.rows[key])

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = self.dataset._read_rows(self.name, self.rows)
        return out if dtype is None else out.astype(dtype)


def _split_code(split: str) -> int:
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    return SPLITS.index(split)


def _plain(value: Any) -> Any:
    """h5py attribute -> plain Python (numpy scalars -> int/float, bytes -> str)."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value
