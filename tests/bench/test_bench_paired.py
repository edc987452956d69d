"""Safety aggregates and paired statistics of bench.metrics on hand-computed numbers, and their
place in summary.csv and report.md."""

from __future__ import annotations

import csv
import math

import pytest

from bench.metrics import (
    PairedDiff,
    aggregate,
    dynamic_groups,
    has_people,
    paired,
    paired_comparisons,
    paired_difference,
    run_contacts,
    standing,
)
from bench.report import render_report, write_summary_csv

G = ("map1", 300, "dynamic2")


def rec(planner, run, outcome="reached", t=0.0, length=0.0, crowd="dynamic2", **extra):
    r = {
        "map": "map1",
        "size": 300,
        "crowd": crowd,
        "planner": planner,
        "run": run,
        "outcome": outcome,
        "success": outcome == "reached",
        "execution_time_s": t,
        "trajectory_length_m": length,
        "cycles": 5,
        "compute_mean_s": 0.01,
        "compute_p95_s": 0.02,
        "compute_max_s": 0.03,
        "shortest_path_m": 10.0,
        "v_max": 1.0,
    }
    r.update(extra)
    return r


def test_paired_difference_by_hand():
    d = paired_difference([3.0, 5.0, 10.0], [1.0, 2.0, 4.0])  # differences 2, 3, 6
    assert d.n == 3 and d.mean == pytest.approx(11 / 3)
    # sd (ddof 1) = sqrt(((2-11/3)^2 + (3-11/3)^2 + (6-11/3)^2) / 2) = sqrt(13/3); se = sd / sqrt(3)
    assert d.se == pytest.approx(math.sqrt(13 / 3) / math.sqrt(3))
    assert d.se == pytest.approx(1.2019, abs=1e-4) and d.clear  # 3.667 > 2 x 1.202
    e = paired_difference([1.0, 0.0, 3.0, 5.0], [0.0, 1.0, 1.0, 5.0])  # 1, -1, 2, 0
    assert e.mean == 0.5 and e.se == pytest.approx(math.sqrt(5 / 3) / 2) and not e.clear  # 0.5 < 2 x 0.645
    one = paired_difference([4.0], [1.0])
    assert one.n == 1 and one.mean == 3.0 and math.isnan(one.se) and not one.clear
    none = paired_difference([], [])
    assert none.n == 0 and math.isnan(none.mean) and not none.clear
    assert paired_difference([2.0, 2.0], [1.0, 1.0]) == PairedDiff(2, 1.0, 0.0)
    assert paired_difference([2.0, 2.0], [1.0, 1.0]).clear  # every run 1 better: no noise at all
    with pytest.raises(ValueError, match="same length"):
        paired_difference([1.0], [1.0, 2.0])


def three_planners():
    """NAMR-RRT, NMR-RRT and Risk-RRT over the same 4 runs (2 = a pedestrian collision for two of them)."""
    namr = [
        rec("namr_rrt", 0, t=20, length=10),
        rec("namr_rrt", 1, t=30, length=14),
        rec("namr_rrt", 2, "collision_pedestrian", 5, 2),
        rec("namr_rrt", 3, t=26, length=11),
    ]
    risk = [
        rec("risk_rrt", 0, t=24, length=11),
        rec("risk_rrt", 1, "collision_pedestrian", 8, 3),
        rec("risk_rrt", 2, t=40, length=20),
        rec("risk_rrt", 3, t=30, length=13),
    ]
    nmr = [
        rec("nmr_rrt", 0, t=19, length=9),
        rec("nmr_rrt", 1, t=22, length=13),
        rec("nmr_rrt", 2, "timeout", 720, 30),
        rec("nmr_rrt", 3, t=27, length=10),
    ]
    return namr + risk + nmr


def test_paired_runs_by_hand():
    by_run = {p: {r["run"]: r for r in three_planners() if r["planner"] == p} for p in ("namr_rrt", "risk_rrt")}
    a, b = by_run["namr_rrt"], by_run["risk_rrt"]
    s = paired(a, b, "success")  # 1,1,0,1 - 1,0,1,1 = 0, 1, -1, 0
    assert (s.n, s.mean) == (4, 0.0) and s.se == pytest.approx(math.sqrt(2 / 3) / 2)
    t = paired(a, b, "time")  # both reached in runs 0 and 3: -4, -4
    assert (t.n, t.mean, t.se) == (2, -4.0, 0.0) and t.clear
    length = paired(a, b, "length")  # -1, -2
    assert (length.n, length.mean) == (2, -1.5) and length.se == pytest.approx(0.5) and length.clear
    # a run one planner lacks is left out
    del b[0]
    assert paired(a, b, "success").n == 3 and paired(a, b, "time").n == 1
    with pytest.raises(ValueError, match="metric"):
        paired(a, b, "speed")


