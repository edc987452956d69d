"""Crowds like people: walking statistics of the benchmark crowds against recorded walkers (ETH/UCY).

    .venv/bin/python -m studies.crowd_calibration --data DIR [--seeds 2027 2028 2029 2030 2031]
        [--duration 300] [--preset current|original] [--set FIELD=VALUE ...]
        [--fit [--fit-seeds 1000 1001 1002 1003 1004] [--fit-iters 40] [--fit-duration 200]]

``DIR`` (or the environment variable ``NAMR_ETHUCY_DIR``) holds the recorded scenes
``biwi_eth.txt`` (read with its time scaled by 10/6, for physical speeds: its README),
``crowds_zara02.txt`` and ``students001.txt`` (0.4 s per 10 frame ids). Prints markdown tables of
every statistic of :mod:`bench.walker_stats` (all sampled every 0.4 s):

1. each recorded scene; the pool of the **tuning scenes** (eth and zara02); the **held-out**
   scene students001 (never used for tuning: reported separately);
2. the benchmark crowds ``dynamic1/2/3`` (social force, with ``--preset`` and ``--set`` values) and
   ``replay1/2/3`` on Map-1/2/3 (``--seeds``, ``--duration`` s each), each pooled over maps and
   seeds, with the ratio of every statistic to the tuning pool (density and nearest neighbour also
   to the density-matched scene: dynamic1 ~ eth, dynamic2 ~ zara02).

Density matching: eth has 6.3 people in view on average, zara02 9.2 and students001 49 (the
recordings' README); dynamic1 (6 people) stands for eth, dynamic2 (12) for zara02, and dynamic3
(20) lies between zara02 and students001, closer to zara02 in people per 100 m² (the tables).

``--fit`` searches :class:`bench.pedestrians.SocialForceSpec` values (a seeded random search
around the starting values, then a local refinement) that bring the ``dynamic1/2/3`` statistics
(pooled, ``--fit-seeds``, never seed 0, the benchmark's evaluation seed) to the tuning pool's; it
prints the best values, then the tables for them on ``--seeds`` (the check seeds).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from bench.pedestrians import SocialForceSpec
from bench.recorded import load_eth_ucy
from bench.crowds import make_crowd
from bench.scenarios import make_scenario
from bench.walker_stats import COMPARED, SAMPLE_DT_S, WalkerSamples, WalkerStats, crowd_samples, pooled_stats

#: scene -> (file, seconds per frame id). biwi_eth's time is scaled by 10/6 (its README).
SCENES = {
    "eth": ("biwi_eth.txt", 0.04 * 10 / 6),
    "zara02": ("crowds_zara02.txt", 0.04),
    "students001": ("students001.txt", 0.04),
}
TUNING = ("eth", "zara02")
HELD_OUT = ("students001",)
#: the recorded scene of about the same people count (density and nearest neighbour)
DENSITY_MATCH = {"dynamic1": "eth", "dynamic2": "zara02", "replay1": "eth", "replay2": "zara02"}
MAPS = ("map1", "map2", "map3")
SOCIAL = ("dynamic1", "dynamic2", "dynamic3")
REPLAY = ("replay1", "replay2", "replay3")

#: SocialForceSpec defaults before the calibration (Helbing & Molnár 1995, Moussaïd et al. 2009,
#: Helbing, Farkas & Vicsek 2000): ``--preset original``.
ORIGINAL = {
    "speed_mean": 1.34,
    "speed_sd": 0.26,
    "speed_range": (0.8, 1.8),
    "pause_range": (0.0, 2.0),
    "tau": 0.5,
    "strength": 4.5,
    "body_strength": 25.0,
    "body_range": 0.08,
    "wall_strength": 10.0,
    "wall_range": 0.2,
    "wall_body_strength": 25.0,
    "wall_brake": 0.0,
    "slow_radius": 1.0,
}

#: the fitted fields and the box the search stays in
SEARCH = {
    "speed_mean": (1.1, 1.8),
    "speed_sd": (0.1, 0.4),
    "pause_hi": (2.0, 12.0),
    "tau": (0.3, 1.0),
    "strength": (1.5, 6.0),
    "wall_strength": (0.5, 10.0),
    "wall_range": (0.08, 0.25),
    "wall_body_strength": (0.0, 25.0),
    "slow_radius": (0.4, 1.5),
}

LABELS = {
    "speed_median": "speed median m/s",
    "speed_p10": "speed p10 m/s",
    "speed_p90": "speed p90 m/s",
    "standing_fraction": "standing (< 0.2 m/s)",
    "cv_error_1s": "CV error 1 s m",
    "cv_error_2s": "CV error 2 s m",
    "cv_error_4s": "CV error 4 s m",
    "heading_rate": "heading change rad/s",
    "nn_distance": "nearest neighbour m",
    "density": "people / 100 m²",
    "people_mean": "people present",
}


def data_dir(arg: str | None) -> Path:
    """The recorded scenes' folder: ``--data`` or ``$NAMR_ETHUCY_DIR``."""
    where = arg or os.environ.get("NAMR_ETHUCY_DIR")
    if not where:
        raise SystemExit("name the ETH/UCY folder with --data DIR or the environment variable NAMR_ETHUCY_DIR")
    path = Path(where)
    if not path.is_dir():
        raise SystemExit(f"not a folder: {path}")
    return path


