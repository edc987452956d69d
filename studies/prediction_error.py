"""Prediction error of the planners' crowd predictor, 1, 2 and 4 s ahead, and its calibration.

    python -m studies.prediction_error [--crowds dynamic2 replay2] [--maps map1 map2 map3]
        [--seeds 0 1 2] [--duration 240] [--models constant_velocity map_aware oracle_velocity]
        [--window S] [--spec strength=0 wall_strength=0] [--json OUT]
        [--models ... low_lag turning damped]

For each map, crowd and seed the crowd walks (no robot); a :class:`plugin.world.crowd.CrowdTracker`
observes it every ``dt`` = 0.2 s, as a planner does, and from every whole second after a 5 s
warm-up predicts every tracked person 1, 2 and 4 s ahead. The error is the distance between the
predicted mean and where the person really is then (people who left are skipped). Printed per
crowd and model: median, 90th percentile and the per-axis RMS of the error, the predictor's
sigma at that look-ahead, and the share of errors within the 90 % radius of its Gaussian
(``2.146 sigma`` for an isotropic 2-D Gaussian: 90 % when calibrated). ``--fit`` prints the
``sigma0, sigma_growth, sigma_accel`` whose 90 % radius matches the measured 90th percentiles.

Besides the plugin's models, three kinematic variants that were measured and not adopted
(:data:`KINEMATIC`, docs/prediction.md): ``low_lag`` (the velocity at the last sighting from a
quadratic least-squares fit over 1 s, instead of the mean slope over 0.8 s, which lags by 0.4 s),
``turning`` (constant speed, turning at the rate measured between the two halves of the last
1.2 s, the rate decaying with a 1 s time constant) and ``damped`` (the speed decaying with a 4 s
time constant: the mean future of someone who may stop). None uses the map.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from collections import defaultdict
from dataclasses import replace

import numpy as np


from bench.config import bench_config_from_mapping
from studies.bench_values import bench_values
from bench.crowds import make_crowd
from bench.episodes import EpisodeFactory, Job
from bench.placement import RECORDED_CROWDS
from bench.sim import CrowdSource
from bench.scenarios import make_scenario
from plugin.world.crowd import CrowdConfig, CrowdTracker

HORIZONS = (1.0, 2.0, 4.0)
DT = 0.2
#: the 90 % radius of an isotropic 2-D Gaussian, in units of its per-axis sigma: sqrt(2 ln 10)
R90 = math.sqrt(2.0 * math.log(10.0))


#: not a predictor: constant velocity from each person's *true* velocity (a finite difference over
#: the crowd's last 0.1 s), what a perfect tracker would give constant velocity
ORACLE = "oracle_velocity"


class _TrueVelocityTracker(CrowdTracker):
    """Constant velocity from the crowd's true velocities at each update (for :data:`ORACLE`)."""

    def __init__(self, people: CrowdSource, config: CrowdConfig) -> None:
        super().__init__(replace(config, model="constant_velocity"))
        self._people = people

    def update(self, now: float, pedestrians: np.ndarray) -> None:
        super().update(now, pedestrians)
        before = {int(r[0]): r[1:] for r in self._people.positions(now - 0.1)}
        rows = {int(r[0]): r[1:] for r in np.asarray(pedestrians).reshape(-1, 3)}
        self._velocity = np.array(
            [
                (rows[int(i)] - before[int(i)]) / 0.1 if int(i) in before and int(i) in rows else np.zeros(2)
                for i in self.ids
            ]
        ).reshape(-1, 2)


