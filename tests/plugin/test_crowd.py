"""CrowdTracker: validation, velocity estimation, forgetting, constant-velocity and map-aware prediction."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pytest

from plugin.world.crowd import CrowdConfig, CrowdTracker, check_pedestrians

if TYPE_CHECKING:
    from plugin.world.occupancy import OccupancyMap


def test_rejects_bad_observations_without_changing_state() -> None:
    tr = CrowdTracker()
    tr.update(0.0, np.array([[1, 0.0, 0.0]]))
    for bad, match in [
        (np.zeros((2, 2)), r"pedestrians must have shape \(M, 3\)"),
        (np.array([[1, np.nan, 0.0]]), "pedestrians must be finite"),
        (np.array([[1.5, 0.0, 0.0]]), "ids"),
        (np.array([[1, 0.0, 0.0], [1, 1.0, 1.0]]), "unique"),
    ]:
        with pytest.raises(ValueError, match=match):
            tr.update(0.5, bad)
    assert tr.now == 0.0 and tr.ids.tolist() == [1]
    with pytest.raises(ValueError, match="earlier"):
        tr.update(-1.0, np.zeros((0, 3)))
    with pytest.raises(ValueError, match="now"):
        tr.update(np.inf, np.zeros((0, 3)))


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="CrowdConfig.sigma0"):
        CrowdConfig(sigma0=0.0)
    with pytest.raises(ValueError, match="CrowdConfig.history"):
        CrowdConfig(history=1)
    with pytest.raises(ValueError, match="CrowdConfig.window"):
        CrowdConfig(window=-1.0)


def test_new_ids_have_zero_velocity_and_constant_velocity_is_recovered() -> None:
    tr = CrowdTracker()
    tr.update(0.0, np.array([[7, 1.0, 2.0]]))
    np.testing.assert_array_equal(tr.velocities, [[0.0, 0.0]])
    for k in range(1, 6):
        t = 0.1 * k
        tr.update(t, np.array([[7, 1.0 + 1.2 * t, 2.0 - 0.5 * t], [9, 5.0, 5.0]]))
    assert tr.ids.tolist() == [7, 9]
    np.testing.assert_allclose(tr.velocities, [[1.2, -0.5], [0.0, 0.0]], atol=1e-9)


def test_velocity_is_smoothed_against_noise() -> None:
    rng = np.random.default_rng(0)
    tr = CrowdTracker(CrowdConfig(window=1.0, history=20))
    truth = np.array([0.8, 0.3])
    diffs = []
    prev = None
    for k in range(15):
        t = 0.1 * k
        p = truth * t + rng.normal(0.0, 0.02, 2)
        tr.update(t, np.array([[0, *p]]))
        if prev is not None:
            diffs.append((p - prev) / 0.1)
        prev = p
    raw_err = np.abs(np.array(diffs[-5:]) - truth).mean()
    smooth_err = np.abs(tr.velocities[0] - truth).mean()
    assert smooth_err < raw_err / 3


def test_outlier_speed_is_clipped() -> None:
    tr = CrowdTracker(CrowdConfig(max_speed=2.0))
    tr.update(0.0, np.array([[1, 0.0, 0.0]]))
    tr.update(0.1, np.array([[1, 5.0, 0.0]]))
    np.testing.assert_allclose(tr.velocities, [[2.0, 0.0]])


def test_unseen_pedestrians_are_kept_then_dropped() -> None:
    tr = CrowdTracker(CrowdConfig(forget_after=1.0))
    tr.update(0.0, np.array([[1, 0.0, 0.0], [2, 3.0, 0.0]]))
    tr.update(0.5, np.array([[1, 0.5, 0.0], [2, 3.0, 0.5]]))
    tr.update(1.0, np.array([[1, 1.0, 0.0]]))  # 2 unseen since 0.5 s
    assert tr.ids.tolist() == [1, 2]
    means, sigmas = tr.predict(np.array([1.0]))
    np.testing.assert_allclose(means[1, 0], [3.0, 1.0])  # extrapolated from its last sighting
    assert sigmas[1, 0] > sigmas[0, 0]
    tr.update(1.6, np.array([[1, 1.6, 0.0]]))
    assert tr.ids.tolist() == [1]
    assert len(tr) == 1


def test_predict_shapes_and_growth() -> None:
    cfg = CrowdConfig(sigma0=0.1, sigma_growth=0.5)
    tr = CrowdTracker(cfg)
    tr.update(0.0, np.array([[3, 0.0, 0.0], [4, 1.0, 1.0]]))
    tr.update(0.4, np.array([[3, 0.4, 0.0], [4, 1.0, 1.0]]))
    times = 0.4 + 0.5 * np.arange(4)
    means, sigmas = tr.predict(times)
    assert means.shape == (2, 4, 2) and sigmas.shape == (2, 4)
    np.testing.assert_allclose(means[0, :, 0], 0.4 + 1.0 * (times - 0.4))
    np.testing.assert_allclose(sigmas[0], 0.1 + 0.5 * (times - 0.4))
    np.testing.assert_allclose(means[1], np.ones((4, 2)))
    empty = CrowdTracker().predict(times)
    assert empty[0].shape == (0, 4, 2) and empty[1].shape == (0, 4)
    with pytest.raises(ValueError, match="times"):
        tr.predict(np.zeros((2, 2)))


def test_same_instant_replaces_and_reset_forgets() -> None:
    tr = CrowdTracker()
    tr.update(0.0, np.array([[1, 0.0, 0.0]]))
    tr.update(0.0, np.array([[1, 1.0, 0.0]]))
    np.testing.assert_array_equal(tr.positions, [[1.0, 0.0]])
    np.testing.assert_array_equal(tr.velocities, [[0.0, 0.0]])
    tr.reset()
    assert len(tr) == 0 and tr.now is None


def test_check_pedestrians_accepts_empty() -> None:
    assert check_pedestrians(np.zeros((0, 3))).shape == (0, 3)
    assert check_pedestrians([]).shape == (0, 3)


def _room() -> OccupancyMap:
    from plugin.world.occupancy import OccupancyMap

    free = np.ones((200, 100), dtype=bool)
    free[:, 60:] = False  # a wall: free space is x < 3.0 m, y in [0, 10] m (resolution 0.05)
    return OccupancyMap(free, resolution=0.05)


def _walker(tr: CrowdTracker, start: tuple[float, float], vel: tuple[float, float]) -> None:
    for k in range(6):
        t = 0.2 * k
        tr.update(t, np.array([[1, start[0] + vel[0] * t, start[1] + vel[1] * t]]))


def test_map_aware_prediction_follows_the_wall_instead_of_walking_through_it() -> None:
    occ = _room()
    vel = (1.0, 0.6)  # toward the wall at x = 3 m, and up along it
    aware, cv = (
        CrowdTracker(CrowdConfig(model="map_aware"), occ),
        CrowdTracker(CrowdConfig(model="constant_velocity"), occ),
    )
    for tr in (aware, cv):
        _walker(tr, (1.0, 1.0), vel)
    times = 1.0 + np.arange(0.0, 3.01, 0.2)
    m_aware, _ = aware.predict(times)
    m_cv, _ = cv.predict(times)
    assert (m_cv[0, -1, 0] > 3.0) and not occ.is_free_m(m_cv[0, -1]).item()  # through the wall
    assert occ.distance_m(m_aware[0]).min() >= 0.15  # stays at least half a person radius off it
    assert m_aware[0, -1, 1] > m_cv[0, -1, 1]  # turned along the wall, keeping the walking speed
    step = np.hypot(*np.diff(m_aware[0], axis=0).T) / 0.2
    np.testing.assert_allclose(step, np.hypot(*vel), atol=0.05)


def test_map_aware_equals_constant_velocity_in_open_space_and_slow_people_stand() -> None:
    occ = _room()
    aware, cv = CrowdTracker(CrowdConfig(model="map_aware"), occ), CrowdTracker(CrowdConfig(model="constant_velocity"))
    for tr in (aware, cv):
        _walker(tr, (0.5, 1.0), (0.0, 0.8))  # along the wall, 2.5 m from it
    times = 1.0 + np.arange(0.0, 2.01, 0.5)
    np.testing.assert_allclose(aware.predict(times)[0], cv.predict(times)[0], atol=1e-9)
    slow = CrowdTracker(CrowdConfig(model="map_aware", stop_speed=0.1), occ)
    _walker(slow, (0.5, 1.0), (0.05, 0.0))
    means, _ = slow.predict(times)
    np.testing.assert_allclose(means[0], np.repeat(slow.positions, times.size, axis=0), atol=1e-12)


def test_sigma_grows_linearly_plus_quadratically() -> None:
    tr = CrowdTracker(CrowdConfig(sigma0=0.1, sigma_growth=0.2, sigma_accel=0.05))
    tr.update(0.0, np.array([[1, 0.0, 0.0]]))
    _, sig = tr.predict(np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(sig[0], [0.1, 0.35, 0.7])
