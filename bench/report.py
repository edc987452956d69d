"""Write ``summary.csv`` and ``report.md`` from aggregated benchmark statistics.

The report holds, per ``(map, size, crowd)`` group, the results table (success, time, length, the
bound ratios, failures) and, where the runs met people, a safety table (contacts with the robot
moving / at rest, with a person only briefly in view, the smallest gap, the time near people);
then the check of the paper's ordering, a paired comparison of every planner pair in every group
with people (same crowd per run), where NAMR-RRT's time and length stand, issue 11's targets
(:mod:`bench.targets`: met or missed by how much) and compute figures.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from bench.metrics import (
    PAPER_ORDER,
    PLANNER_LABELS,
    STOPPED_SPEED,
    CellKey,
    CellStats,
    GroupKey,
    Inversion,
    PairedDiff,
    Standing,
    dynamic_groups,
    ordering_inversions,
    paired_comparisons,
    standing,
)
from bench.sim import SimConfig
from bench.targets import RUNS_PER_CELL, check_targets

_SIM = SimConfig()
#: The safety thresholds the report names when the caller gives none (``SimConfig`` defaults).
DEFAULT_THRESHOLDS: dict[str, float] = {
    "rest_speed": _SIM.rest_speed,
    "short_view_s": _SIM.short_view_s,
    "near_gap": _SIM.near_gap,
}

SUMMARY_COLUMNS: tuple[str, ...] = (
    "map",
    "size",
    "crowd",
    "planner",
    "runs",
    "successes",
    "success_rate",
    "time_mean",
    "time_std",
    "length_mean",
    "length_std",
    "length_ratio",
    "time_ratio",
    "compute_mean_s",
    "compute_p50_s",
    "compute_p95_s",
    "compute_max_s",
    "cpu_mean_s",
    "cycles_mean",
    "tree_size_mean",
    "inference_mean",
    "outcomes",
    "stopped_contacts",
    "contacts",
    "contacts_moving",
    "contacts_at_rest",
    "contacts_sudden",
    "contact_runs",
    "min_gap_mean",
    "min_gap_success_mean",
    "near_time_mean",
    "near_time_success_mean",
)


def write_summary_csv(stats: dict[CellKey, CellStats], path: Path) -> Path:
    """One row per cell with the columns of :data:`SUMMARY_COLUMNS` (``outcomes`` as ``a=1;b=2``)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(SUMMARY_COLUMNS))
        writer.writeheader()
        for s in stats.values():
            row = asdict(s)
            row["outcomes"] = ";".join(f"{k}={v}" for k, v in s.outcomes.items())
            writer.writerow({k: _csv_value(row[k]) for k in SUMMARY_COLUMNS})
    tmp.replace(path)
    return path


def _csv_value(value: Any) -> Any:
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return value


def _pm(mean: float, std: float, digits: int = 1) -> str:
    if math.isnan(mean):
        return "-"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _num(value: float, fmt: str = ".2f") -> str:
    return "-" if math.isnan(value) else format(value, fmt)


def _label(planner: str) -> str:
    return PLANNER_LABELS.get(planner, planner)


def _failure_text(outcomes: dict[str, int], stopped_contacts: int = 0) -> str:
    fails = {k: v for k, v in outcomes.items() if k != "reached"}
    parts = []
    for k, v in fails.items():
        stopped = f" ({stopped_contacts} robot stopped)" if k == "collision_pedestrian" and stopped_contacts else ""
        parts.append(f"{k} {v}{stopped}")
    return ", ".join(parts) or "-"


def _describe_metric(invs: list[Inversion], n_planners: int) -> str:
    """Contradicting pairs of one metric; exact ties are summarised, not listed pair by pair."""
    ties = [i for i in invs if i.better_value == i.worse_value]
    strict = [i for i in invs if i.better_value != i.worse_value]
    parts = [_describe_inversion(i) for i in strict]
    if ties and len(ties) == n_planners * (n_planners - 1) // 2:
        v = ties[0].better_value
        parts.append(
            f"all planners tie at {100 * v:.0f}%" if ties[0].metric == "success" else f"all planners tie at {v:.2f}"
        )
    elif ties:
        parts.append("ties: " + ", ".join(f"{_label(i.claimed_better)} = {_label(i.claimed_worse)}" for i in ties))
    return "; ".join(parts)


