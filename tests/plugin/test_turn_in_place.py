"""No loops: a branch that leaves behind the robot makes it turn where it stands (issue 24, item 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import plugin


def drive(name: str, turn: bool, **config: object) -> tuple[np.ndarray, list[tuple[float, float]], plugin.Status]:
    """The robot at (2.5, 2.5) facing +x, goal 2 m behind it on an open 5 x 5 m map."""
    m = plugin.OccupancyMap(np.ones((100, 100), bool), 0.05)
    heuristic = plugin.ShortestPathHeuristic(m, plugin.RobotModel().radius) if name in ("nmr_rrt", "namr_rrt") else None
    planner = plugin.make_planner(name, m, heuristic=heuristic, config={"turn_in_place": turn, **config}, rng=0)
    pose = np.array([2.5, 2.5, 0.0])
    assert planner.reset(pose, np.array([0.5, 2.5])) is plugin.Status.RUNNING
    poses, commands = [pose.copy()], []
    status = plugin.Status.RUNNING
    for k in range(60):
        res = planner.step(0.2 * k, pose, np.zeros((0, 3)))
        status = res.status
        if status is not plugin.Status.RUNNING:
            break
        v, w = res.command
        commands.append((v, w))
        pose = pose + np.array([v * 0.2 * math.cos(pose[2]), v * 0.2 * math.sin(pose[2]), w * 0.2])
        poses.append(pose.copy())
    return np.array(poses), commands, status


@pytest.mark.parametrize("name", plugin.PLANNER_NAMES)
def test_every_planner_turns_toward_a_goal_behind_it_instead_of_driving_a_loop(name: str) -> None:
    # NAMR-RRT's rule is measured with the paper's guide; its default guide (the region ahead, the
    # goal itself once in view) with the rule is checked below
    paper_guide = {"region_window": 0} if name == "namr_rrt" else {}
    looped, _, status_loop = drive(name, turn=False, **paper_guide)
    turned, _, status = drive(name, turn=True, **paper_guide)
    assert status is plugin.Status.REACHED and status_loop is plugin.Status.REACHED
    assert np.ptp(turned[:, 1]) <= 0.5  # sideways excursion: no circle of radius v / w
    assert np.ptp(turned[:, 1]) < np.ptp(looped[:, 1])
    length = lambda p: float(np.sum(np.hypot(*np.diff(p[:, :2], axis=0).T)))  # noqa: E731
    assert length(turned) < length(looped)


def test_namr_rrt_with_its_default_guide_does_not_loop_either() -> None:
    poses, _, status = drive("namr_rrt", turn=True)
    assert status is plugin.Status.REACHED and np.ptp(poses[:, 1]) <= 0.5
