"""How people walk, in a few numbers: statistics of sampled crowd trajectories.

The same statistics are computed for recorded walkers (ETH/UCY, :func:`bench.recorded.load_eth_ucy`)
and for the benchmark's simulated crowds (:func:`bench.crowds.make_crowd`), from positions
sampled at one common period (``dt``, 0.4 s by default: the recordings' frame step), so that the
two can be compared (``studies/crowd_calibration.py``, ``docs/crowds.md``).

Input: ``xy (M, T, 2)`` metres and ``present (M, T)`` bool, person ``m`` at sample ``k`` (time
``t0 + k dt``), as :meth:`bench.recorded.TrajectoryCrowd.positions_at` returns them. Definitions
(``v_k = (x_{k+1} - x_k) / dt`` is a person's velocity over the sample interval ``k``, defined
where the person is present at both ends):

* **speed** median and 10th / 90th percentiles of ``|v_k|`` over all person-intervals, m/s.
* **standing fraction**: share of person-intervals with ``|v_k| < standing_speed`` (0.2 m/s).
* **constant-velocity error** at horizon ``H`` (1, 2, 4 s): the velocity over the last
  ``history`` seconds (0.4 s: ``(x_k - x_{k-h}) / (h dt)``, ``h = round(history / dt)``) extrapolated
  for ``H``; median of ``|x_{k+H/dt} - (x_k + H v)|`` over every ``(person, k)`` with the person
  present from ``k - h`` to ``k + H/dt``, m.
* **heading change** per second: median of ``|wrap(theta_{k+1} - theta_k)| / dt`` over pairs of
  consecutive intervals in which the person moves (both speeds ``>= standing_speed``), rad/s.
* **nearest neighbour**: median, over every present person at every sample with at least two
  people present, of the distance to the nearest other present person, m.
* **density**: mean people present per 100 m² of the **covered area**: the area of the cells of a
  ``cell`` x ``cell`` m grid (1 m) that any present person's sampled position falls in, over the
  whole sampled time. The same definition for recorded scenes and simulated crowds (for a
  simulated crowd it is the part of the map its people walk on, not the map's free area). The
  mean is over the samples at which anyone is present (as "people in view" of the recordings'
  README; a simulated crowd is always present).

Pooled statistics (several scenes) use the union of the per-scene samples (so a scene weighs by
its person-samples); the density is total person-samples over total ``area x occupied samples``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "COMPARED",
    "HORIZONS_S",
    "SAMPLE_DT_S",
    "STANDING_SPEED",
    "WalkerSamples",
    "WalkerStats",
    "covered_area",
    "crowd_samples",
    "pooled_stats",
    "walker_samples",
    "walker_stats",
]

#: Common sampling period of recorded and simulated crowds, s (the ETH/UCY frame step).
SAMPLE_DT_S = 0.4
#: Below this speed a person counts as standing, m/s.
STANDING_SPEED = 0.2
#: Horizons of the constant-velocity prediction error, s.
HORIZONS_S = (1.0, 2.0, 4.0)


@dataclass(frozen=True)
class WalkerStats:
    """Walking statistics of one crowd (or of a pool of crowds); see the module docstring.

    Attributes:
        speed_median, speed_p10, speed_p90: speed quantiles, m/s.
        standing_fraction: share of person-intervals slower than the standing speed, in [0, 1].
        cv_error_1s, cv_error_2s, cv_error_4s: median constant-velocity displacement error, m.
        heading_rate: median heading change while moving, rad/s.
        nn_distance: median nearest-neighbour distance, m.
        density: mean people present per 100 m² of covered area.
        people_mean: mean people present per sample with anyone present.
        area_m2: covered area, m² (summed over scenes when pooled).
        person_samples: number of (person, sample) pairs present.
    """

    speed_median: float
    speed_p10: float
    speed_p90: float
    standing_fraction: float
    cv_error_1s: float
    cv_error_2s: float
    cv_error_4s: float
    heading_rate: float
    nn_distance: float
    density: float
    people_mean: float
    area_m2: float
    person_samples: int

    def as_dict(self) -> dict[str, float]:
        """The fields by name."""
        return {k: float(v) for k, v in asdict(self).items()}


#: Fields compared against recorded walkers (calibration targets), in table order.
COMPARED = (
    "speed_median",
    "speed_p10",
    "speed_p90",
    "standing_fraction",
    "cv_error_1s",
    "cv_error_2s",
    "cv_error_4s",
    "heading_rate",
    "nn_distance",
    "density",
)


@dataclass(frozen=True)
class WalkerSamples:
    """The per-sample quantities behind :class:`WalkerStats` (1-D arrays; pool several by concatenation).

    Attributes:
        speeds: ``(I,)`` speed of every person-interval, m/s.
        cv_errors: horizon (s) -> ``(J_H,)`` constant-velocity errors, m.
        heading_rates: ``(K,)`` heading changes while moving, rad/s.
        nn: ``(L,)`` nearest-neighbour distances, m.
        person_samples: present (person, sample) pairs.
        occupied_samples: number of sample times at which at least one person is present.
        area_m2: covered area, m².
        standing_speed: the threshold used, m/s.
    """

    speeds: np.ndarray
    cv_errors: dict[float, np.ndarray]
    heading_rates: np.ndarray
    nn: np.ndarray
    person_samples: int
    occupied_samples: int
    area_m2: float
    standing_speed: float


def _check(xy: np.ndarray, present: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    xy = np.asarray(xy, dtype=np.float64)
    present = np.asarray(present, dtype=bool)
    if xy.ndim != 3 or xy.shape[2] != 2 or present.shape != xy.shape[:2]:
        raise ValueError(f"need xy (M, T, 2) and present (M, T), got {xy.shape} and {present.shape}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be > 0 s, got {dt}")
    if not np.isfinite(xy[present]).all():
        raise ValueError("present positions must be finite")
    return xy, present


def covered_area(xy: np.ndarray, present: np.ndarray, cell: float = 1.0) -> float:
    """Area (m²) of the ``cell`` x ``cell`` m grid cells that hold any present position of ``xy (M, T, 2)``."""
    pts = np.asarray(xy)[np.asarray(present, dtype=bool)]
    if pts.size == 0:
        return 0.0
    cells = np.unique(np.floor(pts / cell).astype(np.int64), axis=0)
    return float(cells.shape[0] * cell * cell)


def _nearest(xy: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Nearest-neighbour distances of every present person at samples with >= 2 present, m."""
    out = []
    counts = present.sum(axis=0)
    for k in np.flatnonzero(counts >= 2):
        p = xy[present[:, k], k]
        d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1))
        np.fill_diagonal(d, np.inf)
        out.append(d.min(axis=1))
    return np.concatenate(out) if out else np.zeros(0)


