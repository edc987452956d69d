"""The prediction-error diagnostic's kinematic variants and its sigma fit (studies/prediction_error.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from studies.prediction_error import KINEMATIC, R90, _KinematicTracker, fit_sigma
from plugin.world.crowd import CrowdConfig, CrowdTracker
from tests.bench.test_recorded_crowds import data_dir  # noqa: F401  (the synthetic recordings)

DT = 0.2


def _observe(tracker: CrowdTracker, path, until: float) -> None:
    """Feed one person's positions ``path(t) -> (2,)`` every 0.2 s up to ``until``."""
    for k in range(int(round(until / DT)) + 1):
        t = k * DT
        x, y = path(t)
        tracker.update(t, np.array([[7.0, x, y]]))


def _predict(tracker: CrowdTracker, now: float, ahead: float) -> np.ndarray:
    means, _ = tracker.predict(np.array([now + ahead]))
    return means[0, 0]


@pytest.mark.parametrize("variant", ["low_lag", "turning"])
def test_straight_walker_is_extrapolated_exactly(variant: str) -> None:
    tracker = _KinematicTracker(CrowdConfig(), variant)
    _observe(tracker, lambda t: (1.0 + 1.2 * t, 2.0 - 0.5 * t), 3.0)
    for ahead in (1.0, 2.0):
        assert np.allclose(
            _predict(tracker, 3.0, ahead), [1.0 + 1.2 * (3.0 + ahead), 2.0 - 0.5 * (3.0 + ahead)], atol=1e-6
        )


def test_damped_walker_falls_short_along_the_same_line() -> None:
    tracker = _KinematicTracker(CrowdConfig(), "damped")
    _observe(tracker, lambda t: (1.3 * t, 0.0), 3.0)
    p = _predict(tracker, 3.0, 2.0)
    assert p[1] == pytest.approx(0.0, abs=1e-9)
    assert 3.9 < p[0] < 3.9 + 1.3 * 2.0  # ahead of the last sighting, short of constant velocity


def test_standing_person_stays_for_every_variant() -> None:
    for variant in KINEMATIC:
        tracker = _KinematicTracker(CrowdConfig(), variant)
        _observe(tracker, lambda t: (4.0, 5.0), 2.0)
        assert np.allclose(_predict(tracker, 2.0, 2.0), [4.0, 5.0])


def test_turning_follows_a_circle_better_than_constant_velocity() -> None:
    radius, rate = 3.0, 0.4  # 1.2 m/s on a circle

    def circle(t: float) -> tuple[float, float]:
        return radius * math.cos(rate * t), radius * math.sin(rate * t)

    cv, turning = CrowdTracker(CrowdConfig(model="constant_velocity")), _KinematicTracker(CrowdConfig(), "turning")
    _observe(cv, circle, 4.0)
    _observe(turning, circle, 4.0)
    truth = np.array(circle(5.0))
    assert np.hypot(*(_predict(turning, 4.0, 1.0) - truth)) < 0.7 * np.hypot(*(_predict(cv, 4.0, 1.0) - truth))


def test_low_lag_tracks_an_accelerating_walker_closer() -> None:
    def speeding_up(t: float) -> tuple[float, float]:
        return 0.25 * t**2, 0.0  # speed 0.5 t

    cv, low = CrowdTracker(CrowdConfig(model="constant_velocity")), _KinematicTracker(CrowdConfig(), "low_lag")
    _observe(cv, speeding_up, 2.0)
    _observe(low, speeding_up, 2.0)
    assert low._slope(low._tracks[7], 1.0, True)[0] == pytest.approx(1.0, abs=1e-6)  # the speed now
    assert cv.velocities[0, 0] == pytest.approx(0.8, abs=1e-6)  # the mean over the last 0.8 s


def test_fit_sigma_recovers_a_linear_growth() -> None:
    p90 = {h: R90 * (0.1 + 0.3 * h) for h in (1.0, 2.0, 4.0)}
    s0, growth, accel = fit_sigma(p90)
    assert (s0, growth, accel) == (0.1, pytest.approx(0.3, abs=0.005), pytest.approx(0.0, abs=1e-3))


@pytest.mark.usefixtures("data_dir")
def test_recorded_crowds_are_scored_as_the_benchmark_places_them() -> None:
    from studies import prediction_error

    prediction_error._factory.cache_clear()  # the folder is this test's
    try:
        scored = {
            m: prediction_error.errors("map2", "recorded1", 0, 30.0, CrowdConfig(model=m), m, horizons=(1.0, 6.0))
            for m in ("constant_velocity", "walk_round")
        }
    finally:
        prediction_error._factory.cache_clear()
    for model, per_h in scored.items():
        assert set(per_h) == {1.0, 6.0}
        assert per_h[1.0][0].size > 50 and np.isfinite(per_h[1.0][0]).all(), model
    # the same people at the same instants, whatever the model
    assert scored["walk_round"][6.0][0].size == scored["constant_velocity"][6.0][0].size
