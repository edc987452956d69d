"""The data stage end to end on tiny configs composed from conf/datagen.yaml."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import DictConfig

import datagen
from datagen.astar import shortest_path
from datagen.config import ConfigError, DatagenConfig
from datagen.generate import OutputConflictError, generate, sample_spec
from datagen.preview import main as preview_main
from datagen.sampling import make_sample
from datagen.schema import DTYPES, FIELDS, FORMAT, FORMAT_VERSION, shard_name
from plugin.guidance.features import FEATURE_SCHEMA_VERSION, featurise

TINY = ["num_maps=20", "map_size=80", "num_points=128", "num_shards=3", "workers=1", "progress=false"]


def tiny_cfg(conf_dir: Path, out_dir: Path, *extra: str) -> DictConfig:
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        return compose(config_name="datagen", overrides=[*TINY, f"out_dir={out_dir}", *extra])


def arrays(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path / "dataset.h5" if path.is_dir() else path, "r") as f:
        return {name: f[name][()] for name in FIELDS}


@pytest.fixture(scope="module")
def tiny(conf_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "ds"
    result = generate(tiny_cfg(conf_dir, out))
    assert result.written == (0, 1, 2) and result.merged == out / "dataset.h5"
    return out


def test_default_config_is_the_papers_dataset(conf_dir: Path) -> None:
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = DatagenConfig.from_dict(dict(compose(config_name="datagen")))
    assert (cfg.num_maps, cfg.map_size, cfg.num_points) == (10000, 300, 2048)
    assert (cfg.clearance, cfg.label_radius, cfg.out_dir) == (3.0, 10.0, "data/dataset")
    assert cfg.splits.as_tuple() == (0.8, 0.1, 0.1)


def test_files_follow_the_interfaces_schema(tiny: Path) -> None:
    names = sorted(p.name for p in tiny.iterdir())
    assert names == ["dataset.h5"] + [shard_name(k, 3) for k in range(3)]
    with h5py.File(tiny / "dataset.h5", "r") as f:
        assert f.attrs["format"] == FORMAT and f.attrs["format_version"] == FORMAT_VERSION
        assert f.attrs["feature_schema_version"] == FEATURE_SCHEMA_VERSION
        assert json.loads(f.attrs["config"])["num_maps"] == 20
        assert "pixels" in json.loads(f.attrs["units"])["points"]
        assert (f.attrs["num_samples"], f.attrs["shard"], f.attrs["num_shards"]) == (20, -1, 3)
        for name in FIELDS:
            assert f[name].is_virtual and f[name].dtype == DTYPES[name] and f[name].shape[0] == 20
        assert f["maps"].shape == (20, 80, 80) and f["points"].shape == (20, 128, 2)
        assert f["labels"].shape == (20, 128) and f["path"].shape[2] == 2
    with h5py.File(tiny / shard_name(1, 3), "r") as f:
        assert (f.attrs["num_samples"], f.attrs["shard"]) == (7, 1)
        assert f["maps"].compression == "gzip"
        np.testing.assert_array_equal(f["index"][()], np.arange(6, 13))


def test_every_sample_is_a_correct_labelled_a_star_problem(tiny: Path) -> None:
    ds = datagen.open_dataset(tiny)
    cfg = DatagenConfig.from_dict(ds.config)
    spec = sample_spec(cfg)
    for row in range(len(ds)):
        s = ds.sample(row)
        assert s.index == row and s.seed == 0
        assert s.map.dtype == bool and s.map.shape == (80, 80)
        assert tuple(s.points[0]) == s.start and tuple(s.points[1]) == s.goal
        assert s.map[s.points[:, 1], s.points[:, 0]].all()  # every point in free space
        assert math.dist(s.start, s.goal) >= spec.map.min_start_goal_dist * spec.map.scale
        found = shortest_path(s.map, s.start, s.goal, clearance=cfg.clearance)
        assert found is not None and found[1] == pytest.approx(s.cost, abs=1e-9)
        np.testing.assert_array_equal(found[0], s.path)
        dist = np.sqrt(((s.points[:, None, :] - s.path[None, :, :]) ** 2).sum(-1)).min(axis=1)
        np.testing.assert_array_equal(s.labels, (dist <= cfg.label_radius).astype(np.uint8))
        # OpenCV's distance transform differs in the last float32 bit with the input's alignment
        np.testing.assert_allclose(s.features(), featurise(s.map, s.points, s.start, s.goal), atol=1e-6)
        again = make_sample(spec, 0, row)  # a pure function of (seed, i)
        np.testing.assert_array_equal(again["maps"], s.map.astype(np.uint8))
        np.testing.assert_array_equal(again["points"], s.points)
    assert 0 < np.mean([ds.sample(r).labels.mean() for r in range(len(ds))]) < 1


def test_splits_are_stored_deterministic_blocks(tiny: Path) -> None:
    ds = datagen.open_dataset(tiny)
    np.testing.assert_array_equal(ds.indices("train"), np.arange(16))
    np.testing.assert_array_equal(ds.indices("val"), [16, 17])
    np.testing.assert_array_equal(ds.indices("test"), [18, 19])
    val = ds.load_split("val")
    assert val["maps"].shape == (2, 80, 80) and (val["split"] == 1).all()
    lazy = ds.load_split("val", in_memory=False)
    for name in FIELDS:
        assert lazy[name].shape == val[name].shape
        np.testing.assert_array_equal(np.asarray(lazy[name]), val[name])
    np.testing.assert_array_equal(lazy["maps"][1], val["maps"][1])
    with pytest.raises(ValueError, match="split"):
        ds.indices("holdout")


def test_worker_and_shard_counts_do_not_change_the_data(conf_dir: Path, tiny: Path, tmp_path: Path) -> None:
    two = generate(tiny_cfg(conf_dir, tmp_path / "two", "workers=2"))
    assert two.merged is not None
    for name, ref in arrays(tiny).items():
        np.testing.assert_array_equal(arrays(tmp_path / "two")[name], ref, err_msg=name)
    for k in range(3):  # shard files themselves are byte-identical across worker counts
        assert (tiny / shard_name(k, 3)).read_bytes() == (tmp_path / "two" / shard_name(k, 3)).read_bytes()
    generate(tiny_cfg(conf_dir, tmp_path / "one", "num_shards=1"))
    for name, ref in arrays(tiny).items():
        got = arrays(tmp_path / "one")[name]
        if name == "path":  # padded to the longest path of the file: compare the valid part
            ref, got = ref[:, : got.shape[1]], got[:, : ref.shape[1]]
        np.testing.assert_array_equal(got, ref, err_msg=name)


def test_shard_subsets_then_merge(conf_dir: Path, tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "jobs"
    first = generate(tiny_cfg(conf_dir, out, "shard=1"))
    assert first.written == (1,) and first.merged is None
    with pytest.raises(datagen.DatasetError, match="merge"):
        datagen.open_dataset(out)
    with pytest.raises(FileNotFoundError, match="shard-00000-of-00003"):
        generate(tiny_cfg(conf_dir, out, "merge=true"))
    generate(tiny_cfg(conf_dir, out, "shard=[0,2]", "merge=false"))
    merged = generate(tiny_cfg(conf_dir, out, "merge=true"))
    assert merged.merged == out / "dataset.h5" and merged.samples == 0
    for name, ref in arrays(tiny).items():
        np.testing.assert_array_equal(arrays(out)[name], ref, err_msg=name)


def test_rerun_resumes_and_other_config_is_refused(conf_dir: Path, tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "again"
    generate(tiny_cfg(conf_dir, out, "shard=0"))
    before = (out / shard_name(0, 3)).stat().st_mtime_ns
    rerun = generate(tiny_cfg(conf_dir, out, "chunksize=3", "progress=true"))  # runtime fields may differ
    assert rerun.skipped == (0,) and rerun.written == (1, 2)
    assert (out / shard_name(0, 3)).stat().st_mtime_ns == before
    with pytest.raises(OutputConflictError, match=r"seed \(stored 0, requested 5\)"):
        generate(tiny_cfg(conf_dir, out, "seed=5"))
    with pytest.raises(OutputConflictError, match="num_shards"):
        generate(tiny_cfg(conf_dir, out, "num_shards=2"))
    with h5py.File(out / shard_name(2, 3), "a") as f:  # as if written by another generator version
        f.attrs["generator_version"] = 99
    with pytest.raises(OutputConflictError, match=r"generator_version \(stored 99"):
        generate(tiny_cfg(conf_dir, out))
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in tiny.iterdir())


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_sigkill_mid_run_then_rerun_equals_uninterrupted(
    conf_dir: Path, repo_root: Path, tmp_path: Path, workers: int
) -> None:
    out = tmp_path / "killed"
    args = ["num_maps=96", "map_size=128", "num_points=256", "num_shards=12", f"workers={workers}", "progress=false"]
    cmd = [sys.executable, "-m", "datagen", *args, f"out_dir={out}"]
    proc = subprocess.Popen(
        cmd, cwd=repo_root, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 60
        while not (out / shard_name(1, 12)).exists():
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
            assert time.monotonic() < deadline, "no shard appeared within 60 s"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # any spawned workers of that run
        except ProcessLookupError:
            pass
    done = sorted(p.name for p in out.glob("shard-*.h5"))
    assert 2 <= len(done) < 12 and not (out / "dataset.h5").exists(), done
    rerun = subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=120)  # same command
    assert rerun.returncode == 0, rerun.stderr
    assert f"already complete {list(range(len(done)))}" in rerun.stdout
    assert not list(out.glob("*.tmp"))
    ref = tmp_path / "ref"
    generate(tiny_cfg(conf_dir, ref, *args, "workers=1"))
    for name, want in arrays(ref).items():
        np.testing.assert_array_equal(arrays(out)[name], want, err_msg=name)


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("num_maps=-1", "num_maps"),
        ("clearance=80", "clearance"),
        ("num_points=1", "num_points"),
        ("maps.num_rects=[3,1]", "maps.num_rects"),
        ("splits.train=0.5", "splits"),
        ("+colour=red", "colour"),
        ("+maps.holes=3", "maps.holes"),
        ("shard=7", "shard"),
        ("compression=zip", "compression"),
    ],
)
def test_bad_config_fails_before_any_work_naming_the_field(
    conf_dir: Path, tmp_path: Path, override: str, field: str
) -> None:
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        generate(tiny_cfg(conf_dir, tmp_path / "never", override))
    assert not (tmp_path / "never").exists()


def test_unknown_key_is_rejected_by_hydra_naming_it(conf_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigCompositionException, match="colour"):
        tiny_cfg(conf_dir, tmp_path, "colour=red")


def test_reader_rejects_missing_truncated_foreign_and_broken_datasets(tiny: Path, tmp_path: Path) -> None:
    with pytest.raises(datagen.DatasetError, match="does not exist"):
        datagen.open_dataset(tmp_path / "nothing.h5")
    shard = (tiny / shard_name(0, 3)).read_bytes()
    (tmp_path / "cut.h5").write_bytes(shard[: len(shard) // 2])
    with pytest.raises(datagen.DatasetError, match="truncated"):
        datagen.open_dataset(tmp_path / "cut.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(datagen.DatasetError, match="not a readable HDF5"):
        datagen.open_dataset(tmp_path / "text.h5")
    with h5py.File(tmp_path / "foreign.h5", "w") as f:
        f["maps"] = np.zeros((2, 4, 4))
    with pytest.raises(datagen.DatasetError, match="format"):
        datagen.open_dataset(tmp_path / "foreign.h5")
    (tmp_path / "v2.h5").write_bytes(shard)
    with h5py.File(tmp_path / "v2.h5", "a") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(datagen.DatasetError, match="format_version"):
        datagen.open_dataset(tmp_path / "v2.h5")
    broken = tmp_path / "broken"
    broken.mkdir()
    for p in tiny.iterdir():
        if p.name != shard_name(2, 3):
            (broken / p.name).write_bytes(p.read_bytes())
    with pytest.raises(datagen.DatasetError, match=shard_name(2, 3)):
        datagen.open_dataset(broken)


def test_reader_is_picklable_and_indexes_like_the_file(tiny: Path) -> None:
    import pickle

    with datagen.open_dataset(tiny / "dataset.h5") as ds:
        clone = pickle.loads(pickle.dumps(ds))
        assert clone.sample(7).cost == ds.sample(7).cost and len(clone) == 20
        shard = datagen.open_dataset(tiny / shard_name(2, 3))
        assert len(shard) == 7 and shard.sample(0).index == 13
        np.testing.assert_array_equal(shard.sample(0).map, ds.sample(13).map)
        with pytest.raises(IndexError):
            ds.sample(20)
    with pytest.raises(datagen.DatasetError, match="closed"):
        ds.sample(0)


def test_preview_writes_a_png(tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "p.png"
    preview_main([str(tiny), "--out", str(out), "--num", "4", "--split", "train"])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_random_maps_follow_the_configured_counts_and_scaled_sizes() -> None:
    from datagen.maps import MapSpec, random_map

    rng = np.random.default_rng(0)
    one_rect = MapSpec(64, (1, 1), (0, 0), (10, 10), (16, 16), 32, 0.0)  # scale 2: a 20x20 block
    free = random_map(one_rect, rng)
    ys, xs = np.nonzero(~free)
    assert (~free).sum() == 400 and np.ptp(xs) == np.ptp(ys) == 19
    one_disc = MapSpec(64, (0, 0), (1, 1), (10, 10), (15, 15), 32, 0.0)  # diameter 30 px
    blocked = (~random_map(one_disc, rng)).sum()
    assert abs(blocked - math.pi * 15**2) < 0.05 * math.pi * 15**2
    assert random_map(MapSpec(64, (0, 0), (0, 0), (1, 1), (1, 1), 64, 0.0), rng).all()


def test_a_map_family_without_paths_fails_with_a_clear_error(conf_dir: Path, tmp_path: Path) -> None:
    from datagen.sampling import UnsolvableError

    dense = ["maps.num_rects=[12,12]", "maps.rect_side=[60,60]", "maps.reference_size=80", "maps.max_draws=3"]
    with pytest.raises(UnsolvableError, match="3 draws"):
        generate(tiny_cfg(conf_dir, tmp_path / "dense", *dense, "num_maps=3", "num_shards=1"))
    assert not list((tmp_path / "dense").glob("*.h5*"))  # no partial shard left behind


def test_dataset_dir_can_be_moved(tiny: Path, tmp_path: Path) -> None:
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    for p in tiny.iterdir():
        (moved / p.name).write_bytes(p.read_bytes())
    with datagen.open_dataset(moved) as ds:  # virtual datasets name their shards relatively
        np.testing.assert_array_equal(
            ds.load_split("test")["maps"], datagen.open_dataset(tiny).load_split("test")["maps"]
        )
