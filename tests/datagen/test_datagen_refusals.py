"""datagen refusals (issue 14): a second run on the same shards, a full disk; the lock helper."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from datagen.generate import OutputConflictError, generate
from plugin.filelock import FileLock, LockHeldError
from datagen.schema import shard_name
from datagen.writer import NoSpaceError, is_no_space

TINY = [
    "num_maps=12",
    "map_size=64",
    "num_points=64",
    "num_shards=3",
    "workers=1",
    "progress=false",
    "compression=none",
]


def _cfg(conf_dir: Path, out_dir: Path, *extra: str) -> DictConfig:
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        return compose(config_name="datagen", overrides=[*TINY, f"out_dir={out_dir}", *extra])


def _cli(repo_root: Path, out_dir: Path, prelude: str = "") -> subprocess.CompletedProcess[str]:
    """``python -m datagen <TINY> out_dir=...``, after ``prelude`` (e.g. a monkeypatch) ran in that process."""
    script = (
        prelude + "\nimport runpy, sys\nsys.argv[0] = 'datagen'\nrunpy.run_module('datagen', run_name='__main__')\n"
    )
    cmd = [sys.executable, "-c", script, *TINY, f"out_dir={out_dir}"]
    return subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=120)


# --- the lock helper ---------------------------------------------------------------------------


def test_lock_names_its_holder_and_is_removed_on_release(tmp_path: Path) -> None:
    path = tmp_path / "x.lock"
    with FileLock(path) as lock:
        assert lock.held and path.read_text() == f"{os.getpid()}\n"
        with pytest.raises(LockHeldError, match=f"pid {os.getpid()}") as info:
            FileLock(path).acquire()  # another open file: flock refuses it even in this process
        assert info.value.pid == os.getpid() and info.value.path == path
    assert not path.exists()
    with FileLock(path):  # free again
        pass


def test_lock_of_a_killed_holder_is_free(tmp_path: Path, repo_root: Path) -> None:
    path = tmp_path / "x.lock"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from plugin.filelock import FileLock; FileLock({str(path)!r}).acquire(); print('held', flush=True); input()",
        ],
        cwd=repo_root,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "held\n"
        with pytest.raises(LockHeldError) as info:
            FileLock(path).acquire()
        assert info.value.pid == holder.pid
    finally:
        holder.kill()
        holder.wait(10)
    with FileLock(path):  # the kernel dropped the dead holder's lock; its stale file is reused
        assert path.read_text() == f"{os.getpid()}\n"


# --- a second run on the same out_dir ------------------------------------------------------------


def test_second_run_on_the_same_shards_is_refused_in_one_line_naming_the_pid(repo_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "ds"
    out.mkdir()
    with FileLock(out / f"{shard_name(0, 3)}.lock"):  # this test process plays the first run
        done = _cli(repo_root, out)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("datagen: error: out_dir ") and f"another datagen run (pid {os.getpid()})" in lines[0]
    assert shard_name(0, 3) in lines[0] and "another out_dir" in lines[0]
    assert list(out.iterdir()) == [], "the refused run must not leave files (nor its own locks)"


def test_job_array_tasks_with_other_shards_share_the_out_dir(conf_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "ds"
    out.mkdir()
    with FileLock(out / f"{shard_name(0, 3)}.lock"):  # task 0 is running
        result = generate(_cfg(conf_dir, out, "shard=[1,2]"))
        assert result.written == (1, 2) and result.merged is None
        with pytest.raises(OutputConflictError, match=rf"pid {os.getpid()}\) is producing {shard_name(0, 3)}"):
            generate(_cfg(conf_dir, out))  # a full run overlaps task 0
    assert sorted(p.name for p in out.iterdir()) == [shard_name(1, 3), shard_name(2, 3)]


# --- a full disk ----------------------------------------------------------------------------------

FULL_AT_SHARD_1 = textwrap.dedent(
    """
    import errno, os
    from datagen import writer

    flush = writer.ShardWriter._flush

    def full_disk(self):
        if self.shard == 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.tmp))
        flush(self)

    writer.ShardWriter._flush = full_disk
    """
)


def test_full_disk_is_one_line_exit_1_and_keeps_finished_shards(repo_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "ds"
    done = _cli(repo_root, out, FULL_AT_SHARD_1)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        f"datagen: error: no space left on device writing {out / shard_name(1, 3)}"
    ]
    assert sorted(p.name for p in out.iterdir()) == [shard_name(0, 3)], "shard 0 kept; no .tmp, .lock or dataset.h5"
    with h5py.File(out / shard_name(0, 3), "r") as f:
        assert f["index"][()].tolist() == [0, 1, 2, 3]


def test_no_space_is_recognised_in_plain_and_hdf5_errors() -> None:
    assert is_no_space(OSError(errno.ENOSPC, "No space left on device"))
    hdf5 = RuntimeError(
        "Can't decrement id ref count (file write failed: time = Tue Dec 15 03:50:13 2026\n, filename = "
        "'x.h5.tmp', file descriptor = 3, errno = 28, error message = 'No space left on device', buf = 0x1)"
    )
    assert is_no_space(hdf5)
    assert not is_no_space(OSError(errno.EACCES, "Permission denied"))
    assert not is_no_space(RuntimeError("Can't write data (errno = 5, error message = 'Input/output error')"))
    assert str(NoSpaceError(Path("/d/shard.h5"))) == "no space left on device writing /d/shard.h5"


def test_an_out_dir_inside_a_file_or_read_only_is_one_line_before_any_work(tmp_path: Path) -> None:
    import os

    from datagen.cli import writable_dir
    from datagen.config import ConfigError

    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match=r"config field 'out_dir' = '.*file/data': Not a directory"):
        writable_dir(blocker / "data", "out_dir")
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    try:
        if os.access(ro, os.W_OK):  # root ignores the mode bits: nothing to test then
            pytest.skip("running as a user who may write anywhere")
        with pytest.raises(ConfigError, match=r"Permission denied"):
            writable_dir(ro / "out", "out_dir")
    finally:
        os.chmod(ro, 0o755)
