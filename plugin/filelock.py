"""An exclusive, non-blocking lock file that names its holder: ``with FileLock(path): ...``.

The lock is an ``fcntl.flock`` on ``path`` (created if missing) and the file holds the pid of
the process that has it, so a refused process can say who is in the way. The kernel drops the
lock when the holder dies (even by ``kill -9``), so a stale file never blocks anyone. The file is
removed on release; a process that opened the file just before that removal notices (the path
names another file, or none, once it has the lock) and tries again on the new file.

Shared by every stage that must not run twice on one output (datagen shards, a benchmark folder);
in the plugin package because datagen and bench both import it (standard library only). POSIX only (``fcntl``).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from types import TracebackType


class LockHeldError(RuntimeError):
    """Another process holds the lock.

    Attributes:
        path: the lock file.
        pid: the holder's pid as written in the file, or None when it could not be read (the
            holder has just taken the lock and not written it yet).
    """

    def __init__(self, path: Path, pid: int | None) -> None:
        self.path = path
        self.pid = pid
        super().__init__(f"{path} is locked by another process ({self.holder})")

    @property
    def holder(self) -> str:
        """``"pid <n>"``, or ``"pid unknown"``, for messages."""
        return f"pid {self.pid}" if self.pid is not None else "pid unknown"


class FileLock:
    """Exclusive lock on ``path`` for this process; a context manager (or :meth:`acquire` /
    :meth:`release`). Not re-entrant: acquiring it twice in one process raises."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """True while this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> FileLock:
        """Take the lock without waiting and write this pid into the file.

        Raises:
            LockHeldError: another process (or another :class:`FileLock` of this one) holds it.
            RuntimeError: this object holds it already.
        """
        if self._fd is not None:
            raise RuntimeError(f"{self.path} is already locked by this FileLock")
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                raise LockHeldError(self.path, pid) from None
            except BaseException:
                os.close(fd)
                raise
            if _same_file(fd, self.path):
                break
            os.close(fd)  # the holder released and removed this file meanwhile: lock the new one
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        """Remove the file and drop the lock (no-op when not held)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            self.path.unlink(missing_ok=True)  # while still locked: nobody can be inside meanwhile
        finally:
            os.close(fd)  # closing drops the flock

    def __enter__(self) -> FileLock:
        return self.acquire()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    own = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino)


class OutputLocationError(OSError):
    """A stage's output folder cannot be made or written (the message names the config field)."""


def writable_dir(path: str | os.PathLike[str], field: str, keep: bool = True) -> Path:
    """Make ``path`` (a stage's output folder) and prove that a file can be written in it, before
    any long work, so a file in the way, a read-only disk or a missing permission is one line.

    Args:
        path: the folder (created with its parents).
        field: the config field that named it, for the message (``out_dir``, ``out``).
        keep: False: remove the folders this call made once the check passed (a stage that may
            still refuse its input leaves nothing behind; it makes the folder when it writes).

    Raises:
        OutputLocationError: ``config field '<field>' = '<path>': <reason> (<OS error>)``.
    """
    folder = Path(path)
    made = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.NamedTemporaryFile(dir=folder, prefix=".write-test-", delete=True).close()
        if not keep:
            for p in made:  # deepest first
                p.rmdir()
    except OSError as err:
        reason = err.strerror or str(err)
        raise OutputLocationError(
            f"config field {field!r} = {str(folder)!r}: {reason} ({type(err).__name__})"
        ) from None
    return folder
