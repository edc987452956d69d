"""Write shard files atomically and merge them into ``dataset.h5`` (HDF5 virtual datasets).

HDF5 is not crash-safe, so every file is written under ``<name>.tmp`` and renamed into place
(``os.replace``, after ``fsync``) only when complete: a killed run leaves complete shards and at
most one stale shard ``.tmp``, which the run that makes that shard again overwrites. A run only
touches the temporary files of its own shards, so job-array tasks can share one ``out_dir``.

A full disk surfaces as :class:`NoSpaceError` naming the file (see :func:`no_space_as`); the
temporary file is discarded without the HDF5 error cascade (and crash at exit) that closing a
half-written file on a full disk otherwise causes.
"""

from __future__ import annotations

import errno
import json
import os
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

import h5py
import numpy as np

from datagen.config import DatagenConfig
from datagen.families import FAMILY_NAMES
from datagen.schema import (
    DTYPES,
    FIELDS,
    FORMAT,
    FORMAT_VERSION,
    GENERATOR_VERSION,
    MERGED_NAME,
    PATH_PAD,
    UNITS,
    shard_bounds,
    shard_name,
    split_of,
)
from plugin.guidance.features import FEATURE_SCHEMA_VERSION

TMP_SUFFIX = ".tmp"
#: Datasets stored compressed, one chunk per sample; the small per-sample scalars are contiguous.
#: Multi-byte ones get the byte-shuffle filter (points: 8.2 -> 5.2 kB per sample with gzip-1).
COMPRESSED = frozenset({"maps", "points", "labels", "path"})
#: With ``compression: gzip``, the chunks of these datasets are encoded in Python
#: (:func:`encode_chunk`: the bytes HDF5's shuffle and deflate filters write) and written with
#: ``write_direct_chunk``, so that a worker process can encode them beside the sample it made.
#: ``path`` is not among them: its chunks are padded to the shard's longest path, known at commit.
DIRECT = ("maps", "points", "labels")


class EncodedChunk(bytes):
    """One sample's chunk of a :data:`DIRECT` dataset, as :func:`encode_chunk` made it."""


def encode_chunk(row: np.ndarray, level: int) -> EncodedChunk:
    """HDF5's filter pipeline for one chunk, in Python: byte shuffle (items wider than a byte), then
    deflate (zlib format) at ``level``. Byte for byte what h5py writes for the same chunk with
    ``compression="gzip"``, ``shuffle=itemsize > 1`` (a test checks it)."""
    data = np.ascontiguousarray(row)
    if data.dtype.itemsize > 1:
        raw = data.view(np.uint8).reshape(-1, data.dtype.itemsize).T.tobytes()
    else:
        raw = data.tobytes()
    return EncodedChunk(zlib.compress(raw, level))


def direct_level(cfg: DatagenConfig) -> int | None:
    """The gzip level at which :data:`DIRECT` chunks are encoded outside HDF5 (None: HDF5's
    filters do it, for ``lzf`` and ``none``)."""
    return cfg.compression_level if cfg.compression == "gzip" else None


def encode_sample(sample: dict[str, np.ndarray], level: int) -> dict[str, Any]:
    """``sample`` with its :data:`DIRECT` rows encoded (:func:`encode_chunk`, at the field's stored
    dtype): what a worker sends to the writer (a default sample: 8 kB against 100 kB of arrays)."""
    out: dict[str, Any] = dict(sample)
    for name in DIRECT:
        out[name] = encode_field(name, sample[name], level)
    return out


def encode_field(name: str, row: np.ndarray, level: int) -> EncodedChunk:
    """:func:`encode_chunk` of one sample's ``row`` of field ``name``, cast to its stored dtype."""
    return encode_chunk(np.asarray(row).astype(DTYPES[name], copy=False), level)