def walker_samples(
    xy: np.ndarray,
    present: np.ndarray,
    dt: float = SAMPLE_DT_S,
    standing_speed: float = STANDING_SPEED,
    history: float = 0.4,
    horizons: Sequence[float] = HORIZONS_S,
    cell: float = 1.0,
) -> WalkerSamples:
    """The per-sample quantities of one crowd (see the module docstring for the definitions).

    Args:
        xy: ``(M, T, 2)`` positions, m, sampled every ``dt``.
        present: ``(M, T)`` bool; a person's presence should be one contiguous span (positions
            outside it are ignored).
        dt: sample period, s.
        standing_speed: below this a person stands, m/s.
        history: the constant-velocity predictor's velocity is taken over this last stretch, s
            (rounded to whole samples, at least one).
        horizons: prediction horizons, s (the true position between two samples is interpolated).
        cell: grid cell of the covered area, m.

    Raises:
        ValueError: mismatched shapes, ``dt <= 0``, non-finite present positions.
    """
    xy, present = _check(xy, present, dt)
    both = present[:, 1:] & present[:, :-1]  # (M, T-1)
    vel = (xy[:, 1:] - xy[:, :-1]) / dt  # (M, T-1, 2)
    speed = np.sqrt((vel**2).sum(axis=-1))
    h = max(1, int(round(history / dt)))
    errors: dict[float, np.ndarray] = {}
    m, t = present.shape
    for horizon in horizons:
        # the future position at k + H / dt samples, linear between samples (1 s is 2.5 samples)
        steps = float(horizon) / dt
        s0 = int(math.floor(steps + 1e-9))
        frac = steps - s0 if steps - s0 > 1e-9 else 0.0
        s1 = s0 + (1 if frac else 0)
        if t <= h + s1 or s0 < 0:
            errors[float(horizon)] = np.zeros(0)
            continue
        n = t - h - s1
        past, now = xy[:, :n], xy[:, h : h + n]
        fut = xy[:, h + s0 : h + s0 + n] + frac * (xy[:, h + s1 : h + s1 + n] - xy[:, h + s0 : h + s0 + n])
        ok = present[:, :n] & present[:, h : h + n] & present[:, h + s1 : h + s1 + n]
        pred = now + (now - past) * (steps / h)
        err = np.sqrt(((fut - pred) ** 2).sum(axis=-1))
        errors[float(horizon)] = err[ok]
    moving = both & (speed >= standing_speed)
    theta = np.arctan2(vel[..., 1], vel[..., 0])
    turn = np.abs((theta[:, 1:] - theta[:, :-1] + math.pi) % (2 * math.pi) - math.pi) / dt
    rates = turn[moving[:, 1:] & moving[:, :-1]]
    return WalkerSamples(
        speeds=speed[both],
        cv_errors=errors,
        heading_rates=rates,
        nn=_nearest(xy, present),
        person_samples=int(present.sum()),
        occupied_samples=int((present.sum(axis=0) > 0).sum()),
        area_m2=covered_area(xy, present, cell),
        standing_speed=float(standing_speed),
    )