class _KinematicTracker(CrowdTracker):
    """The tracker's history and sigma, with one of the :data:`KINEMATIC` means (no map)."""

    def __init__(self, config: CrowdConfig, variant: str) -> None:
        super().__init__(replace(config, model="constant_velocity"))
        self.variant = variant

    @staticmethod
    def _slope(track: np.ndarray, window: float, quadratic: bool) -> np.ndarray:
        """``(2,)`` velocity at the track's last time from a least-squares polynomial over ``window`` s."""
        rec = track[track[:, 0] >= track[-1, 0] - window]
        order = 2 if quadratic and rec.shape[0] >= 4 else 1
        if rec.shape[0] < 2:
            return np.zeros(2)
        basis = np.vander(rec[:, 0] - rec[-1, 0], order + 1, increasing=True)
        return np.linalg.lstsq(basis, rec[:, 1:], rcond=None)[0][1]

    def _mean(self, track: np.ndarray, ahead: np.ndarray) -> np.ndarray:
        """``(T, 2)`` predicted positions ``ahead`` ``(T,)`` s after the last sighting."""
        p = track[-1, 1:]
        v = self._slope(track, 1.0 if self.variant == "low_lag" else self.config.window, self.variant == "low_lag")
        speed = float(np.hypot(*v))
        if speed < self.config.stop_speed:
            return np.repeat(p[None], ahead.size, axis=0)
        if self.variant == "damped":
            return p + v[None] * (4.0 * (1.0 - np.exp(-ahead / 4.0)))[:, None]
        if self.variant != "turning":
            return p + v[None] * ahead[:, None]
        rec = track[track[:, 0] >= track[-1, 0] - 1.2]
        if rec.shape[0] < 5:
            return p + v[None] * ahead[:, None]
        half = rec.shape[0] // 2
        v1, v2 = self._slope(rec[: half + 1], 10.0, False), self._slope(rec[half:], 10.0, False)
        turn = math.remainder(math.atan2(v2[1], v2[0]) - math.atan2(v1[1], v1[0]), 2.0 * math.pi)
        rate = float(np.clip(turn / max(rec[half:, 0].mean() - rec[: half + 1, 0].mean(), 1e-3), -1.5, 1.5))
        out = np.empty((ahead.size, 2))
        for j, h in enumerate(ahead):
            ts = np.linspace(0.0, h, max(2, int(h / 0.05) + 1))
            heading = math.atan2(v[1], v[0]) + rate * (1.0 - np.exp(-ts))  # rate decays with 1 s
            out[j] = p + speed * np.array([np.trapezoid(np.cos(heading), ts), np.trapezoid(np.sin(heading), ts)])
        return out

    def predict(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        means, sigmas = super().predict(times)
        ts = np.asarray(times, dtype=np.float64)
        for i, pid in enumerate(self.ids):
            track = self._tracks[int(pid)]
            means[i] = self._mean(track, np.maximum(ts - track[-1, 0], 0.0))
        return means, sigmas


#: the kinematic variants of :class:`_KinematicTracker` (module docstring)
KINEMATIC = ("low_lag", "turning", "damped")


def errors(
    map_name: str,
    crowd: str,
    seed: int,
    duration: float,
    config: CrowdConfig,
    model: str | None = None,
    spec: dict[str, object] | None = None,
    horizons: tuple[float, ...] = HORIZONS,
) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Per look-ahead: ``(errors (E,) m, sigmas (E,) m)`` over one crowd's walk (``model``
    :data:`ORACLE`: the true-velocity extrapolation; ``spec``: crowd overrides). A recorded crowd
    (``recorded1/2/3``, from the folder ``NAMR_ETHUCY_DIR`` names) is run ``seed`` of the
    benchmark's cell, placed on the map as ``python -m bench`` places it."""
    if crowd in RECORDED_CROWDS:  # placed as the benchmark places them: run ``seed`` of the cell
        factory = _factory()
        job = Job(map_name, 300, crowd, seed, "risk_rrt")
        sc = factory.scenario(map_name, 300, seed)
        people = factory.crowd(job)
    else:
        sc = make_scenario(map_name)
        people = make_crowd(crowd, sc, seed=seed, **(spec or {}))
    if model == ORACLE:
        tracker: CrowdTracker = _TrueVelocityTracker(people, config)
    elif model in KINEMATIC:
        tracker = _KinematicTracker(config, model)
    else:
        tracker = CrowdTracker(config, sc.map)
    return replay_errors(tracker, people, 0.0, int(round(duration / DT)), horizons)


@functools.cache
def _factory() -> EpisodeFactory:
    """The benchmark's episode factory on its default config (the recorded crowds' placement)."""
    return EpisodeFactory(bench_config_from_mapping(bench_values()))


