"""The control lattice (``lattice_width``): a beam of control sequences grown from the root each cycle."""

from __future__ import annotations

import numpy as np
import pytest

from plugin import make_planner
from plugin.interfaces import Status
from plugin.planners import PLANNER_NAMES
from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel, propagate

from tests.plugin.test_planners import build, closed_loop, random_map

ROBOT = RobotModel()
NO_PEDS = np.zeros((0, 3))


def footprint_gap(pose: np.ndarray, xy: np.ndarray) -> float:
    """Distance from ``xy`` to the robot's rectangle at ``pose``, m (0 inside)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    dx, dy = xy[0] - pose[0], xy[1] - pose[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return float(np.hypot(max(abs(lx) - ROBOT.length / 2, 0.0), max(abs(ly) - ROBOT.width / 2, 0.0)))


def open_room(size: int = 120) -> OccupancyMap:
    free = np.ones((size, size), dtype=bool)
    free[:2], free[-2:], free[:, :2], free[:, -2:] = False, False, False, False
    return OccupancyMap(free)


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_lattice_alone_reaches_the_horizon_with_valid_unique_children(name: str) -> None:
    """No sampled growth at all: the lattice still gives a branch of horizon_steps levels, every
    parent keeps one child per control, and every node is within the risk thresholds."""
    m = open_room()
    p = build(name, m, lattice_width=4, iterations_per_cycle=0, initial_iterations=0, goal_bias=0.0)
    start, goal = np.array([1.0, 1.0, 0.0]), np.array([5.5, 5.5])
    assert p.reset(start, goal) is Status.RUNNING
    res = p.step(0.0, start, NO_PEDS)
    assert res.status is Status.RUNNING and res.info.seeded and res.info.seeded > 0
    tree = p.tree
    assert int(tree.depths.max()) == p.config.horizon_steps
    assert res.trajectory.shape[0] >= p.config.min_branch_steps + 1
    for parent in range(tree.size):
        kids = tree.children(parent)
        assert np.unique(np.round(tree.controls[kids], 9), axis=0).shape[0] == kids.size
    assert (tree.static_risks <= p.config.risk_threshold + 1e-12).all()
    # the branch heads for the goal (distance to it shrinks along the branch)
    d = np.hypot(*(res.trajectory[:, :2] - goal).T)
    assert d[-1] < d[0] - 1.0


def test_lattice_off_adds_nothing_and_changes_nothing() -> None:
    m, start, goal = random_map(3)
    runs = []
    for cfg in ({}, {"lattice_width": 0}):
        p = build("risk_rrt", m, seed=1, **cfg)
        p.reset(start, goal)
        status, results, poses = closed_loop(p, start, 40)
        assert all(r.info.seeded == 0 for r in results if r.info.planned)
        runs.append(poses)
    np.testing.assert_array_equal(runs[0], runs[1])


def test_lattice_steps_aside_for_a_person_walking_head_on_in_a_corridor_without_sampling() -> None:
    """A 3.3 m corridor, a person walking down its middle toward the robot: with the lattice and no
    sampled growth the robot reaches the goal past the person, never without a safe branch, never
    touching (without the lattice and without sampling it never leaves the start)."""
    free = np.zeros((70, 240), dtype=bool)
    free[4:66, 2:238] = True  # 0.054 m/px: 3.35 m wide, 12.7 m long
    m = OccupancyMap(free)
    p = make_planner("risk_rrt", m, config={"lattice_width": 6, "iterations_per_cycle": 0, "initial_iterations": 0}, rng=0)
    start, goal = np.array([0.6, 1.89, 0.0]), np.array([11.5, 1.89])

    def person(t: float) -> np.ndarray:
        return np.array([[7, 11.0 - 1.0 * t, 1.89]])

    assert p.reset(start, goal) is Status.RUNNING
    pose, t = start.copy(), 0.0
    gaps = []
    for _ in range(150):
        res = p.step(t, pose, person(t))
        assert res.status is not Status.STOPPED_NO_SAFE_TRAJECTORY, t
        if res.status is Status.REACHED:
            break
        pose = propagate(pose, np.array(res.command), 0.2)
        t += 0.2
        gaps.append(footprint_gap(pose, person(t)[0, 1:]))
    assert res.status is Status.REACHED
    assert min(gaps) > 0.3  # the person's 0.3 m disc never touches the robot's footprint
