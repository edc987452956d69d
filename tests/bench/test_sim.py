"""Episode simulator: collision along the motion, timeout, outcome classification, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugin.interfaces import CycleInfo, Status, StepResult
from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel, propagate
from bench.sim import Outcome, SimConfig, run_episode

RES = 0.054


class GoToGoal:
    """A trivial planner honouring the step contract: turn towards the goal and drive at v_max."""

    def __init__(self, robot: RobotModel, noise: float = 0.0, seed: int = 0, reset_status: Status = Status.RUNNING):
        self.robot = robot
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        self.reset_status = reset_status
        self.goal = np.zeros(2)
        self.calls = 0

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        self.goal = np.asarray(goal_xy, float)
        return self.reset_status

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        self.calls += 1
        dx, dy = self.goal - robot_pose[:2]
        err = math.atan2(dy, dx) - robot_pose[2]
        err = (err + math.pi) % (2 * math.pi) - math.pi
        w = float(np.clip(3.0 * err + self.noise * self.rng.normal(), -self.robot.w_max, self.robot.w_max))
        v = self.robot.v_max if abs(err) < 0.5 else 0.0
        return StepResult(
            Status.RUNNING, (v, w), np.zeros((0, 3)), np.zeros(0), CycleInfo(planned=True, tree_size=7 + self.calls)
        )


class Still(GoToGoal):
    def step(self, now, robot_pose, pedestrians):
        return StepResult(Status.STOPPED_NO_SAFE_TRAJECTORY, (0.0, 0.0), np.zeros((0, 3)), np.zeros(0))


class Fixed(GoToGoal):
    def __init__(self, robot, command):
        super().__init__(robot)
        self.command = command

    def step(self, now, robot_pose, pedestrians):
        return StepResult(Status.RUNNING, self.command, np.zeros((0, 3)), np.zeros(0))


class Crashes(GoToGoal):
    def step(self, now, robot_pose, pedestrians):
        if now > 0.5:
            raise RuntimeError("tree corrupted")
        return super().step(now, robot_pose, pedestrians)


class NoCrowd:
    def positions(self, t: float) -> np.ndarray:
        return np.zeros((0, 3))


class LinearCrowd:
    """Pedestrians moving in straight lines: ``p(t) = p0 + v t``."""

    def __init__(self, p0, vel):
        self.p0 = np.asarray(p0, float).reshape(-1, 2)
        self.vel = np.asarray(vel, float).reshape(-1, 2)

    def positions(self, t: float) -> np.ndarray:
        xy = self.p0 + self.vel * t
        return np.column_stack([np.arange(len(xy)), xy])


def open_map(w: int = 120, h: int = 60) -> OccupancyMap:
    free = np.ones((h, w), bool)
    return OccupancyMap(free, resolution=RES)


def test_reaches_goal_on_a_straight_line():
    robot = RobotModel()
    m = open_map()
    start = np.array([1.0, 1.6, 0.0])
    goal = np.array([5.0, 1.6])
    cfg = SimConfig(dt=0.2, goal_tolerance=0.25)
    res = run_episode(GoToGoal(robot), m, robot, NoCrowd(), start, goal, cfg)
    assert res.outcome is Outcome.REACHED and res.success
    # straight at v_max from the start: enters the goal disc after 4 - 0.25 m
    assert res.trajectory_length == pytest.approx(3.75, abs=0.03)
    assert res.execution_time == pytest.approx(3.75 / robot.v_max, abs=0.03)
    assert res.cycles == math.ceil(res.execution_time / cfg.dt)
    assert res.trajectory[0, 0] == 0.0 and np.allclose(res.trajectory[0, 1:], start)
    assert np.hypot(*(res.trajectory[-1, 1:3] - goal)) <= 0.25 + 1e-9
    assert res.tree_sizes.tolist() == [8.0 + i for i in range(res.cycles)]
    s = res.summary()
    assert s["outcome"] == "reached" and s["compute_max_s"] >= s["compute_p95_s"] >= 0.0


def test_fast_robot_through_thin_wall_between_cycle_ends_is_a_collision():
    free = np.ones((40, 200), bool)
    free[:, 100] = False  # a 1-px (5.4 cm) wall at x = 5.427 m
    m = OccupancyMap(free, resolution=RES)
    robot = RobotModel(v_max=10.0, length=0.02, width=0.02)  # radius 1.4 cm, 2 m per 0.2 s cycle
    start = np.array([4.4, 1.0, 0.0])
    cfg = SimConfig(dt=0.2, goal_tolerance=0.25)
    # cycle ends at x = 4.4 and 6.4 are both free: only a check along the motion sees the wall
    end = propagate(start, np.array([10.0, 0.0]), 0.2)
    assert m.is_free_m(start[:2], robot.radius) and m.is_free_m(end[:2], robot.radius)
    res = run_episode(Fixed(robot, (10.0, 0.0)), m, robot, NoCrowd(), start, np.array([9.0, 1.0]), cfg)
    assert res.outcome is Outcome.COLLISION_OBSTACLE
    assert res.cycles == 1
    assert 0.0 < res.execution_time < 0.2
    assert 5.3 < res.trajectory[-1, 1] < 5.45  # stopped at the wall, not beyond it
    assert res.contact_speed == pytest.approx(10.0)


def test_pedestrian_crossing_between_cycle_ends_is_a_collision():
    robot = RobotModel()
    m = open_map(200, 100)
    start = np.array([1.0, 2.7, 0.0])
    # a runner crossing the robot's line at x = 1.5 m, 4 m/s downwards, there only around t = 0.5 s
    crowd = LinearCrowd([[1.5, 4.7]], [[0.0, -4.0]])
    res = run_episode(GoToGoal(robot), m, robot, crowd, start, np.array([9.0, 2.7]), SimConfig(dt=0.4))
    assert res.outcome is Outcome.COLLISION_PEDESTRIAN
    assert "pedestrian 0" in res.message
    assert not math.isclose(res.execution_time % 0.4, 0.0, abs_tol=1e-9)
    assert res.contact_speed is not None and res.contact_speed > 0.1  # the robot was driving
    assert res.summary()["contact_speed_mps"] == pytest.approx(res.contact_speed, abs=1e-6)


def test_footprint_rectangle_is_exact_and_the_disc_conservative():
    robot = RobotModel()  # 0.45 m square, circumscribed radius 0.318 m
    m = open_map(200, 100)
    start = np.array([3.0, 2.7, 0.0])
    # a person 0.58 m ahead: 0.355 m from the square's front face, 0.262 m from the disc
    crowd = LinearCrowd([[3.58, 2.7]], [[0.0, 0.0]])
    goal = np.array([1.0, 2.7])
    disc = run_episode(Still(robot), m, robot, crowd, start, goal, SimConfig(footprint="disc", max_time=1.0))
    rect = run_episode(Still(robot), m, robot, crowd, start, goal, SimConfig(max_time=1.0))
    assert disc.outcome is Outcome.INVALID_START and rect.outcome is Outcome.TIMEOUT
    # turned by 45 degrees the square's corner (0.318 m out) comes within 0.3 m of the person
    turned = run_episode(
        Still(robot), m, robot, crowd, np.array([3.0, 2.7, math.pi / 4]), goal, SimConfig(max_time=1.0)
    )
    assert turned.outcome is Outcome.INVALID_START
    # a person 0.6 m away on the diagonal: the corner (gap 0.282 m) touches, a face (0.375 m) does not
    crowd_diag = LinearCrowd([[3.0 + 0.6 / math.sqrt(2), 2.7 + 0.6 / math.sqrt(2)]], [[0.0, 0.0]])
    corner = run_episode(Still(robot), m, robot, crowd_diag, start, goal, SimConfig(max_time=1.0))
    assert corner.outcome is Outcome.INVALID_START
    face = run_episode(
        Still(robot), m, robot, crowd_diag, np.array([3.0, 2.7, math.pi / 4]), goal, SimConfig(max_time=1.0)
    )
    assert face.outcome is Outcome.TIMEOUT
    # against obstacles: a wall 0.27 m from the centre touches the disc but not the square
    free = np.ones((100, 200), bool)
    free[:, 61:] = False  # wall face at x = 3.294 m
    wall = OccupancyMap(free, resolution=RES)
    near_wall = np.array([3.294 - 0.27, 2.7, 0.0])
    assert (
        run_episode(Still(robot), wall, robot, NoCrowd(), near_wall, goal, SimConfig(max_time=1.0)).outcome
        is Outcome.TIMEOUT
    )
    assert (
        run_episode(
            Still(robot), wall, robot, NoCrowd(), near_wall, goal, SimConfig(footprint="disc", max_time=1.0)
        ).outcome
        is Outcome.INVALID_START
    )
    rotated = np.array([3.294 - 0.27, 2.7, math.pi / 4])  # its corner now reaches 0.318 m: into the wall
    assert (
        run_episode(Still(robot), wall, robot, NoCrowd(), rotated, goal, SimConfig(max_time=1.0)).outcome
        is Outcome.INVALID_START
    )


def test_stopped_robot_times_out():
    robot = RobotModel()
    cfg = SimConfig(dt=0.5, max_time=20.0)
    res = run_episode(Still(robot), open_map(), robot, NoCrowd(), np.array([1.0, 1.0, 0.0]), np.array([5.0, 1.0]), cfg)
    assert res.outcome is Outcome.TIMEOUT
    assert res.cycles == 40 and res.stopped_cycles == 40
    assert res.execution_time == pytest.approx(20.0)
    assert res.trajectory_length == 0.0
    assert np.isnan(res.tree_sizes).all()


def test_outcome_classification():
    robot = RobotModel()
    m_free = np.ones((60, 120), bool)
    m_free[20:40, 40:60] = False
    m = OccupancyMap(m_free, resolution=RES)
    goal = np.array([5.0, 1.6])
    inside = m.grid_to_world(np.array([50.0, 30.0]))
    res = run_episode(GoToGoal(robot), m, robot, NoCrowd(), np.array([*inside, 0.0]), goal)
    assert res.outcome is Outcome.INVALID_START and "static obstacle" in res.message and res.cycles == 0

    near_ped = LinearCrowd([[1.2, 0.5]], [[0.0, 0.0]])
    res = run_episode(GoToGoal(robot), m, robot, near_ped, np.array([1.0, 0.5, 0.0]), goal)
    assert res.outcome is Outcome.INVALID_START and "pedestrian" in res.message

    for status, outcome in [
        (Status.INVALID_START, Outcome.INVALID_START),
        (Status.INVALID_GOAL, Outcome.INVALID_GOAL),
        (Status.GOAL_UNREACHABLE, Outcome.GOAL_UNREACHABLE),
    ]:
        planner = GoToGoal(robot, reset_status=status)
        res = run_episode(planner, m, robot, NoCrowd(), np.array([1.0, 0.5, 0.0]), goal)
        assert res.outcome is outcome and planner.calls == 0

    res = run_episode(Crashes(robot), m, robot, NoCrowd(), np.array([3.5, 0.5, 0.0]), goal)
    assert res.outcome is Outcome.PLANNER_ERROR and "RuntimeError: tree corrupted" in res.message
    assert res.cycles == 4  # t = 0, 0.2, 0.4 fine, t = 0.6 raises

    res = run_episode(Fixed(robot, (2.0 * robot.v_max, 0.0)), m, robot, NoCrowd(), np.array([2.5, 0.5, 0.0]), goal)
    assert res.outcome is Outcome.PLANNER_ERROR and "outside the robot's limits" in res.message

    # driving straight into the block is an obstacle collision
    left_of_block = m.grid_to_world(np.array([20.0, 30.0]))
    res = run_episode(Fixed(robot, (1.0, 0.0)), m, robot, NoCrowd(), np.array([*left_of_block, 0.0]), goal)
    assert res.outcome is Outcome.COLLISION_OBSTACLE


def test_episode_repeats_exactly_with_the_same_seed():
    robot = RobotModel()
    m = open_map(200, 100)
    crowd = LinearCrowd([[6.0, 0.5], [3.0, 5.0]], [[-0.3, 0.4], [0.2, -0.5]])
    args = (m, robot, crowd, np.array([0.6, 2.7, 0.0]), np.array([9.5, 2.7]), SimConfig())
    a = run_episode(GoToGoal(robot, noise=0.5, seed=3), *args)
    b = run_episode(GoToGoal(robot, noise=0.5, seed=3), *args)
    c = run_episode(GoToGoal(robot, noise=0.5, seed=4), *args)
    assert a.outcome == b.outcome and a.cycles == b.cycles
    assert np.array_equal(a.trajectory, b.trajectory)
    assert not np.array_equal(a.trajectory, c.trajectory)


def test_bad_arguments_fail_before_any_work():
    robot = RobotModel()
    planner = GoToGoal(robot)
    with pytest.raises(ValueError, match="start_pose"):
        run_episode(planner, open_map(), robot, NoCrowd(), np.array([1.0, 1.0]), np.array([2.0, 2.0]))
    with pytest.raises(ValueError, match="goal_xy"):
        run_episode(planner, open_map(), robot, NoCrowd(), np.array([1.0, 1.0, 0.0]), np.array([np.nan, 2.0]))
    with pytest.raises(ValueError, match="SimConfig.dt"):
        SimConfig(dt=0.0)
    assert planner.calls == 0
