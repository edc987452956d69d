"""Planning efficiency as motion-planning benchmarks measure it: one plan from a standing start.

The closed loop of :mod:`bench.sim` mixes planning with driving and people. Here a planner plans
once, with no motion and no people, until its tree first reaches the goal region, as OMPL's
benchmarks time a planner's ``solve``. The planner is stepped again and again at the same instant,
so its root stays and every step grows the same tree (the step contract: a step less than
``dt / 2`` after the last keeps the root). The tree's depth and size limits are raised
(:data:`ONESHOT_LIMITS`) so that a far goal is reachable at all.

Example::

    from bench.oneshot import plan_once, oneshot_config
    planner = plugin.make_planner("namr_rrt", occ, heuristic=h, config=oneshot_config("namr_rrt"), rng=0)
    result = plan_once(planner, start_pose, goal_xy, max_iterations=20000)
    result.solved, result.iterations, result.planning_time_s
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from plugin.interfaces import Status
from plugin.planners import config_class
from plugin.planners.core import TreePlanner

#: Planner fields raised for a one-shot plan: a tree deep and large enough for any goal of the
#: benchmark's maps (1000 levels of 0.2 s = 200 s of driving), no wall-clock budget.
ONESHOT_LIMITS: dict[str, Any] = {"horizon_steps": 1000, "max_nodes": 200_000, "budget": "iterations"}
#: Growth iterations per step while planning once (the stopping check runs after each step).
ONESHOT_CHUNK = 50

__all__ = [
    "ONESHOT_LIMITS",
    "OneShotResult",
    "oneshot_config",
    "plan_once",
    "render_oneshot_report",
    "unsolved_picture_name",
]


@dataclass(frozen=True)
class OneShotResult:
    """What one plan from a standing start took.

    Attributes:
        solved: the tree reached the goal region within ``max_iterations``.
        iterations: growth iterations run (the planner's ``CycleInfo.iterations`` summed).
        planning_time_s: wall-clock seconds of the steps, s.
        nodes: root-tree nodes at the end.
        trajectory_length_m: length of the branch to the goal region, m (None when not solved).
        status: the planner's reset status (``running`` when it could plan).
    """

    solved: bool
    iterations: int
    planning_time_s: float
    nodes: int
    trajectory_length_m: float | None
    status: str

    def record(self) -> dict[str, Any]:
        """The fields as a JSON-ready dict (for ``results.jsonl``)."""
        return asdict(self)


def oneshot_config(name: str, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The config mapping of planner ``name`` for a one-shot plan: ``overrides`` (e.g. the sweep's
    ``planner_configs.<name>``), then :data:`ONESHOT_LIMITS`, and ``iterations_per_cycle`` =
    :data:`ONESHOT_CHUNK`, ``initial_iterations`` 0 (the budget is counted here, not per cycle)."""
    known = {f for f in config_class(name).__dataclass_fields__}
    merged = {**dict(overrides or {}), **ONESHOT_LIMITS, "iterations_per_cycle": ONESHOT_CHUNK, "initial_iterations": 0}
    return {k: v for k, v in merged.items() if k in known}


def plan_once(planner: TreePlanner, start_pose: np.ndarray, goal_xy: np.ndarray, max_iterations: int) -> OneShotResult:
    """Reset ``planner`` and grow its tree at ``start_pose`` ``(3,)`` (m, rad) until a node lies in
    the region of ``goal_xy`` ``(2,)`` m, or ``max_iterations`` growth iterations have run, or the
    tree can grow no more.

    Raises:
        ValueError: ``max_iterations`` < 1.
    """
    if max_iterations < 1:
        raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
    start = np.asarray(start_pose, dtype=np.float64)
    goal = np.asarray(goal_xy, dtype=np.float64)
    status = planner.reset(start, goal)
    if status is not Status.RUNNING:
        return OneShotResult(False, 0, 0.0, 0, None, status.value)
    nobody = np.zeros((0, 3))
    iterations, elapsed, nodes = 0, 0.0, 0
    while iterations < max_iterations:
        tic = time.perf_counter()
        res = planner.step(0.0, start, nobody)  # the same instant: the root stays, the tree grows
        elapsed += time.perf_counter() - tic
        grown = int(res.info.iterations or 0)
        iterations += grown
        nodes = res.info.tree_size
        reached = planner.growth.goal_node  # a root-tree node in the goal region (growth stops there)
        if reached >= 0:
            xy = planner.tree.states[planner.tree.path(reached), :2]
            length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
            return OneShotResult(True, iterations, elapsed, nodes, length, status.value)
        if grown == 0:  # full, or nothing left to grow
            break
    return OneShotResult(False, iterations, elapsed, nodes, None, status.value)


def unsolved_picture_name(planner: str, map_name: str, size: int, run: int) -> str:
    """File name (under ``<out_dir>/pictures``) of the search picture of an unsolved one-shot run."""
    return f"oneshot_unsolved_{planner}_{map_name}_{size}_run{run}.png"


#: The planner every other is paired with in the report (NAMR-RRT is Multi-Risk-RRT plus guidance).
_REFERENCE = "namr_rrt"


def _median(values: Sequence[float]) -> float:
    return float(np.median(values)) if len(values) else math.nan


def _fmt(value: float, digits: int = 0) -> str:
    return "-" if math.isnan(value) else f"{value:.{digits}f}"


def render_oneshot_report(
    records: Sequence[Mapping[str, Any]],
    title: str,
    command: str | None = None,
    budget: int | None = None,
    map_labels: Mapping[tuple[str, int], str] | None = None,
    pictures: Mapping[str, str] | None = None,
) -> str:
    """The Markdown report of a ``mode: oneshot`` sweep: per map and size, each planner's solved
    runs and medians (iterations, planning time, nodes, length over the shortest path), then
    NAMR-RRT paired with each other planner run by run (the median ratio of iterations, and of
    planning time, over the runs both solved; an unsolved run counts at the budget), then the
    unsolved runs with their search pictures (``pictures``: run key -> path relative to the report)."""
    lines = [f"# {title}", ""]
    if command:
        lines += ["Command:", "", "```", command, "```", ""]
    lines += [
        "One plan per run from a standing start, no people, until the tree first reaches the goal region "
        f"(mode=oneshot; at most {budget if budget is not None else '?'} growth iterations). Medians over the runs "
        "each planner solved; `len/opt` is the plan's length over the shortest collision-free path.",
        "",
    ]
    groups: dict[tuple[str, int], dict[str, dict[int, Mapping[str, Any]]]] = defaultdict(lambda: defaultdict(dict))
    for r in records:
        groups[(str(r["map"]), int(r["size"]))][str(r["planner"])][int(r["run"])] = r
    for (map_name, size), by_planner in groups.items():
        name = (map_labels or {}).get((map_name, size), f"{map_name}, {size} px")
        lines += [
            f"## {name}",
            "",
            "| planner | solved | iterations | planning time (s) | nodes | len/opt |",
            "|---|---|---|---|---|---|",
        ]
        for planner, runs in by_planner.items():
            ok = [r for r in runs.values() if r["success"]]
            ratio = [r["trajectory_length_m"] / r["shortest_path_m"] for r in ok if r.get("shortest_path_m")]
            lines.append(
                f"| {planner} | {len(ok)}/{len(runs)} | {_fmt(_median([r['iterations'] for r in ok]))} | "
                f"{_fmt(_median([r['planning_time_s'] for r in ok]), 2)} | {_fmt(_median([r['nodes'] for r in ok]))} | "
                f"{_fmt(_median(ratio), 2)} |"
            )
        lines.append("")
        ref = by_planner.get(_REFERENCE)
        others = [p for p in by_planner if p != _REFERENCE]
        if ref is not None and others:
            lines += [
                f"Paired with {_REFERENCE}, run by run (its value over the other's; < 1: {_REFERENCE} needs less):",
                "",
                "| other planner | runs | median iterations ratio | median time ratio |",
                "|---|---|---|---|",
            ]
            for planner in others:
                both = sorted(set(ref) & set(by_planner[planner]))
                it = [ref[k]["iterations"] / max(by_planner[planner][k]["iterations"], 1) for k in both]
                tm = [ref[k]["planning_time_s"] / max(by_planner[planner][k]["planning_time_s"], 1e-9) for k in both]
                lines.append(f"| {planner} | {len(both)} | {_fmt(_median(it), 2)} | {_fmt(_median(tm), 2)} |")
            lines.append("")
    unsolved = [r for r in records if r.get("outcome") == "unsolved"]
    if unsolved:
        lines += [
            "## Unsolved runs",
            "",
            "Each picture shows the search as it stood when the budget ran out: root tree (blue), sub-trees, "
            "the network's region (yellow) and waypoints (red).",
            "",
            "| planner | map | size | run | iterations | nodes | search |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in unsolved:
            pic = (pictures or {}).get(str(r["key"]))
            lines.append(
                f"| {r['planner']} | {r['map']} | {r['size']} | {r['run']} | {r['iterations']} | {r['nodes']} | "
                + (f"[picture]({pic})" if pic else "-")
                + " |"
            )
        lines.append("")
    return "\n".join(lines)
