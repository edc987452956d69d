"""Aggregate per-run benchmark records into per-cell statistics and check the paper's ordering.

A *record* is one line of ``results.jsonl`` (a dict, see :mod:`bench.runner`); a *cell* is
one ``(map, size, crowd, planner)`` combination. Means and standard deviations of execution time
and trajectory length are taken over the successful runs only (as in the paper's Figs. 8-10), and
the counts are reported beside them so that a mean over few successes is visible as such.

Safety beside success (:class:`CellStats`): pedestrian contacts with the robot moving or at rest,
contacts with a person who had been in view for less than ``sim.short_view_s``, the smallest
surface gap to a person and the time spent within ``sim.near_gap`` of one.

Paired comparisons (:func:`paired_difference`, :func:`paired_comparisons`,
:func:`namr_standing`): run ``i`` of a ``(map, size, crowd)`` group meets the same crowd with every
planner, so two planners are compared by the per-run differences; the paired standard error is
``sd(differences, ddof=1) / sqrt(n)``.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench.sim import REST_SPEED

#: The paper's claimed ranking, best first (Section V-B).
PAPER_ORDER: tuple[str, ...] = ("namr_rrt", "nmr_rrt", "multi_risk_rrt", "bi_risk_rrt", "risk_rrt")

#: Display names, as the paper writes them.
PLANNER_LABELS: dict[str, str] = {
    "risk_rrt": "Risk-RRT",
    "bi_risk_rrt": "Bi-Risk-RRT",
    "multi_risk_rrt": "Multi-Risk-RRT",
    "nmr_rrt": "NMR-RRT",
    "namr_rrt": "NAMR-RRT",
}

#: m/s; a pedestrian collision with the robot slower than this counts as "robot stopped" (the
#: default of ``sim.rest_speed``; records that carry ``contact_robot_moving`` use their own).
STOPPED_SPEED = REST_SPEED

CellKey = tuple[str, int, str, str]  # (map, size_px, crowd, planner)
GroupKey = tuple[str, int, str]  # (map, size_px, crowd)


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and population standard deviation; ``(nan, nan)`` for no values."""
    if len(values) == 0:
        return math.nan, math.nan
    arr = np.asarray(values, dtype=np.float64)
    return float(arr.mean()), float(arr.std())


@dataclass(frozen=True)
class CellStats:
    """Statistics of one ``(map, size, crowd, planner)`` cell.

    Times in seconds (simulated), lengths in metres, compute in seconds of wall clock per cycle.
    ``length_ratio`` is trajectory length over the shortest collision-free path (>= 1 up to the
    grid discretisation); ``time_ratio`` is execution time over ``shortest / v_max`` (>= 1).
    Both are means over successful runs with a known bound. ``cpu_mean_s`` is CPU seconds per
    cycle (all threads of the worker), less sensitive than wall clock to a shared machine.
    ``stopped_contacts`` counts the pedestrian collisions with the robot slower than
    :data:`STOPPED_SPEED` (a person walking into a robot that had stopped or nearly so).

    Safety (every pedestrian contact of the cell's runs; more than one per run only with
    ``sim.continue_after_contact``): ``contacts`` in all, ``contacts_moving`` / ``contacts_at_rest``
    with the robot's speed at or above / below ``sim.rest_speed``, ``contacts_sudden`` with a person
    in view for less than ``sim.short_view_s``; ``contact_runs`` runs with at least one contact.
    ``min_gap_mean`` is the mean over runs (with someone present) of the run's smallest surface gap
    to a person (m, 0 at contact), ``min_gap_success_mean`` the same over successful runs;
    ``near_time_mean`` / ``near_time_success_mean`` the mean seconds within ``sim.near_gap`` of a
    person. NaN where no run qualifies; records without these fields (older sweeps) count from
    ``outcome`` and ``contact_speed_mps`` and give no gap figures.
    """

    map: str
    size: int
    crowd: str
    planner: str
    runs: int
    successes: int
    success_rate: float
    time_mean: float
    time_std: float
    length_mean: float
    length_std: float
    length_ratio: float
    time_ratio: float
    compute_mean_s: float
    compute_p50_s: float
    compute_p95_s: float
    compute_max_s: float
    cpu_mean_s: float
    cycles_mean: float
    tree_size_mean: float
    inference_mean: float
    outcomes: dict[str, int] = field(default_factory=dict)
    stopped_contacts: int = 0
    contacts: int = 0
    contacts_moving: int = 0
    contacts_at_rest: int = 0
    contacts_sudden: int = 0
    contact_runs: int = 0
    min_gap_mean: float = math.nan
    min_gap_success_mean: float = math.nan
    near_time_mean: float = math.nan
    near_time_success_mean: float = math.nan

    @property
    def key(self) -> CellKey:
        return (self.map, self.size, self.crowd, self.planner)

    def success_se(self) -> float:
        """Standard error of the success rate (binomial)."""
        p = self.success_rate
        return math.sqrt(max(p * (1.0 - p), 0.0) / self.runs) if self.runs else math.nan