def test_paired_comparisons_cover_every_pair_in_the_papers_order():
    comps = paired_comparisons(three_planners())
    assert [(c.a, c.b) for c in comps] == [("namr_rrt", "nmr_rrt"), ("namr_rrt", "risk_rrt"), ("nmr_rrt", "risk_rrt")]
    nmr_risk = comps[2]  # both reached in runs 0 and 3: time -5, -3 (sd sqrt(2), se 1)
    assert nmr_risk.group == G and nmr_risk.time.mean == -4.0 and nmr_risk.time.se == pytest.approx(1.0)
    assert nmr_risk.time.clear  # 4 > 2 x 1
    assert paired_comparisons(three_planners(), groups=[("map9", 300, "dynamic2")]) == []


def test_namr_standing_lowest_within_above_undecided():
    records = three_planners()
    # time means over successes: NMR 22.67 < NAMR 25.33 < Risk 31.33; NAMR - NMR over runs 0, 1, 3:
    # 1, 8, -1: mean 2.667, sd sqrt(67/3), se 2.729 -> within one paired SE
    t = standing(records, G, "time")
    assert (t.verdict, t.best) == ("within", "nmr_rrt")
    assert t.value == pytest.approx(76 / 3) and t.best_value == pytest.approx(68 / 3)
    assert (
        t.diff is not None
        and t.diff.mean == pytest.approx(8 / 3)
        and t.diff.se == pytest.approx(math.sqrt(67 / 3) / math.sqrt(3))
    )
    # length: NMR 10.67 < NAMR 11.67; differences 1, 1, 1: se 0 -> above
    ln = standing(records, G, "length")
    assert (ln.verdict, ln.best, ln.diff) == ("above", "nmr_rrt", PairedDiff(3, 1.0, 0.0))
    # without NMR-RRT NAMR-RRT is the lowest on both
    no_nmr = [r for r in records if r["planner"] != "nmr_rrt"]
    assert standing(no_nmr, G, "time").verdict == "lowest" and standing(no_nmr, G, "length").diff is None
    # a tie counts as lowest
    tie = [rec("namr_rrt", 0, t=10, length=5), rec("risk_rrt", 0, t=10, length=4)]
    assert standing(tie, G, "time").verdict == "lowest" and standing(tie, G, "length").verdict == "undecided"
    fails = [rec("namr_rrt", 0, "timeout", 720, 9), rec("risk_rrt", 0, t=10, length=4)]
    assert standing(fails, G, "time").verdict == "no success"
    with pytest.raises(ValueError, match="time or length"):
        standing(records, G, "success")


def test_contacts_moving_at_rest_sudden_and_gaps_per_cell():
    records = [
        rec(
            "risk_rrt",
            0,
            "collision_pedestrian",
            5,
            2,
            contacts=1,
            contacts_moving=1,
            contacts_sudden=0,
            contact_robot_moving=True,
            contact_speed_mps=0.6,
            min_gap_m=0.0,
            near_time_s=2.0,
        ),
        rec(
            "risk_rrt",
            1,
            "collision_pedestrian",
            6,
            2,
            contacts=1,
            contacts_moving=0,
            contacts_sudden=1,
            contact_robot_moving=False,
            contact_speed_mps=0.0,
            min_gap_m=0.0,
            near_time_s=1.0,
        ),
        rec(
            "risk_rrt",
            2,
            "reached",
            20,
            12,
            contacts=0,
            contacts_moving=0,
            contacts_sudden=0,
            min_gap_m=0.4,
            near_time_s=3.0,
        ),
        rec(
            "risk_rrt",
            3,
            "reached",
            22,
            12,
            contacts=0,
            contacts_moving=0,
            contacts_sudden=0,
            min_gap_m=0.8,
            near_time_s=0.0,
        ),
        # continue_after_contact: 3 contacts in one run, 2 with the robot moving, 1 sudden; outcome stays
        rec(
            "risk_rrt",
            4,
            "collision_pedestrian",
            7,
            3,
            contacts=3,
            contacts_moving=2,
            contacts_sudden=1,
            contact_robot_moving=True,
            contact_speed_mps=0.5,
            min_gap_m=0.0,
            near_time_s=4.0,
        ),
    ]
    s = aggregate(records)[(*G, "risk_rrt")]
    assert (s.contacts, s.contacts_moving, s.contacts_at_rest, s.contacts_sudden, s.contact_runs) == (5, 3, 2, 2, 3)
    assert s.stopped_contacts == 1  # the existing count (outcome with the robot below 0.1 m/s) is kept
    assert s.min_gap_mean == pytest.approx(1.2 / 5) and s.min_gap_success_mean == pytest.approx(0.6)
    assert s.near_time_mean == pytest.approx(2.0) and s.near_time_success_mean == pytest.approx(1.5)


