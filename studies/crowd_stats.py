"""How people-like are the built-in crowds? Close encounters, walking into a standing robot, timing.

    .venv/bin/python -m studies.crowd_stats [--seeds 5] [--duration 300] [--points 3]

For the replay crowd ``replay2``, the social-force crowd ``dynamic2`` and ``dynamic2`` with
``react_to_robot`` on (12 people each), on the three 300 px maps and ``--seeds`` seeds:

* **close encounters / min**: a pair of people whose centres come within 0.6 m (two 0.3 m discs
  touching); a pair counts again only after it has separated to 0.8 m (a pair that starts that
  close, only after separating). Per minute of crowd.
* **robot walked into / min**: a robot-sized disc (radius 0.32 m) stands still at ``--points``
  random points on the routes (a uniformly random point of a random anchor-to-anchor route); a
  person walking into it is a centre coming within 0.32 + 0.3 m of the point (counted again after
  leaving to 0.82 m; someone standing there at t = 0 only after leaving). Per minute per standing
  disc. The reactive crowd is simulated with the disc
  reported to it (``observe_robot``) at 10 Hz; the others are the same trajectories as without it.
* **mean speed** of the people (all the time, pauses included), m/s.

Then the generation time of a ``dynamic3`` crowd (20 people, 730 s), median of 3, per map. Prints
markdown tables (``docs/crowds.md`` quotes them).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from bench.crowds import make_crowd, make_reactive_crowd
from bench.replay import CrowdSpec
from bench.routes import route_network
from bench.scenarios import SCENARIO_MAPS, make_scenario

STEP = 0.1  # s, sampling of the trajectories
CLOSE, CLOSE_OFF = 0.6, 0.8  # m
ROBOT_R, PERSON_R = 0.32, 0.3  # m


def onsets(dist: np.ndarray, on: float, off: float) -> int:
    """Entries into ``dist < on`` along the last axis, re-armed only after ``dist > off``; what is
    already within ``on`` at the start counts only after it has separated."""
    d = dist.reshape(-1, dist.shape[-1])
    count = 0
    armed = d[:, 0] >= on
    for k in range(d.shape[1]):
        enter = armed & (d[:, k] < on)
        count += int(enter.sum())
        armed = (armed & ~enter) | (d[:, k] > off)
    return count


def pair_distances(xy: np.ndarray) -> np.ndarray:
    """``(P, T)`` distances of every pair of ``xy (M, T, 2)``."""
    i, j = np.triu_indices(xy.shape[0], 1)
    return np.hypot(*(xy[i] - xy[j]).transpose(2, 0, 1))


def route_points(scenario_name: str, rng: np.random.Generator, count: int) -> np.ndarray:
    """``(count, 2)`` uniformly random points of random anchor-to-anchor routes of a map."""
    sc = make_scenario(scenario_name)
    net = route_network(sc.map, CrowdSpec(num_people=1), np.stack([sc.start_pose[:2], sc.goal_xy]))
    out = []
    n = net.anchors.shape[0]
    for _ in range(count):
        a, b = rng.choice(n, size=2, replace=False)
        path = net.route(int(a), int(b))
        seg = np.hypot(*np.diff(path, axis=0).T)
        s = rng.uniform(0.0, seg.sum())
        k = int(np.searchsorted(np.cumsum(seg), s))
        f = (s - (np.cumsum(seg)[k] - seg[k])) / seg[k]
        out.append(path[k] + f * (path[k + 1] - path[k]))
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--points", type=int, default=3)
    args = parser.parse_args()
    times = np.arange(0.0, args.duration, STEP)
    minutes = args.duration / 60.0
    rows: dict[str, dict[str, Any]] = {
        k: {"close": 0, "hits": 0, "discs": 0, "speed": []}
        for k in ("replay2", "dynamic2", "dynamic2 + react_to_robot")
    }
    crowds = 0
    for name in SCENARIO_MAPS:
        sc = make_scenario(name)
        for seed in range(args.seeds):
            crowds += 1
            points = route_points(name, np.random.default_rng([seed, 99]), args.points)
            for label, kind in (("replay2", "replay2"), ("dynamic2", "dynamic2")):
                xy, _ = make_crowd(kind, sc, seed=seed, duration=args.duration).positions_at(times)
                rows[label]["close"] += onsets(pair_distances(xy), CLOSE, CLOSE_OFF)
                rows[label]["speed"].append(float(np.hypot(*np.diff(xy, axis=1).transpose(2, 0, 1)).mean() / STEP))
                for p in points:
                    gap = np.hypot(*(xy - p).transpose(2, 0, 1))
                    rows[label]["hits"] += onsets(gap, ROBOT_R + PERSON_R, ROBOT_R + PERSON_R + 0.2)
                    rows[label]["discs"] += 1
            row = rows["dynamic2 + react_to_robot"]
            for p in points:
                crowd = make_reactive_crowd("dynamic2", sc, seed=seed, duration=args.duration)
                xy = np.empty((len(crowd), times.size, 2))
                for k, t in enumerate(times):
                    crowd.observe_robot(float(t), p, ROBOT_R)
                    xy[:, k] = crowd.positions(float(t))[:, 1:]
                gap = np.hypot(*(xy - p).transpose(2, 0, 1))
                row["hits"] += onsets(gap, ROBOT_R + PERSON_R, ROBOT_R + PERSON_R + 0.2)
                row["discs"] += 1
                row["close"] += onsets(pair_distances(xy), CLOSE, CLOSE_OFF)
                row["speed"].append(float(np.hypot(*np.diff(xy, axis=1).transpose(2, 0, 1)).mean() / STEP))
    print(
        f"{len(SCENARIO_MAPS)} maps x {args.seeds} seeds x {args.duration:g} s, 12 people; "
        f"{args.points} standing discs per map and seed"
    )
    print()
    print("| crowd | close encounters (< 0.6 m) / min | robot disc walked into / min | mean speed (m/s) |")
    print("|---|---|---|---|")
    for label, r in rows.items():
        n_crowds = crowds if label != "dynamic2 + react_to_robot" else r["discs"]
        close = r["close"] / (n_crowds * minutes)
        hits = r["hits"] / (r["discs"] * minutes)
        print(f"| {label} | {close:.2f} | {hits:.3f} | {np.mean(r['speed']):.2f} |")
    print()
    print("| map | dynamic3 (20 people, 730 s) generation, median of 3 (s) |")
    print("|---|---|")
    for name in SCENARIO_MAPS:
        sc = make_scenario(name)
        make_crowd("dynamic1", sc, seed=0, duration=1.0)  # route network and wall field memoised
        spent = []
        for seed in range(3):
            tic = time.perf_counter()
            make_crowd("dynamic3", sc, seed=100 + seed)
            spent.append(time.perf_counter() - tic)
        print(f"| {name} | {np.median(spent):.2f} |")


if __name__ == "__main__":
    main()
