"""``python -m bench.compare``: identical runs pass, a changed or missing run fails."""

from __future__ import annotations

import json
from pathlib import Path

from bench.compare import main


def _write(path: Path, rows: list[dict]) -> Path:
    path.mkdir()
    (path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


ROW = {
    "key": "map1/300/static/risk_rrt/0",
    "outcome": "reached",
    "execution_time_s": 27.9,
    "trajectory_length_m": 27.3,
    "cycles": 140,
    "wall_s": 2.0,
}


def test_identical_runs_pass_and_timing_fields_are_ignored(tmp_path, capsys):
    a = _write(tmp_path / "a", [ROW])
    b = _write(tmp_path / "b", [dict(ROW, wall_s=3.5)])
    assert main([str(a), str(b)]) == 0
    assert "1 of 1 runs identical" in capsys.readouterr().out


def test_a_changed_or_missing_run_fails(tmp_path, capsys):
    a = _write(tmp_path / "a", [ROW, dict(ROW, key="k2")])
    b = _write(tmp_path / "b", [dict(ROW, cycles=141)])
    assert main([str(a / "results.jsonl"), str(b)]) == 1
    out = capsys.readouterr().out
    assert "cycles 140 -> 141" in out and "k2: only in before" in out


def test_paired_differences_of_two_settings_from_gzipped_records(tmp_path, capsys):
    import gzip

    def run(i: int, success: bool, moving: bool | None) -> dict:
        return {
            "key": f"map1/300/dynamic2/namr_rrt/{i}",
            "planner": "namr_rrt",
            "success": success,
            "contact_robot_moving": moving,
        }

    before = [run(0, False, True), run(1, False, True), run(2, True, None), run(3, False, False)]
    after = [run(0, False, False), run(1, True, None), run(2, True, None), run(3, False, False), run(4, True, None)]
    paths = []
    for name, rows in (("before", before), ("after", after)):
        path = tmp_path / f"{name}.jsonl.gz"
        with gzip.open(path, "wt") as fh:
            fh.write("".join(json.dumps(r) + "\n" for r in rows))
        paths.append(str(path))
    assert main([*paths, "--paired"]) == 0
    out = capsys.readouterr().out
    # run 4 has no partner; success diffs (0, 1, 0, 0): +25.0 ± 25.0 pp; moving (-1, -1, 0, 0): -50.0 ± 28.9
    assert "success, all: after - before +25.0 ± 25.0 pp over 4 paired runs (1 -> 2; +1 / -0 runs)" in out
    assert (
        "contact with the robot moving, namr_rrt: after - before -50.0 ± 28.9 pp over 4 paired runs (2 -> 0; +0 / -2 runs)"
        in out
    )


def test_paired_by_scene_reads_each_recording_apart(tmp_path, capsys):
    def run(i: int, scene: str, success: bool) -> dict:
        return {
            "key": f"map1/300/recorded2/risk_rrt/{i}",
            "planner": "risk_rrt",
            "crowd": "recorded2",
            "map": "map1",
            "success": success,
            "contact_robot_moving": False,
            "recorded_crowd": {"file": scene},
        }

    before = [run(0, "a.txt", False), run(1, "a.txt", False), run(2, "b.txt", True)]
    after = [run(0, "a.txt", True), run(1, "a.txt", False), run(2, "b.txt", False)]
    paths = [str(_write(tmp_path / "before", before)), str(_write(tmp_path / "after", after))]
    assert main([*paths, "--paired", "--by", "scene"]) == 0
    out = capsys.readouterr().out
    assert "success, risk_rrt, a.txt: after - before +50.0 ± 50.0 pp over 2 paired runs (0 -> 1; +1 / -0 runs)" in out
    assert "success, risk_rrt, b.txt: after - before -100.0 ± nan pp over 1 paired runs (1 -> 0; +0 / -1 runs)" in out
    assert "success, all: after - before +0.0 ± 57.7 pp over 3 paired runs (1 -> 1; +1 / -1 runs)" in out


def test_paired_time_and_length_over_the_runs_both_reached(tmp_path, capsys):
    def run(i: int, success: bool, time_s: float, length: float) -> dict:
        return {
            "key": f"map1/300/static/risk_rrt/{i}",
            "planner": "risk_rrt",
            "success": success,
            "execution_time_s": time_s,
            "trajectory_length_m": length,
        }

    before = [run(0, True, 20.0, 10.0), run(1, True, 30.0, 12.0), run(2, False, 99.0, 50.0)]
    after = [run(0, True, 21.0, 10.5), run(1, True, 33.0, 12.5), run(2, True, 25.0, 11.0)]
    paths = [str(_write(tmp_path / "before", before)), str(_write(tmp_path / "after", after))]
    assert main([*paths, "--paired"]) == 0
    out = capsys.readouterr().out
    # run 2 is left out (reached on one side only): time diffs (1, 3), length diffs (0.5, 0.5)
    assert "time to goal, risk_rrt: after - before +2.00 ± 1.00 s over 2 runs both reached" in out
    assert "trajectory length, all: after - before +0.50 ± 0.00 m over 2 runs both reached" in out


def test_paired_one_shot_records_compare_their_iterations(tmp_path, capsys):
    def run(i: int, iterations: int) -> dict:
        return {
            "key": f"rooms0_600/300/static/namr_rrt/{i}",
            "planner": "namr_rrt",
            "success": True,
            "iterations": iterations,
        }

    a = _write(tmp_path / "a", [run(0, 1000), run(1, 4000), run(2, 20000)])
    b = _write(tmp_path / "b", [run(0, 1000), run(1, 2000), run(2, 5000)])
    assert main([str(a), str(b), "--paired"]) == 0
    # ratios 1, 0.5, 0.25: median 0.5; differences 0, -2000, -15000: mean -5667, SE 8144 / sqrt(3) = 4702
    assert (
        "iterations, namr_rrt: median of paired ratios after / before 0.50, after - before -5667 ± 4702 over 3 paired runs"
        in capsys.readouterr().out
    )
