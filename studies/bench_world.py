"""Time the world model: scenario maps, synthetic crowds, crowd replay and risk evaluation.

    .venv/bin/python -m studies.bench_world [--sizes 300 700] [--repeats 3]

Prints a markdown table of medians over ``--repeats`` (seconds or milliseconds as labelled):
building the map (rasterise + distance field), generating the ``dynamic3`` crowd (730 s of
walking) cold (route network built) and warm (network memoised, i.e. every later seed of the
map), one ``positions(t)`` query, and one ``RiskModel.collision`` call for 5000 nodes x 20
pedestrians x 30 prediction times.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.risk import RiskModel
from plugin.world.robot import RobotModel
from bench.crowds import make_crowd
from bench.routes import clear_route_cache
from bench.scenarios import SCENARIO_MAPS, make_scenario


def _median(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 700])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    robot = RobotModel()
    print(
        "| map | size | map + distance field (ms) | dynamic3 crowd cold (s) | warm (s) "
        "| positions(t) (ms) | risk 5000x20 (ms) |"
    )
    print("|---|---|---|---|---|---|---|")
    for size in args.sizes:
        for name in SCENARIO_MAPS:
            t_map = _median(lambda: make_scenario(name, size).map.distance_field_m, args.repeats)
            sc = make_scenario(name, size)

            def cold() -> None:
                clear_route_cache()
                make_crowd("dynamic3", sc, seed=0)

            t_cold = _median(cold, args.repeats)
            seeds = iter(range(1, 1 + args.repeats))
            t_warm = _median(lambda: make_crowd("dynamic3", sc, seed=next(seeds)), args.repeats)
            crowd = make_crowd("dynamic3", sc, seed=0)
            t_query = _median(lambda: [crowd.positions(t) for t in np.linspace(0, 700, 100)], args.repeats) / 100
            tracker = CrowdTracker(CrowdConfig())
            tracker.update(0.0, crowd.positions(0.0))
            tracker.update(0.2, crowd.positions(0.2))
            means, sigmas = tracker.predict(0.2 + 0.2 * np.arange(30))
            risk = RiskModel(sc.map, robot.radius, tracker.radius)
            rng = np.random.default_rng(0)
            xy = sc.map.sample_free_m(rng, 5000)
            idx = rng.integers(0, 30, 5000)
            t_risk = _median(lambda: risk.collision(xy, idx, means, sigmas), args.repeats)
            print(
                f"| {name} | {size} | {1e3 * t_map:.1f} | {t_cold:.2f} | {t_warm:.3f} "
                f"| {1e3 * t_query:.3f} | {1e3 * t_risk:.1f} |"
            )


if __name__ == "__main__":
    main()
