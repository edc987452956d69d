"""Doors and corners: a passage the robot fits through is used, one it does not fit is a status.

The robot's circumscribed disc is 0.636 m across (0.45 m square); tree nodes need the robot
radius + ``clearance_margin`` (0.338 m) on the conservative distance field (hard), and by default
braking must end at the braking clearance (0.378 m, where ``P_static`` = ``risk_threshold``). A
door between the two used to close the way without a status: the planners circled in front of it
until the time limit (and a start in a corner closer than the braking clearance never moved).
"""

from __future__ import annotations

import numpy as np
import pytest

from plugin import make_planner
from plugin.interfaces import Status
from plugin.planners import PLANNER_NAMES, TreePlanner
from plugin.planners.fallback import escape_command
from plugin.world.robot import propagate
from plugin.world.occupancy import OccupancyMap
from tests.plugin.test_planners import assert_commands_within_limits, assert_trajectories_free, build, closed_loop

RES = 0.05


def wall_with_door(door_px: int) -> OccupancyMap:
    """8 m x 4 m (160 x 80 px at 0.05 m), a 0.2 m wall across at x = 4 m with a ``door_px`` gap
    centred at y = 2 m; the only way from the left half to the right half."""
    free = np.ones((80, 160), dtype=bool)
    free[:, 78:82] = False
    top = 40 - door_px // 2
    free[top : top + door_px, 78:82] = True
    return OccupancyMap(free, RES)


START = np.array([1.5, 2.0, 0.0])
GOAL = np.array([6.5, 2.0])


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_a_door_narrower_than_the_braking_clearance_is_passed(name: str) -> None:
    m = wall_with_door(15)  # 0.75 m: conservative clearance in the door between 0.338 and 0.378 m
    p = build(name, m)
    assert p.reset(START, GOAL) is Status.RUNNING
    assert p.passage_clearance is not None
    assert p.checker.clearance <= p.passage_clearance < p.checker.default_braking_clearance
    assert p.checker.braking_clearance == pytest.approx(p.passage_clearance)
    status, results, poses = closed_loop(p, START, 400)
    assert status is Status.REACHED, f"{name}: {status} after {len(results)} cycles at {poses[-1]}"
    assert_commands_within_limits(results)
    assert_trajectories_free(m, results, poses)


@pytest.mark.parametrize("name", ["risk_rrt", "namr_rrt"])
def test_a_door_the_robot_does_not_fit_is_goal_unreachable(name: str) -> None:
    m = wall_with_door(12)  # 0.6 m < the robot's 0.636 m disc
    p = build(name, m)
    assert p.reset(START, GOAL) is Status.GOAL_UNREACHABLE
    assert p.passage_clearance is None
    assert "wide enough for the robot's 0.64 m disc" in p.status_detail
    # 0.7 m: the bare disc fits, but not with the clearance every tree node needs
    q = build(name, wall_with_door(14))
    assert q.reset(START, GOAL) is Status.GOAL_UNREACHABLE
    assert "passages narrower than the 0.68 m this robot needs" in q.status_detail
    assert q.reset(START, np.array([3.0, 3.0])) is Status.RUNNING and q.status_detail == ""
    assert p.step(0.0, START, np.zeros((0, 3))).status is Status.GOAL_UNREACHABLE


def test_open_maps_keep_the_default_limits() -> None:
    m = wall_with_door(40)  # a 2 m opening
    p = make_planner("risk_rrt", m, rng=0)
    assert p.reset(START, GOAL) is Status.RUNNING
    assert p.passage_clearance == pytest.approx(p.checker.default_braking_clearance)
    assert p.checker.braking_clearance == p.checker.default_braking_clearance
    assert p.checker.static_threshold == p.config.risk_threshold
    # a narrow problem on the same planner does not leak into the next one
    narrow = make_planner("risk_rrt", wall_with_door(15), rng=0)
    assert (
        narrow.reset(START, GOAL) is Status.RUNNING
        and narrow.checker.braking_clearance < narrow.checker.default_braking_clearance
    )
    assert narrow.reset(np.array([1.5, 1.0, 0.0]), np.array([3.0, 3.0])) is Status.RUNNING  # same side of the wall
    assert narrow.checker.braking_clearance == narrow.checker.default_braking_clearance


