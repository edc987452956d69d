"""Refusals of the sweep before any run: a second sweep on a locked out_dir, a results file whose
settings.json is missing or unreadable; and the generic lock of bench/lock.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from bench import BenchSetupError, run_benchmark
from plugin.filelock import FileLock, LockHeldError

QUICK = {
    "planners": ["risk_rrt"], "maps": ["map1"], "crowds": ["static"], "runs": 1, "max_time": 3.0,
    "workers": 1, "progress": False, "heuristic": {"kind": "standin"},
    "pictures": {"bars": False, "trajectories": False, "snapshots": False},
    "planner_configs": {"risk_rrt": {"iterations_per_cycle": 20, "initial_iterations": 40}},
}
CLI_QUICK = ["planners=[risk_rrt]", "maps=[map1]", "crowds=[static]", "runs=1", "max_time=3.0", "workers=1",
             "progress=false", "heuristic.kind=standin", "pictures.bars=false", "pictures.trajectories=false",
             "pictures.snapshots=false"]
HOLD = "import sys, time\nfrom plugin.filelock import FileLock\nFileLock(sys.argv[1]).acquire()\nprint('locked', flush=True)\ntime.sleep(120)\n"


def test_file_lock_excludes_a_second_holder_and_names_the_first(tmp_path):
    path = tmp_path / ".lock"
    first = FileLock(path).acquire()
    assert first.held and path.read_text().strip() == str(os.getpid())
    with pytest.raises(LockHeldError) as info:
        FileLock(path).acquire()  # flock is per open file: a second lock in one process is refused too
    assert info.value.pid == os.getpid() and info.value.holder == f"pid {os.getpid()}"
    with pytest.raises(RuntimeError, match="already locked"):
        first.acquire()
    first.release()
    assert not first.held
    with FileLock(path) as again:  # free again once released
        assert again.held
    assert not again.held


def test_a_second_sweep_on_a_locked_out_dir_is_refused_with_one_line(tmp_path, repo_root):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "results.jsonl").write_text('{"key": "x"}\n')
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out / ".lock")], cwd=repo_root,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        with pytest.raises(BenchSetupError, match=f"in use by another benchmark run \\(pid {holder.pid}"):
            run_benchmark({**QUICK, "out_dir": str(out), "resume": False})
        assert (out / "results.jsonl").read_text() == '{"key": "x"}\n'  # resume=false deleted nothing
        proc = subprocess.run([sys.executable, "-m", "bench", *CLI_QUICK, f"out_dir={out}"], cwd=repo_root,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 1
        assert proc.stderr.strip() == (
            f"bench: error: out_dir {out} is in use by another benchmark run (pid {holder.pid}, lock {out / '.lock'}); "
            "wait for it to finish, or use another out_dir"
        )
    finally:
        holder.kill()
        holder.wait(timeout=10)
    with FileLock(out / ".lock"):  # the kernel dropped the dead holder's lock
        pass


def test_results_without_settings_are_refused(tmp_path):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "results.jsonl").write_text('{"key": "map1/300/static/risk_rrt/0", "outcome": "reached"}\n')
    with pytest.raises(BenchSetupError, match="settings.json is missing, so the settings they were made with are unknown"):
        run_benchmark({**QUICK, "out_dir": str(out)})
    assert not (out / "settings.json").exists()  # the old rows were not labelled with the new settings
    res = run_benchmark({**QUICK, "out_dir": str(out), "resume": False})  # the way out the message names
    assert res.ran == 1 and json.loads((out / "settings.json").read_text())["seed"] == 0


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", "\xff\xfe"])
def test_unreadable_settings_are_refused_with_one_line(tmp_path, text):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "results.jsonl").write_text('{"key": "map1/300/static/risk_rrt/0", "outcome": "reached"}\n')
    (out / "settings.json").write_bytes(text.encode("latin-1"))
    with pytest.raises(BenchSetupError) as info:
        run_benchmark({**QUICK, "out_dir": str(out)})
    message = str(info.value)
    assert "settings.json" in message and "use another out_dir, or resume=false" in message and "\n" not in message
    assert (out / "settings.json").read_bytes() == text.encode("latin-1")  # left as it was


def test_an_empty_results_file_needs_no_settings(tmp_path):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "results.jsonl").write_text("")
    assert run_benchmark({**QUICK, "out_dir": str(out)}).ran == 1
