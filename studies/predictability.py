"""How predictable is each crowd to the planners' tracker? Its self-check, read every cycle.

    python -m studies.predictability [--crowds dynamic1 ... replay3] [--maps map1 map2 map3]
        [--seeds 55] [--duration 60] [--threshold 0.15]

For each map, crowd and seed the crowd walks (no robot) and a map-aware
:class:`plugin.world.crowd.CrowdTracker` observes it every 0.2 s and predicts 6 s ahead, as a
planner does. After every
update its :attr:`~plugin.world.crowd.CrowdTracker.recent_error` (the median error of its own 1 s
predictions over the last people who moved) is read; printed per crowd: its 5th, 50th and 95th
percentiles over all cycles that had one, and the share of those cycles at or below
``--threshold`` (the planners' ``predictable_error``).
"""

from __future__ import annotations

import argparse

import numpy as np

from bench.scenarios import make_crowd, make_scenario
from plugin.world.crowd import CrowdConfig, CrowdTracker

DT = 0.2


def recent_errors(map_name: str, crowd: str, seed: int, duration: float) -> np.ndarray:
    """``(C,)`` the tracker's ``recent_error`` (m) at every cycle of one crowd's walk that had one."""
    sc = make_scenario(map_name)
    people = make_crowd(crowd, sc, seed=seed)
    tracker = CrowdTracker(CrowdConfig(), sc.map)
    out = []
    for k in range(int(round(duration / DT)) + 1):
        tracker.update(k * DT, people.positions(k * DT))
        tracker.predict(k * DT + DT * np.arange(31))  # a planner's prediction grid, 6 s
        if (err := tracker.recent_error) is not None:
            out.append(err)
    return np.array(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crowds", nargs="+", default=["dynamic1", "dynamic2", "dynamic3", "replay1", "replay2", "replay3"])
    parser.add_argument("--maps", nargs="+", default=["map1", "map2", "map3"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[55])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--threshold", type=float, default=0.15)
    args = parser.parse_args(argv)
    print(f"| crowd | cycles | recent_error 5 / 50 / 95 % (m) | share at or below {args.threshold:g} m |")
    print("|---|---|---|---|")
    for crowd in args.crowds:
        v = np.concatenate([recent_errors(m, crowd, s, args.duration) for m in args.maps for s in args.seeds])
        q = np.quantile(v, [0.05, 0.5, 0.95]) if v.size else [float("nan")] * 3
        share = float(np.mean(v <= args.threshold)) if v.size else float("nan")
        print(f"| {crowd} | {v.size} | {q[0]:.2f} / {q[1]:.2f} / {q[2]:.2f} | {100 * share:.0f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