def cell_key(record: dict[str, Any]) -> CellKey:
    """The cell a record belongs to."""
    return (str(record["map"]), int(record["size"]), str(record["crowd"]), str(record["planner"]))


def _number(value: Any) -> float:
    """A record's number as a float; None (not measured) becomes NaN."""
    return math.nan if value is None else float(value)


def run_contacts(record: dict[str, Any]) -> tuple[int, int, int]:
    """``(contacts, with the robot moving, with a person in view < short_view_s)`` of one run.

    Records written before these fields existed give 1 contact for a ``collision_pedestrian``
    outcome, moving when ``contact_speed_mps`` >= :data:`STOPPED_SPEED`, never sudden (unknown).
    """
    if "contacts" in record:
        return int(record["contacts"]), int(record.get("contacts_moving", 0)), int(record.get("contacts_sudden", 0))
    if record.get("outcome") != "collision_pedestrian":
        return 0, 0, 0
    speed = record.get("contact_speed_mps")
    return 1, int(speed is None or float(speed) >= STOPPED_SPEED), 0


def aggregate(records: Iterable[dict[str, Any]]) -> dict[CellKey, CellStats]:
    """Per-cell statistics of run records, ordered by map, size and crowd as they first appear in
    ``records``, then Risk-RRT ... NAMR-RRT.

    Args:
        records: dicts with at least ``map, size, crowd, planner, outcome, execution_time_s,
            trajectory_length_m, cycles, compute_mean_s, compute_p95_s, compute_max_s``; optional
            ``shortest_path_m`` and ``v_max`` for the bound ratios, ``tree_size_mean`` and
            ``inference_count``.
    """
    by_cell: dict[CellKey, list[dict[str, Any]]] = defaultdict(list)
    first: dict[Any, int] = {}
    for rec in records:
        key = cell_key(rec)
        by_cell[key].append(rec)
        for part in (("map", key[0]), ("size", key[1]), ("crowd", key[2])):
            first.setdefault(part, len(first))

    display = tuple(reversed(PAPER_ORDER))  # Risk-RRT first, as the paper's figures

    def order(key: CellKey) -> tuple[Any, ...]:
        planner = key[3]
        rank = display.index(planner) if planner in display else len(display)
        return (first[("map", key[0])], first[("size", key[1])], first[("crowd", key[2])], rank, planner)

    stats: dict[CellKey, CellStats] = {}
    for key in sorted(by_cell, key=order):
        recs = by_cell[key]
        ok = [r for r in recs if r["outcome"] == "reached"]
        times = [float(r["execution_time_s"]) for r in ok]
        lengths = [float(r["trajectory_length_m"]) for r in ok]
        length_ratios, time_ratios = [], []
        for r in ok:
            bound = r.get("shortest_path_m")
            if bound is not None and bound > 0:
                length_ratios.append(float(r["trajectory_length_m"]) / bound)
                vmax = r.get("v_max")
                if vmax:
                    time_ratios.append(float(r["execution_time_s"]) / (bound / float(vmax)))
        outcomes: dict[str, int] = defaultdict(int)
        for r in recs:
            outcomes[str(r["outcome"])] += 1
        tm, ts = _mean_std(times)
        lm, ls = _mean_std(lengths)
        ran = [r for r in recs if int(r.get("cycles", 0)) > 0]
        stats[key] = CellStats(
            map=key[0],
            size=key[1],
            crowd=key[2],
            planner=key[3],
            runs=len(recs),
            successes=len(ok),
            success_rate=len(ok) / len(recs),
            time_mean=tm,
            time_std=ts,
            length_mean=lm,
            length_std=ls,
            length_ratio=_mean_std(length_ratios)[0],
            time_ratio=_mean_std(time_ratios)[0],
            compute_mean_s=_mean_std([float(r["compute_mean_s"]) for r in ran])[0],
            compute_p50_s=_mean_std([float(r["compute_p50_s"]) for r in ran if "compute_p50_s" in r])[0],
            compute_p95_s=_mean_std([float(r["compute_p95_s"]) for r in ran])[0],
            compute_max_s=max((float(r["compute_max_s"]) for r in ran), default=math.nan),
            cpu_mean_s=_mean_std([float(r["cpu_mean_s"]) for r in ran if "cpu_mean_s" in r])[0],
            cycles_mean=_mean_std([float(r["cycles"]) for r in recs])[0],
            tree_size_mean=_mean_std(
                [_number(r.get("tree_size_mean")) for r in ran if r.get("tree_size_mean") is not None]
            )[0],
            inference_mean=_mean_std([float(r.get("inference_count", 0)) for r in recs])[0],
            outcomes=dict(sorted(outcomes.items())),
            stopped_contacts=sum(
                1
                for r in recs
                if r["outcome"] == "collision_pedestrian"
                and r.get("contact_speed_mps") is not None
                and float(r["contact_speed_mps"]) < STOPPED_SPEED
            ),
            **_safety(recs),
        )
    return stats


