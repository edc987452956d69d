"""The benchmark end to end: a tiny sweep composed with Hydra writes results, summary, report and
pictures; an interrupted sweep resumes; bad names and files fail before any work."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from bench import bench_config_from_mapping, run_benchmark
from bench.episodes import EpisodeFactory
from bench.runner import load_results

# Tiny growth budgets and a 3 s limit keep each episode well under a second.
TINY = [
    "maps=[map1]",
    "sizes=[300]",
    "crowds=[static]",
    "runs=2",
    "max_time=3.0",
    "heuristic.kind=standin",
    "workers=1",
    "progress=false",
    "pictures.snapshot_count=2",
    *[
        f"planner_configs.{p}.{k}={v}"
        for p in ("risk_rrt", "bi_risk_rrt", "multi_risk_rrt", "nmr_rrt", "namr_rrt")
        for k, v in (("iterations_per_cycle", 20), ("initial_iterations", 40))
    ],
]

WALL_FIELDS = {
    "wall_s",
    "setup_s",
    "compute_mean_s",
    "compute_p50_s",
    "compute_p95_s",
    "compute_max_s",
    "compute_total_s",
    "cpu_mean_s",
    "cpu_total_s",
}


def composed(conf_dir: Path, out_dir: Path, *overrides: str) -> dict:
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        cfg = compose("bench", overrides=[*TINY, f"out_dir={out_dir}", *overrides])
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def comparable(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if k not in WALL_FIELDS}


def test_tiny_sweep_writes_results_summary_report_and_pictures(conf_dir, tmp_path):
    out = tmp_path / "bench"
    cfg = composed(conf_dir, out, "planners=[risk_rrt,multi_risk_rrt,namr_rrt]")
    res = run_benchmark(cfg, command="python -m bench tiny")
    assert res.ran == 6
    recs = load_results(out / "results.jsonl")
    assert sorted(r["key"] for r in recs) == sorted(
        f"map1/300/static/{p}/{i}" for p in ("risk_rrt", "multi_risk_rrt", "namr_rrt") for i in range(2)
    )
    for r in recs:
        assert r["outcome"] in {"reached", "timeout", "collision_obstacle", "collision_pedestrian", "planner_error"}
        assert r["cycles"] >= 1 and r["compute_max_s"] >= r["compute_p95_s"] >= r["compute_p50_s"] > 0
        assert r["execution_time_s"] <= 3.0 + 1e-9
        traj = np.asarray(r["trajectory"])
        assert traj.shape[1] == 3 and traj[0, 0] == 0.0
        # the recorded length is the arc length: at least the chord sum of the recorded poses
        assert r["trajectory_length_m"] >= np.hypot(*np.diff(traj[:, 1:], axis=0).T).sum() - 1e-2
        assert r["shortest_path_m"] > np.hypot(*(traj[0, 1:] - np.array([15.23, 15.23])))  # start -> goal crow flight
    assert {r["inference_count"] > 0 for r in recs if r["planner"] == "namr_rrt"} == {True}
    assert {r["inference_count"] for r in recs if r["planner"] != "namr_rrt"} == {0}

    with (out / "summary.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["planner"], r["runs"]) for r in rows] == [("risk_rrt", "2"), ("multi_risk_rrt", "2"), ("namr_rrt", "2")]
    for row in rows:
        succ = sum(r["outcome"] == "reached" for r in recs if r["planner"] == row["planner"])
        assert int(row["successes"]) == succ

    report = (out / "report.md").read_text()
    assert "python -m bench tiny" in report
    assert "### map1, 300 px (16.2 x 16.2 m), crowd static" in report  # the map's real size in the title
    assert "projection" not in report  # one map and crowd at 2 runs: no paper-scale projection
    assert (
        "Not checked: the targets are stated for 20 runs per cell, this run has at most 2." in report
        or "## Against the targets" not in report
    )
    for label in ("Risk-RRT", "Multi-Risk-RRT", "NAMR-RRT"):
        assert f"| {label} |" in report
    assert "paper's ordering" in report and "standin" in report
    pics = out / "pictures"
    for name in ("bars_map1_300.png", "trajectories_map1_300_static.png", "search_namr_rrt_map1_300_static_run0.png"):
        assert (pics / name).stat().st_size > 1000
    assert "re-ran" not in report  # the search pictures were captured while the sweep ran


def test_interrupted_sweep_resumes_and_repeats_exactly(conf_dir, tmp_path):
    out = tmp_path / "bench"
    cfg = composed(conf_dir, out, "planners=[risk_rrt,bi_risk_rrt]", "pictures.snapshots=false", "pictures.bars=false")
    first = run_benchmark(cfg)
    assert first.ran == 4
    lines = (out / "results.jsonl").read_text().splitlines(keepends=True)
    # interrupted: one full line kept, the next one torn in the middle of its write
    (out / "results.jsonl").write_text(lines[0] + lines[1][: len(lines[1]) // 2])
    again = run_benchmark(cfg)
    assert again.ran == 3
    recs = load_results(out / "results.jsonl")
    assert len(recs) == 4 and len({r["key"] for r in recs}) == 4
    assert recs[0] == json.loads(lines[0])  # the kept run was not re-run
    before = {r["key"]: comparable(r) for r in first.records}
    after = {r["key"]: comparable(r) for r in recs}
    assert before == after  # deterministic budget: re-running gives identical runs
    # nothing left to do: a third call runs nothing, and re-runs one episode (exactly) for pictures
    pics = composed(conf_dir, out, "planners=[risk_rrt,bi_risk_rrt]", "pictures.snapshot_planner=bi_risk_rrt")
    assert run_benchmark(pics).ran == 0
    report = (out / "report.md").read_text()
    assert "re-ran map1/300/static/bi_risk_rrt/0: identical to the recorded run" in report
    assert (out / "pictures" / "search_bi_risk_rrt_map1_300_static_run0.png").exists()
    # more runs per cell only adds the new ones
    more = composed(
        conf_dir, out, "planners=[risk_rrt,bi_risk_rrt]", "runs=3", "pictures.snapshots=false", "pictures.bars=false"
    )
    assert run_benchmark(more).ran == 2


def test_resume_with_other_settings_is_refused(conf_dir, tmp_path):
    out = tmp_path / "bench"
    pics = ["pictures.snapshots=false", "pictures.bars=false", "pictures.trajectories=false"]
    run_benchmark(composed(conf_dir, out, "planners=[risk_rrt]", "runs=1", *pics))
    with pytest.raises(ValueError, match="differing: seed"):
        run_benchmark(composed(conf_dir, out, "planners=[risk_rrt]", "runs=1", "seed=5", *pics))
    res = run_benchmark(composed(conf_dir, out, "planners=[risk_rrt]", "runs=1", "seed=5", "resume=false", *pics))
    assert res.ran == 1 and len(load_results(out / "results.jsonl")) == 1


def test_worker_processes_give_the_same_runs(conf_dir, tmp_path):
    pics = ["pictures.snapshots=false", "pictures.bars=false", "pictures.trajectories=false"]
    one = run_benchmark(composed(conf_dir, tmp_path / "a", "planners=[risk_rrt,nmr_rrt]", *pics))
    two = run_benchmark(composed(conf_dir, tmp_path / "b", "planners=[risk_rrt,nmr_rrt]", "workers=2", *pics))
    assert {r["key"]: comparable(r) for r in one.records} == {r["key"]: comparable(r) for r in two.records}


@pytest.mark.parametrize(
    "override, message",
    [
        ("maps=[map9]", "unknown map name(s) ['map9']; valid: map1, map2, map3"),
        ("crowds=[dynamic7]", "unknown crowd name(s) ['dynamic7']; valid: static, dynamic1, dynamic2, dynamic3"),
        ("planners=[rrt_star]", "unknown planner name(s) ['rrt_star']; valid: risk_rrt, bi_risk_rrt"),
        ("budget=fast", "budget must be one of ['iterations', 'time'], got 'fast'"),
        ("+planner_configs.risk_rrt.speed=3", "unknown RiskRRTConfig field(s) ['speed']"),
        ("+robot.wmax=2", "unknown robot field(s) ['wmax']"),
        ("+robot.v_max=-1", "RobotModel.v_max must be > 0"),
        ("+prediction.sigma_growth=-0.1", "CrowdConfig.sigma_growth must be >= 0"),
        ("+prediction.pedestrian_radius=0.2", "prediction.pedestrian_radius is not a benchmark setting"),
    ],
)
def test_bad_settings_fail_before_any_work(conf_dir, tmp_path, override, message):
    out = tmp_path / "never"
    with pytest.raises(ValueError) as info:
        run_benchmark(composed(conf_dir, out, override))
    assert message in str(info.value)
    assert not out.exists()


def test_missing_model_fails_before_any_work(conf_dir, tmp_path):
    out = tmp_path / "never"
    cfg = composed(
        conf_dir, out, "planners=[namr_rrt]", "heuristic.kind=onnx", "heuristic.model_path=nowhere/model.onnx"
    )
    with pytest.raises(FileNotFoundError, match="nowhere/model.onnx"):
        run_benchmark(cfg)
    assert not out.exists()


def test_malformed_trajectory_file_names_the_line(conf_dir, tmp_path):
    data = tmp_path / "crowd.txt"
    data.write_text("0\t1\t1.0\t2.0\n10\t1\t1.1\t2.0\n20\t1\tx\t2.0\n")
    out = tmp_path / "never"
    cfg = composed(conf_dir, out, "+crowd@crowd_configs.eth=eth_ucy", f"crowd_configs.eth.path={data}", "crowds=[eth]")
    with pytest.raises(ValueError, match=r"crowd.txt:3: non-numeric"):
        run_benchmark(cfg)
    cfg["crowd_configs"]["eth"]["path"] = str(tmp_path / "missing.txt")
    with pytest.raises(FileNotFoundError, match="missing.txt"):
        run_benchmark(cfg)
    assert not out.exists()


def test_file_crowd_is_replayed(conf_dir, tmp_path):
    # one pedestrian standing on the robot's start: every run is an invalid start
    data = tmp_path / "crowd.txt"
    data.write_text("0\t7\t0.97\t0.97\n10\t7\t0.97\t0.97\n")
    cfg = composed(
        conf_dir,
        tmp_path / "b",
        "+crowd@crowd_configs.eth=eth_ucy",
        f"crowd_configs.eth.path={data}",
        "crowds=[eth]",
        "planners=[risk_rrt]",
        "runs=1",
        "pictures.snapshots=false",
    )
    res = run_benchmark(cfg)
    assert [r["outcome"] for r in res.records] == ["invalid_start"]
    assert "pedestrian 7" in res.records[0]["message"]


def test_cli_lists_valid_names_and_plugin_never_imports_hydra(repo_root):
    proc = subprocess.run(
        [sys.executable, "-m", "bench", "maps=[nowhere]"], cwd=repo_root, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 1
    assert proc.stderr.strip() == "bench: error: unknown map name(s) ['nowhere']; valid: map1, map2, map3"
    code = (
        "import sys, bench, bench.sim, bench.draw; assert 'hydra' not in sys.modules and 'omegaconf' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], cwd=repo_root, check=True, timeout=120)


def _children(pid: int) -> set[int]:
    """Pids whose parent is ``pid`` (from /proc)."""
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_workers_exit_when_the_sweep_process_is_killed(tmp_path):
    import signal
    import time

    cmd = [
        sys.executable,
        "-m",
        "bench",
        *[t for t in TINY if not t.startswith(("workers", "runs", "max_time"))],
        "runs=40",
        "max_time=30",
        "workers=2",
        "pictures.bars=false",
        "pictures.trajectories=false",
        "pictures.snapshots=false",
        f"out_dir={tmp_path / 'out'}",
    ]
    proc = subprocess.Popen(
        cmd, cwd=Path(__file__).resolve().parents[2], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + 60
        workers: set[int] = set()
        while time.monotonic() < deadline and len(workers) < 2:
            # the spawn start method adds a resource tracker beside the two workers
            workers = {
                p for p in _children(proc.pid) if "spawn_main" in Path(f"/proc/{p}/cmdline").read_text(errors="ignore")
            }
            time.sleep(0.2)
        assert len(workers) >= 2, "the sweep did not start its workers"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(_alive(p) for p in workers):
            time.sleep(0.2)
        assert not any(_alive(p) for p in workers), "workers outlived the killed sweep"
    finally:
        if proc.poll() is None:
            proc.kill()


SAFETY_FIELDS = {
    "contact_robot_moving",
    "contact_in_view_s",
    "contact_sudden",
    "contacts",
    "contacts_moving",
    "contacts_sudden",
    "min_gap_m",
    "near_time_s",
    "final_outcome",
    "final_time_s",
}


def test_sweep_among_people_records_safety_and_reports_paired_comparisons(conf_dir, tmp_path):
    pics = ["pictures.snapshots=false", "pictures.bars=false", "pictures.trajectories=false"]
    out = tmp_path / "people"
    # one run per cell: building a crowd takes seconds
    res = run_benchmark(
        composed(conf_dir, out, "planners=[risk_rrt,namr_rrt]", "crowds=[static,dynamic1]", "runs=1", *pics)
    )
    recs = load_results(out / "results.jsonl")
    assert res.ran == 4 and all(SAFETY_FIELDS <= set(r) for r in recs)
    for r in recs:
        if r["crowd"] == "static":
            assert r["min_gap_m"] is None and r["near_time_s"] == 0.0 and r["contacts"] == 0
        else:
            assert r["min_gap_m"] is not None and r["min_gap_m"] >= 0.0
        assert r["final_outcome"] == r["outcome"]  # the default mode ends at the first contact
        assert (r["contact_robot_moving"] is None) == (r["outcome"] != "collision_pedestrian")
    with (out / "summary.csv").open() as fh:
        assert {"contacts_moving", "contacts_at_rest", "contacts_sudden", "min_gap_mean", "near_time_mean"} <= set(
            next(csv.DictReader(fh))
        )
    report = (out / "report.md").read_text()
    assert report.count("Safety:") == 1 and "## Paired comparison (same crowd per run)" in report
    assert "| NAMR-RRT - Risk-RRT |" in report and "### NAMR-RRT's execution time and length" in report
    assert "an episode ends at the first contact" in report
    # continue_after_contact and the thresholds are sim settings (result settings: a resume with
    # other values is refused)
    cfg = bench_config_from_mapping(composed(conf_dir, out, "+sim.continue_after_contact=true", "+sim.rest_speed=0.2"))
    sim = EpisodeFactory(cfg).sim_config("risk_rrt")
    assert sim.continue_after_contact is True and sim.rest_speed == 0.2
    with pytest.raises(ValueError, match="differing: sim"):
        run_benchmark(
            composed(
                conf_dir,
                out,
                "planners=[risk_rrt,namr_rrt]",
                "crowds=[static,dynamic1]",
                "runs=1",
                "+sim.continue_after_contact=true",
                *pics,
            )
        )
    with pytest.raises(ValueError, match="SimConfig.continue_after_contact must be true or false"):
        run_benchmark(composed(conf_dir, tmp_path / "never", "+sim.continue_after_contact=3"))


def test_the_network_sees_where_the_robot_fits_when_told(conf_dir, tmp_path):
    from bench.episodes import Job

    small = {}
    for overrides, want in (
        (("heuristic.kind=onnx", "heuristic.robot_clearance=true"), None),
        (("heuristic.kind=onnx",), 0.0),
    ):
        factory = EpisodeFactory(bench_config_from_mapping(composed(conf_dir, tmp_path, *overrides)))
        job = Job("map1", 300, "static", 0, "namr_rrt")
        sc = factory.scenario("map1", 300, 0)
        h = factory.heuristic(job, sc.map)
        try:
            assert h.clearance_m == (factory.robot.radius if want is None else want)
            assert h.occupancy_map is sc.map  # results are snapped and checked on the map itself
            small[want] = h.free_small.copy()
        finally:
            h.close()
    # the network's grid: without the cells nearer an obstacle than the robot's radius
    assert (small[None] <= small[0.0]).all() and small[None].sum() < 0.9 * small[0.0].sum()
    with initialize_config_dir(config_dir=str(conf_dir), version_base=None):
        paper = OmegaConf.to_container(compose("bench", overrides=["experiment=paper"]), resolve=True)
    assert paper["heuristic"]["robot_clearance"] is False  # type: ignore[index]