def replay_errors(
    tracker: CrowdTracker,
    people: CrowdSource,
    t_start: float,
    steps: int,
    horizons: tuple[float, ...] = HORIZONS,
) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Per look-ahead of ``horizons`` (s): ``(errors (E,) m, sigmas (E,) m)`` of ``tracker``
    observing ``people`` every :data:`DT` s from ``t_start`` for ``steps`` steps and predicting from
    every whole second after a 5 s warm-up (people gone by then are skipped)."""
    out: dict[float, tuple[list[float], list[float]]] = {h: ([], []) for h in horizons}
    every = int(round(1.0 / DT))
    for k in range(steps + 1):
        t = t_start + k * DT
        tracker.update(t, people.positions(t))
        if k * DT < 5.0 or k % every or len(tracker) == 0:
            continue
        means, sigmas = tracker.predict(t + np.array(horizons))
        ids = tracker.ids
        for j, h in enumerate(horizons):
            truth = people.positions(t + h)
            where = {int(r[0]): r[1:] for r in truth}
            for i, pid in enumerate(ids):
                if int(pid) in where:
                    out[h][0].append(float(np.hypot(*(means[i, j] - where[int(pid)]))))
                    out[h][1].append(float(sigmas[i, j]))
    return {h: (np.array(e), np.array(s)) for h, (e, s) in out.items()}


def fit_sigma(p90: dict[float, float]) -> tuple[float, float, float]:
    """``(sigma0, sigma_growth, sigma_accel)`` >= 0 with ``R90 * sigma(h)`` closest to ``p90[h]``
    (least squares over the look-aheads; sigma0 fixed at the tracker's default 0.1 m)."""
    s0 = 0.1
    hs = np.array(sorted(p90))
    target = np.array([p90[h] for h in hs]) / R90 - s0
    best = (math.inf, 0.0, 0.0)
    for g in np.linspace(0.0, 1.5, 301):
        rest = target - g * hs
        q = max(0.0, float((rest * hs**2).sum() / (hs**4).sum()))
        res = float(((rest - q * hs**2) ** 2).sum())
        if res < best[0]:
            best = (res, float(g), q)
    return s0, best[1], best[2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crowds", nargs="+", default=["dynamic2"])
    parser.add_argument("--maps", nargs="+", default=["map1", "map2", "map3"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--duration", type=float, default=240.0)
    parser.add_argument(
        "--models",
        nargs="+",
        default=["constant_velocity", "map_aware"],
        help=f"also {ORACLE} (constant velocity from the true velocity) and {', '.join(KINEMATIC)}",
    )
    parser.add_argument(
        "--window", type=float, default=None, help="the tracker's velocity window, s (default CrowdConfig's)"
    )
    parser.add_argument(
        "--spec", nargs="*", default=[], metavar="KEY=VALUE", help="crowd overrides, e.g. strength=0 wall_strength=0"
    )
    parser.add_argument(
        "--sigma",
        nargs=3,
        type=float,
        metavar=("S0", "GROWTH", "ACCEL"),
        help="sigma model to evaluate (default: CrowdConfig's)",
    )
    parser.add_argument("--horizons", nargs="+", type=float, default=list(HORIZONS), help="look-aheads, s")
    parser.add_argument("--fit", action="store_true", help="print the sigma parameters that calibrate each model")
    parser.add_argument("--json", help="write the table as JSON here")
    args = parser.parse_args(argv)
    spec: dict[str, object] = {k: float(v) for k, v in (item.split("=", 1) for item in args.spec)}
    horizons = tuple(args.horizons)
    rows = []
    print(
        "| crowd | model | look-ahead (s) | errors | median (m) | p90 (m) | RMS per axis (m) | sigma (m) | within 90 % radius |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for crowd in args.crowds:
        for model in args.models:
            kw: dict[str, object] = {"model": "constant_velocity" if model == ORACLE or model in KINEMATIC else model}
            if args.window is not None:
                kw["window"] = args.window
            if args.sigma:
                kw.update(sigma0=args.sigma[0], sigma_growth=args.sigma[1], sigma_accel=args.sigma[2])
            cfg = CrowdConfig(**kw)  # type: ignore[arg-type]
            pooled: dict[float, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
            for map_name in args.maps:
                for seed in args.seeds:
                    for h, pair in errors(map_name, crowd, seed, args.duration, cfg, model, spec, horizons).items():
                        pooled[h].append(pair)
            p90s = {}
            for h in horizons:
                e = np.concatenate([p[0] for p in pooled[h]])
                s = np.concatenate([p[1] for p in pooled[h]])
                if e.size == 0:
                    continue
                row = {
                    "crowd": crowd,
                    "model": model,
                    "horizon_s": h,
                    "n": int(e.size),
                    "median_m": float(np.median(e)),
                    "p90_m": float(np.quantile(e, 0.9)),
                    "rms_axis_m": float(np.sqrt(np.mean(e**2) / 2.0)),
                    "sigma_m": float(np.median(s)),
                    "within_r90": float(np.mean(e <= R90 * s)),
                }
                p90s[h] = row["p90_m"]
                rows.append(row)
                print(
                    f"| {crowd} | {model} | {h:g} | {row['n']} | {row['median_m']:.2f} | {row['p90_m']:.2f} | "
                    f"{row['rms_axis_m']:.2f} | {row['sigma_m']:.2f} | {100 * row['within_r90']:.0f} % |"
                )
            if args.fit and p90s:
                s0, g, q = fit_sigma(p90s)
                print(
                    f"|   | fit for {model} on {crowd}: sigma0={s0:g} sigma_growth={g:.3f} sigma_accel={q:.3f} | | | | | | | |"
                )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