def _safety(recs: list[dict[str, Any]]) -> dict[str, Any]:
    """The safety fields of :class:`CellStats` of one cell's records."""
    counts = [run_contacts(r) for r in recs]
    seen = [r for r in recs if r.get("min_gap_m") is not None]
    seen_ok = [r for r in seen if r["outcome"] == "reached"]
    total = sum(c[0] for c in counts)
    moving = sum(c[1] for c in counts)
    return {
        "contacts": total,
        "contacts_moving": moving,
        "contacts_at_rest": total - moving,
        "contacts_sudden": sum(c[2] for c in counts),
        "contact_runs": sum(1 for c in counts if c[0] > 0),
        "min_gap_mean": _mean_std([float(r["min_gap_m"]) for r in seen])[0],
        "min_gap_success_mean": _mean_std([float(r["min_gap_m"]) for r in seen_ok])[0],
        "near_time_mean": _mean_std([float(r.get("near_time_s", 0.0)) for r in seen])[0],
        "near_time_success_mean": _mean_std([float(r.get("near_time_s", 0.0)) for r in seen_ok])[0],
    }


@dataclass(frozen=True)
class Inversion:
    """A pair of planners whose measured order contradicts the paper's claim in one group.

    ``claimed_better`` should beat ``claimed_worse`` on ``metric`` but does not. ``clear`` is True
    when the gap exceeds the combined standard error (else it is within noise).
    """

    group: GroupKey
    metric: str
    claimed_better: str
    claimed_worse: str
    better_value: float
    worse_value: float
    clear: bool


def _metric(stats: CellStats, metric: str) -> tuple[float, float, int]:
    """(value, standard error, n) of a metric of a cell; success is higher-better."""
    if metric == "success":
        return stats.success_rate, stats.success_se(), stats.runs
    if metric == "time":
        n = stats.successes
        return stats.time_mean, stats.time_std / math.sqrt(n) if n else math.nan, n
    if metric == "length":
        n = stats.successes
        return stats.length_mean, stats.length_std / math.sqrt(n) if n else math.nan, n
    raise ValueError(f"metric must be one of success, time, length; got {metric!r}")


