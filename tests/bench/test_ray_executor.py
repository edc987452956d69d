"""``executor=ray``: the benchmark on a real local Ray cluster (2 CPUs, started once for this module)
gives the local executor's runs record for record, resumes by finished run, and a worker process
killed in the middle of a run costs only that run."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from ray_helpers import kill_first_titled
from test_bench import composed, comparable

from bench import BenchSetupError, run_benchmark
from bench.runner import load_results

ray = pytest.importorskip("ray")

#: 2 planners x {static, dynamic2} x 2 runs = 8 runs in 4 bundles (one per crowd and run).
SWEEP = [
    "planners=[risk_rrt,multi_risk_rrt]",
    "crowds=[static,dynamic2]",
    "pictures.snapshots=false",
    "pictures.bars=false",
    "pictures.trajectories=false",
]
RUNS = 2


@pytest.fixture(scope="module")
def cluster():
    """A local Ray cluster of 2 CPUs for the module (the executor uses the running session)."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local_runs(conf_dir, tmp_path_factory) -> dict[str, str]:
    """The sweep with the local executor (in-process): key -> JSON of the record without wall times."""
    res = run_benchmark(composed(conf_dir, tmp_path_factory.mktemp("local") / "out", *SWEEP, f"runs={RUNS}"))
    assert res.ran == 2 * 2 * RUNS
    return {r["key"]: json.dumps(comparable(r)) for r in res.records}


def same_as_local(path: Path, local: dict[str, str]) -> list[dict]:
    """The records of ``path``: every key once, each equal to the local run's apart from wall times."""
    recs = load_results(path)
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)), "a run was recorded twice"
    assert {k: json.dumps(comparable(r)) for k, r in zip(keys, recs)} == {k: local[k] for k in keys}
    return recs


def test_ray_gives_the_local_runs(cluster, local_runs, conf_dir, tmp_path):
    out = tmp_path / "ray"
    res = run_benchmark(composed(conf_dir, out, *SWEEP, f"runs={RUNS}", "executor=ray", "workers=2"))
    assert res.ran == len(local_runs)
    recs = same_as_local(out / "results.jsonl", local_runs)
    assert len(recs) == len(local_runs)
    # paired split: the two planners of a run share one worker, which built their crowd once
    for run in range(RUNS):
        setup = [r["setup_s"] for r in recs if r["crowd"] == "dynamic2" and r["run"] == run]
        assert len(setup) == 2 and min(setup) < 0.05 < max(setup)
    assert "Ray workers (the running Ray session, 2 CPUs)" in (out / "report.md").read_text()


def test_ray_sweep_resumes_by_finished_run(cluster, local_runs, conf_dir, tmp_path):
    out = tmp_path / "ray"
    first = run_benchmark(composed(conf_dir, out, *SWEEP, "runs=1", "executor=ray"))
    assert first.ran == 4
    lines = (out / "results.jsonl").read_text().splitlines(keepends=True)
    # interrupted: two runs written, the third torn in the middle of its line
    (out / "results.jsonl").write_text(lines[0] + lines[1] + lines[2][: len(lines[2]) // 2])
    again = run_benchmark(composed(conf_dir, out, *SWEEP, f"runs={RUNS}", "executor=ray"))
    assert again.ran == len(local_runs) - 2
    recs = same_as_local(out / "results.jsonl", local_runs)
    assert len(recs) == len(local_runs)
    assert [json.dumps(r) for r in recs[:2]] == [json.dumps(json.loads(x)) for x in lines[:2]]  # kept, not re-run


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_killed_worker_loses_only_its_run(cluster, local_runs, conf_dir, tmp_path, caplog):
    out = tmp_path / "ray"
    cfg = composed(conf_dir, out, *SWEEP, f"runs={RUNS}", "executor=ray", "workers=2")
    outcome: dict[str, object] = {}

    def sweep() -> None:
        try:
            outcome["result"] = run_benchmark(cfg)
        except BaseException as exc:  # reported by the assertions below
            outcome["error"] = exc

    thread = threading.Thread(target=sweep)
    thread.start()
    results = out / "results.jsonl"
    # once a run finished (the sweep is under way), kill a worker in the middle of a run
    killed = kill_first_titled(
        thread, "ray::RayWorker.call", lambda: results.exists() and results.read_bytes().count(b"\n") >= 1
    )
    assert not thread.is_alive()
    assert "error" not in outcome, outcome.get("error")
    assert killed is not None, "no worker was caught in the middle of a run"
    assert any("a Ray worker died" in r.getMessage() for r in caplog.records)
    recs = same_as_local(results, local_runs)
    assert len(recs) == len(local_runs)
    assert outcome["result"].ran == len(local_runs)  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    "override, message",
    [
        ("executor=cluster", "executor must be one of ['local', 'ray'], got 'cluster'"),
        ("ray_address=''", "ray_address must be null or a Ray cluster address (host:6379), got ''"),
    ],
)
def test_bad_executor_fails_before_any_work(conf_dir, tmp_path, override, message):
    out = tmp_path / "never"
    with pytest.raises(BenchSetupError) as info:
        run_benchmark(composed(conf_dir, out, *SWEEP, override))
    assert message in str(info.value)
    assert not out.exists()


def test_cli_refusals_name_the_field_and_the_plugin_never_imports_ray(repo_root, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "bench", "executor=slurm", f"out_dir={tmp_path / 'never'}"],
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1
    assert proc.stderr.strip() == "bench: error: executor must be one of ['local', 'ray'], got 'slurm'"
    assert not (tmp_path / "never").exists()
    # no cluster at the address: one line at once (Ray itself would wait minutes), no run made
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "bench",
            *SWEEP,
            "executor=ray",
            "ray_address=127.0.0.1:1",
            f"out_dir={tmp_path / 'none'}",
        ],
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().startswith("bench: error: executor=ray: no Ray cluster answers at 127.0.0.1:1 (")
    assert not (tmp_path / "none" / "results.jsonl").exists()
    code = (
        "import sys\n"
        "import plugin, plugin.planners, plugin.guidance.heuristic, plugin.world.crowd\n"
        "assert not {'ray', 'executors'} & set(sys.modules), 'the plugin imports executors or ray'\n"
        "import datagen.generate, datagen.config\n"
        "assert 'ray' not in sys.modules and 'bench' not in sys.modules, 'datagen imports ray or bench'\n"
        "import bench, bench.runner\n"
        "assert 'ray' not in sys.modules, 'bench imports ray before a Ray sweep starts'\n"
    )
    subprocess.run([sys.executable, "-c", code], cwd=repo_root, check=True, timeout=120)