def recorded_samples(folder: Path, dt: float = SAMPLE_DT_S) -> dict[str, WalkerSamples]:
    """Every recorded scene's samples (its whole span, every ``dt`` s)."""
    out = {}
    for name, (file, spf) in SCENES.items():
        crowd = load_eth_ucy(folder / file, seconds_per_frame=spf)
        t0, t1 = crowd.time_span
        out[name] = crowd_samples(crowd, t0, t1 + 1e-9, dt)
    return out


def _spec_kwargs(values: Mapping[str, object]) -> dict[str, object]:
    """Study values (``pause_hi`` is the top of ``pause_range``) -> SocialForceSpec fields."""
    kw = dict(values)
    if "pause_hi" in kw:
        kw["pause_range"] = (0.0, float(kw.pop("pause_hi")))  # type: ignore[arg-type]
    return kw


def crowd_stats(
    kind: str, seeds: Sequence[int], duration: float, values: dict[str, object] | None = None
) -> WalkerStats:
    """A benchmark crowd's statistics pooled over Map-1/2/3 and ``seeds`` (``duration`` s each)."""
    parts = []
    over = _spec_kwargs(values or {}) if kind.startswith("dynamic") else {}
    for m in MAPS:
        sc = make_scenario(m)
        for seed in seeds:
            crowd = make_crowd(kind, sc, seed=int(seed), duration=float(duration), **over)
            parts.append(crowd_samples(crowd, 0.0, duration))
    return pooled_stats(parts)


def _fmt(v: float, name: str) -> str:
    if v != v:
        return "–"
    if name in ("standing_fraction",):
        return f"{v:.3f}"
    if name in ("density", "people_mean"):
        return f"{v:.2f}"
    return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


def stats_table(rows: Sequence[tuple[str, WalkerStats]]) -> str:
    """Markdown: one row per crowd, one column per statistic."""
    cols = [*COMPARED, "people_mean"]
    head = "| crowd | " + " | ".join(LABELS[c] for c in cols) + " |"
    lines = [head, "|---|" + "---|" * len(cols)]
    for label, s in rows:
        lines.append(f"| {label} | " + " | ".join(_fmt(getattr(s, c), c) for c in cols) + " |")
    return "\n".join(lines)


def _ratio(value: float, ref: float) -> str:
    """``value / ref`` to two places, ``*`` outside 0.8-1.2; ``–`` where undefined."""
    if not (ref == ref and value == value) or ref == 0:
        return "–"
    r = value / ref
    return f"{r:.2f}" + ("" if 0.8 <= r <= 1.2 else "*")