def ordering_inversions(
    stats: dict[CellKey, CellStats], metrics: Sequence[str] = ("success", "time", "length")
) -> list[Inversion]:
    """Every pair (i, j), i before j in :data:`PAPER_ORDER`, where i does not beat j.

    Success is compared by rate (higher is better; a tie is an inversion since the paper claims a
    strict order), time and length by the mean over successes (lower is better). A planner with no
    success has no time/length and loses to one with successes on those metrics.
    """
    groups: dict[GroupKey, dict[str, CellStats]] = defaultdict(dict)
    for s in stats.values():
        groups[(s.map, s.size, s.crowd)][s.planner] = s
    out: list[Inversion] = []
    for group, cells in groups.items():
        present = [p for p in PAPER_ORDER if p in cells]
        for metric in metrics:
            for a_idx, better in enumerate(present):
                for worse in present[a_idx + 1 :]:
                    va, sa, na = _metric(cells[better], metric)
                    vb, sb, nb = _metric(cells[worse], metric)
                    if metric == "success":
                        wrong = not va > vb
                        gap = vb - va
                    else:
                        if na == 0 and nb == 0:
                            continue
                        if na == 0 or nb == 0:
                            wrong = na == 0
                            gap = math.inf if wrong else 0.0
                        else:
                            wrong = not va < vb
                            gap = va - vb
                    if not wrong:
                        continue
                    noise = math.sqrt(np.nansum([sa**2, sb**2]))
                    out.append(Inversion(group, metric, better, worse, va, vb, clear=bool(gap > noise and gap > 0)))
    return out


# ---------------------------------------------------------------------------------------------
# paired comparisons: run i of a group meets the same crowd with every planner

#: Per-run field of each paired metric.
PAIRED_FIELDS: dict[str, str] = {"success": "success", "time": "execution_time_s", "length": "trajectory_length_m"}


@dataclass(frozen=True)
class PairedDiff:
    """Mean of per-run differences ``a - b`` with its paired standard error.

    ``se = sd(differences, ddof=1) / sqrt(n)`` (NaN for fewer than 2 pairs); ``clear`` when
    ``|mean| > 2 se`` (never with fewer than 2 pairs).
    """

    n: int
    mean: float
    se: float

    @property
    def clear(self) -> bool:
        return self.n >= 2 and not math.isnan(self.se) and abs(self.mean) > 2.0 * self.se


def paired_difference(a: Sequence[float], b: Sequence[float]) -> PairedDiff:
    """:class:`PairedDiff` of ``a[i] - b[i]`` (same length; NaN mean for no pairs)."""
    if len(a) != len(b):
        raise ValueError(f"paired values need the same length, got {len(a)} and {len(b)}")
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    n = int(d.size)
    if n == 0:
        return PairedDiff(0, math.nan, math.nan)
    se = float(d.std(ddof=1) / math.sqrt(n)) if n >= 2 else math.nan
    return PairedDiff(n, float(d.mean()), se)


def _reached(record: dict[str, Any]) -> bool:
    return record.get("outcome") == "reached"


def _by_group(records: Iterable[dict[str, Any]]) -> dict[GroupKey, dict[str, dict[int, dict[str, Any]]]]:
    """``group -> planner -> run -> record`` (groups in first-seen order)."""
    out: dict[GroupKey, dict[str, dict[int, dict[str, Any]]]] = {}
    for r in records:
        key = cell_key(r)
        out.setdefault(key[:3], {}).setdefault(key[3], {})[int(r["run"])] = r
    return out


def _planner_order(planners: Iterable[str]) -> list[str]:
    """Paper order (NAMR-RRT first), then planners the paper does not rank."""
    present = list(dict.fromkeys(planners))
    return [p for p in PAPER_ORDER if p in present] + [p for p in present if p not in PAPER_ORDER]


def paired(runs_a: dict[int, dict[str, Any]], runs_b: dict[int, dict[str, Any]], metric: str) -> PairedDiff:
    """Paired difference ``a - b`` of ``metric`` over the runs both planners have.

    ``success`` (1 reached, 0 not) over every common run; ``time`` (``execution_time_s``) and
    ``length`` (``trajectory_length_m``) over the common runs that both reached the goal.
    """
    if metric not in PAIRED_FIELDS:
        raise ValueError(f"metric must be one of {', '.join(PAIRED_FIELDS)}; got {metric!r}")
    common = sorted(set(runs_a) & set(runs_b))
    if metric == "success":
        return paired_difference(
            [float(_reached(runs_a[i])) for i in common], [float(_reached(runs_b[i])) for i in common]
        )
    both = [i for i in common if _reached(runs_a[i]) and _reached(runs_b[i])]
    name = PAIRED_FIELDS[metric]
    return paired_difference([float(runs_a[i][name]) for i in both], [float(runs_b[i][name]) for i in both])


