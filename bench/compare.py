"""Compare two benchmark result files run by run: ``python -m bench.compare BEFORE AFTER``.

Each argument is a ``results.jsonl`` (or the folder holding it). Runs are matched by their key
(``map/size/crowd/planner/run``); the deterministic fields (:data:`FIELDS`: outcome, simulated
execution time, trajectory length, cycle count) must agree exactly. Prints one line per
differing run and a summary; exits 1 when any run differs or is missing on one side, so a
refactor that must not change behaviour can be checked with one command (docs/ARCHITECTURE.md).

``--paired`` compares two settings instead (the same crowds, a changed parameter): per planner
and over all runs both sides hold, the paired difference AFTER - BEFORE of success and of a
contact with the robot moving (mean ± standard error of the per-run differences, in percentage
points, :func:`bench.metrics.paired_difference`), the counts on each side and how many runs went
up and down (a one-shot ``mode=oneshot`` record's success is ``solved``), and over the runs both
sides reached the paired difference of time to goal and trajectory length, and for one-shot
records the growth iterations of every pair (an unsolved run at its cap): the median of the
paired ratios and the mean difference; exits 0. ``--by
crowd|map|scene`` adds the same lines per planner and group (``scene``: the recording file a run
of a recorded crowd drew, so a held-out scene can be read apart).
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bench.metrics import paired_difference

#: fields that a behaviour-preserving change keeps identical in the ``iterations`` budget
FIELDS = ("outcome", "execution_time_s", "trajectory_length_m", "cycles")


def load_results(path: str | Path) -> dict[str, dict[str, Any]]:
    """Rows of a ``results.jsonl`` (a file, gzipped or not, or the folder holding it), keyed by run key."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.jsonl"
    rows: dict[str, dict[str, Any]] = {}
    with gzip.open(p, "rt") if p.suffix == ".gz" else p.open() as fh:
        for line in fh:
            if line.strip():
                row = json.loads(line)
                rows[row["key"]] = row
    return rows


def compare(before: dict[str, dict[str, Any]], after: dict[str, dict[str, Any]]) -> list[str]:
    """One message per run that is missing on one side or differs in a field of :data:`FIELDS`."""
    problems = [f"{k}: only in before" for k in sorted(before.keys() - after.keys())]
    problems += [f"{k}: only in after" for k in sorted(after.keys() - before.keys())]
    for key in sorted(before.keys() & after.keys()):
        diff = [
            f"{f} {before[key].get(f)!r} -> {after[key].get(f)!r}"
            for f in FIELDS
            if before[key].get(f) != after[key].get(f)
        ]
        if diff:
            problems.append(f"{key}: " + ", ".join(diff))
    return problems


#: per-run outcomes :func:`paired_lines` compares
PAIRED = {
    "success": lambda r: float(bool(r.get("success"))),
    "contact with the robot moving": lambda r: float(bool(r.get("contact_robot_moving"))),
}

#: per-run measures :func:`paired_lines` compares over the runs both sides reached: (field, unit)
PAIRED_REACHED = {
    "time to goal": ("execution_time_s", "s"),
    "trajectory length": ("trajectory_length_m", "m"),
}


#: ``--by``: what a record is grouped by besides its planner
GROUPS = {
    "crowd": lambda r: str(r["crowd"]),
    "map": lambda r: str(r["map"]),
    "scene": lambda r: str((r.get("recorded_crowd") or {}).get("file", r["crowd"])),  # the recording a run drew
}


def paired_lines(
    before: dict[str, dict[str, Any]], after: dict[str, dict[str, Any]], by: str | None = None
) -> list[str]:
    """``--paired``: one line per planner (and ``all``) and outcome of :data:`PAIRED`, then per
    measure of :data:`PAIRED_REACHED`; with ``by`` (a key of :data:`GROUPS`, read from the before
    record) one line per planner and group too."""
    keys = sorted(before.keys() & after.keys())
    planners = sorted({before[k]["planner"] for k in keys})
    group = GROUPS[by] if by else None
    cells: list[tuple[str, str | None]] = [(p, None) for p in [*planners, "all"]]
    if group is not None:
        values = sorted({group(before[k]) for k in keys})
        cells = [(p, v) for p in [*planners, "all"] for v in [*values, None]]

    def cell_keys(planner: str, g: str | None) -> list[str]:
        return [
            k
            for k in keys
            if (planner == "all" or before[k]["planner"] == planner)
            and (g is None or group is None or group(before[k]) == g)
        ]

    lines = []
    for name, value in PAIRED.items():
        for planner, g in cells:
            ks = cell_keys(planner, g)
            if not ks:
                continue
            a, b = [value(after[k]) for k in ks], [value(before[k]) for k in ks]
            d = paired_difference(a, b)
            up, down = sum(x > y for x, y in zip(a, b)), sum(x < y for x, y in zip(a, b))
            lines.append(
                f"{name}, {_label(planner, g)}: after - before {100 * d.mean:+.1f} ± {100 * d.se:.1f} pp over {d.n} paired runs"
                f" ({int(sum(b))} -> {int(sum(a))}; +{up} / -{down} runs)"
            )
    for name, (field, unit) in PAIRED_REACHED.items():
        for planner, g in cells:
            ks = [
                k
                for k in cell_keys(planner, g)
                if before[k].get("success")
                and after[k].get("success")
                and None not in (before[k].get(field), after[k].get(field))
            ]
            if ks:
                d = paired_difference([float(after[k][field]) for k in ks], [float(before[k][field]) for k in ks])
                lines.append(
                    f"{name}, {_label(planner, g)}: after - before {d.mean:+.2f} ± {d.se:.2f} {unit} over {d.n} runs both reached"
                )
    for planner, g in cells:  # one-shot records: growth iterations of every pair (an unsolved run at its cap)
        ks = [k for k in cell_keys(planner, g) if before[k].get("iterations") and after[k].get("iterations")]
        if ks:
            a, b = [float(after[k]["iterations"]) for k in ks], [float(before[k]["iterations"]) for k in ks]
            d = paired_difference(a, b)
            ratio = float(np.median(np.divide(a, b)))
            lines.append(
                f"iterations, {_label(planner, g)}: median of paired ratios after / before {ratio:.2f}, "
                f"after - before {d.mean:+.0f} ± {d.se:.0f} over {d.n} paired runs"
            )
    return lines


def _label(planner: str, group: str | None) -> str:
    return planner if group is None else f"{planner}, {group}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument(
        "--paired", action="store_true", help="paired differences of success and moving contacts (two settings)"
    )
    parser.add_argument("--by", choices=sorted(GROUPS), help="--paired: also per crowd, map or recorded scene")
    args = parser.parse_args(argv)
    before, after = load_results(args.before), load_results(args.after)
    if args.paired:
        print("\n".join(paired_lines(before, after, args.by)))
        return 0
    problems = compare(before, after)
    for line in problems:
        print(line)
    same = len(before.keys() & after.keys()) - sum(1 for p in problems if "only in" not in p)
    print(f"{same} of {len(before.keys() | after.keys())} runs identical in {', '.join(FIELDS)}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
