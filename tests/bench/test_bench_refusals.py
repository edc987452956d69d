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
    "planners": ["risk_rrt"],
    "maps": ["map1"],
    "crowds": ["static"],
    "runs": 1,
    "max_time": 3.0,
    "workers": 1,
    "progress": False,
    "heuristic": {"kind": "standin"},
    "pictures": {"bars": False, "trajectories": False, "snapshots": False},
    "planner_configs": {"risk_rrt": {"iterations_per_cycle": 20, "initial_iterations": 40}},
}
CLI_QUICK = [
    "planners=[risk_rrt]",
    "maps=[map1]",
    "crowds=[static]",
    "runs=1",
    "max_time=3.0",
    "workers=1",
    "progress=false",
    "heuristic.kind=standin",
    "pictures.bars=false",
    "pictures.trajectories=false",
    "pictures.snapshots=false",
]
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
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out / ".lock")], cwd=repo_root, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        with pytest.raises(BenchSetupError, match=f"in use by another benchmark run \\(pid {holder.pid}"):
            run_benchmark({**QUICK, "out_dir": str(out), "resume": False})
        assert (out / "results.jsonl").read_text() == '{"key": "x"}\n'  # resume=false deleted nothing
        proc = subprocess.run(
            [sys.executable, "-m", "bench", *CLI_QUICK, f"out_dir={out}"],
            cwd=repo_root,
            capture_output=True,
            text=True,
            timeout=120,
        )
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
    with pytest.raises(
        BenchSetupError, match="settings.json is missing, so the settings they were made with are unknown"
    ):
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


@pytest.mark.parametrize(
    "override, message",
    [
        ({"runs": 0}, "runs must be in [1, 1e+06], got 0"),
        ({"workers": 1.5}, "workers must be an integer, got 1.5"),
        ({"max_time": 0.0}, "max_time must be >= 1e-06, got 0.0"),
        ({"mode": "batch"}, "mode must be one of ['closed_loop', 'oneshot'], got 'batch'"),
        ({"resume": "yes"}, "resume must be true or false, got 'yes'"),
        ({"sizes": [4]}, "sizes[] must be integers in [8, 10000]"),
        ({"heuristic": {"kind": "standin", "max_iter": 0}}, "heuristic.max_iter must be in [1, 1000], got 0"),
        ({"heuristic": {"kind": "standin", "threshold": 2.0}}, "heuristic.threshold must be in [0, 1], got 2.0"),
        ({"heuristic": {"kind": "magic"}}, "heuristic.kind must be one of ['onnx', 'standin', 'auto'], got 'magic'"),
        ({"pictures": {"scale": 9}}, "pictures.scale must be in [1, 8], got 9"),
        ({"pictures": {"video": 1}}, "pictures.video must be true or false, got 1"),
        ({"pictures": {"snapshot_planner": "rrt"}}, "pictures.snapshot_planner must be one of ["),
    ],
)
def test_settings_are_checked_by_the_parameter_mechanism_naming_the_field(override, message):
    """bench/config.py declares its numbers, switches and choices with plugin.params: one line that
    names the field, raised when the config is built (before any work)."""
    from bench.config import bench_config_from_mapping

    with pytest.raises(ValueError) as info:
        bench_config_from_mapping({**QUICK, **override})
    assert message in str(info.value) and "\n" not in str(info.value)


def test_optional_settings_accept_none():
    from bench.config import bench_config_from_mapping

    cfg = bench_config_from_mapping(
        {**QUICK, "heuristic": {"kind": "standin", "threshold": None, "relaxed_threshold": None}}
    )
    assert cfg.heuristic.threshold is None and cfg.heuristic.relaxed_threshold is None