@dataclass(frozen=True)
class PairedComparison:
    """Planner ``a`` minus planner ``b`` in one ``(map, size, crowd)`` group, run by run.

    ``success`` is in fractions of runs (positive: ``a`` reached the goal more often); ``time`` (s)
    and ``length`` (m) over the runs both reached (negative: ``a`` faster / shorter).
    """

    group: GroupKey
    a: str
    b: str
    success: PairedDiff
    time: PairedDiff
    length: PairedDiff


def has_people(records: Sequence[dict[str, Any]]) -> bool:
    """Whether a group's runs met people: someone was present in a run (``min_gap_m`` recorded)
    or a pedestrian contact; for records older than ``min_gap_m``, a crowd not named ``static``."""
    if any(r.get("outcome") == "collision_pedestrian" for r in records):
        return True
    if any("min_gap_m" in r for r in records):
        return any(r.get("min_gap_m") is not None for r in records)
    return any(str(r.get("crowd")) != "static" for r in records)


def dynamic_groups(records: Iterable[dict[str, Any]]) -> list[GroupKey]:
    """The ``(map, size, crowd)`` groups whose runs met people (:func:`has_people`), first-seen order."""
    groups = _by_group(records)
    return [
        g for g, by_planner in groups.items() if has_people([r for runs in by_planner.values() for r in runs.values()])
    ]


def paired_comparisons(
    records: Iterable[dict[str, Any]], groups: Iterable[GroupKey] | None = None
) -> list[PairedComparison]:
    """Every planner pair ``(a, b)``, ``a`` before ``b`` in the paper's order (NAMR-RRT first), of
    every group (or of ``groups``), compared run by run (:func:`paired`)."""
    by_group = _by_group(records)
    wanted = list(by_group) if groups is None else [g for g in groups if g in by_group]
    out: list[PairedComparison] = []
    for g in wanted:
        planners = _planner_order(by_group[g])
        for i, a in enumerate(planners):
            for b in planners[i + 1 :]:
                ra, rb = by_group[g][a], by_group[g][b]
                out.append(
                    PairedComparison(
                        g, a, b, paired(ra, rb, "success"), paired(ra, rb, "time"), paired(ra, rb, "length")
                    )
                )
    return out


@dataclass(frozen=True)
class Standing:
    """Where one planner's mean time or length stands in a group.

    ``verdict``: ``lowest`` (its mean over its successes is the lowest, ties included),
    ``within`` (the paired difference to the lowest planner, over the runs both reached, is at most
    one paired standard error), ``above`` (more than that), ``undecided`` (fewer than 2 runs that
    both reached), ``no success`` (the planner never reached the goal). ``best`` is the planner with
    the lowest mean; ``diff`` the paired difference planner - best (None when ``lowest``).
    """

    group: GroupKey
    metric: str
    planner: str
    verdict: str
    value: float
    best: str | None
    best_value: float
    diff: PairedDiff | None


def standing(records: Iterable[dict[str, Any]], group: GroupKey, metric: str, planner: str = "namr_rrt") -> Standing:
    """Is ``planner``'s mean ``metric`` (``time`` or ``length``, over successes) the lowest of
    ``group``, or within the paired standard error of the lowest? See :class:`Standing`."""
    if metric not in ("time", "length"):
        raise ValueError(f"metric must be time or length; got {metric!r}")
    name = PAIRED_FIELDS[metric]
    by_planner = _by_group(records).get(group, {})
    means: dict[str, float] = {}
    for p in _planner_order(by_planner):
        values = [float(r[name]) for r in by_planner[p].values() if _reached(r)]
        if values:
            means[p] = float(np.mean(values))
    nan = math.nan
    if planner not in means:
        best = min(means, key=lambda p: means[p]) if means else None
        return Standing(group, metric, planner, "no success", nan, best, means.get(best, nan) if best else nan, None)
    best = min(means, key=lambda p: (means[p], p != planner))  # a tie goes to ``planner``
    if best == planner:
        return Standing(group, metric, planner, "lowest", means[planner], best, means[best], None)
    diff = paired(by_planner[planner], by_planner[best], metric)
    if diff.n < 2:
        verdict = "undecided"
    else:
        verdict = "within" if diff.mean <= diff.se else "above"
    return Standing(group, metric, planner, verdict, means[planner], best, means[best], diff)
