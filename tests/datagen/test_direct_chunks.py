"""Chunks encoded outside HDF5 (datagen.writer.encode_chunk) are the bytes HDF5's own filters write."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from datagen.config import DatagenConfig
from datagen.generate import sample_spec
from datagen.sampling import make_sample
from datagen.schema import DTYPES
from datagen.writer import DIRECT, ShardWriter, encode_chunk, encode_sample


def h5py_chunk(tmp_path: Path, row: np.ndarray, level: int) -> bytes:
    """The stored bytes of ``row`` written by h5py as one gzip (+ shuffle) chunk."""
    with h5py.File(tmp_path / "ref.h5", "w") as f:
        ds = f.create_dataset(
            "x",
            data=row[None],
            chunks=(1, *row.shape),
            compression="gzip",
            compression_opts=level,
            shuffle=row.dtype.itemsize > 1,
        )
        _, data = ds.id.read_direct_chunk((0,) * ds.ndim)
    return bytes(data)


@pytest.mark.parametrize("level", [1, 4, 9])
@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.int64])
def test_encoded_chunk_is_what_hdf5_writes(tmp_path: Path, dtype: type, level: int) -> None:
    rng = np.random.default_rng(level)
    row = rng.integers(0, 300, size=(257, 3)).astype(dtype)  # odd sizes: no block alignment to lean on
    assert encode_chunk(row, level) == h5py_chunk(tmp_path, row, level)


def tiny_config(conf_dir: Path, out_dir: Path, *extra: str) -> DatagenConfig:
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        overrides = ["num_maps=4", "map_size=64", "num_points=32", "num_shards=1", f"out_dir={out_dir}", *extra]
        return DatagenConfig.from_dict(dict(compose(config_name="datagen", overrides=overrides)))


def write(cfg: DatagenConfig, out: Path, samples: list[dict]) -> Path:
    out.mkdir()
    with ShardWriter(out, cfg, 0) as writer:
        for sample in samples:
            writer.add(sample)
        return writer.commit()


def test_worker_encoded_and_writer_encoded_samples_give_one_file(conf_dir: Path, tmp_path: Path) -> None:
    cfg = tiny_config(conf_dir, tmp_path)
    raw = [make_sample(sample_spec(cfg), cfg.seed, i) for i in range(4)]
    here = write(cfg, tmp_path / "here", raw)
    there = write(cfg, tmp_path / "there", [encode_sample(s, cfg.compression_level) for s in raw])
    assert here.read_bytes() == there.read_bytes()
    with h5py.File(here, "r") as f:
        for name in DIRECT:
            assert f[name].compression == "gzip" and f[name].shuffle == (DTYPES[name].itemsize > 1)
            np.testing.assert_array_equal(f[name][()], np.stack([s[name] for s in raw]).astype(DTYPES[name]))


def test_a_row_of_the_wrong_shape_is_refused_naming_the_field(conf_dir: Path, tmp_path: Path) -> None:
    cfg = tiny_config(conf_dir, tmp_path)
    sample = make_sample(sample_spec(cfg), cfg.seed, 0)
    sample["points"] = sample["points"][:-1]
    with ShardWriter(tmp_path, cfg, 0) as writer, pytest.raises(ValueError, match=r"points of sample 0 has shape"):
        writer.add(sample)