def _q(values: np.ndarray, q: float) -> float:
    return float(np.quantile(values, q)) if values.size else math.nan


def pooled_stats(parts: Sequence[WalkerSamples]) -> WalkerStats:
    """:class:`WalkerStats` of the union of several crowds' samples (one crowd: its statistics).

    Quantiles are over the concatenated samples (a crowd weighs by its samples); the density is
    ``100 * sum(person_samples) / sum(area_m2 * occupied_samples)``; ``people_mean`` is
    person-samples over occupied samples. Statistics without any sample are NaN.
    """
    if not parts:
        raise ValueError("need at least one crowd's samples")
    speeds = np.concatenate([p.speeds for p in parts])
    nn = np.concatenate([p.nn for p in parts])
    rates = np.concatenate([p.heading_rates for p in parts])
    standing = parts[0].standing_speed

    def cv(h: float) -> float:
        return _q(np.concatenate([p.cv_errors.get(h, np.zeros(0)) for p in parts]), 0.5)

    person_samples = sum(p.person_samples for p in parts)
    samples = sum(p.occupied_samples for p in parts)
    area_time = sum(p.area_m2 * p.occupied_samples for p in parts)
    return WalkerStats(
        speed_median=_q(speeds, 0.5),
        speed_p10=_q(speeds, 0.1),
        speed_p90=_q(speeds, 0.9),
        standing_fraction=float((speeds < standing).mean()) if speeds.size else math.nan,
        cv_error_1s=cv(1.0),
        cv_error_2s=cv(2.0),
        cv_error_4s=cv(4.0),
        heading_rate=_q(rates, 0.5),
        nn_distance=_q(nn, 0.5),
        density=100.0 * person_samples / area_time if area_time > 0 else math.nan,
        people_mean=person_samples / samples if samples else math.nan,
        area_m2=float(sum(p.area_m2 for p in parts)),
        person_samples=int(person_samples),
    )


def walker_stats(
    xy: np.ndarray,
    present: np.ndarray,
    dt: float = SAMPLE_DT_S,
    standing_speed: float = STANDING_SPEED,
    history: float = 0.4,
    cell: float = 1.0,
) -> WalkerStats:
    """Walking statistics of one crowd's sampled positions (definitions: module docstring).

    Args:
        xy: ``(M, T, 2)`` metres, sampled every ``dt`` seconds.
        present: ``(M, T)`` bool.
        dt: sample period, s (use :data:`SAMPLE_DT_S` for recorded and simulated crowds alike).
        standing_speed: m/s.
        history: velocity window of the constant-velocity predictor, s.
        cell: grid cell of the covered area (density), m.

    Returns:
        A :class:`WalkerStats` (constant-velocity errors at 1, 2 and 4 s).
    """
    return pooled_stats([walker_samples(xy, present, dt, standing_speed, history, HORIZONS_S, cell)])


def crowd_samples(crowd: object, t0: float, t1: float, dt: float = SAMPLE_DT_S, **kwargs: object) -> WalkerSamples:
    """:func:`walker_samples` of a crowd with ``positions_at(times) -> (xy, present)`` sampled at
    ``t0, t0 + dt, ...`` below ``t1`` (s)."""
    times = np.arange(float(t0), float(t1) - 1e-9, dt)
    xy, present = crowd.positions_at(times)  # type: ignore[attr-defined]
    return walker_samples(xy, present, dt, **kwargs)  # type: ignore[arg-type]
