"""Issue 11's targets on hand-made cells (bench/targets.py) and their table in report.md."""

from __future__ import annotations

from bench.metrics import aggregate
from bench.report import render_report
from bench.targets import check_targets


def rec(planner, run, crowd, outcome="reached", t=20.0, length=20.0, moving=0, map_name="map1"):
    contact = outcome == "collision_pedestrian"
    return {
        "map": map_name,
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
        "contacts": int(contact),
        "contacts_moving": moving,
        "contacts_sudden": 0,
        "contact_speed_mps": (0.5 if moving else 0.0) if contact else None,
    }


def sweep():
    """20 runs per cell. NAMR-RRT: every static and Dynamic-1 run reached (Dynamic-1 faster than
    Risk-RRT), 18 of 20 on Dynamic-2 (one contact with the robot moving, one at rest), each
    reached Dynamic-2 run 1 m longer than Risk-RRT's. Risk-RRT: two Dynamic-1 runs end in a
    contact with the robot moving (10 %)."""
    out = []
    for run in range(20):
        out += [rec("namr_rrt", run, "static"), rec("risk_rrt", run, "static")]
        out.append(rec("namr_rrt", run, "dynamic1", t=20.0))
        risk_d1 = "collision_pedestrian" if run in (3, 7) else "reached"
        out.append(rec("risk_rrt", run, "dynamic1", risk_d1, t=25.0 + run % 2, moving=int(run in (3, 7))))
        d2 = "collision_pedestrian" if run < 2 else "reached"
        out.append(rec("namr_rrt", run, "dynamic2", d2, moving=int(run == 0), length=21.0 + run % 3))
        out.append(rec("risk_rrt", run, "dynamic2", length=20.0 + run % 3))
    return out


def by_target(checks):
    return {(c.group[2], c.target): c for c in checks}


def test_targets_met_and_missed_by_how_much():
    records = sweep()
    checks = by_target(check_targets(aggregate(records), records))
    assert checks[("static", "success")].met and checks[("static", "success")].measured == "100 % (20/20)"
    assert checks[("dynamic1", "success")].met  # 100 % >= 98 %
    d2 = checks[("dynamic2", "success")]
    assert not d2.met and d2.measured == "90 % (18/20)" and d2.shortfall == "5 pp short"
    # moving contacts: the worst planner of the cell counts
    m1 = checks[("dynamic1", "moving contacts")]
    assert not m1.met and m1.measured == "worst Risk-RRT: 10 % of 20 runs" and m1.shortfall == "9 pp over"
    m2 = checks[("dynamic2", "moving contacts")]
    assert not m2.met and m2.measured.startswith("worst NAMR-RRT: 5 %")
    # time and length: NAMR-RRT lowest on Dynamic-1, 1 m longer than Risk-RRT on Dynamic-2 (paired, no spread)
    assert checks[("dynamic1", "time")].met and checks[("dynamic1", "time")].measured == "lowest (20.0 s)"
    length = checks[("dynamic2", "length")]
    assert not length.met and length.measured.startswith("above: +1.00 ± 0.00 m vs Risk-RRT (18 pairs)")
    assert ("static", "moving contacts") not in checks and ("static", "time") not in checks
    calm = [r for r in records if r["crowd"] == "dynamic1" and r["run"] not in (3, 7)]
    none = by_target(check_targets(aggregate(calm), calm))[("dynamic1", "moving contacts")]
    assert none.met and none.measured == "none in 2 planner(s) x 18 runs"


def test_a_planner_that_never_reaches_and_cells_without_namr():
    records = [rec("namr_rrt", r, "dynamic3", "collision_pedestrian") for r in range(3)] + [
        rec("risk_rrt", r, "dynamic3") for r in range(3)
    ]
    checks = by_target(check_targets(aggregate(records), records))
    assert checks[("dynamic3", "time")].measured == "no success" and not checks[("dynamic3", "time")].met
    assert checks[("dynamic3", "success")].shortfall == "90 pp short"
    only_risk = [r for r in records if r["planner"] == "risk_rrt"]
    left = by_target(check_targets(aggregate(only_risk), only_risk))
    assert set(left) == {("dynamic3", "moving contacts")}  # no NAMR-RRT cells: nothing of its own to check


def test_report_lists_the_targets_and_flags_few_runs():
    records = sweep()
    text = render_report(aggregate(records), records=records)
    part = text.split("## Against the targets (issue 11)")[1]
    assert "| map1, 300 px, crowd dynamic2 | success | >= 95 % | 90 % (18/20) | **no** | 5 pp short |" in part
    assert "stated for 20 runs per cell" not in part
    few = [r for r in records if r["run"] < 5]
    assert "Not checked: the targets are stated for 20 runs per cell, this run has at most 5." in render_report(
        aggregate(few), records=few
    )