def ratio_table(rows: Sequence[tuple[str, WalkerStats]], ref: WalkerStats, matched: dict[str, WalkerStats]) -> str:
    """Markdown: every statistic over the tuning pool's (``*``: outside 0.8-1.2); ``speed p10`` as
    a difference (m/s), since the recorded value is about 0; density and nearest neighbour also
    over the density-matched scene's."""
    head = (
        "| crowd | "
        + " | ".join(LABELS[c] for c in COMPARED)
        + " | density / matched scene | nearest neighbour / matched scene |"
    )
    lines = [head, "|---|" + "---|" * (len(COMPARED) + 2)]
    for label, s in rows:
        cells = []
        for c in COMPARED:
            if c == "speed_p10":
                cells.append(f"{s.speed_p10 - ref.speed_p10:+.3f}")
                continue
            cells.append(_ratio(getattr(s, c), getattr(ref, c)))
        m = matched.get(label.split(" ")[0])
        for c in ("density", "nn_distance"):
            cells.append("–" if m is None else _ratio(getattr(s, c), getattr(m, c)))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------------- the fit

#: statistics the fit matches, with weights; density and nearest neighbour are set by the people
#: count and the map (not fitted); speed p10 is matched as a difference (the recorded one is ~0)
#: the constant-velocity errors at 2 and 4 s weigh little: the maps' short, turning routes keep
#: them far above the recordings' whatever the parameters (``docs/crowds.md``), and with full
#: weight they would drag the speeds down to shorten the mispredictions
FIT_WEIGHTS = {
    "speed_median": 2.0,
    "speed_p90": 1.0,
    "standing_fraction": 1.0,
    "cv_error_1s": 0.5,
    "cv_error_2s": 0.1,
    "cv_error_4s": 0.05,
    "heading_rate": 1.0,
}


def loss(stats: Sequence[WalkerStats], ref: WalkerStats) -> float:
    """Weighted squared log-ratios to ``ref`` (excess beyond 20 % counts tenfold), plus speed p10."""
    total = 0.0
    for s in stats:
        for c, w in FIT_WEIGHTS.items():
            r = abs(math.log(max(getattr(s, c), 1e-6) / getattr(ref, c)))
            total += w * (r * r + 10.0 * max(0.0, r - math.log(1.2)) ** 2)
        total += ((s.speed_p10 - ref.speed_p10) / 0.1) ** 2
    return total / len(stats)


def _clip(values: dict[str, float]) -> dict[str, float]:
    return {k: float(min(max(v, SEARCH[k][0]), SEARCH[k][1])) for k, v in values.items()}


