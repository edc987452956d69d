"""One-shot planning efficiency on the data stage's map families (issue 24's target at 600 px).

    python -m studies.family_oneshot --out DIR [--families rooms offices maze] [--size 600]
        [--maps 2] [--first 0] [--runs 5] [--planners multi_risk_rrt namr_rrt] [--workers 2]
        [--robot-clearance] [--pictures]

Writes ``--maps`` maps of each family from index ``--first`` on
(:func:`studies.budget_curves.family_map_configs`: map ``k`` from seed ``k + 10``) as PNG files into ``DIR/maps`` and runs ``python -m bench mode=oneshot`` on
them as file maps, with the geodesic network (the one for maps of one's own), into ``DIR/oneshot``
(resumable). The sweep's ``report.md`` pairs NAMR-RRT with each other planner run by run (median
ratio of iterations); this prints, per family, each planner's solved runs and median iterations
and the median paired ratio NAMR-RRT / Multi-Risk-RRT.
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import defaultdict
from pathlib import Path

import yaml

from bench.runner import run_benchmark
from studies.budget_curves import family_and_size, family_map_configs


def summary(records: list[dict]) -> str:
    """Markdown table per family: solved and median iterations per planner, NAMR / Multi ratio."""
    by: dict[str, dict[str, dict[tuple[str, int], dict]]] = defaultdict(lambda: defaultdict(dict))
    for r in records:
        family = family_and_size(r["map"])[0]
        by[family][r["planner"]][(r["map"], r["run"])] = r
    lines = ["| family | planner | solved | median iterations | NAMR-RRT / Multi-Risk-RRT, median of paired ratios |"]
    lines.append("|---|---|---|---|---|")
    for family, planners in sorted(by.items()):
        namr, multi = planners.get("namr_rrt", {}), planners.get("multi_risk_rrt", {})
        pairs = [namr[k]["iterations"] / multi[k]["iterations"] for k in sorted(set(namr) & set(multi))]
        for name, runs in sorted(planners.items()):
            rs = list(runs.values())
            ratio = f"{statistics.median(pairs):.2f} ({len(pairs)} pairs)" if name == "namr_rrt" and pairs else ""
            med = statistics.median(r["iterations"] for r in rs)
            lines.append(f"| {family} | {name} | {sum(r['solved'] for r in rs)}/{len(rs)} | {med:.0f} | {ratio} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--families", nargs="+", default=["rooms", "offices", "maze"])
    ap.add_argument("--size", type=int, default=600)
    ap.add_argument("--maps", type=int, default=2)
    ap.add_argument("--first", type=int, default=0, help="the first map index (map k is drawn from seed k + 10)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--planners", nargs="+", default=["multi_risk_rrt", "namr_rrt"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="PLANNER.FIELD=VALUE",
        help="planner config overrides, e.g. namr_rrt.region_window=2 (values as YAML/JSON)",
    )
    ap.add_argument(
        "--robot-clearance",
        action="store_true",
        help="the network sees where the robot fits (heuristic.robot_clearance)",
    )
    ap.add_argument(
        "--pictures",
        action="store_true",
        help="draw each unsolved run's search into OUT/oneshot/pictures (listed in the report)",
    )
    args = ap.parse_args(argv)
    overrides: dict[str, dict[str, object]] = {}
    for item in args.set:
        key, _, value = item.partition("=")
        planner, _, field = key.partition(".")
        if not (planner and field and value):
            ap.error(f"--set takes PLANNER.FIELD=VALUE, got {item!r}")
        overrides.setdefault(planner, {})[field] = yaml.safe_load(value)
    out = Path(args.out)
    maps = family_map_configs(out, args.families, [args.size], args.maps, args.first)
    run_benchmark(
        {
            "mode": "oneshot",
            "planners": args.planners,
            "maps": list(maps),
            "map_configs": maps,
            "sizes": [300],  # a file map runs at its own size
            "runs": args.runs,
            "workers": args.workers,
            "heuristic": {
                "kind": "onnx",
                "model_path": "shipped:namr_pointnet2_geodesic.onnx",
                "robot_clearance": args.robot_clearance,
            },
            "pictures": {"bars": False, "trajectories": False, "snapshots": args.pictures},
            "out_dir": str(out / "oneshot"),
            **({"planner_configs": overrides} if overrides else {}),
        }
    )
    records = [json.loads(line) for line in (out / "oneshot" / "results.jsonl").read_text().splitlines()]
    print(summary(records))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
