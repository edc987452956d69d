"""Where a tree's growth iterations go in the cycles before it empties (issue 23, docs/results/tree_truth).

    python -m studies.tree_starvation --planner risk_rrt --map map1 --crowd dynamic2 --run 2 \
        [--truth] [--last 12] [bench override key=value ...]

Runs one benchmark episode exactly as ``python -m bench`` does (``conf/bench.yaml`` composed with the
overrides; with ``--truth`` the planner's tracker is replaced by the crowd's true future, as in
``studies.foresight --mode tree-truth``) and prints, for each of the last ``--last`` planning
cycles: the root tree's size after the cycle, how many of the cycle's root-tree Extends added a
node, the depth of the node each Extend started from (a count per depth 0, 1, 2, ...), and how
many nodes of each depth still have a candidate that Extend could add (``Growth.candidates``: a
control whose motion passes every check and is not yet a child). A tree whose Extends all start
from nodes with no candidate left cannot grow, however many iterations it runs.

A diagnostic: it wraps ``Growth.extend_many``, ``Growth.extend`` and ``Growth._nearest`` of this
process to count, and changes nothing the planner computes.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from bench.config import bench_config_from_mapping
from studies.bench_values import bench_values
from bench.episodes import EpisodeFactory, Job
from bench.sim import CrowdSource, CycleRecord
from plugin.planners.growth import Growth
from studies.foresight import OracleTracker


@contextmanager
def counting_extends(counts: dict[str, Any]) -> Iterator[None]:
    """While open, every root-tree Extend adds to ``counts``: ``tried``, ``added``, and in
    ``depths`` (a list) the depth of the node it started from (``Growth._nearest``'s choice)."""
    many, one, nearest = Growth.extend_many, Growth.extend, Growth._nearest

    def extend_many(self: Growth, targets: np.ndarray) -> np.ndarray:
        out = many(self, targets)
        counts["tried"] += targets.shape[0]
        counts["added"] += int((out >= 0).sum())
        return out

    def extend(self: Growth, x_rand: np.ndarray) -> int:
        new = one(self, x_rand)
        counts["tried"] += 1
        counts["added"] += int(new >= 0)
        return new

    def chosen(self: Growth, targets: np.ndarray) -> np.ndarray:
        parent = nearest(self, targets)
        counts["depths"] += self.tree.depths[parent[parent >= 0]].tolist()
        return parent

    Growth.extend_many, Growth.extend, Growth._nearest = extend_many, extend, chosen  # type: ignore[method-assign]
    try:
        yield
    finally:
        Growth.extend_many, Growth.extend, Growth._nearest = many, one, nearest  # type: ignore[method-assign]


def candidates_left(growth: Growth, node: int) -> int:
    """How many controls Extend could still add to ``node``: its candidates that pass every check
    (``Growth.candidates``) and are not the control of a child it has."""
    controls, _, ok, _, _ = growth.candidates(node)
    used = growth._used_controls(np.array([node]), controls[None])[0]
    return int((ok & ~used).sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="risk_rrt")
    parser.add_argument("--map", default="map1")
    parser.add_argument("--crowd", default="dynamic2")
    parser.add_argument("--run", type=int, default=2)
    parser.add_argument("--truth", action="store_true", help="the planner predicts the crowd's true future")
    parser.add_argument("--sigma", type=float, default=0.1, help="--truth: the prediction's sigma, m")
    parser.add_argument("--last", type=int, default=12, help="cycles printed, counted back from the episode's end")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/bench.yaml (key=value)")
    args = parser.parse_args(argv)
    values = bench_values(["progress=false", *args.overrides])
    values.update(planners=[args.planner], maps=[args.map], crowds=[args.crowd])
    factory = EpisodeFactory(bench_config_from_mapping(values))
    job = Job(args.map, 300, args.crowd, args.run, args.planner)
    scenario = factory.scenario(job.map, job.size, job.run)
    counts: dict[str, Any] = {"tried": 0, "added": 0, "depths": []}
    lines: list[str] = []

    def hook(rec: CycleRecord) -> None:
        tree, growth = rec.planner.tree, rec.planner.growth
        left = np.array([candidates_left(growth, i) for i in range(tree.size)])
        top = int(tree.depths.max(initial=0))
        live = np.bincount(tree.depths[left > 0], minlength=top + 1)
        started = np.bincount(np.array(counts["depths"], dtype=np.int64), minlength=1)
        lines.append(
            f"| {rec.now:.1f} | {tree.size} | {counts['added']} of {counts['tried']} | "
            f"{' '.join(map(str, started.tolist()))} | {' '.join(map(str, live.tolist()))} | "
            f"{rec.result.command[0]:.2f} |"
        )
        counts.update(tried=0, added=0, depths=[])

    def oracle(truth: CrowdSource) -> OracleTracker:
        return OracleTracker(factory.crowd_config, scenario.map, truth, args.sigma)

    with counting_extends(counts):
        result, _ = factory.run(job, on_cycle=hook, predictor=oracle if args.truth else None)
    print(f"{args.planner} on {args.map} / {args.crowd} / run {args.run}: {result.outcome.value} {result.message}\n")
    print(
        "| t (s) | nodes after the cycle | Extends that added a node | depth of the node each Extend started from (count per depth 0, 1, ...) | nodes with a candidate left, by depth | command v (m/s) |"
    )
    print("|---|---|---|---|---|---|")
    print("\n".join(lines[-args.last :]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
