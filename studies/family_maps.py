"""The planners on the data stage's map families (maps unlike the paper's), without people.

    python -m studies.family_maps [--families rooms offices maze] [--maps 8]
        [--planners risk_rrt namr_rrt] [--max-time 240]

For map ``k`` of each family (``datagen.families.draw_map`` at 300 px, 0.054 m/px, seed
``k + 10``) the start is the most open cell of the left fifth of the map and the goal that of the
right fifth (start heading 0). Each planner (for a robot of the given square footprint) runs one static episode
(:func:`bench.sim.run_episode`, the benchmark's simulator; NMR/NAMR-RRT with the shipped
geodesic network) and the outcome, time and length are printed per map, then counted per family
and planner. ``goal_unreachable`` is a ``reset`` status: the robot's disc does not fit through the
doors between start and goal.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

import numpy as np

import plugin
from bench.recorded import TrajectoryCrowd
from bench.sim import SimConfig, run_episode
from datagen.config import DatagenConfig
from datagen.families import draw_map
from plugin.world.occupancy import OccupancyMap

RESOLUTION = 0.054
MODEL = Path(__file__).resolve().parents[1] / "checkpoints" / "namr_pointnet2_geodesic.onnx"


def family_problem(family: str, k: int, size: int = 300) -> tuple[OccupancyMap, np.ndarray, np.ndarray]:
    """Map ``k`` of ``family`` at ``size`` px (0.054 m/px), its start pose ``(3,)`` and goal ``(2,)``
    (metres, radians)."""
    free = draw_map(family, DatagenConfig(map_size=int(size)).map_spec(), np.random.default_rng(k + 10))
    occ = OccupancyMap(free, RESOLUTION)
    field = occ.distance_field_m
    w = free.shape[1]
    cols = np.arange(w)[None, :]

    def most_open(c0: int, c1: int) -> np.ndarray:
        row, col = np.unravel_index(np.argmax(np.where((cols >= c0) & (cols < c1), field, 0.0)), field.shape)
        return occ.grid_to_world(np.array([float(col), float(row)]))

    return occ, np.append(most_open(0, w // 5), 0.0), most_open(4 * w // 5, w)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", default=["rooms", "offices", "maze"])
    parser.add_argument("--maps", type=int, default=8, help="maps per family (k = 0 .. maps - 1)")
    parser.add_argument("--planners", nargs="+", default=["risk_rrt", "namr_rrt"])
    parser.add_argument("--max-time", type=float, default=240.0, help="simulated time limit, s")
    parser.add_argument(
        "--robot-size", type=float, default=0.45, help="side of the robot's square footprint, m (default 0.45)"
    )
    args = parser.parse_args(argv)
    robot = plugin.RobotModel(length=args.robot_size, width=args.robot_size)
    counts: Counter[tuple[str, str, str]] = Counter()
    print("| family | map | planner | outcome | time (s) | length (m) | wall clock (s) |")
    print("|---|---|---|---|---|---|---|")
    for family in args.families:
        for k in range(args.maps):
            occ, start, goal = family_problem(family, k)
            for name in args.planners:
                heuristic = None
                if name in ("nmr_rrt", "namr_rrt"):
                    heuristic = plugin.NeuralHeuristic(plugin.OnnxRegionModel(str(MODEL)), occ, deterministic=True)
                planner = plugin.make_planner(name, occ, robot=robot, heuristic=heuristic, rng=k)
                t0 = time.perf_counter()
                res = run_episode(
                    planner, occ, robot, TrajectoryCrowd([], []), start, goal, SimConfig(max_time=args.max_time)
                )
                if heuristic is not None:
                    heuristic.close()
                outcome = res.outcome.value
                counts[(family, name, outcome)] += 1
                print(
                    f"| {family} | {k} | {name} | {outcome} | {res.execution_time:.1f} | {res.trajectory_length:.1f} | {time.perf_counter() - t0:.0f} |",
                    flush=True,
                )
    print("\n| family | planner | outcomes |\n|---|---|---|")
    for family in args.families:
        for name in args.planners:
            got = {o: n for (f, p, o), n in sorted(counts.items()) if f == family and p == name}
            print(f"| {family} | {name} | {', '.join(f'{o} {n}' for o, n in got.items())} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
