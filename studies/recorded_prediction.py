"""Prediction error of the crowd predictors on recorded ETH/UCY walkers, and the cost of ``predict``.

    python -m studies.recorded_prediction DATA_DIR [--val biwi_eth crowds_zara02]
        [--heldout students001] [--models constant_velocity map_aware learned] [--weights FILE]
        [--json OUT]
    python -m studies.recorded_prediction --timing [--people 20] [--calls 2000]

Error (the protocol of ``studies.prediction_error``): a recording is replayed (linear between its
frames, time scaled as the benchmark does, :func:`studies.walker_model.load_scene`); a
:class:`plugin.world.crowd.CrowdTracker` observes everyone present every 0.2 s and, from every
whole second after a 5 s warm-up, predicts every tracked person 1, 2 and 4 s ahead; the error is
the distance to where the person then is (people gone by then are skipped).

* ``--val`` scenes: their validation split only (the last 20 % in time,
  :func:`studies.walker_model.split_time`), the tracker starting empty at the split.
* ``--heldout`` scenes: the whole recording (never used for fitting or choices).
* An open recording has no map: ``map_aware`` and ``learned`` get an all-free map covering the
  scene's positions plus 3 m on every side (0.054 m cells), so ``map_aware`` is constant velocity
  except that both stop people at that map's edge.

``--timing``: ``predict`` at the NAMR-RRT planner's 31 look-ahead times (``now + 0.2 n``,
``n = 0 .. 30``) for ``--people`` walkers tracked for 4 s at 0.2 s, the learned model (with a
map, as the planners run it) against constant velocity and map-aware in the same process,
median over ``--calls`` calls each (interleaved).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from bench.placement import recorded_data_dir
from bench.recorded import TrajectoryCrowd
from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.learned import SHIPPED_WEIGHTS, WalkerModel, load_walker_model
from plugin.world.occupancy import OccupancyMap
from plugin.world.walkround import WalkRound
from studies.prediction_error import DT, HORIZONS, replay_errors
from studies.walker_model import load_scene, split_time

MODELS = ("constant_velocity", "map_aware", "walk_round", "learned")
MAP_MARGIN_M = 3.0
MAP_RESOLUTION = 0.054


def open_map(crowd: TrajectoryCrowd, margin: float = MAP_MARGIN_M) -> OccupancyMap:
    """An all-free map over the recording's positions plus ``margin`` m on every side."""
    pts = np.concatenate([xy for _, xy in crowd.tracks()])
    lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    w, h = (np.ceil((hi - lo) / MAP_RESOLUTION)).astype(int)
    return OccupancyMap(np.ones((h, w), dtype=bool), MAP_RESOLUTION, (float(lo[0]), float(lo[1])))


def errors(
    crowd: TrajectoryCrowd, t_start: float, model: str, walker: WalkerModel | None
) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Per look-ahead: ``(errors (E,) m, sigmas (E,) m)`` over the replay from ``t_start``."""
    occ = open_map(crowd) if model in ("map_aware", "learned") else None
    tracker = CrowdTracker(CrowdConfig(model=model), occ, walker_model=walker)
    steps = int(np.floor((crowd.time_span[1] - t_start) / DT + 1e-9))
    return replay_errors(tracker, crowd, t_start, steps)


def error_table(
    folder: Path, val: list[str], heldout: list[str], models: list[str], walker: WalkerModel | None
) -> list[dict[str, object]]:
    """Rows ``{split, scene, model, horizon_s, n, median_m, p90_m, within_r90}``; pooled rows for
    the validation split's scenes together (``scene: all``)."""
    r90 = float(np.sqrt(2.0 * np.log(10.0)))
    rows: list[dict[str, object]] = []
    for split, stems in (("validation", val), ("held-out", heldout)):
        if not stems:
            continue
        for model in models:
            pooled: dict[float, list[tuple[np.ndarray, np.ndarray]]] = {h: [] for h in HORIZONS}
            for stem in stems:
                crowd = load_scene(folder, stem)
                start = split_time(crowd) if split == "validation" else crowd.time_span[0]
                res = errors(crowd, start, model, walker)
                for h in HORIZONS:
                    pooled[h].append(res[h])
            for h in HORIZONS:
                e = np.concatenate([p[0] for p in pooled[h]])
                s = np.concatenate([p[1] for p in pooled[h]])
                rows.append(
                    {
                        "split": split,
                        "scenes": "+".join(stems),
                        "model": model,
                        "horizon_s": h,
                        "n": int(e.size),
                        "median_m": float(np.median(e)) if e.size else float("nan"),
                        "p90_m": float(np.quantile(e, 0.9)) if e.size else float("nan"),
                        "within_r90": float(np.mean(e <= r90 * s)) if e.size else float("nan"),
                    }
                )
    return rows


