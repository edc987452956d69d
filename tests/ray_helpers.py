"""Helpers shared by the Ray executor tests (tests/bench, tests/datagen); tests/ is on sys.path."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path


def processes_titled(title: str) -> list[int]:
    """Pids whose process title (``/proc/<pid>/cmdline``, set by Ray) starts with ``title``."""
    out = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="ignore")
        except OSError:
            continue
        if text.startswith(title):
            out.append(int(cmdline.parent.name))
    return out


def kill_first_titled(thread: threading.Thread, title: str, ready: Callable[[], bool] = lambda: True) -> int | None:
    """While ``thread`` runs (at most 120 s), SIGKILL the first process titled ``title`` once
    ``ready()``; then wait for the thread (at most 180 s). Returns the killed pid, None if none."""
    killed = None
    deadline = time.monotonic() + 120
    while thread.is_alive() and time.monotonic() < deadline and killed is None:
        if ready():
            busy = processes_titled(title)
            if busy:
                killed = busy[0]
                os.kill(killed, signal.SIGKILL)
        time.sleep(0.05)
    thread.join(timeout=180)
    return killed