@pytest.mark.parametrize("name", ["risk_rrt", "multi_risk_rrt", "namr_rrt"])
@pytest.mark.parametrize(
    "start",
    [(0.36, 0.36, 0.0), (0.36, 0.36, np.pi), (0.36, 2.0, np.pi / 2)],
    ids=["corner_east", "corner_west", "along_wall"],
)
def test_a_start_near_a_wall_leaves_it(name: str, start: tuple[float, float, float]) -> None:
    """0.34 m of conservative clearance from the map's border, above the hard clearance (0.338 m),
    below the braking one (0.378 m): before, the tree stayed at its root every cycle
    (``STOPPED_NO_SAFE_TRAJECTORY`` for ever) while ``reset`` said RUNNING."""
    m = wall_with_door(40)
    pose = np.array(start)
    p: TreePlanner = build(name, m)
    assert p.reset(pose, np.array([3.0, 3.0])) is Status.RUNNING
    assert p.checker.clearance < float(p.checker.clearance_at(pose[None, :2])[0]) < p.checker.default_braking_clearance
    status, results, poses = closed_loop(p, pose, 200)
    assert status is Status.REACHED, f"{name}: {status}, moved {np.hypot(*(poses[-1, :2] - pose[:2])):.2f} m"
    assert_commands_within_limits(results)
    assert_trajectories_free(m, results, poses)


@pytest.mark.parametrize("name", ["risk_rrt", "multi_risk_rrt", "namr_rrt"])
@pytest.mark.parametrize(
    "start",
    [(0.34, 2.0, np.pi / 2), (0.33, 2.0, -np.pi / 2), (0.33, 0.33, np.pi)],
    ids=["along_wall", "along_wall_down", "corner_facing_it"],
)
def test_a_start_closer_than_the_hard_clearance_backs_away(name: str, start: tuple[float, float, float]) -> None:
    """0.29 m of conservative clearance (0.33-0.34 m to the border): the robot's disc is free, but no
    arc from there keeps the hard clearance, so the tree has no child; the escape
    (``fallback: escape``) turns and backs the robot away, keeping the disc free, until it does."""
    m = wall_with_door(40)
    pose = np.array(start)
    p: TreePlanner = build(name, m)
    assert p.reset(pose, np.array([3.0, 3.0])) is Status.RUNNING
    assert float(p.checker.clearance_at(pose[None, :2])[0]) < p.checker.clearance
    status, results, poses = closed_loop(p, pose, 200)
    assert status is Status.REACHED
    assert any(r.info.fallback == "escape" for r in results)
    assert_commands_within_limits(results)
    assert_trajectories_free(m, results, poses)


def test_the_escape_keeps_clear_of_predicted_people() -> None:
    m = wall_with_door(40)
    p = build("risk_rrt", m)
    root = np.array([0.34, 2.0, 0.0])  # facing away from the wall: the escape would drive east
    controls = p.growth.control_set(np.zeros(2))
    alone = escape_command(p.checker, root, controls, np.zeros((0, 31, 2)), 0.2, 5)
    assert alone is not None and alone[0] > 0
    # a person standing 0.5 m east of the robot: driving east would touch them, so it turns or waits
    person = np.tile(np.array([[0.84, 2.0]]), (31, 1))[None]
    near = escape_command(p.checker, root, controls, person, 0.2, 5)
    assert near is None or not np.allclose(near, alone)
    if near is not None:  # its held roll-out keeps the contact radius at every step's end
        ends = propagate(root[None, None, :], near[None, None, :], 0.2 * np.arange(1, 6)[None, :])  # (1, 5, 3)
        assert (np.hypot(*(ends[0, :, :2] - person[0, 0]).T) >= p.checker.risk.contact_radius).all()
