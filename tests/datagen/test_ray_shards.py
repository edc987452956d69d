"""``python -m datagen executor=ray``: one Ray task per shard on a real local Ray cluster (2 CPUs,
started once for this module) writes the local run's shard files byte for byte, resumes by shard,
and a shard whose worker process is killed is run again."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import h5py
import numpy as np
import pytest
from ray_helpers import kill_first_titled
from test_datagen import arrays, tiny_cfg

from datagen.config import ConfigError
from datagen.generate import SHARD_TMP_PREFIX, generate, sweep_dead_shard_dirs
from datagen.schema import MERGED_NAME, shard_name

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def cluster():
    """A local Ray cluster of 2 CPUs for the module (the executor uses the running session)."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    yield
    ray.shutdown()


def assert_same_dataset(got: Path, want: Path, num_shards: int) -> None:
    """Shard files byte for byte; ``dataset.h5`` array for array and attribute for attribute (its
    virtual datasets carry creation times, so its bytes differ between any two runs)."""
    for k in range(num_shards):
        name = shard_name(k, num_shards)
        assert (got / name).read_bytes() == (want / name).read_bytes(), name
    for name, ref in arrays(want).items():
        np.testing.assert_array_equal(arrays(got)[name], ref, err_msg=name)
    with h5py.File(got / MERGED_NAME, "r") as a, h5py.File(want / MERGED_NAME, "r") as b:
        assert dict(a.attrs) == dict(b.attrs)


@pytest.fixture(scope="module")
def local(conf_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("local") / "ds"
    generate(tiny_cfg(conf_dir, out))
    return out


def test_ray_shards_are_the_local_files(cluster, conf_dir: Path, local: Path, tmp_path: Path) -> None:
    out = tmp_path / "ray"
    result = generate(tiny_cfg(conf_dir, out, "executor=ray", "workers=2"))
    assert result.written == (0, 1, 2) and result.merged == out / MERGED_NAME and result.samples == 20
    assert sorted(p.name for p in out.iterdir() if not p.name.endswith(".lock")) == sorted(
        [MERGED_NAME, *(shard_name(k, 3) for k in range(3))]
    )
    assert_same_dataset(out, local, 3)
    # resume by shard: only the missing one is made again, with either executor
    (out / shard_name(1, 3)).unlink()
    again = generate(tiny_cfg(conf_dir, out, "executor=ray"))
    assert again.written == (1,) and again.skipped == (0, 2)
    assert_same_dataset(out, local, 3)
    (out / shard_name(2, 3)).unlink()
    assert generate(tiny_cfg(conf_dir, out)).written == (2,)
    assert_same_dataset(out, local, 3)


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_killed_shard_task_is_run_again(cluster, conf_dir: Path, tmp_path: Path) -> None:
    big = [
        "num_maps=200",
        "map_size=300",
        "num_shards=2",
    ]  # 1-2 s of work per shard (40 maps were too few to catch once datagen got faster)
    generate(tiny_cfg(conf_dir, tmp_path / "local", *big))
    out = tmp_path / "ray"
    outcome: dict[str, object] = {}

    def run() -> None:
        try:
            outcome["result"] = generate(tiny_cfg(conf_dir, out, *big, "executor=ray"))
        except BaseException as exc:  # reported by the assertions below
            outcome["error"] = exc

    thread = threading.Thread(target=run)
    thread.start()
    killed = kill_first_titled(thread, "ray::shard_file")  # a worker in the middle of a shard
    assert not thread.is_alive()
    assert "error" not in outcome, outcome.get("error")
    assert killed is not None, "no shard task was caught running"
    assert outcome["result"].written == (0, 1)  # type: ignore[attr-defined]
    assert_same_dataset(out, tmp_path / "local", 2)
    # the killed worker's temporary folder was removed by the task run again
    assert not list(Path(tempfile.gettempdir()).glob(f"{SHARD_TMP_PREFIX}{killed}-*"))


def test_bad_executor_fails_before_any_work_naming_the_field(conf_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^executor must be one of \['local', 'ray'\], got 'spark'$"):
        generate(tiny_cfg(conf_dir, tmp_path / "never", "executor=spark"))
    assert not (tmp_path / "never").exists()


def test_sweep_removes_only_the_folders_of_dead_workers(tmp_path: Path) -> None:
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    dead = tmp_path / f"{SHARD_TMP_PREFIX}{gone.pid}-abc"
    alive = tmp_path / f"{SHARD_TMP_PREFIX}{os.getpid()}-def"
    other = tmp_path / f"{SHARD_TMP_PREFIX}notapid-x"
    for folder in (dead, alive, other):
        folder.mkdir()
        (folder / "shard-00000-of-00002.h5.tmp").write_bytes(b"partial")
    assert sweep_dead_shard_dirs(tmp_path) == [dead]
    assert not dead.exists() and alive.exists() and other.exists()
