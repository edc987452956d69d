"""studies.budget_curves: the family maps are real image files the benchmark reads, and the table
counts what the records say."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from plugin.world.occupancy import OccupancyMap
from studies.budget_curves import family_map_configs, table
from studies.family_maps import RESOLUTION, family_problem


def test_family_maps_are_written_as_images_the_benchmark_can_read(tmp_path: Path) -> None:
    configs = family_map_configs(tmp_path, ["maze"], [300], 1)
    assert list(configs) == ["maze0_300"]
    spec = configs["maze0_300"]
    occ = OccupancyMap.from_image(spec["path"], resolution=RESOLUTION)
    want, start, goal = family_problem("maze", 0, 300)
    np.testing.assert_array_equal(occ.free, want.free)
    assert spec["start"] == [float(v) for v in start] and spec["goal"] == [float(v) for v in goal]


def test_the_table_counts_successes_and_medians_per_budget(tmp_path: Path) -> None:
    def write(budget: int, part: str, rows: list[dict]) -> None:
        path = tmp_path / f"b{budget}" / part / "results.jsonl"
        path.parent.mkdir(parents=True)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))

    def rec(m: str, size: int, ok: bool, t: float, length: float) -> dict:
        return {
            "map": m,
            "size": size,
            "planner": "risk_rrt",
            "success": ok,
            "final_time_s": t,
            "trajectory_length_m": length,
            "shortest_path_m": 10.0,
        }

    write(10, "paper", [rec("map1", 300, True, 20.0, 12.0), rec("map1", 300, False, 720.0, 3.0)])
    write(150, "paper", [rec("map1", 300, True, 18.0, 11.0), rec("map1", 300, True, 22.0, 13.0)])
    write(150, "families", [rec("rooms0_600", 300, True, 30.0, 15.0), rec("rooms1_600", 300, True, 40.0, 17.0)])
    text = table(tmp_path, [10, 150], ["risk_rrt"])
    rows = {line.split(" | ")[0].lstrip("| "): line for line in text.splitlines()[2:]}
    assert rows["map1 300"].endswith("| 1/2 / 20.0 / 1.20 | 2/2 / 20.0 / 1.20 |")
    assert rows["rooms 600"].endswith("| - | 2/2 / 35.0 / 1.60 |")


def test_the_family_oneshot_summary_pairs_namr_with_multi_run_by_run() -> None:
    from studies.family_oneshot import summary

    def rec(planner: str, m: str, run: int, it: int, solved: bool = True) -> dict:
        return {"planner": planner, "map": m, "run": run, "iterations": it, "solved": solved}

    rows = [rec("multi_risk_rrt", "rooms0_600", 0, 1000), rec("namr_rrt", "rooms0_600", 0, 400)]
    rows += [rec("multi_risk_rrt", "rooms1_600", 0, 2000), rec("namr_rrt", "rooms1_600", 0, 1200, solved=False)]
    text = summary(rows)
    namr = next(line for line in text.splitlines() if "| namr_rrt |" in line)
    assert namr == "| rooms | namr_rrt | 1/2 | 800 | 0.50 (2 pairs) |"  # ratios 0.4 and 0.6


def test_paired_lists_where_namr_rrt_is_worse_beyond_one_se(tmp_path: Path) -> None:
    from studies.budget_curves import paired

    def row(planner: str, run: int, ok: bool, t: float, length: float) -> str:
        r = {"map": "map1", "size": 300, "run": run, "planner": planner, "success": ok}
        return json.dumps({**r, "final_time_s": t, "trajectory_length_m": length}) + "\n"

    path = tmp_path / "b25" / "paper" / "results.jsonl"
    path.parent.mkdir(parents=True)
    # NAMR-RRT: runs 0 and 1 reached (20.0 s / 10.0 m, 20.1 s / 10.2 m), run 2 not. Risk-RRT is
    # faster and shorter in both pairs (18 s, 9 m) and reached run 2 too, a success difference of
    # -1/3 +- 1/3 (within one SE). Bi-Risk-RRT is slower; Multi-Risk-RRT reached nothing.
    lines = [
        row("namr_rrt", 0, True, 20.0, 10.0),
        row("namr_rrt", 1, True, 20.1, 10.2),
        row("namr_rrt", 2, False, 0, 0),
    ]
    lines += [row("risk_rrt", k, True, 18.0, 9.0) for k in range(3)]
    lines += [row("bi_risk_rrt", k, True, 25.0, 12.0) for k in range(3)]
    lines += [row("multi_risk_rrt", k, False, 0, 0) for k in range(3)]
    path.write_text("".join(lines))
    text = paired(tmp_path, [25]).splitlines()
    assert text[0] == "namr_rrt worse than another planner beyond one paired SE: 1 of 3"
    assert text[1:] == [
        "- Map-1/2/3 300, 25 it, against risk_rrt: final_time_s +2.05 ± 0.05 s (2 pairs); "
        "trajectory_length_m +1.10 ± 0.10 m (2 pairs)"
    ]