def timing(people: int, calls: int, walker: WalkerModel | None, seed: int = 0) -> dict[str, float]:
    """Median ``predict`` time, µs, of the predictors on the same observations (the map: 300 px,
    16.2 m square, a 3.2 m block in its middle; constant velocity does not use it). ``walk_round``
    as the planners run it (its routes memoised from the call before), and ``walk_round_cold``:
    :meth:`plugin.world.walkround.WalkRound.predict` alone on the same people, its memo emptied
    before every call (every way round searched afresh)."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(0.5, 15.5, (people, 2))
    heading = rng.uniform(-np.pi, np.pi, people)
    speed = rng.uniform(0.5, 1.5, people)
    free = np.ones((300, 300), dtype=bool)
    free[120:180, 120:180] = False
    occ = OccupancyMap(free, MAP_RESOLUTION)
    trackers = {
        "constant_velocity": CrowdTracker(CrowdConfig(model="constant_velocity")),
        "map_aware": CrowdTracker(CrowdConfig(model="map_aware"), occ),
        "walk_round": CrowdTracker(CrowdConfig(model="walk_round"), occ),
        "learned": CrowdTracker(CrowdConfig(model="learned"), occ, walker_model=walker),
    }
    cold = WalkRound(occ, CrowdConfig().pedestrian_radius)
    now = 0.0
    for k in range(21):  # 4 s at 0.2 s
        now = k * DT
        turn = heading + 0.2 * np.sin(now + np.arange(people))
        xy = start + (speed * now)[:, None] * np.stack([np.cos(turn), np.sin(turn)], axis=1)
        obs = np.concatenate([np.arange(people)[:, None], xy + rng.normal(0.0, 0.02, xy.shape)], axis=1)
        for tr in trackers.values():
            tr.update(now, obs)
    times = now + DT * np.arange(31)
    walkers = trackers["walk_round"]
    vel = walkers.velocities
    vel[np.hypot(vel[:, 0], vel[:, 1]) < walkers.config.stop_speed] = 0.0  # standing, as the tracker has it
    ahead = np.repeat((times - now)[None, :], len(walkers), axis=0)
    spent: dict[str, list[float]] = {k: [] for k in [*trackers, "walk_round_cold"]}
    for _ in range(calls):
        for name, tr in trackers.items():
            t0 = time.perf_counter()
            tr.predict(times)
            spent[name].append(time.perf_counter() - t0)
        cold.forget_routes()
        t0 = time.perf_counter()
        cold.predict(walkers.positions, vel, ahead)
        spent["walk_round_cold"].append(time.perf_counter() - t0)
    out = {f"{k}_us": 1e6 * float(np.median(v)) for k, v in spent.items()}
    out["ratio"] = out["learned_us"] / out["constant_velocity_us"]
    out["ratio_map_aware"] = out["learned_us"] / out["map_aware_us"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data_dir", nargs="?", default=None, help="folder of ETH/UCY files (default $NAMR_ETHUCY_DIR)")
    parser.add_argument("--val", nargs="*", default=["biwi_eth", "crowds_zara02"])
    parser.add_argument("--heldout", nargs="*", default=["students001"])
    parser.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    parser.add_argument("--weights", default=str(SHIPPED_WEIGHTS), help="walker-model file for 'learned'")
    parser.add_argument("--timing", action="store_true", help="time predict instead (no data needed)")
    parser.add_argument("--people", type=int, default=20)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--json", help="write the rows as JSON here")
    args = parser.parse_args(argv)
    walker = load_walker_model(args.weights)
    if args.timing:
        res = timing(args.people, args.calls, walker)
        print(
            f"predict, {args.people} people, 31 times: constant_velocity {res['constant_velocity_us']:.0f} us, "
            f"map_aware {res['map_aware_us']:.0f} us, walk_round {res['walk_round_us']:.0f} us "
            f"(cold {res['walk_round_cold_us']:.0f} us), learned {res['learned_us']:.0f} us "
            f"(x{res['ratio']:.1f} constant velocity, x{res['ratio_map_aware']:.2f} map_aware)"
        )
        if args.json:
            Path(args.json).write_text(json.dumps(res, indent=1))
        return 0
    folder = recorded_data_dir(args.data_dir, what="studies.recorded_prediction", key="DATA_DIR")
    rows = error_table(folder, args.val, args.heldout, args.models, walker)
    print("| split | scenes | model | look-ahead (s) | errors | median (m) | p90 (m) | within 90 % radius |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['split']} | {r['scenes']} | {r['model']} | {r['horizon_s']:g} | {r['n']} | {r['median_m']:.3f} | "
            f"{r['p90_m']:.3f} | {100 * float(r['within_r90']):.0f} % |"  # type: ignore[arg-type]
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
