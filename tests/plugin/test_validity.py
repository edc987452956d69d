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


def _chaser(speed: float = 1.6, start: float = 1.0, steps: int = 31) -> tuple[np.ndarray, np.ndarray]:
    """A person walking along y = 2.5 m in +x at ``speed`` m/s from x = ``start`` m."""
    x = start + speed * 0.2 * np.arange(steps)
    return np.stack([x, np.full(steps, 2.5)], axis=1)[None], np.full((1, steps), 0.1)


def test_rest_unavoidable_leaves_out_a_person_who_would_walk_into_the_robot_at_rest() -> None:
    # the robot at x = 2 m, 0.8 m/s in +x; a faster person 1 m behind on its line, and one
    # standing 2.3 m to the side, whom stopping keeps clear of
    chaser, sig = _chaser()
    side = np.broadcast_to(np.array([2.0, 0.2]), (1, 31, 2))
    means, sigmas = np.concatenate([chaser, side]), np.concatenate([sig, np.full((1, 31), 0.1)])
    root = np.array([2.0, 2.5, 0.0])
    on = _checker(rest_unavoidable=2.0)
    assert on.unavoidable_at_rest(root, 0.8, means, sigmas, 2.0).tolist() == [True, False]
    late, _ = _chaser(start=-6.0)  # reaches the robot's stop about 5 s from now
    assert on.unavoidable_at_rest(root, 0.8, late, sig, 2.0).tolist() == [False]
    assert on.unavoidable_at_rest(root, 0.8, late, sig, 6.0).tolist() == [True]
    # Extend's candidates from the root: fleeing ahead at speed fails the rest check (the chaser
    # reaches its stop) unless the chaser is left out; the node's own risk is checked either way
    controls = np.array([[[1.0, 0.0], [0.0, 0.0]]])
    args = (root[None], np.zeros(1, dtype=np.int64), np.zeros(1), np.array([0.8]), controls)
    off = _checker(rest_unavoidable=0.0, slow_gap=0.0)
    on = _checker(rest_unavoidable=2.0, slow_gap=0.0)  # the speed limit near people apart
    off.prepare_crowd(means, sigmas, root, 0.8)
    on.prepare_crowd(means, sigmas, root, 0.8)
    assert on.rest_exempt.tolist() == [True, False] and off.rest_exempt.tolist() == [False, False]
    _, ok_off, risk_off, _ = off.candidates(*args, means, sigmas)
    _, ok_on, risk_on, _ = on.candidates(*args, means, sigmas)
    assert not ok_off[0, 0] and ok_on[0, 0]
    np.testing.assert_array_equal(risk_on, risk_off)
    # the per-cycle re-check's rest risk leaves them out alike; another prediction is checked whole
    pose, v, depth = root[None], np.array([1.0]), np.array([1])
    assert on.rest_risk(pose, v, depth, means, sigmas)[0] < 1e-6 < off.rest_risk(pose, v, depth, means, sigmas)[0]
    assert (
        on.rest_risk(pose, v, depth, means.copy(), sigmas.copy())[0] == off.rest_risk(pose, v, depth, means, sigmas)[0]
    )


def test_rest_unavoidable_lifts_the_speed_limit_near_the_same_people() -> None:
    # the chaser 1 m behind: fleeing at 1 m/s is over the speed limit near them (0.88 m centre
    # gap at the node: limit 0.48 m/s) unless passive safety leaves them out
    means, sigmas = _chaser()
    root = np.array([2.0, 2.5, 0.0])
    controls = np.array([[[1.0, 0.0]]])
    args = (root[None], np.zeros(1, dtype=np.int64), np.zeros(1), np.array([0.8]), controls, means, sigmas)
    on, off = _checker(rest_unavoidable=2.0), _checker(rest_unavoidable=0.0)
    on.prepare_crowd(means, sigmas, root, 0.8)
    off.prepare_crowd(means, sigmas, root, 0.8)
    assert on.candidates(*args)[1].tolist() == [[True]] and off.candidates(*args)[1].tolist() == [[False]]
    node, v, depth = np.array([[2.2, 2.5]]), np.array([1.0]), np.array([1])
    assert on.speed_ok(node, v, v, depth, means).all() and not off.speed_ok(node, v, v, depth, means).any()
