"""The tracker's self-check (``CrowdTracker.recent_error``) and the rest hold it switches
(``rest_hold_predictable`` / ``predictable_error``, shared by every planner)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugin import make_planner
from plugin.interfaces import Status
from plugin.planners.config import RiskRRTConfig
from plugin.planners.validity import MotionChecker
from plugin.world.crowd import CHECK_MIN_SAMPLES, CrowdConfig, CrowdTracker
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import RiskModel
from plugin.world.robot import RobotModel

DT = 0.2


def _feed(tracker: CrowdTracker, people, seconds: float) -> list[float | None]:
    """Observe ``people(t) -> (M, 3)`` every 0.2 s; ``recent_error`` after each update."""
    out = []
    for k in range(int(round(seconds / DT)) + 1):
        tracker.update(k * DT, people(k * DT))
        tracker.predict(k * DT + DT * np.arange(31))  # as a planner: the 1 s column is scored
        out.append(tracker.recent_error)
    return out


def _straight(t: float) -> np.ndarray:
    return np.array([[1, 1.0 + 1.2 * t, 2.0], [2, 3.0, 1.0 + 0.8 * t], [3, 5.0, 5.0]])  # two walk, one stands


def _zigzag(t: float) -> np.ndarray:
    """Two walkers who turn by 90 degrees every second (1.2 m/s)."""
    phase = math.floor(t)
    x = 0.6 * (phase + 1) + 1.2 * (t - phase) * (phase % 2 == 0)
    y = 0.6 * phase + 1.2 * (t - phase) * (phase % 2 == 1)
    return np.array([[1, 1.0 + x, 1.0 + y], [2, 9.0 - x, 9.0 - y]])


def test_recent_error_waits_for_samples_then_is_zero_for_straight_walkers() -> None:
    errors = _feed(CrowdTracker(CrowdConfig(model="constant_velocity")), _straight, 12.0)
    # the first score needs 1 s of look-ahead, then two movers a cycle (the stander never counts)
    first = next(i for i, e in enumerate(errors) if e is not None)
    assert first * DT >= 1.0 + (CHECK_MIN_SAMPLES / 2 - 1) * DT - 1e-9
    assert errors[-1] == pytest.approx(0.0, abs=1e-9)


def test_recent_error_needs_predictions_that_reach_one_second() -> None:
    tracker = CrowdTracker(CrowdConfig(model="constant_velocity"))
    for k in range(60):
        tracker.update(k * DT, _straight(k * DT))
        tracker.predict(k * DT + np.array([0.0, 0.5]))  # never 1 s ahead: nothing to score
    assert tracker.recent_error is None


def test_recent_error_is_large_for_people_who_turn_and_reset_forgets() -> None:
    tracker = CrowdTracker(CrowdConfig(model="constant_velocity"))
    errors = _feed(tracker, _zigzag, 12.0)
    assert errors[-1] is not None and errors[-1] > 0.3
    tracker.reset()
    assert tracker.recent_error is None


def test_set_rest_hold_is_the_checker_built_with_that_hold() -> None:
    occ = OccupancyMap(np.ones((100, 200), dtype=bool), resolution=0.05)
    robot = RobotModel()

    def checker(hold: float) -> MotionChecker:
        return MotionChecker(occ, robot, RiskRRTConfig(rest_hold=hold), RiskModel(occ, robot.radius, 0.3))

    t = np.arange(31) * 0.2
    means = np.stack([np.where(t < 0.8, 5.0, 1.0), np.full(31, 2.5)], axis=1)[None]  # arrives 0.8 s after the stop
    sigmas = np.full((1, 31), 0.1)
    pose, v, depth = np.array([[1.0, 2.5, 0.0]]), np.array([0.0]), np.array([0])
    switched = checker(0.0)
    switched.set_rest_hold(1.0)
    assert switched.rest_risk(pose, v, depth, means, sigmas)[0] == checker(1.0).rest_risk(pose, v, depth, means, sigmas)[0] > 0.9
    controls = robot.control_set(np.array([0.5]), np.array([0.0]), DT)
    a, b = switched.motions.gather(np.array([[0.5, 0.0]])), checker(1.0).motions.gather(np.array([[0.5, 0.0]]))
    np.testing.assert_array_equal(a.rest_steps, b.rest_steps)
    np.testing.assert_array_equal(a.controls[0], controls[0])
    switched.set_rest_hold(0.0)
    assert switched.rest_risk(pose, v, depth, means, sigmas)[0] < 1e-6


@pytest.mark.parametrize("name", ["risk_rrt", "multi_risk_rrt"])
@pytest.mark.parametrize("people,expected", [(_straight, 1.0), (_zigzag, 0.0)])
def test_planners_use_the_predictable_hold_only_among_predictable_people(name: str, people, expected: float) -> None:
    occ = OccupancyMap(np.ones((200, 200), dtype=bool), resolution=0.054)
    planner = make_planner(name, occ, config={"predictable_error": 0.15}, rng=0)  # rest_hold 0, rest_hold_predictable 1
    assert planner.reset(np.array([0.6, 9.0, 0.0]), np.array([10.0, 9.0])) is Status.RUNNING
    holds = []
    for k in range(40):  # the robot stands still: only the hold is under test
        res = planner.step(k * DT, np.array([0.6, 9.0, 0.0]), people(k * DT))
        holds.append(res.info.rest_hold)
    assert holds[0] == 0.0  # nothing scored yet: rest_hold
    assert holds[-1] == expected
    assert planner.checker.rest_hold == expected
    # off by default (predictable_error 0)
    plain = make_planner(name, occ, rng=0)
    plain.reset(np.array([0.6, 9.0, 0.0]), np.array([10.0, 9.0]))
    for k in range(40):
        res = plain.step(k * DT, np.array([0.6, 9.0, 0.0]), people(k * DT))
    assert res.info.rest_hold == 0.0
