"""Compute-budget curves of the closed loop: success, time and length against growth iterations per cycle.

    python -m studies.budget_curves --out DIR [--budgets 10 25 50 150] [--sizes 300 500 700]
        [--runs 4] [--families rooms offices maze] [--family-sizes 300 600] [--family-maps 2]
        [--first-map 0] [--planners risk_rrt ...] [--workers 1] [--report-only]

For each budget ``B`` every planner runs with ``iterations_per_cycle = B`` (``budget: iterations``,
the benchmark's default; everything else at its default) on static maps, through
``bench.run_benchmark`` (so the records are the benchmark's, resumable: an interrupted study
picks up where it stopped):

* the paper's Map-1/2/3 at ``--sizes`` with the benchmark's default network, into ``DIR/b<B>/paper``
  (``--sizes`` with no value leaves them out);
* ``--family-maps`` maps of each data-stage family from map ``--first-map`` on
  (``studies.family_maps.family_problem``: map
  ``k`` drawn from seed ``k + 10``, start and goal the most open cells of its left and right fifths)
  at ``--family-sizes``, written as PNG files into ``DIR/maps`` and run as the benchmark's file maps
  with the geodesic network (the one ``docs/benchmark.md`` gives for maps of one's own), into
  ``DIR/b<B>/families``.

Then prints one markdown table: per map (and size) and planner, for each budget, the successes,
the median time to the goal and the median length over the shortest path (len/opt) of the
successful runs, then :func:`paired`: where NAMR-RRT is worse than another planner beyond one paired
SE. ``--report-only`` prints both for what is already in ``DIR``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2

from bench.runner import run_benchmark
from plugin.planners import PLANNER_NAMES
from studies.family_maps import RESOLUTION, family_problem

_QUIET = {"bars": False, "trajectories": False, "snapshots": False}


def family_map_configs(
    out: Path, families: list[str], sizes: list[int], count: int, first: int = 0
) -> dict[str, dict[str, Any]]:
    """Write the family maps ``first .. first + count - 1`` as PNG files under ``out / "maps"`` and
    return their file-map configs (``{name: {kind: file, path, resolution, start, goal}}``), one per
    family, map and size."""
    folder = out / "maps"
    folder.mkdir(parents=True, exist_ok=True)
    configs: dict[str, dict[str, Any]] = {}
    for family in families:
        for size in sizes:
            for k in range(first, first + count):
                occ, start, goal = family_problem(family, k, size)
                path = folder / f"{family}{k}_{size}.png"
                if not path.exists():
                    cv2.imwrite(str(path), occ.free.astype("uint8") * 255)
                configs[f"{family}{k}_{size}"] = {
                    "kind": "file",
                    "path": str(path),
                    "resolution": RESOLUTION,
                    "start": [float(v) for v in start],
                    "goal": [float(v) for v in goal],
                }
    return configs


def family_and_size(map_name: str) -> tuple[str, str]:
    """``("rooms", "600")`` for a family map named by :func:`family_map_configs` (``rooms0_600``)."""
    name, size = map_name.rsplit("_", 1)
    return name.rstrip("0123456789"), size


def run(args: argparse.Namespace) -> None:
    """Run (or resume) every budget's two sweeps."""
    out = Path(args.out)
    families = (
        family_map_configs(out, args.families, args.family_sizes, args.family_maps, args.first_map)
        if args.families
        else {}
    )
    for budget in args.budgets:
        common = {
            "planners": args.planners,
            "crowds": ["static"],
            "runs": args.runs,
            "workers": args.workers,
            "budget": "iterations",
            "pictures": dict(_QUIET),
            "planner_configs": {p: {"iterations_per_cycle": int(budget)} for p in args.planners},
        }
        if args.sizes:
            run_benchmark(
                {
                    **common,
                    "maps": ["map1", "map2", "map3"],
                    "sizes": args.sizes,
                    "out_dir": str(out / f"b{budget}" / "paper"),
                }
            )
        if families:
            run_benchmark(
                {
                    **common,
                    "maps": list(families),
                    "map_configs": families,
                    "sizes": [300],  # a file map runs at its own size
                    "heuristic": {"kind": "onnx", "model_path": "shipped:namr_pointnet2_geodesic.onnx"},
                    "out_dir": str(out / f"b{budget}" / "families"),
                }
            )


def _records(out: Path, budgets: list[int]) -> list[tuple[int, str, dict[str, Any]]]:
    """``(budget, part, record)`` of every run under ``out`` (``part``: ``paper`` or ``families``)."""
    rows = []
    for budget in budgets:
        for part in ("paper", "families"):
            path = out / f"b{budget}" / part / "results.jsonl"
            if path.exists():
                rows += [(budget, part, json.loads(line)) for line in path.read_text().splitlines()]
    return rows


