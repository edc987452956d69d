"""StepResult.info is a typed CycleInfo: the same fields in every status, a flag for waiting on
people, a logged warning when the guidance falls back, and a failed reset that says so."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from plugin import make_planner
from plugin.interfaces import HOLD_RADIUS, CycleInfo, Status
from plugin.world.occupancy import OccupancyMap
from tests.plugin.test_guide_fallback import Scripted

NO_PEOPLE = np.zeros((0, 3))


def corridor() -> OccupancyMap:
    """A 6 x 1.5 m corridor (0.05 m cells) with walls along both long sides."""
    free = np.ones((30, 120), bool)
    free[:2, :] = free[-2:, :] = False
    return OccupancyMap(free, 0.05)


def test_every_status_carries_the_same_fields() -> None:
    names = {f.name for f in dataclasses.fields(CycleInfo)}
    m = corridor()
    planner = make_planner("risk_rrt", m, rng=0)
    assert planner.reset(np.array([0.5, 0.75, 0.0]), np.array([5.5, 0.75])) is Status.RUNNING
    running = planner.step(0.0, np.array([0.5, 0.75, 0.0]), NO_PEOPLE)
    reached = planner.step(0.2, np.array([5.5, 0.75, 0.0]), NO_PEOPLE)
    assert planner.reset(np.array([-3.0, 0.75, 0.0]), np.array([5.5, 0.75])) is Status.INVALID_START
    invalid = planner.step(0.0, np.array([-3.0, 0.75, 0.0]), NO_PEOPLE)
    assert (running.status, reached.status, invalid.status) == (Status.RUNNING, Status.REACHED, Status.INVALID_START)
    for res in (running, reached, invalid):
        assert isinstance(res.info, CycleInfo) and set(res.info.as_dict()) == names
    assert running.info.planned and running.info.iterations and running.info.best_node is not None
    assert running.info.rerooted == "start" and running.info.fallback is None
    for res in (reached, invalid):
        assert not res.info.planned and res.info.iterations is None and res.info.best_node is None


def test_a_person_blocking_the_corridor_shows_as_holding_for_people() -> None:
    m = corridor()
    planner = make_planner("risk_rrt", m, rng=0)
    start = np.array([1.0, 0.75, 0.0])
    assert planner.reset(start, np.array([5.5, 0.75])) is Status.RUNNING
    person = np.array([[7.0, 1.6, 0.75]])  # standing still 0.6 m ahead, filling the corridor's width
    held = []
    for k in range(15):
        res = planner.step(0.2 * k, start, person)  # the robot does not move: the pose stays
        held.append((res.info.holding_for_people, res.info.held_s, res.command[0]))
    assert all(abs(v) <= 0.05 for _, _, v in held[-5:])
    assert held[-1][0] and held[-1][1] >= 1.0  # held for a second at least, and still holding
    times = [s for flag, s, _ in held if flag]
    assert times == sorted(times)  # grows while the person stays
    # the same robot with nobody near it is not holding for people
    far = np.array([[7.0, 5.5, 0.75 + HOLD_RADIUS + 1.0]])
    planner.reset(start, np.array([5.5, 0.75]))
    assert not planner.step(0.0, start, far).info.holding_for_people


def test_guidance_fallback_is_flagged_and_logged_once(caplog: pytest.LogCaptureFixture) -> None:
    m = OccupancyMap(np.ones((60, 60), bool))
    planner = make_planner("namr_rrt", m, heuristic=Scripted(False, "netInfer passes exhausted (5 of 5)"), rng=0)
    planner.reset(np.array([0.5, 1.5, 0.0]), np.array([2.8, 1.5]))
    with caplog.at_level(logging.WARNING, logger="plugin.planners"):
        results = [planner.step(0.2 * k, np.array([0.5, 1.5, 0.0]), NO_PEOPLE) for k in range(3)]
    assert all(r.info.guidance_fallback for r in results)
    warnings = [r for r in caplog.records if r.name == "plugin.planners"]
    assert len(warnings) == 1 and "netInfer passes exhausted" in warnings[0].getMessage()
    ok = make_planner("namr_rrt", m, heuristic=Scripted(True), rng=0)
    ok.reset(np.array([0.5, 1.5, 0.0]), np.array([2.8, 1.5]))
    assert not ok.step(0.0, np.array([0.5, 1.5, 0.0]), NO_PEOPLE).info.guidance_fallback


class Closed(Scripted):
    """A heuristic that was closed: every request raises."""

    def request(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> None:
        raise RuntimeError("heuristic is closed")

    def infer(self, from_xy: np.ndarray, goal_xy: np.ndarray):  # type: ignore[no-untyped-def]
        raise RuntimeError("heuristic is closed")


def test_a_failed_reset_leaves_a_status_that_says_so() -> None:
    m = OccupancyMap(np.ones((60, 60), bool))
    planner = make_planner("namr_rrt", m, heuristic=Closed(True), rng=0)
    with pytest.raises(RuntimeError, match="closed"):
        planner.reset(np.array([0.5, 1.5, 0.0]), np.array([2.8, 1.5]))
    assert planner.status is Status.RESET_FAILED and "closed" in planner.status_detail
    res = planner.step(0.0, np.array([0.5, 1.5, 0.0]), NO_PEOPLE)
    assert res.status is Status.RESET_FAILED and res.command == (0.0, 0.0) and not res.info.planned
