"""People in view of the recorded crowds ``recorded1/2/3`` on Map-1/2/3, as the benchmark builds them.

    NAMR_ETHUCY_DIR=/path/to/ethucy .venv/bin/python -m studies.recorded_density [--runs 20] [--seed 0]
        [--size 300] [--maps map1 map2 map3] [--crowds recorded1 recorded2 recorded3]

For every map and crowd, builds the crowds of runs ``0..runs-1`` exactly as ``python -m bench``
does (``bench.episodes.EpisodeFactory.crowd``, the benchmark's crowd seeds for ``--seed``) and
prints a markdown table: the mean number of people present (in view) over each run's window
(sampled every 0.2 s) and over its first 60 s, averaged over the runs (with the smallest and the
largest run), how often each recording was drawn, the runs short of the target, the walkers
kept (and how many of them have a stretch left out), and the walkers and stretches left out (through an obstacle, within a person radius of one, or off the map) per
run, and where people appear in the first 60 s (on open floor, at the map's edge, at a block: see
:func:`appearance_places`). Nothing is tuned: the figures describe the crowds; the recordings are only read.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np

from bench.config import bench_config_from_mapping
from bench.episodes import EpisodeFactory, Job
from bench.placement import OBSTACLE_RULES, RECORDED_CROWDS, RECORDED_DEFAULTS


def in_view(crowd: object, t1: float) -> float:
    """Mean number of people present at the times ``0, 0.2, ... < t1``."""
    times = np.arange(0.0, t1, 0.2)
    return float(crowd.positions_at(times)[1].sum(axis=0).mean())  # type: ignore[attr-defined]


def appearance_places(crowd: object, occ: object, t1: float = 60.0) -> tuple[int, int, int]:
    """Where people appear in ``(0, t1]`` (:meth:`bench.recorded.TrajectoryCrowd.appearances`):
    ``(open floor, the map's edge, a block)``. At the edge: a first position within 0.8 m of the
    map's border; at a block: otherwise within 0.6 m of an obstacle; open floor: the rest."""
    _, _, xy = crowd.appearances(0.0, t1)  # type: ignore[attr-defined]
    x0, x1, y0, y1 = occ.bounds_m  # type: ignore[attr-defined]
    edge = (xy[:, 0] < x0 + 0.8) | (xy[:, 0] > x1 - 0.8) | (xy[:, 1] < y0 + 0.8) | (xy[:, 1] > y1 - 0.8)
    block = ~edge & (occ.distance_m(xy) < 0.6)  # type: ignore[attr-defined]
    return int((~edge & ~block).sum()), int(edge.sum()), int(block.sum())


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--size", type=int, default=300)
    ap.add_argument("--maps", nargs="+", default=["map1", "map2", "map3"])
    ap.add_argument("--crowds", nargs="+", default=list(RECORDED_CROWDS))
    ap.add_argument("--obstacles", choices=OBSTACLE_RULES, default=RECORDED_DEFAULTS["obstacles"])
    ap.add_argument("--lead-in", type=float, default=RECORDED_DEFAULTS["lead_in_s"], help="lead_in_s, s (0: off)")
    args = ap.parse_args(argv)
    cfg = bench_config_from_mapping(
        {
            "maps": args.maps,
            "crowds": args.crowds,
            "runs": args.runs,
            "seed": args.seed,
            "sizes": [args.size],
            "crowd_configs": {
                name: {
                    "kind": "recorded",
                    "people": RECORDED_CROWDS[name],
                    "obstacles": args.obstacles,
                    "lead_in_s": args.lead_in,
                }
                for name in args.crowds
            },
        }
    )
    factory = EpisodeFactory(cfg)
    tic = time.perf_counter()
    print(
        f"runs 0..{args.runs - 1}, seed {args.seed}, {args.size} px, obstacles: {args.obstacles}, lead-in {args.lead_in:g} s; folder {factory.recordings(args.crowds[0]).folder}"
    )
    print()
    print(
        "| map | crowd | target | in view (window) mean [min, max] | in view (first 60 s) | files drawn | short | kept walkers (of them cut) / run | walkers cut / run | left out entirely / run | stretches left out / run | walked round / run (not) | dropped at start/goal / run | appear in the first 60 s / run: open floor, edge, block |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for map_name in args.maps:
        for crowd_name in args.crowds:
            window, first, files, infos, places = [], [], Counter(), [], []
            for run in range(args.runs):
                crowd = factory.crowd(Job(map_name, args.size, crowd_name, run, "risk_rrt"))
                info = crowd.info
                window.append(in_view(crowd, float(info["window_s"])))
                first.append(in_view(crowd, min(60.0, float(info["window_s"]))))
                files[str(info["file"]).removesuffix(".txt")] += 1
                infos.append(info)
                places.append(appearance_places(crowd, factory.scenario(map_name, args.size, run).map))

            def per_run(key: str) -> str:
                return f"{np.mean([i[key] for i in infos]):.1f}"

            drawn = ", ".join(f"{f} {n}" for f, n in sorted(files.items()))
            print(
                f"| {map_name} | {crowd_name} | {cfg.crowd_spec(crowd_name)['people']:g} | {np.mean(window):.1f} "
                f"[{min(window):.1f}, {max(window):.1f}] | {np.mean(first):.1f} | {drawn} | "
                f"{sum(bool(i['short']) for i in infos)} | {per_run('walkers_kept')} ({per_run('walkers_kept_cut')}) | {per_run('walkers_cut')} | {per_run('walkers_left_out')} | "
                f"{per_run('stretches_left_out')} | {per_run('detours')} ({per_run('detours_failed')}) | "
                f"{per_run('dropped_start_goal')} | " + ", ".join(f"{v:.1f}" for v in np.mean(places, axis=0)) + " |"
            )
    print()
    print(f"({time.perf_counter() - tic:.0f} s)")


if __name__ == "__main__":
    main()