def table(out: Path, budgets: list[int], planners: list[str]) -> str:
    """The markdown table of the records under ``out`` (see the module docstring)."""
    cells: dict[tuple[str, str], dict[int, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for budget, part, r in _records(out, budgets):
        # rooms0_600 -> rooms 600: the maps of a family and size together
        label = " ".join(family_and_size(r["map"])) if part == "families" else f"{r['map']} {r['size']}"
        cells[(label, r["planner"])][budget].append(r)
    head = "| map | planner | " + " | ".join(f"{b} it: success / time (s) / len/opt" for b in budgets) + " |"
    lines = [head, "|---|---|" + "---|" * len(budgets)]
    order = {p: i for i, p in enumerate(planners)}
    for (label, planner), per in sorted(cells.items(), key=lambda kv: (kv[0][0], order.get(kv[0][1], 99))):
        row = [label, planner]
        for budget in budgets:
            rs = per.get(budget, [])
            ok = [r for r in rs if r["success"]]
            if not rs:
                row.append("-")
                continue
            time_s = statistics.median(r["final_time_s"] for r in ok) if ok else float("nan")
            ratio = [r["trajectory_length_m"] / r["shortest_path_m"] for r in ok if r.get("shortest_path_m")]
            rel = f"{statistics.median(ratio):.2f}" if ratio else "-"
            row.append(f"{len(ok)}/{len(rs)} / {time_s:.1f} / {rel}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def _mean_se(values: list[float]) -> tuple[float, float]:
    if len(values) < 2:
        return (values[0] if values else 0.0), 0.0
    return statistics.mean(values), statistics.stdev(values) / math.sqrt(len(values))


def paired(out: Path, budgets: list[int], reference: str = "namr_rrt") -> str:
    """``reference`` against every other planner, run by run, per cell (Map-1/2/3 pooled per size,
    each family per size, each budget): the comparisons where it is worse beyond one paired SE.

    Worse = the mean paired difference (``reference`` minus the other, over the runs both
    reached) of the time to the goal or of the driven length exceeds its standard error, or
    ``reference`` reached fewer runs by more than one SE of the paired success difference. Runs
    that are ``goal_unreachable`` for every planner count as failures for both. Returns a
    Markdown list with the count first."""
    cells: dict[tuple[str, int], dict[str, dict[tuple[str, int, int], dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(dict)
    )
    for budget, part, r in _records(out, budgets):
        label = " ".join(family_and_size(r["map"])) if part == "families" else f"Map-1/2/3 {r['size']}"
        cells[(label, budget)][r["planner"]][(r["map"], r["size"], r["run"])] = r
    worse, compared = [], 0
    for (label, budget), by in sorted(cells.items()):
        mine = by.get(reference, {})
        for other, theirs in sorted(by.items()):
            keys = sorted(set(mine) & set(theirs))
            if other == reference or not keys:
                continue
            compared += 1
            both = [k for k in keys if mine[k]["success"] and theirs[k]["success"]]
            found = []
            won = _mean_se([float(mine[k]["success"]) - float(theirs[k]["success"]) for k in keys])
            if won[0] + won[1] < 0:
                ok = sum(mine[k]["success"] for k in keys), sum(theirs[k]["success"] for k in keys)
                found.append(f"reached {ok[0]} against {ok[1]} of {len(keys)}")
            for field, unit in (("final_time_s", "s"), ("trajectory_length_m", "m")):
                m, se = _mean_se([mine[k][field] - theirs[k][field] for k in both])
                if both and m - se > 0:
                    found.append(f"{field} {m:+.2f} ± {se:.2f} {unit} ({len(both)} pairs)")
            if found:
                worse.append(f"- {label}, {budget} it, against {other}: " + "; ".join(found))
    return "\n".join(
        [f"{reference} worse than another planner beyond one paired SE: {len(worse)} of {compared}", *worse]
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--budgets", type=int, nargs="+", default=[10, 25, 50, 150])
    ap.add_argument("--sizes", type=int, nargs="*", default=[300, 500, 700], help="Map-1/2/3 sizes (none: left out)")
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--families", nargs="*", default=["rooms", "offices", "maze"])
    ap.add_argument("--family-sizes", type=int, nargs="+", default=[300, 600])
    ap.add_argument("--family-maps", type=int, default=2)
    ap.add_argument("--first-map", type=int, default=0, help="the first family map (seed k + 10 for map k)")
    ap.add_argument("--planners", nargs="+", default=list(PLANNER_NAMES))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    if not args.report_only:
        run(args)
    print(table(Path(args.out), args.budgets, args.planners))
    print()
    print(paired(Path(args.out), args.budgets))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