def fit(
    ref: WalkerStats,
    start: dict[str, float],
    seeds: Sequence[int],
    duration: float,
    iters: int,
    rng_seed: int = 0,
    base: Mapping[str, object] | None = None,
) -> tuple[dict[str, float], float]:
    """Random search (a third of the iterations, uniform in :data:`SEARCH`) then a shrinking
    Gaussian refinement around the best; returns the best values and their loss. ``base``: other
    SocialForceSpec fields held fixed (e.g. ``--preset original``)."""
    rng = np.random.default_rng(rng_seed)

    def evaluate(values: dict[str, float]) -> float:
        kw = dict(base or {})
        kw.update(_spec_kwargs(values))
        kw["speed_range"] = (
            max(0.3, values["speed_mean"] - 2.5 * values["speed_sd"]),
            values["speed_mean"] + 2.5 * values["speed_sd"],
        )
        return loss([crowd_stats(k, seeds, duration, kw) for k in SOCIAL], ref)

    best, best_loss = dict(start), evaluate(start)
    print(f"fit: start loss {best_loss:.3f} {json.dumps(best)}", flush=True)
    for it in range(iters):
        if it < iters // 3:
            cand = {k: float(rng.uniform(*SEARCH[k])) for k in SEARCH}
        else:
            scale = 0.15 * (1.0 - (it - iters // 3) / max(1, iters - iters // 3)) + 0.03
            cand = _clip({k: best[k] + scale * (SEARCH[k][1] - SEARCH[k][0]) * float(rng.normal()) for k in SEARCH})
        value = evaluate(cand)
        if value < best_loss:
            best, best_loss = cand, value
            print(
                f"fit: {it + 1}/{iters} loss {value:.3f} {json.dumps({k: round(v, 3) for k, v in best.items()})}",
                flush=True,
            )
    return best, best_loss


def _parse_set(items: Sequence[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for item in items:
        key, _, text = item.partition("=")
        value = json.loads(text)
        out[key] = tuple(value) if isinstance(value, list) else value
    return out


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--data", default=None, help="ETH/UCY folder (default: $NAMR_ETHUCY_DIR)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[2027, 2028, 2029, 2030, 2031])
    parser.add_argument("--duration", type=float, default=300.0, help="seconds of each simulated crowd")
    parser.add_argument(
        "--preset",
        choices=["current", "original"],
        default="current",
        help="current: SocialForceSpec's defaults; original: the values before the calibration",
    )
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=JSON", help="SocialForceSpec overrides")
    parser.add_argument("--no-replay", action="store_true", help="leave out replay1/2/3")
    parser.add_argument("--fit", action="store_true")
    parser.add_argument("--fit-seeds", type=int, nargs="+", default=[1000, 1001, 1002, 1003, 1004])
    parser.add_argument("--fit-iters", type=int, default=40)
    parser.add_argument("--fit-duration", type=float, default=200.0)
    args = parser.parse_args(argv)
    if 0 in args.fit_seeds and args.fit:
        raise SystemExit("seed 0 is the benchmark's evaluation seed: tune on other seeds")
    t_start = time.perf_counter()
    rec = recorded_samples(data_dir(args.data))
    scene_stats = {k: pooled_stats([v]) for k, v in rec.items()}
    ref = pooled_stats([rec[k] for k in TUNING])
    values: dict[str, object] = dict(ORIGINAL) if args.preset == "original" else {}
    values.update(_parse_set(args.set))
    if args.fit:
        defaults = SocialForceSpec(num_people=1)
        start = {k: float(values.get(k, getattr(defaults, k, 0.0))) for k in SEARCH if k != "pause_hi"}  # type: ignore[arg-type]
        start["pause_hi"] = float(values.get("pause_range", defaults.pause_range)[1])  # type: ignore[index]
        best, best_loss = fit(ref, _clip(start), args.fit_seeds, args.fit_duration, args.fit_iters, base=values)
        values = {**values, **_spec_kwargs(best)}
        values["speed_range"] = (
            max(0.3, best["speed_mean"] - 2.5 * best["speed_sd"]),
            best["speed_mean"] + 2.5 * best["speed_sd"],
        )
        print(
            f"\nfitted (loss {best_loss:.3f}, seeds {args.fit_seeds}, {args.fit_duration:g} s): {json.dumps(values)}\n"
        )
    print("## Recorded walkers (every 0.4 s; eth time-scaled by 10/6)\n")
    rows = [(f"{k} (tuning)" if k in TUNING else f"{k} (held out)", scene_stats[k]) for k in SCENES]
    rows.insert(len(TUNING), ("eth + zara02 pooled (tuning)", ref))
    print(stats_table(rows))
    label = f"preset {args.preset}" + (f", set {values}" if args.set or args.fit else "")
    print(f"\n## Benchmark crowds ({label}; Map-1/2/3 x seeds {args.seeds}, {args.duration:g} s each)\n")
    kinds = SOCIAL + (() if args.no_replay else REPLAY)
    crowd_rows = []
    for kind in kinds:
        crowd_rows.append((kind, crowd_stats(kind, args.seeds, args.duration, values)))
    print(stats_table(crowd_rows))
    print("\n## Ratio to the tuning pool (eth + zara02); * outside 0.8-1.2; speed p10 as a difference, m/s\n")
    matched = {k: scene_stats[v] for k, v in DENSITY_MATCH.items()}
    print(ratio_table(crowd_rows + [("students001 (held out)", scene_stats["students001"])], ref, matched))
    print(f"\n({time.perf_counter() - t_start:.0f} s)")


if __name__ == "__main__":
    main()