class NoSpaceError(RuntimeError):
    """The device ran out of space while ``path`` was being written (files finished before stay)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        super().__init__(f"no space left on device writing {path}")


def is_no_space(err: BaseException) -> bool:
    """True for an ENOSPC failure: an ``OSError`` with that errno, or an h5py error (``OSError`` or
    ``RuntimeError``) whose HDF5 message reports it (``errno = 28, error message = 'No space...'``)."""
    if isinstance(err, OSError) and err.errno == errno.ENOSPC:
        return True
    text = str(err)
    return isinstance(err, (OSError, RuntimeError)) and (
        f"errno = {errno.ENOSPC}," in text or os.strerror(errno.ENOSPC) in text
    )


@contextmanager
def no_space_as(path: Path) -> Iterator[None]:
    """Turn an ENOSPC failure (:func:`is_no_space`) inside the block into :class:`NoSpaceError` naming ``path``."""
    try:
        yield
    except (OSError, RuntimeError) as err:
        if is_no_space(err):
            raise NoSpaceError(path) from err
        raise


def discard(file: h5py.File, path: Path) -> None:
    """Close the h5py ``file`` at ``path``, thrown away after a failed write, without raising.

    Closing flushes HDF5's cache; on a full disk that fails again, prints a traceback per open
    object and leaves the library in a state that crashes the interpreter. Truncating the file
    first frees its space, so that flush succeeds (the caller deletes the file anyway).
    """
    if not file.id.valid:
        return
    try:
        os.truncate(path, 0)
    except OSError:
        pass
    try:
        file.close()
    except (OSError, RuntimeError):
        pass


def file_attrs(cfg: DatagenConfig, num_samples: int, shard: int) -> dict[str, Any]:
    """The file attributes of a shard (``shard`` >= 0) or of the merged file (``shard`` = -1)."""
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "feature_schema_version": FEATURE_SCHEMA_VERSION,
        "generator_version": GENERATOR_VERSION,
        "config": json.dumps(cfg.content_dict(), sort_keys=True),
        "units": json.dumps(UNITS, sort_keys=True),
        "families": json.dumps(list(FAMILY_NAMES)),
        "num_samples": num_samples,
        "shard": shard,
        "num_shards": cfg.num_shards,
    }


class ShardWriter:
    """Collects the samples of one shard, in index order, into ``<out_dir>/<shard name>.tmp``.

    Rows are buffered in blocks and written per block; with gzip the :data:`DIRECT` rows are
    written as each sample comes (as chunks encoded here, or already encoded by the worker:
    :func:`encode_sample`); ``path`` (padded to the shard's longest path) is written at
    :meth:`commit`, which renames the file into place. Use as a context manager: leaving it
    without :meth:`commit` deletes the temporary file.
    """

    def __init__(self, out_dir: Path, cfg: DatagenConfig, shard: int, block: int = 64) -> None:
        self.cfg = cfg
        self.shard = shard
        self.begin, self.end = shard_bounds(shard, cfg.num_shards, cfg.num_maps)
        self.final = out_dir / shard_name(shard, cfg.num_shards)
        self.tmp = self.final.with_name(self.final.name + TMP_SUFFIX)
        self.block = block
        self._paths: list[np.ndarray] = []
        self._level = direct_level(cfg)
        direct = DIRECT if self._level is not None else ()
        self._buffer: dict[str, list[np.ndarray]] = {n: [] for n in FIELDS if n != "path" and n not in direct}
        self._rows = 0
        self._flushed = 0
        self.tmp.unlink(missing_ok=True)
        self._file = h5py.File(self.tmp, "w")
        n = self.end - self.begin
        size, points = cfg.map_size, cfg.num_points
        shapes = {
            "maps": (size, size),
            "points": (points, 2),
            "labels": (points,),
            "start": (2,),
            "goal": (2,),
            "path_len": (),
            "cost": (),
            "split": (),
            "seed": (),
            "index": (),
            "family": (),
        }
        self._row_shapes = shapes
        compression: dict[str, Any] = {}
        if cfg.compression == "gzip":
            compression = {"compression": "gzip", "compression_opts": cfg.compression_level}
        elif cfg.compression == "lzf":
            compression = {"compression": "lzf"}
        self._compression = compression
        self._datasets: dict[str, h5py.Dataset] = {}
        for name, shape in shapes.items():
            extra = self._filters(name, (1, *shape)) if name in COMPRESSED else {}
            # handles kept open: a write failure then raises at flush instead of being printed
            # (and swallowed) when a temporary dataset object is deallocated
            self._datasets[name] = self._file.create_dataset(
                name, shape=(n, *shape), dtype=DTYPES[name], track_times=False, **extra
            )
        for key, value in file_attrs(cfg, n, shard).items():
            self._file.attrs[key] = value

    def _filters(self, name: str, chunks: tuple[int, ...]) -> dict[str, Any]:
        if not self._compression:
            return {}
        return dict(self._compression, chunks=chunks, shuffle=DTYPES[name].itemsize > 1)

    def add(self, sample: dict[str, Any]) -> None:
        """Append the next sample (global index ``begin + rows so far``)."""
        expected = self.begin + self._rows
        if int(sample["index"]) != expected:
            raise ValueError(f"shard {self.shard} expects sample {expected}, got {int(sample['index'])}")
        if self._level is not None:
            for name in DIRECT:
                self._write_chunk(name, sample[name])
        for name, rows in self._buffer.items():
            if name != "split":
                rows.append(sample[name])
        self._paths.append(sample["path"])
        self._rows += 1
        if self._rows - self._flushed >= self.block:
            self._flush()

    def _write_chunk(self, name: str, row: np.ndarray | EncodedChunk) -> None:
        """Write this sample's chunk of :data:`DIRECT` dataset ``name`` (encoding it unless it is)."""
        dataset = self._datasets[name]
        shape = self._row_shapes[name]
        if not isinstance(row, EncodedChunk):
            row = np.asarray(row)
            if row.shape != shape:
                raise ValueError(f"{name} of sample {self.begin + self._rows} has shape {row.shape}, expected {shape}")
            assert self._level is not None
            row = encode_field(name, row, self._level)
        dataset.id.write_direct_chunk((self._rows,) + (0,) * len(shape), row)

    @property
    def complete(self) -> bool:
        """True once every sample of the shard was added."""
        return self.begin + self._rows == self.end

    def _flush(self) -> None:
        lo, hi = self._flushed, self._rows
        if hi == lo:
            return
        index = np.arange(self.begin + lo, self.begin + hi)
        self._buffer["split"] = [split_of(index, self.cfg.num_maps, self.cfg.splits.as_tuple())]
        for name, rows in self._buffer.items():
            self._datasets[name][lo:hi] = np.concatenate(rows) if name == "split" else np.stack(rows)
            rows.clear()
        self._flushed = hi

    def commit(self) -> Path:
        """Write the paths, close, fsync and rename the file into place; returns its path."""
        if not self.complete:
            raise RuntimeError(f"shard {self.shard} has {self._rows} of {self.end - self.begin} samples")
        self._flush()
        longest = max(p.shape[0] for p in self._paths)
        path = np.full((len(self._paths), longest, 2), PATH_PAD, dtype=DTYPES["path"])
        for row, p in enumerate(self._paths):
            path[row, : p.shape[0]] = p
        self._file.create_dataset("path", data=path, track_times=False, **self._filters("path", (1, longest, 2)))
        self._file.flush()  # a full disk fails here, cleanly, rather than inside close()
        self._file.close()
        _replace_durably(self.tmp, self.final)
        return self.final

    def __enter__(self) -> ShardWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        """Delete the temporary file (committed or not: after :meth:`commit` it no longer exists)."""
        try:
            if exc is not None:
                discard(self._file, self.tmp)
            elif self._file.id.valid:
                self._file.close()
        finally:
            self.tmp.unlink(missing_ok=True)


def merge_shards(out_dir: Path, cfg: DatagenConfig) -> Path:
    """Write ``<out_dir>/dataset.h5``: one virtual dataset per field over all shards, in order.

    Source file names are stored relative (``shard-...h5``), so the directory can be moved.
    ``path`` is as wide as the longest shard path; narrower shards read as -1 past their width.

    Raises:
        FileNotFoundError: naming the missing shards.
    """
    names = [shard_name(k, cfg.num_shards) for k in range(cfg.num_shards)]
    missing = [n for n in names if not (out_dir / n).is_file()]
    if missing:
        raise FileNotFoundError(
            f"cannot merge {out_dir}: {len(missing)} of {cfg.num_shards} shards missing ({', '.join(missing[:5])}"
            f"{', ...' if len(missing) > 5 else ''}); produce them first (python -m datagen shard=... )"
        )
    shapes: list[dict[str, tuple[int, ...]]] = []
    for name in names:
        with h5py.File(out_dir / name, "r") as f:
            shapes.append({field: f[field].shape for field in FIELDS})
    total = sum(s["index"][0] for s in shapes)
    longest = max(s["path"][1] for s in shapes)
    final = out_dir / MERGED_NAME
    # per-process name: the last jobs of an array may merge at the same moment
    tmp = final.with_name(f"{final.name}.{os.getpid()}{TMP_SUFFIX}")
    try:
        with no_space_as(final), _discarded_on_error(tmp) as f:
            for field in FIELDS:
                inner = shapes[0][field][1:]
                if field == "path":
                    inner = (longest, 2)
                layout = h5py.VirtualLayout(shape=(total, *inner), dtype=DTYPES[field])
                row = 0
                for name, shape in zip(names, shapes):
                    n = shape[field][0]
                    source = h5py.VirtualSource(name, field, shape=shape[field], dtype=DTYPES[field])
                    if field == "path":
                        layout[row : row + n, : shape[field][1]] = source
                    else:
                        layout[row : row + n] = source
                    row += n
                fill = PATH_PAD if field == "path" else 0
                f.create_virtual_dataset(field, layout, fillvalue=fill)
            for key, value in file_attrs(cfg, total, -1).items():
                f.attrs[key] = value
            f.attrs["shard_files"] = json.dumps(names)
        with no_space_as(final):
            _replace_durably(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)
    return final


@contextmanager
def _discarded_on_error(path: Path) -> Iterator[h5py.File]:
    """``with h5py.File(path, "w")`` that :func:`discard` s the file when the block raises."""
    file = h5py.File(path, "w")
    try:
        yield file
        file.flush()  # a full disk fails here, cleanly, rather than inside close()
        file.close()
    except BaseException:
        discard(file, path)
        raise


def _replace_durably(tmp: Path, final: Path) -> None:
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, final)
    dir_fd = os.open(final.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