def _describe_inversion(inv: Inversion) -> str:
    def val(v: float) -> str:
        if inv.metric == "success":
            return f"{100 * v:.0f}%"
        return "no success" if math.isnan(v) else f"{v:.2f}"

    strength = "clear" if inv.clear else "within noise"
    return (
        f"{_label(inv.claimed_better)} {val(inv.better_value)} vs "
        f"{_label(inv.claimed_worse)} {val(inv.worse_value)} ({strength})"
    )


def _signed(d: PairedDiff, scale: float = 1.0, digits: int = 1, unit: str = "") -> str:
    """``+1.2 ± 0.4 (n) *``: paired mean difference, its standard error, pairs, ``*`` when > 2 SE."""
    if d.n == 0:
        return "-"
    se = "-" if math.isnan(d.se) else f"{scale * d.se:.{digits}f}"
    mark = " *" if d.clear else ""
    return f"{scale * d.mean:+.{digits}f}{unit} ± {se}{unit} ({d.n}){mark}"


def _safety_table(cells: list[CellStats], th: Mapping[str, float]) -> list[str]:
    lines = [
        f"| planner | success | pedestrian contacts (runs) | robot moving / at rest | in view < {th['short_view_s']:g} s | "
        f"min gap (m): all / successes | time within {th['near_gap']:g} m (s): all / successes |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in cells:
        lines.append(
            f"| {_label(s.planner)} | {100 * s.success_rate:.0f}% ({s.successes}/{s.runs}) | "
            f"{s.contacts} ({s.contact_runs}) | {s.contacts_moving} / {s.contacts_at_rest} | {s.contacts_sudden} | "
            f"{_num(s.min_gap_mean)} / {_num(s.min_gap_success_mean)} | "
            f"{_num(s.near_time_mean, '.1f')} / {_num(s.near_time_success_mean, '.1f')} |"
        )
    return lines


def _group_title(g: GroupKey) -> str:
    return f"{g[0]}, {g[1]} px, crowd {g[2]}"


def _paired_section(records: Sequence[dict[str, Any]]) -> list[str]:
    groups = dynamic_groups(records)
    if not groups:
        return []
    lines = [
        "## Paired comparison (same crowd per run)",
        "",
        "Run i of a group meets the same people with every planner, so planners are compared run by "
        "run: A - B of success (percentage points, over the runs both have), of execution time (s) and "
        "of trajectory length (m) over the runs both reached the goal; ± is the paired standard error "
        "(sd of the differences / sqrt(n)), (n) the pairs, `*` marks |mean| > 2 SE. Negative time and "
        "length favour A.",
        "",
    ]
    comparisons = paired_comparisons(records, groups)
    for g in groups:
        these = [c for c in comparisons if c.group == g]
        if not these:
            continue
        lines += [f"### {_group_title(g)}", "", "| A - B | success | time (s) | length (m) |", "|---|---|---|---|"]
        for c in these:
            lines.append(
                f"| {_label(c.a)} - {_label(c.b)} | {_signed(c.success, 100.0, 0, ' pp')} | "
                f"{_signed(c.time)} | {_signed(c.length, digits=2)} |"
            )
        lines.append("")
    planners = {str(r["planner"]) for r in records}
    if "namr_rrt" in planners and len(planners) > 1:
        lines += [
            "### NAMR-RRT's execution time and length",
            "",
            "Per group with people: `lowest` when NAMR-RRT's mean over its successes is the lowest; else "
            "the paired difference to the planner with the lowest mean (over the runs both reached) and "
            "whether it is `within` one paired standard error, `above` it, or `undecided` (fewer than 2 "
            "such runs).",
            "",
            "| group | time | length |",
            "|---|---|---|",
        ]
        for g in groups:
            cells = [_standing_text(standing(records, g, m)) for m in ("time", "length")]
            lines.append(f"| {_group_title(g)} | {cells[0]} | {cells[1]} |")
        lines.append("")
    return lines


def _targets_section(stats: dict[CellKey, CellStats], records: Sequence[dict[str, Any]]) -> list[str]:
    """Issue 11's targets (:mod:`bench.targets`): met, or missed by how much."""
    checks = check_targets(stats, records)
    if not checks:
        return []
    runs = max(c.runs for c in checks)
    if runs < RUNS_PER_CELL:  # a quick look: a table of targets over a handful of runs says nothing
        return [
            "## Against the targets (issue 11)",
            "",
            f"Not checked: the targets are stated for {RUNS_PER_CELL} runs per cell, this run has at most {runs}.",
            "",
        ]
    missed = sum(not c.met for c in checks)
    lines = [
        "## Against the targets (issue 11)",
        "",
        f"NAMR-RRT's success per crowd, contacts with the robot moving in every cell with people (the "
        f"worst planner shown), and NAMR-RRT's time and length against the lowest (paired). {len(checks) - missed} "
        f"of {len(checks)} met. Why a target is missed is measured in docs/results/benchmark-history.md, not here.",
        "",
    ]
    few = sorted({c.runs for c in checks if c.runs < RUNS_PER_CELL})
    if few:
        lines += [
            f"The targets are stated for {RUNS_PER_CELL} runs per cell; these cells have {', '.join(map(str, few))}.",
            "",
        ]
    lines += ["| group | target | wanted | measured | met | short by |", "|---|---|---|---|---|---|"]
    for c in checks:
        lines.append(
            f"| {_group_title(c.group)} | {c.target} | {c.wanted} | {c.measured} | {'yes' if c.met else '**no**'} | {c.shortfall} |"
        )
    lines.append("")
    return lines


def _standing_text(st: Standing) -> str:
    unit, digits = (" s", 1) if st.metric == "time" else (" m", 2)
    if st.verdict == "no success":
        return "no success"
    if st.verdict == "lowest":
        return f"lowest ({st.value:.{digits}f}{unit})"
    d = st.diff if st.diff is not None else PairedDiff(0, math.nan, math.nan)
    return f"{st.verdict}: {_signed(d, digits=digits, unit=unit)} vs {_label(str(st.best))}"


def render_report(
    stats: dict[CellKey, CellStats],
    *,
    title: str = "NAMR-RRT benchmark",
    command: str | None = None,
    settings: dict[str, Any] | None = None,
    pictures: Sequence[Path] = (),
    out_dir: Path | None = None,
    notes: Sequence[str] = (),
    records: Sequence[dict[str, Any]] | None = None,
    thresholds: Mapping[str, float] | None = None,
    map_labels: Mapping[tuple[str, int], str] | None = None,
) -> str:
    """The Markdown report: per map x crowd x size table (and safety table), ordering check,
    paired comparison, compute, pictures.

    Args:
        stats: output of :func:`bench.metrics.aggregate`.
        command: the command line that produced the results (shown verbatim).
        settings: a few key settings to print (budget mode, runs per cell, seed, ...).
        pictures: picture files to link (relative to ``out_dir`` when given).
        notes: extra lines (e.g. which heuristic model was used).
        records: the run records behind ``stats``; without them there is no paired comparison.
        thresholds: ``rest_speed``, ``short_view_s``, ``near_gap`` the runs were measured with
            (default :data:`DEFAULT_THRESHOLDS`).
        map_labels: ``(map, size)`` -> the name a group title gives it (a map file's real size);
            default ``<map>, <size> px``.

    Sections that do not apply to the run are left out: the paper's ordering needs two of its
    planners, the targets table the runs per cell they are stated for.
    """
    th = {**DEFAULT_THRESHOLDS, **(thresholds or {})}
    lines: list[str] = [f"# {title}", ""]
    if command:
        lines += ["Command:", "", "```", command, "```", ""]
    if settings:
        lines += ["| setting | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in settings.items()]
        lines.append("")
    lines += [f"- {n}" for n in notes]
    if notes:
        lines.append("")
    total = sum(s.runs for s in stats.values())
    lines += [
        f"{total} runs in {len(stats)} cells. Time (simulated seconds) and length (metres) are "
        "mean ± std over successful runs; `len/opt` is trajectory length over the shortest "
        "collision-free path (A* at the robot's clearance), `time/opt` is execution time over that "
        "length divided by v_max (both >= 1; means over successes). A pedestrian collision counts "
        f"as `robot stopped` when the robot moved slower than {STOPPED_SPEED:g} m/s at contact (the "
        "replayed person walked into it).",
        "",
        "Safety (groups with people): every pedestrian contact, with the robot moving or at rest "
        f"(speed at contact >= / < {th['rest_speed']:g} m/s: a robot at rest did what it could), and "
        f"with a person present in the crowd for less than {th['short_view_s']:g} s before the contact "
        "(appeared next to the robot: bad luck rather than fault); (runs) is the runs with a contact. "
        "The gap is the surface gap: distance between the person's disc and the robot's footprint "
        "(0 at contact); `min gap` is the mean over runs of each run's smallest gap, the time within "
        f"{th['near_gap']:g} m the mean seconds per run with a person that close (sampled at the "
        "simulator's collision checks, <= 0.05 s apart).",
        "",
    ]
    groups: dict[tuple[str, int, str], list[CellStats]] = defaultdict(list)
    for s in stats.values():
        groups[(s.map, s.size, s.crowd)].append(s)
    inversions = ordering_inversions(stats)
    inv_by_group: dict[tuple[str, int, str], list[Inversion]] = defaultdict(list)
    for inv in inversions:
        inv_by_group[inv.group].append(inv)

    people_groups = set(dynamic_groups(records)) if records else set()
    lines += ["## Results", ""]
    for (map_name, size, crowd), cells in groups.items():
        name = (map_labels or {}).get((map_name, size), f"{map_name}, {size} px")
        lines += [f"### {name}, crowd {crowd}", ""]
        lines += [
            "| planner | success | time (s) | length (m) | len/opt | time/opt | failures |",
            "|---|---|---|---|---|---|---|",
        ]
        for s in cells:
            lines.append(
                f"| {_label(s.planner)} | {100 * s.success_rate:.0f}% ({s.successes}/{s.runs}) | "
                f"{_pm(s.time_mean, s.time_std)} | {_pm(s.length_mean, s.length_std, 2)} | "
                f"{_num(s.length_ratio)} | {_num(s.time_ratio)} | {_failure_text(s.outcomes, s.stopped_contacts)} |"
            )
        lines.append("")
        if (map_name, size, crowd) in people_groups or any(s.contacts or not math.isnan(s.min_gap_mean) for s in cells):
            lines += ["Safety:", ""] + _safety_table(cells, th) + [""]
        invs = inv_by_group.get((map_name, size, crowd), [])
        compared = [p for p in PAPER_ORDER if any(c.planner == p for c in cells)]
        if len(compared) >= 2:
            if invs:
                lines.append("Disagrees with the paper's ordering (NAMR > NMR > Multi > Bi > Risk):")
                lines.append("")
                for metric in ("success", "time", "length"):
                    these = [i for i in invs if i.metric == metric]
                    if these:
                        lines.append(f"- {metric}: " + _describe_metric(these, len(compared)))
            else:
                lines.append("Agrees with the paper's ordering on success, time and length.")
            lines.append("")

    paper_planners = {s.planner for s in stats.values()} & set(PAPER_ORDER)
    if len(paper_planners) >= 2:
        lines += _agreement_section(inversions, groups)

    if records:
        lines += _paired_section(records)
        lines += _targets_section(stats, records)
    lines += _compute_section(stats)
    if pictures:
        lines += ["## Pictures", ""]
        for pic in pictures:
            rel = Path(pic).relative_to(out_dir) if out_dir is not None else Path(pic)
            lines.append(f"![{rel.stem}]({rel.as_posix()})")
            lines.append("")
    return "\n".join(lines)


def _agreement_section(
    inversions: list[Inversion], groups: Mapping[tuple[str, int, str], list[CellStats]]
) -> list[str]:
    """The paper's ordering NAMR > NMR > Multi > Bi > Risk against every group."""
    lines = ["## Agreement with the paper's claims", ""]
    if not inversions:
        lines.append("Every cell agrees with the claimed ordering NAMR > NMR > Multi > Bi > Risk.")
    else:
        n_groups = len({i.group for i in inversions})
        n_clear = sum(i.clear for i in inversions)
        lines.append(
            f"The claimed ordering NAMR > NMR > Multi > Bi > Risk is contradicted by {len(inversions)} "
            f"planner pairs in {n_groups} of {len(groups)} map/size/crowd groups; {n_clear} of those "
            "gaps exceed the combined standard error (the rest are within noise)."
        )
        best: dict[str, dict[str, int]] = {m: defaultdict(int) for m in ("success", "time", "length")}
        for cells in groups.values():
            for metric in best:
                winner = _winner(cells, metric)
                if winner:
                    best[metric][winner] += 1
        lines.append("")
        lines.append("Best planner per group (number of groups it wins alone; ties not counted):")
        lines.append("")
        for metric, counts in best.items():
            text = ", ".join(f"{_label(p)} {n}" for p, n in sorted(counts.items(), key=lambda kv: -kv[1]))
            lines.append(f"- {metric}: {text or '-'}")
    lines.append("")
    return lines


def _compute_section(stats: dict[CellKey, CellStats]) -> list[str]:
    """Compute per planning cycle, per planner, weighted by runs."""
    lines = ["## Compute per planning cycle (wall clock)", ""]
    lines += [
        "| planner | mean (ms) | p50 (ms) | p95 (ms) | max (ms) | CPU mean (ms) | cycles/run | tree nodes | inferences/run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    per_planner: dict[str, list[CellStats]] = defaultdict(list)
    for s in stats.values():
        per_planner[s.planner].append(s)
    for planner in [p for p in reversed(PAPER_ORDER) if p in per_planner] + [
        p for p in per_planner if p not in PAPER_ORDER
    ]:
        cells = per_planner[planner]
        w = [c.runs for c in cells]

        def wmean(attr: str, cells: list[CellStats] = cells, w: list[int] = w) -> float:
            vals = [(getattr(c, attr), n) for c, n in zip(cells, w) if not math.isnan(getattr(c, attr))]
            return sum(v * n for v, n in vals) / sum(n for _, n in vals) if vals else math.nan

        lines.append(
            f"| {_label(planner)} | {_num(1e3 * wmean('compute_mean_s'), '.1f')} | "
            f"{_num(1e3 * wmean('compute_p50_s'), '.1f')} | "
            f"{_num(1e3 * wmean('compute_p95_s'), '.1f')} | "
            f"{_num(1e3 * max(c.compute_max_s for c in cells), '.1f')} | "
            f"{_num(1e3 * wmean('cpu_mean_s'), '.1f')} | "
            f"{_num(wmean('cycles_mean'), '.0f')} | {_num(wmean('tree_size_mean'), '.0f')} | "
            f"{_num(wmean('inference_mean'), '.1f')} |"
        )
    lines.append("")
    return lines


def _winner(cells: list[CellStats], metric: str) -> str | None:
    """The single best planner of a group on ``metric``; None on a tie or without values."""
    if metric == "success":
        values = [(c.success_rate, c.planner) for c in cells]
        best = max((v for v, _ in values), default=math.nan)
    else:
        attr = "time_mean" if metric == "time" else "length_mean"
        values = [(getattr(c, attr), c.planner) for c in cells if not math.isnan(getattr(c, attr))]
        best = min((v for v, _ in values), default=math.nan)
    winners = [p for v, p in values if v == best]
    return winners[0] if len(winners) == 1 else None


def write_report(text: str, path: Path) -> Path:
    """Write ``text`` atomically to ``path``."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def recorded_crowd_notes(records: Sequence[dict[str, Any]]) -> list[str]:
    """One note per recorded crowd (``kind: recorded``, records with ``recorded_crowd``): the mean
    people in view against the target and how many walkers and stretches were left out (through an
    obstacle, within a person radius of one or off the map) or dropped at the start or goal, over
    that crowd's distinct runs (each run's crowd is counted once, not once per planner)."""
    runs: dict[str, dict[tuple[str, int, int], dict[str, Any]]] = defaultdict(dict)
    for r in records:
        info = r.get("recorded_crowd")
        if isinstance(info, Mapping):
            runs[r["crowd"]][(r["map"], r["size"], r["run"])] = dict(info)
    notes = []
    for crowd, by_run in runs.items():
        infos = list(by_run.values())

        def total(key: str, infos: list[dict[str, Any]] = infos) -> int:
            return int(sum(int(i.get(key, 0)) for i in infos))

        files = sorted({str(i.get("file")) for i in infos})
        short = sum(bool(i.get("short")) for i in infos)
        notes.append(
            f"recorded crowd {crowd}: {len(infos)} run crowd(s) from {', '.join(files)}; mean people in view "
            f"{sum(float(i['mean_in_view']) for i in infos) / len(infos):.1f} (target {float(infos[0]['target']):g})"
            f"{f', {short} run(s) short of it' if short else ''}; left out (obstacle, map edge): "
            f"{total('stretches_left_out')} stretch(es) of {total('walkers_cut')} walker(s), "
            f"{total('walkers_left_out')} of them entirely, of {total('walkers')} in the windows; "
            f"{total('dropped_start_goal')} dropped on the start or goal at t = 0; {total('thinned')} thinned to the target, "
            f"{total('walkers_kept')} kept ({total('walkers_kept_cut')} of them vanish at an obstacle or the map edge "
            "and come back as another id)"
            + (
                f"; {total('detours')} blocked stretch(es) walked round ({total('detours_failed')} too long)"
                if any("detours" in i for i in infos)
                else ""
            )
            + (
                f"; {total('lead_ins')} stretch(es) walked in, {lead_s / max(total('lead_ins'), 1):.1f} s each on average"
                if (lead_s := sum(float(i.get("lead_in_total_s", 0.0)) for i in infos))
                else ""
            )
        )
    return notes
