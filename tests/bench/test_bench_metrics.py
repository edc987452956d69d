"""Per-cell statistics, bound ratios and the paper-ordering check on hand-made records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.episodes import derive_seed, shortest_path_length
from bench.metrics import aggregate, ordering_inversions
from bench.report import render_report
from plugin.world.occupancy import OccupancyMap


def rec(planner, outcome, t=0.0, length=0.0, crowd="static", run=0, bound=10.0):
    return {
        "map": "map1",
        "size": 300,
        "crowd": crowd,
        "planner": planner,
        "run": run,
        "outcome": outcome,
        "execution_time_s": t,
        "trajectory_length_m": length,
        "cycles": 5,
        "compute_mean_s": 0.01,
        "compute_p95_s": 0.02,
        "compute_max_s": 0.03,
        "shortest_path_m": bound,
        "v_max": 1.0,
        "tree_size_mean": 100.0,
        "inference_count": 2,
    }


def test_means_and_stds_are_over_successes_only():
    records = [
        rec("namr_rrt", "reached", 20.0, 12.0),
        rec("namr_rrt", "reached", 30.0, 14.0, run=1),
        rec("namr_rrt", "timeout", 720.0, 80.0, run=2),
        rec("namr_rrt", "collision_pedestrian", 3.0, 1.0, run=3),
    ]
    s = aggregate(records)[("map1", 300, "static", "namr_rrt")]
    assert (s.runs, s.successes, s.success_rate) == (4, 2, 0.5)
    assert (s.time_mean, s.time_std) == (25.0, 5.0)
    assert (s.length_mean, s.length_std) == (13.0, 1.0)
    assert s.length_ratio == pytest.approx(1.3)
    assert s.time_ratio == pytest.approx(2.5)  # 25 s over (10 m / 1 m/s)
    assert s.outcomes == {"collision_pedestrian": 1, "reached": 2, "timeout": 1}


def test_pedestrian_contacts_with_the_robot_stopped_are_counted_and_reported():
    records = [rec("risk_rrt", "collision_pedestrian", 5.0, 2.0, run=k) for k in range(3)]
    for r, speed in zip(records, (0.0, 0.05, 0.8)):
        r["contact_speed_mps"] = speed
    records.append(rec("risk_rrt", "collision_obstacle", 5.0, 2.0, run=3) | {"contact_speed_mps": 0.0})
    records.append(rec("risk_rrt", "reached", 20.0, 12.0, run=4) | {"contact_speed_mps": None})
    stats = aggregate(records)
    assert stats[("map1", 300, "static", "risk_rrt")].stopped_contacts == 2
    assert "collision_pedestrian 3 (2 robot stopped)" in render_report(stats)


def test_no_success_gives_nan_not_zero():
    s = aggregate([rec("risk_rrt", "timeout", 720.0, 50.0)])[("map1", 300, "static", "risk_rrt")]
    assert s.success_rate == 0.0 and math.isnan(s.time_mean) and math.isnan(s.length_ratio)


def test_ordering_inversions_follow_the_papers_claim():
    records = []
    # claimed order NAMR > NMR > Multi > Bi > Risk; here NMR beats NAMR clearly on time, and
    # Bi-Risk-RRT ties Risk-RRT on success (a strict claim: a tie counts, within noise)
    times = {
        "namr_rrt": [40, 41, 42, 43],
        "nmr_rrt": [20, 21, 22, 23],
        "multi_risk_rrt": [50, 51, 52, 53],
        "bi_risk_rrt": [60, 61, 62, 63],
        "risk_rrt": [70, 71, 72, 73],
    }
    for p, ts in times.items():
        for i, t in enumerate(ts):
            records.append(rec(p, "reached", float(t), float(t) / 2, run=i))
    invs = ordering_inversions(aggregate(records))
    got = {(i.metric, i.claimed_better, i.claimed_worse, i.clear) for i in invs}
    pairs = [
        ("namr_rrt", "nmr_rrt"),
        ("namr_rrt", "multi_risk_rrt"),
        ("namr_rrt", "bi_risk_rrt"),
        ("namr_rrt", "risk_rrt"),
        ("nmr_rrt", "multi_risk_rrt"),
        ("nmr_rrt", "bi_risk_rrt"),
        ("nmr_rrt", "risk_rrt"),
        ("multi_risk_rrt", "bi_risk_rrt"),
        ("multi_risk_rrt", "risk_rrt"),
        ("bi_risk_rrt", "risk_rrt"),
    ]
    expected = {("success", a, b, False) for a, b in pairs}  # all succeed: every pair ties
    expected |= {("time", "namr_rrt", "nmr_rrt", True), ("length", "namr_rrt", "nmr_rrt", True)}
    assert got == expected
    text = render_report(aggregate(records))
    assert "NAMR-RRT 41.50 vs NMR-RRT 21.50 (clear)" in text
    assert "contradicted by 12 planner pairs" in text
    assert "- success: all planners tie at 100%" in text


def test_a_planner_without_success_loses_on_time_and_length():
    records = [rec("namr_rrt", "timeout", 720.0, 9.0), rec("risk_rrt", "reached", 30.0, 20.0)]
    invs = ordering_inversions(aggregate(records))
    assert {(i.metric, i.clear) for i in invs} == {("success", True), ("time", True), ("length", True)}


def test_shortest_path_length_is_the_octile_cost_at_the_clearance():
    free = np.ones((40, 60), bool)
    free[0:30, 30] = False  # a wall from the top, gap at the bottom rows 30-39
    m = OccupancyMap(free, resolution=0.1)
    start, goal = m.grid_to_world(np.array([10.0, 5.0])), m.grid_to_world(np.array([50.0, 5.0]))
    plain = shortest_path_length(m, start, goal, 0.0)
    wider = shortest_path_length(m, start, goal, 0.3)
    assert plain is not None and wider is not None
    assert plain >= 0.1 * (2 * math.hypot(20, 25) - 1)  # around the wall's end, at least the two legs
    assert wider > plain
    assert shortest_path_length(m, start, goal, 0.6) is None  # the 1 m gap closes for a 0.6 m clearance


def test_derived_seeds_are_stable_and_distinct():
    a = derive_seed(0, "crowd", "map1", 300, "dynamic1", 0)
    assert a == derive_seed(0, "crowd", "map1", 300, "dynamic1", 0)
    assert (
        len(
            {
                a,
                derive_seed(0, "crowd", "map1", 300, "dynamic1", 1),
                derive_seed(1, "crowd", "map1", 300, "dynamic1", 0),
            }
        )
        == 3
    )
    assert 0 <= a < 2**63
