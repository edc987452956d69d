"""Extend's checks among people: passive safety (the braking stop clear of predicted people) and
the speed limit near people."""

from __future__ import annotations

import numpy as np

from plugin.planners.config import RiskRRTConfig
from plugin.planners.validity import MotionChecker
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import RiskModel
from plugin.world.robot import RobotModel


def _checker(**cfg: object) -> MotionChecker:
    occ = OccupancyMap(np.ones((100, 200), dtype=bool), resolution=0.05)
    robot = RobotModel()  # a_max 1.5 m/s^2, radius 0.318 m
    return MotionChecker(occ, robot, RiskRRTConfig(**cfg), RiskModel(occ, robot.radius, 0.3))  # type: ignore[arg-type]


def _standing(xy: tuple[float, float], steps: int = 31, sigma: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    means = np.broadcast_to(np.array(xy, float), (1, steps, 2)).copy()
    return means, np.full((1, steps), sigma)


def test_rest_risk_is_high_when_the_stop_ends_in_a_person_and_low_when_slow_enough() -> None:
    chk = _checker()
    means, sigmas = _standing((2.0, 2.5))
    pose = np.array([[1.0, 2.5, 0.0], [1.0, 2.5, 0.0]])  # 1 m before the person, heading at them
    risk = chk.rest_risk(pose, np.array([1.0, 0.1]), np.array([1, 1]), means, sigmas)
    # 1 m/s stops after 0.33 m: 0.67 m centre gap, 0.05 m beyond the contact radius 0.618 with
    # sigma 0.1: exp(-0.5 * 0.49^2) = 0.89, far above the risk threshold 0.3
    assert risk[0] > 0.85
    # 0.1 m/s stops after 3 mm: 0.997 m centre gap, 0.38 m beyond contact with sigma 0.1 -> tiny
    assert risk[1] < 1e-2
    assert chk.rest_risk(
        pose, np.array([1.0, 0.1]), np.array([1, 1]), np.zeros((0, 31, 2)), np.zeros((0, 31))
    ).tolist() == [0.0, 0.0]


def test_rest_risk_looks_at_the_robot_at_rest_rest_hold_seconds_later() -> None:
    chk = _checker(rest_hold=1.0)
    t = np.arange(31) * 0.2
    # a person who reaches the stop point 0.8 s after the robot stopped
    x = np.where(t < 0.8, 5.0, 1.0)
    means = np.stack([x, np.full(31, 2.5)], axis=1)[None]
    sigmas = np.full((1, 31), 0.1)
    pose = np.array([[1.0, 2.5, 0.0]])
    assert chk.rest_risk(pose, np.array([0.0]), np.array([0]), means, sigmas)[0] > 0.9
    short = _checker(rest_hold=0.4)
    assert short.rest_risk(pose, np.array([0.0]), np.array([0]), means, sigmas)[0] < 1e-6


def test_speed_limit_near_people_unless_braking() -> None:
    chk = _checker(slow_gap=1.0, slow_speed=0.3)
    means, _ = _standing((2.0, 2.5))
    xy = np.array([[1.2, 2.5]] * 4)  # 0.8 m centre distance: surface gap 0.18 m -> limit 0.43 m/s
    v = np.array([1.0, 0.4, 0.7, 0.8])
    v_parent = np.array([1.0, 0.4, 1.0, 1.0])  # the third brakes at a_max (1.5 m/s^2 x 0.2 s)
    np.testing.assert_array_equal(
        chk.speed_ok(xy, v, v_parent, np.ones(4, dtype=np.int64), means), [False, True, True, False]
    )
    far = np.array([[0.5, 2.5]])  # 1.5 m: gap 0.88 m -> limit 0.92 m/s
    assert chk.speed_ok(far, np.array([0.9]), np.array([0.9]), np.ones(1, dtype=np.int64), means).all()
    off = _checker(slow_gap=0.0)
    assert off.speed_ok(xy, v, v, np.ones(4, dtype=np.int64), means).all()
