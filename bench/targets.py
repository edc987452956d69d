"""Issue 11's targets, checked on a sweep's cells: met, or missed by how much.

The targets (for NAMR-RRT, per map, 20 runs per cell, 300 px, the default crowds):

* success >= :data:`SUCCESS_TARGETS` of the crowd: 100 % static, 98 / 95 / 90 % with 6 / 12 / 20
  people (``dynamic1/2/3``), 80 % on the replay crowd of 12 (``replay2``);
* contacts with the robot moving in at most :data:`MOVING_CONTACT_MAX` of the runs of every
  cell with people (``dynamic1/2/3``), whichever planner;
* NAMR-RRT's mean execution time and trajectory length the lowest of the group, or within the
  paired standard error of the lowest (:func:`bench.metrics.standing`), in every dynamic group.

:func:`check_targets` returns one :class:`TargetCheck` per target and group present in the
records; :func:`bench.report.render_report` prints them. The checks say nothing about why a
target is missed: docs/benchmark.md measures that.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from bench.metrics import PLANNER_LABELS, CellKey, CellStats, GroupKey, run_contacts, standing

#: crowd -> NAMR-RRT's least success rate
SUCCESS_TARGETS: dict[str, float] = {
    "static": 1.0,
    "dynamic1": 0.98,
    "dynamic2": 0.95,
    "dynamic3": 0.90,
    "replay2": 0.80,
}
#: the crowds whose cells must keep contacts with the robot moving rare, and how rare (share of runs)
MOVING_CONTACT_CROWDS: tuple[str, ...] = ("dynamic1", "dynamic2", "dynamic3")
MOVING_CONTACT_MAX = 0.01
#: the runs per cell the targets are stated for
RUNS_PER_CELL = 20
PLANNER = "namr_rrt"


@dataclass(frozen=True)
class TargetCheck:
    """One target in one ``(map, size, crowd)`` group.

    Attributes:
        group: the group.
        target: ``success``, ``moving contacts``, ``time`` or ``length``.
        wanted: what the target asks, as text (``>= 95 %``).
        measured: what the runs gave, as text.
        met: whether it is met.
        shortfall: by how much it is missed, as text (``""`` when met).
        runs: runs behind the figure (fewer than :data:`RUNS_PER_CELL` is flagged by the report).
    """

    group: GroupKey
    target: str
    wanted: str
    measured: str
    met: bool
    shortfall: str
    runs: int


def _pct(x: float) -> str:
    return f"{100.0 * x:.0f} %"


def check_targets(stats: dict[CellKey, CellStats], records: Sequence[dict[str, Any]]) -> list[TargetCheck]:
    """Every target of the module docstring that the cells in ``stats`` (and their run
    ``records``) let one check; empty without NAMR-RRT's cells."""
    out: list[TargetCheck] = []
    groups = sorted({(k[0], k[1], k[2]) for k in stats})
    for group in groups:
        m, size, crowd = group
        namr = stats.get((m, size, crowd, PLANNER))
        if namr is not None and crowd in SUCCESS_TARGETS:
            want = SUCCESS_TARGETS[crowd]
            met = namr.success_rate >= want - 1e-12
            out.append(
                TargetCheck(
                    group,
                    "success",
                    f">= {_pct(want)}",
                    f"{_pct(namr.success_rate)} ({namr.successes}/{namr.runs})",
                    met,
                    "" if met else f"{100.0 * (want - namr.success_rate):.0f} pp short",
                    namr.runs,
                )
            )
        cells = [s for s in stats.values() if (s.map, s.size, s.crowd) == group and s.runs]
        if crowd in MOVING_CONTACT_CROWDS and cells:
            out.append(_moving_check(records, group, cells))
            if namr is not None and len(cells) > 1:
                out += [_standing_check(records, group, metric, namr.runs) for metric in ("time", "length")]
    return out


def _moving_check(records: Sequence[dict[str, Any]], group: GroupKey, cells: list[CellStats]) -> TargetCheck:
    """The share of runs with a contact with the robot moving, in the group's worst cell."""
    shares = {s.planner: _moving_runs(records, s.key) / s.runs for s in cells}
    worst = max(cells, key=lambda s: (shares[s.planner], s.planner == PLANNER))
    share, fewest = shares[worst.planner], min(s.runs for s in cells)
    met = share <= MOVING_CONTACT_MAX + 1e-12
    label = PLANNER_LABELS.get(worst.planner, worst.planner)
    measured = (
        f"worst {label}: {_pct(share)} of {worst.runs} runs"
        if share > 0
        else f"none in {len(cells)} planner(s) x {fewest} runs"
    )
    return TargetCheck(
        group,
        "moving contacts",
        f"<= {100 * MOVING_CONTACT_MAX:g} % of runs, every planner",
        measured,
        met,
        "" if met else f"{100.0 * (share - MOVING_CONTACT_MAX):.0f} pp over",
        fewest,
    )


def _standing_check(records: Sequence[dict[str, Any]], group: GroupKey, metric: str, runs: int) -> TargetCheck:
    """NAMR-RRT's mean ``metric`` (``time`` / ``length``) against the group's lowest (paired)."""
    st = standing(records, group, metric, PLANNER)
    unit, digits = (" s", 1) if metric == "time" else (" m", 2)
    d = st.diff
    if st.verdict == "lowest":
        measured, shortfall = f"lowest ({st.value:.{digits}f}{unit})", ""
    elif st.verdict == "no success" or d is None:
        measured, shortfall = "no success", "no run reached the goal"
    elif st.verdict == "undecided":
        best = PLANNER_LABELS.get(str(st.best), str(st.best))
        measured, shortfall = (
            f"undecided vs {best}: both reached the goal in {d.n} run(s)",
            "too few runs both reached the goal",
        )
    else:
        best = PLANNER_LABELS.get(str(st.best), str(st.best))
        measured = f"{st.verdict}: {d.mean:+.{digits}f} ± {d.se:.{digits}f}{unit} vs {best} ({d.n} pairs)"
        shortfall = "" if st.verdict == "within" else f"{d.mean - d.se:.{digits}f}{unit} beyond one SE"
    return TargetCheck(
        group, metric, "lowest, or within one paired SE", measured, st.verdict in ("lowest", "within"), shortfall, runs
    )


def _moving_runs(records: Iterable[dict[str, Any]], key: CellKey) -> int:
    """Runs of cell ``key`` with at least one contact with the robot moving."""
    return sum(
        1
        for r in records
        if (str(r["map"]), int(r["size"]), str(r["crowd"]), str(r["planner"])) == key and run_contacts(r)[1] > 0
    )
