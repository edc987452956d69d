"""The learned walker predictor (``model: learned``): the shipped weights, shapes, a straight walker,
the constant-velocity fallback, interpolation between horizons and refusals. No recorded data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.occupancy import OccupancyMap
from plugin.world.learned import (
    FORMAT,
    SHIPPED_WEIGHTS,
    interpolate_horizons,
    load_walker_model,
    resample_tracks,
)


def walk(tracker: CrowdTracker, seconds: float, velocity: tuple[float, float], start: float = 0.0) -> float:
    """Feed one person (id 3) walking straight from (1, 2) every 0.2 s; returns the last time."""
    t = start
    for k in range(int(round(seconds / 0.2)) + 1):
        t = start + 0.2 * k
        tracker.update(t, np.array([[3, 1.0 + velocity[0] * t, 2.0 + velocity[1] * t]]))
    return t


def test_shipped_weights_load_and_are_small() -> None:
    model = load_walker_model()
    assert SHIPPED_WEIGHTS.stat().st_size < 200 * 1024
    assert model.info["format"] == FORMAT
    assert "students001" not in model.info["train_scenes"]  # the held-out scene
    np.testing.assert_allclose(model.horizons, model.step * np.arange(1, model.horizons.size + 1))
    assert model.min_steps >= 1 and model.past_steps >= model.min_steps
    assert model.past_span == pytest.approx(model.step * model.past_steps)


def test_predict_shapes_and_sigma_law() -> None:
    cfg = CrowdConfig(model="learned")
    tr = CrowdTracker(cfg)
    for k in range(20):
        t = 0.2 * k
        tr.update(t, np.array([[1, t, 0.0], [2, 5.0, 0.5 * t], [4, 3.0, 3.0]]))
    times = tr.now + 0.2 * np.arange(31)  # type: ignore[operator]
    means, sigmas = tr.predict(times)
    assert means.shape == (3, 31, 2) and sigmas.shape == (3, 31)
    assert np.isfinite(means).all()
    ahead = times - tr.now  # type: ignore[operator]
    np.testing.assert_allclose(sigmas, np.broadcast_to(cfg.sigma0 + cfg.sigma_growth * ahead, (3, 31)))
    np.testing.assert_allclose(means[:, 0], tr.positions, atol=1e-9)  # zero look-ahead: the last sighting
    empty = CrowdTracker(cfg).predict(times)
    assert empty[0].shape == (0, 31, 2) and empty[1].shape == (0, 31)


@pytest.mark.parametrize("velocity", [(1.2, 0.0), (-0.6, 0.9)])
def test_straight_walker_is_predicted_straight(velocity: tuple[float, float]) -> None:
    tr = CrowdTracker(CrowdConfig(model="learned"))
    now = walk(tr, 4.0, velocity)
    times = now + np.array([1.0, 2.0, 4.0])
    means, _ = tr.predict(times)
    v = np.array(velocity)
    speed = float(np.hypot(*v))
    rel = means[0] - tr.positions[0]
    along = rel @ v / speed
    lateral = rel @ np.array([-v[1], v[0]]) / speed
    np.testing.assert_allclose(lateral, 0.0, atol=0.05)  # no turn invented
    np.testing.assert_allclose(along, speed * (times - now), rtol=0.25)  # about the same speed


def test_history_is_kept_for_the_past_span() -> None:
    tr = CrowdTracker(CrowdConfig(model="learned", history=5))
    walk(tr, 6.0, (1.0, 0.0))
    track = tr._tracks[3]
    assert track[-1, 0] - track[0, 0] >= load_walker_model().past_span
    plain = CrowdTracker(CrowdConfig(model="constant_velocity", history=5))
    walk(plain, 6.0, (1.0, 0.0))
    assert plain._tracks[3].shape[0] == 5


def test_short_history_falls_back_to_constant_velocity() -> None:
    learned = CrowdTracker(CrowdConfig(model="learned"))
    cv = CrowdTracker(CrowdConfig(model="constant_velocity"))
    for tr in (learned, cv):
        walk(tr, 0.4, (1.0, 0.5))  # 0.4 s tracked: less than the shortest model input
        tr.update(0.6, np.array([[3, 1.6, 2.3], [8, 0.0, 0.0]]))
    times = 0.6 + np.array([0.0, 1.0, 2.0])
    np.testing.assert_array_equal(learned.predict(times)[0], cv.predict(times)[0])


def test_interpolation_between_and_beyond_horizons() -> None:
    horizons = 0.4 * np.arange(1, 4)
    disp = np.array([[[0.4, 0.0], [0.8, 0.2], [1.0, 0.6]]])
    ahead = np.array([[0.0, 0.2, 0.4, 1.0, 1.2, 2.0]])
    out = interpolate_horizons(disp, horizons, ahead)
    np.testing.assert_allclose(out[0], [[0, 0], [0.2, 0], [0.4, 0], [0.9, 0.4], [1.0, 0.6], [1.4, 1.4]], atol=1e-12)


def test_resample_tracks_interpolates_linearly_and_clamps() -> None:
    track = np.array([[0.0, 0.0, 0.0], [0.3, 0.3, 0.6], [1.0, 1.0, 2.0]])
    short = np.array([[0.5, 5.0, 5.0], [0.7, 5.2, 5.0]])
    out = resample_tracks([track, short, short[:1]], 0.4, 2)
    np.testing.assert_allclose(out[0], [[0.2, 0.4], [0.6, 1.2], [1.0, 2.0]], atol=1e-12)
    np.testing.assert_allclose(out[1], [[5.0, 5.0], [5.0, 5.0], [5.2, 5.0]], atol=1e-12)  # before 0.5 s: clamped
    np.testing.assert_allclose(out[2], [[5.0, 5.0]] * 3)


def test_config_refuses_unknown_model() -> None:
    with pytest.raises(ValueError, match="CrowdConfig.model"):
        CrowdConfig(model="social_gan")


def test_bad_weights_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        load_walker_model(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, info=np.array(json.dumps({"format": "other"})), horizons=np.arange(3.0))
    with pytest.raises(ValueError, match="format"):
        load_walker_model(bad)
    with np.load(SHIPPED_WEIGHTS) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["linear_8"] = arrays["linear_8"][:-1]
    cut = tmp_path / "cut.npz"
    np.savez(cut, **arrays)
    with pytest.raises(ValueError, match="8 steps"):
        load_walker_model(cut)


def test_with_a_map_a_learned_path_stops_at_the_wall() -> None:
    free = np.ones((200, 100), dtype=bool)
    free[:, 60:] = False  # a wall at x = 3 m (resolution 0.05 m)
    occ = OccupancyMap(free, resolution=0.05)
    learned = CrowdTracker(CrowdConfig(model="learned"), occ)
    blind = CrowdTracker(CrowdConfig(model="learned"))
    for tr in (learned, blind):
        for k in range(16):  # 3 s towards the wall, and one far from it walking along y
            t = 0.2 * k
            tr.update(t, np.array([[1, -1.0 + 1.0 * t, 1.0 + 0.6 * t], [2, 0.5, 1.0 + 0.8 * t]]))
    times = 3.0 + np.arange(0.0, 3.01, 0.2)
    m_learned, m_blind = learned.predict(times)[0], blind.predict(times)[0]
    assert not occ.is_free_m(m_blind[0, -1]).item()  # without the map: through the wall
    assert occ.distance_m(m_learned[0]).min() >= 0.15  # with it: stops half a person radius off it
    hit = int(np.argmax(occ.distance_m(m_blind[0]) < 0.15))
    np.testing.assert_allclose(m_learned[0, :hit], m_blind[0, :hit])  # the learned path up to there
    np.testing.assert_allclose(m_learned[0, hit:], np.repeat(m_blind[0, hit - 1 : hit], times.size - hit, axis=0))
    np.testing.assert_allclose(m_learned[1], m_blind[1])  # in the open the learned path is kept