def test_records_older_than_the_safety_fields_still_count():
    old = [
        rec("risk_rrt", 0, "collision_pedestrian", 5, 2, contact_speed_mps=0.05),
        rec("risk_rrt", 1, "collision_pedestrian", 5, 2, contact_speed_mps=0.5),
        rec("risk_rrt", 2, "reached", 20, 12, tree_size_mean=None),
    ]
    assert [run_contacts(r) for r in old] == [(1, 0, 0), (1, 1, 0), (0, 0, 0)]
    s = aggregate(old)[(*G, "risk_rrt")]
    assert (s.contacts, s.contacts_moving, s.contacts_at_rest) == (2, 1, 1)
    assert math.isnan(s.min_gap_mean) and math.isnan(s.near_time_mean) and math.isnan(s.tree_size_mean)


def test_dynamic_groups_are_the_ones_that_met_people():
    static = [rec("risk_rrt", 0, crowd="static", min_gap_m=None), rec("namr_rrt", 0, crowd="static", min_gap_m=None)]
    people = [rec("risk_rrt", 0, min_gap_m=0.7), rec("namr_rrt", 0, min_gap_m=None)]
    assert dynamic_groups(static + people) == [G]
    assert not has_people(static) and has_people(people)
    # records without min_gap_m (older sweeps): by the crowd's name, or a pedestrian collision
    assert not has_people([rec("risk_rrt", 0, crowd="static")]) and has_people([rec("risk_rrt", 0)])
    assert has_people([rec("risk_rrt", 0, "collision_pedestrian", crowd="static")])


def test_summary_and_report_show_safety_and_the_paired_comparison(tmp_path):
    records = three_planners() + [
        rec(p, 0, crowd="static", t=15, length=9, min_gap_m=None) for p in ("namr_rrt", "risk_rrt")
    ]
    for r in records:
        if r["crowd"] == "dynamic2":
            r.update(
                min_gap_m=0.0 if r["outcome"] == "collision_pedestrian" else 0.5,
                near_time_s=1.0,
                contacts=int(r["outcome"] == "collision_pedestrian"),
                contacts_moving=int(r["outcome"] == "collision_pedestrian"),
                contacts_sudden=0,
            )
    stats = aggregate(records)
    with write_summary_csv(stats, tmp_path / "summary.csv").open() as fh:
        rows = {(r["crowd"], r["planner"]): r for r in csv.DictReader(fh)}
    risk = rows[("dynamic2", "risk_rrt")]
    assert (risk["contacts"], risk["contacts_moving"], risk["contacts_at_rest"], risk["contacts_sudden"]) == (
        "1",
        "1",
        "0",
        "0",
    )
    assert float(risk["min_gap_mean"]) == pytest.approx(0.375) and float(risk["near_time_mean"]) == 1.0
    assert rows[("static", "risk_rrt")]["min_gap_mean"] == ""  # nobody there: no gap

    text = render_report(stats, records=records, thresholds={"short_view_s": 0.5})
    assert text.count("Safety:") == 1  # only the group with people gets a safety table
    assert "| Risk-RRT | 75% (3/4) | 1 (1) | 1 / 0 | 0 | 0.38 / 0.50 | 1.0 / 1.0 |" in text
    assert "in view < 0.5 s" in text and "time within 0.5 m" in text
    assert "## Paired comparison (same crowd per run)" in text
    assert "### map1, 300 px, crowd static" in text.split("## Paired comparison")[0]
    paired_part = text.split("## Paired comparison")[1].split("## Against the targets")[0]
    assert "crowd static" not in paired_part  # no paired table for the group without people
    assert "| NAMR-RRT - Risk-RRT | +0 pp ± 41 pp (4) | -4.0 ± 0.0 (2) * | -1.50 ± 0.50 (2) * |" in paired_part
    assert "| NMR-RRT - Risk-RRT | +0 pp ± 41 pp (4) | -4.0 ± 1.0 (2) * | -2.50 ± 0.50 (2) * |" in paired_part
    assert (
        "| map1, 300 px, crowd dynamic2 | within: +2.7 s ± 2.7 s (3) vs NMR-RRT | above: +1.00 m ± 0.00 m (3) * vs NMR-RRT |"
        in paired_part
    )
    # without records (an older caller): the report still renders, with no paired section
    assert "## Paired comparison" not in render_report(stats)
