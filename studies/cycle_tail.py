"""What makes the slowest planning cycles slow (issue 26, "the cycle's tail").

    python -m studies.cycle_tail [--planners namr_rrt risk_rrt] [--maps map1] [--crowds dynamic3]
        [--runs 3] [--share 0.05] [bench override key=value ...]

Runs benchmark episodes exactly as ``python -m bench`` does (``conf/bench.yaml`` composed with the
overrides: the shipped ONNX network for the guided planners, the iteration budget) and records,
for every planning cycle, its wall-clock time with what the cycle did
(:class:`plugin.CycleInfo`: a netInfer request, an inference, how the root moved, nodes pruned,
tree and sub-tree sizes, a fallback). It then compares the slowest ``--share`` of the cycles (per planner, over all runs)
with the rest: how often each kind of event happens in each group and the mean tree size. A
kind that is far more frequent among the slow cycles is what the tail is made of.

Run it in a process without torch (onnxruntime is ~2x slower beside it) and read the wall-clock
figures as load-dependent; the event shares are what survive a shared machine.
A reference operation (a numpy add of 150 floats) is timed at the start for that reason.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from typing import Any

import numpy as np
from tqdm import tqdm

from bench.config import bench_config_from_mapping
from studies.bench_values import bench_values
from bench.episodes import EpisodeFactory, Job
from bench.sim import CycleRecord
from studies.bench_planner_cycle import reference_us


def collect(factory: EpisodeFactory, job: Job) -> list[dict[str, Any]]:
    """One episode; per planning cycle: wall-clock seconds of the step and the cycle's events."""
    rows: list[dict[str, Any]] = []
    inferences = [0]

    def hook(rec: CycleRecord) -> None:
        info = rec.result.info
        inferred = info.inference_count > inferences[0]
        inferences[0] = info.inference_count
        if info.planned:
            rows.append(
                {
                    "wall": rec.compute_s,
                    "requested": bool(info.requested),
                    "inferred": inferred,
                    "measured": info.rerooted == "measured",
                    "pruned": int(info.pruned or 0) > 0,
                    "fallback": info.fallback is not None,
                    "tree": int(info.tree_size),
                    "subtree": int(info.subtree_nodes),
                    "first": info.cycle == 0,
                }
            )

    factory.run(job, on_cycle=hook)
    return rows


def summarise(planner: str, rows: list[dict[str, Any]], share: float) -> list[str]:
    """Table lines comparing the slowest ``share`` of ``rows`` (by wall clock) with the rest."""
    rows = [r for r in rows if not r["first"]]  # the first cycle adds initial_iterations
    wall = np.array([r["wall"] for r in rows]) * 1e3
    cut = float(np.quantile(wall, 1.0 - share))
    slow = [r for r, w in zip(rows, wall) if w >= cut]
    rest = [r for r, w in zip(rows, wall) if w < cut]
    lines = [
        f"### {planner}: {len(rows)} cycles; wall p50 {np.percentile(wall, 50):.1f} ms, p95 "
        f"{np.percentile(wall, 95):.1f} ms, max {wall.max():.1f} ms; the slowest {share:.0%}: >= {cut:.1f} ms",
        "",
        "| event in the cycle | share among the slowest | share among the rest |",
        "|---|---|---|",
    ]
    for key, label in (
        ("requested", "a netInfer request started"),
        ("inferred", "a network inference ran (inference count rose)"),
        ("measured", "re-rooted at the measured pose (tree restarted)"),
        ("pruned", "nodes pruned by the new prediction"),
        ("fallback", "no safe branch (fallback)"),
    ):
        a = np.mean([r[key] for r in slow]) if slow else float("nan")
        b = np.mean([r[key] for r in rest]) if rest else float("nan")
        lines.append(f"| {label} | {a:.0%} | {b:.0%} |")
    lines.append(
        f"| mean tree nodes | {np.mean([r['tree'] for r in slow]):.0f} | {np.mean([r['tree'] for r in rest]):.0f} |"
    )
    lines.append(
        f"| mean sub-tree nodes | {np.mean([r['subtree'] for r in slow]):.0f} | "
        f"{np.mean([r['subtree'] for r in rest]):.0f} |"
    )
    lines.append("")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planners", nargs="+", default=["namr_rrt", "risk_rrt"])
    parser.add_argument("--maps", nargs="+", default=["map1"])
    parser.add_argument("--crowds", nargs="+", default=["dynamic3"])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--share", type=float, default=0.05, help="the slowest share of cycles compared with the rest")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/bench.yaml (key=value)")
    args = parser.parse_args(argv)
    if not 0.0 < args.share < 1.0:
        raise SystemExit(f"--share must lie in (0, 1), got {args.share}")
    values = bench_values(args.overrides)
    values.update(planners=args.planners, maps=args.maps, crowds=args.crowds)
    factory = EpisodeFactory(bench_config_from_mapping(values))
    print(f"reference: {reference_us():.2f} us for a numpy add of 150 floats (about 0.7 us on an idle core)\n")
    per: dict[str, list[dict[str, Any]]] = defaultdict(list)
    jobs = [
        Job(m, 300, c, r, p) for p in args.planners for m in args.maps for c in args.crowds for r in range(args.runs)
    ]
    for job in tqdm(jobs, desc="episodes"):
        per[job.planner] += collect(factory, job)
    for planner, rows in per.items():
        print("\n".join(summarise(planner, rows, args.share)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
