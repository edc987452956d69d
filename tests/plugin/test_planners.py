"""The five planners: step contract, statuses, bad input, closed-loop success, limits and collisions."""

from __future__ import annotations

import time

import numpy as np
import pytest

from plugin import make_planner
from plugin.interfaces import Status, StepResult
from plugin.world.crowd import CrowdConfig
from plugin.world.occupancy import OccupancyMap
from plugin.planners import PLANNER_NAMES, TreePlanner
from plugin.world.geodesic import connected
from plugin.world.robot import RobotModel, propagate
from bench.sim import Outcome, SimConfig, run_episode
from plugin.guidance.samplers import Sampler
from plugin.guidance.standin import ShortestPathHeuristic
from bench.recorded import TrajectoryCrowd

ROBOT = RobotModel()
DT = 0.2
NO_PEDS = np.zeros((0, 3))


def random_map(seed: int, size: int = 64, n_rect: int = 4) -> tuple[OccupancyMap, np.ndarray, np.ndarray]:
    """A seeded ``size`` px map (0.054 m/px) with random blocks, a start pose and a goal at least
    half the map apart, connected with 0.15 m to spare around the robot disc."""
    rng = np.random.default_rng(seed)
    free = np.ones((size, size), dtype=bool)
    for _ in range(n_rect):
        w, h = rng.integers(size // 10, size // 4, size=2)
        x, y = rng.integers(0, size - size // 10, size=2)
        free[y : y + h, x : x + w] = False
    m = OccupancyMap(free)
    r = ROBOT.radius
    while True:
        s, g = m.sample_free_m(rng, 2, r + 0.1)
        if np.hypot(*(s - g)) > 0.5 * m.width_m and connected(m, r + 0.15, s, g):
            return m, np.array([s[0], s[1], rng.uniform(-np.pi, np.pi)]), g


def build(
    name: str,
    m: OccupancyMap,
    seed: int = 0,
    robot: RobotModel = ROBOT,
    crowd_config: CrowdConfig | None = None,
    **config: object,
) -> TreePlanner:
    heuristic = ShortestPathHeuristic(m, robot.radius) if name in ("nmr_rrt", "namr_rrt") else None
    return make_planner(
        name, m, robot=robot, heuristic=heuristic, config=config or None, crowd_config=crowd_config, rng=seed
    )


def closed_loop(
    planner: TreePlanner, start: np.ndarray, max_cycles: int, peds=None
) -> tuple[Status, list[StepResult], np.ndarray]:
    """Execute each returned command for ``dt`` with the exact unicycle model; returns the last
    status, every StepResult and the executed poses ``(K, 3)``."""
    pose, t, results, poses = start.copy(), 0.0, [], [start.copy()]
    for _ in range(max_cycles):
        res = planner.step(t, pose, NO_PEDS if peds is None else peds(t))
        results.append(res)
        if res.status is Status.REACHED:
            break
        pose = propagate(pose, np.array(res.command), DT)
        poses.append(pose)
        t += DT
    return results[-1].status, results, np.array(poses)


def assert_commands_within_limits(results: list[StepResult]) -> None:
    prev = np.zeros(2)
    for res in results:
        v, w = res.command
        assert ROBOT.v_min - 1e-9 <= v <= ROBOT.v_max + 1e-9
        assert abs(w) <= ROBOT.w_max + 1e-9
        assert abs(v - prev[0]) <= ROBOT.a_max * DT + 1e-9, (prev, res.command)
        assert abs(w - prev[1]) <= ROBOT.alpha_max * DT + 1e-9, (prev, res.command)
        prev = np.array(res.command)


def assert_trajectories_free(m: OccupancyMap, results: list[StepResult], poses: np.ndarray) -> None:
    for res in results:
        if res.trajectory.shape[0]:
            assert (m.distance_m(res.trajectory[:, :2]) >= ROBOT.radius).all()
            np.testing.assert_allclose(np.diff(res.times), DT)
    assert (m.distance_m(poses[:, :2]) >= ROBOT.radius).all()


# ------------------------------------------------------------------ statuses


@pytest.fixture(scope="module")
def box_map() -> OccupancyMap:
    """64 px map with a 4 px ring enclosing the region around (2.6, 1.7) m."""
    free = np.ones((64, 64), dtype=bool)
    free[22:52, 36:40] = False
    free[22:52, 60:64] = False
    free[22:26, 36:64] = False
    free[48:52, 36:64] = False
    free[5:10, 5:10] = False
    return OccupancyMap(free)


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_invalid_start_goal_and_unreachable(name: str, box_map: OccupancyMap) -> None:
    p = build(name, box_map)
    inside_block = np.array([0.4, box_map.height_m - 0.4, 0.0])
    assert p.reset(inside_block, np.array([1.0, 1.0])) is Status.INVALID_START
    assert p.reset(np.array([-1.0, 1.0, 0.0]), np.array([1.0, 1.0])) is Status.INVALID_START
    start = np.array([1.0, 1.0, 0.0])
    assert p.reset(start, np.array([50.0, 1.0])) is Status.INVALID_GOAL
    assert p.reset(start, np.array([0.4, box_map.height_m - 0.4])) is Status.INVALID_GOAL
    enclosed = box_map.grid_to_world(np.array([48.0, 37.0]))
    t0 = time.perf_counter()
    assert p.reset(start, enclosed) is Status.GOAL_UNREACHABLE
    for k in range(3):
        res = p.step(0.2 * k, start, NO_PEDS)
        assert res.status is Status.GOAL_UNREACHABLE and res.command == (0.0, 0.0)
        assert res.trajectory.shape == (0, 3)
    assert time.perf_counter() - t0 < 5.0
    assert p.reset(start, np.array([1.0, 2.6])) is Status.RUNNING


def test_step_before_reset() -> None:
    p = build("risk_rrt", OccupancyMap(np.ones((40, 40), dtype=bool)))
    with pytest.raises(RuntimeError, match="reset"):
        p.step(0.0, np.zeros(3), NO_PEDS)


# ------------------------------------------------------------------ bad input


def test_unknown_planner_lists_the_valid_names() -> None:
    m = OccupancyMap(np.ones((40, 40), dtype=bool))
    with pytest.raises(ValueError, match="unknown planner name 'rrt_star'.*namr_rrt"):
        make_planner("rrt_star", m)
    with pytest.raises(ValueError, match="heuristic"):
        make_planner("namr_rrt", m)
    with pytest.raises(TypeError, match="occupancy_map"):
        make_planner("risk_rrt", np.ones((4, 4)))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rng"):
        make_planner("risk_rrt", m, rng="seed")  # type: ignore[arg-type]


def test_bad_input_raises_naming_the_argument_before_any_change() -> None:
    m = OccupancyMap(np.ones((60, 60), dtype=bool))
    p = build("multi_risk_rrt", m, seed=3)
    start, goal = np.array([0.6, 0.6, 0.0]), np.array([2.6, 2.6])
    with pytest.raises(ValueError, match="start_pose"):
        p.reset(np.array([np.nan, 0.6, 0.0]), goal)
    with pytest.raises(ValueError, match="start_pose"):
        p.reset(np.array([0.6, 0.6]), goal)
    with pytest.raises(ValueError, match="goal_xy"):
        p.reset(start, np.array([np.inf, 1.0]))
    assert p.status is None  # nothing happened
    assert p.reset(start, goal) is Status.RUNNING
    first = p.step(0.0, start, NO_PEDS)
    size, t0, status = p.tree.size, p.tree.t0, p.status
    bad_calls = [
        (dict(now=0.2, robot_pose=np.array([0.6, np.nan, 0.0]), pedestrians=NO_PEDS), "robot_pose"),
        (dict(now=0.2, robot_pose=np.array([0.6, 0.6, np.inf]), pedestrians=NO_PEDS), "robot_pose"),
        (dict(now=0.2, robot_pose=start[:2], pedestrians=NO_PEDS), "robot_pose"),
        (dict(now=0.2, robot_pose=start, pedestrians=np.zeros((3, 2))), "pedestrians"),
        (dict(now=0.2, robot_pose=start, pedestrians=np.array([[0, np.nan, 1.0]])), "pedestrians"),
        (dict(now=-1.0, robot_pose=start, pedestrians=NO_PEDS), "now"),
        (dict(now=float("nan"), robot_pose=start, pedestrians=NO_PEDS), "now"),
    ]
    for kwargs, word in bad_calls:
        with pytest.raises(ValueError, match=word):
            p.step(**kwargs)
        assert (p.tree.size, p.tree.t0, p.status) == (size, t0, status)
        assert len(p.crowd) == 0
    assert first.status is Status.RUNNING


def test_negative_dt_is_rejected() -> None:
    m = OccupancyMap(np.ones((40, 40), dtype=bool))
    with pytest.raises(ValueError, match="dt"):
        make_planner("risk_rrt", m, config={"dt": -0.2})


# ------------------------------------------------------------------ step contract


def test_root_moves_to_the_executed_child_or_restarts_at_the_measured_pose() -> None:
    m = OccupancyMap(np.ones((60, 60), dtype=bool))
    p = build("risk_rrt", m, seed=1)
    start = np.array([0.6, 0.6, 0.8])
    p.reset(start, np.array([2.8, 2.8]))
    r0 = p.step(0.0, start, NO_PEDS)
    assert r0.status is Status.RUNNING and r0.info.rerooted == "start"
    np.testing.assert_allclose(r0.trajectory[0], start)
    np.testing.assert_allclose(r0.times[:2], [0.0, DT])
    executed = propagate(start, np.array(r0.command), DT)
    np.testing.assert_allclose(r0.trajectory[1], executed, atol=1e-9)
    r1 = p.step(DT, executed, NO_PEDS)
    assert r1.info.rerooted == "child"
    np.testing.assert_allclose(r1.trajectory[0], executed, atol=1e-9)
    assert r1.times[0] == pytest.approx(DT)
    # every kept node descends from the executed child: depth-1 nodes are its children
    assert (p.tree.parents[1:] >= 0).all()
    off = propagate(executed, np.array(r1.command), DT) + np.array([0.3, 0.0, 0.0])
    r2 = p.step(2 * DT, off, NO_PEDS)
    assert r2.info.rerooted == "measured"
    np.testing.assert_allclose(r2.trajectory[0], off)
    assert abs(r2.command[0] - r1.command[0]) <= ROBOT.a_max * DT + 1e-9


def _surrounded(fallback: str) -> tuple[TreePlanner, np.ndarray, np.ndarray, np.ndarray, StepResult]:
    """A planner whose robot, after two cycles, is ringed by ten people 0.75 m away (no safe branch)."""
    m = OccupancyMap(np.ones((80, 80), dtype=bool))
    p = build("risk_rrt", m, seed=2, risk_threshold=0.2, fallback=fallback)
    start = np.array([2.16, 2.16, 0.0])
    p.reset(start, np.array([3.8, 3.8]))
    res = p.step(0.0, start, NO_PEDS)
    pose = propagate(start, np.array(res.command), DT)
    res = p.step(DT, pose, NO_PEDS)
    assert res.status is Status.RUNNING
    angles = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    ring = np.column_stack([np.arange(10), pose[0] + 0.75 * np.cos(angles), pose[1] + 0.75 * np.sin(angles)])
    prev = np.array(res.command)
    pose = propagate(pose, prev, DT)
    ring[:, 1:] += pose[:2] - ring[:, 1:].mean(axis=0)
    return p, pose, prev, ring, p.step(2 * DT, pose, ring)


def test_stops_with_maximal_deceleration_when_no_safe_branch() -> None:
    p, pose, prev, ring, res = _surrounded("brake")
    assert res.status is Status.STOPPED_NO_SAFE_TRAJECTORY and res.info.fallback == "brake"
    assert res.trajectory.shape == (0, 3)
    expected_v = max(prev[0] - ROBOT.a_max * DT, 0.0)
    assert res.command[0] == pytest.approx(expected_v)
    assert abs(res.command[1]) == pytest.approx(max(abs(prev[1]) - ROBOT.alpha_max * DT, 0.0))
    # people leave (the tracker forgets them after CrowdConfig.forget_after = 1 s): planning resumes
    for k in range(3, 12):
        pose = propagate(pose, np.array(res.command), DT)
        res = p.step(k * DT, pose, NO_PEDS)
    assert res.status is Status.RUNNING


def test_evades_within_the_limits_when_no_safe_branch() -> None:
    p, pose, prev, ring, res = _surrounded("evade")
    assert res.status is Status.STOPPED_NO_SAFE_TRAJECTORY and res.info.fallback == "evade"
    assert res.trajectory.shape == (0, 3)
    v, w = res.command
    assert ROBOT.v_min <= v <= ROBOT.v_max and abs(w) <= ROBOT.w_max
    assert abs(v - prev[0]) <= ROBOT.a_max * DT + 1e-9 and abs(w - prev[1]) <= ROBOT.alpha_max * DT + 1e-9


@pytest.mark.parametrize("name", ["risk_rrt", "namr_rrt"])
def test_dodge_leaves_the_way_of_a_person_about_to_walk_into_the_robot(name: str) -> None:
    """Open space, one person crossing the robot's line at 1.4 m/s (not reacting), reaching it at
    x = 6 m after 6 s. With passive safety against everyone (``rest_unavoidable`` 0) and without
    ``dodge_steps`` (0) the robot waits in their path and is hit at rest; with the default 10, the
    branch that ends where they will walk is left for the root child that meets them later, and the
    robot reaches the goal. Leaving out the people whom stopping cannot avoid (the default
    ``rest_unavoidable``) reaches it without the dodge too."""
    m = OccupancyMap(np.ones((120, 200), dtype=bool))
    start, goal = np.array([1.0, 3.2, 0.0]), np.array([9.8, 3.2])
    crowd = TrajectoryCrowd([0], [(np.array([6.0 - 3.0 / 1.4, 6.0 + 3.0 / 1.4]), np.array([[6.0, 0.2], [6.0, 6.2]]))])
    outcomes, dodged = {}, {}
    for steps, window in ((0, 0.0), (10, 0.0), (0, 2.0)):
        p = build(name, m, seed=0, dodge_steps=steps, rest_unavoidable=window)
        flags: list[bool] = []
        res = run_episode(
            p, m, ROBOT, crowd, start, goal, SimConfig(max_time=30.0), lambda c: flags.append(c.result.info.dodged)
        )
        outcomes[steps, window], dodged[steps, window] = res.outcome, sum(flags)
    assert outcomes == {
        (0, 0.0): Outcome.COLLISION_PEDESTRIAN,
        (10, 0.0): Outcome.REACHED,
        (0, 2.0): Outcome.REACHED,
    }
    assert dodged[0, 0.0] == 0 and dodged[10, 0.0] > 0


def test_rest_unavoidable_keeps_going_from_a_faster_person_behind() -> None:
    """Open space, one person 2.5 m behind the robot on its line, walking the same way at 1.4 m/s
    (not reacting; the robot's top speed is 1 m/s). With passive safety against everyone
    (``rest_unavoidable`` 0) every fast node's braking stop is where the person will be, so the
    robot slows down in their way and is hit; leaving out the people whom stopping cannot avoid
    (2 s), it keeps its speed, leaves their line and reaches the goal."""
    m = OccupancyMap(np.ones((120, 200), dtype=bool))
    start, goal = np.array([1.0, 3.2, 0.0]), np.array([9.8, 3.2])
    crowd = TrajectoryCrowd([0], [(np.array([0.0, 10.0]), np.array([[-1.5, 3.2], [12.5, 3.2]]))])
    outcomes = {}
    for window in (0.0, 2.0):
        p = build("risk_rrt", m, seed=0, rest_unavoidable=window)
        outcomes[window] = run_episode(p, m, ROBOT, crowd, start, goal, SimConfig(max_time=30.0)).outcome
    assert outcomes == {0.0: Outcome.COLLISION_PEDESTRIAN, 2.0: Outcome.REACHED}


def test_avoids_a_person_walking_head_on() -> None:
    """Open space, one person walking straight at the robot at 1.4 m/s (not reacting): with the
    selection's near-term risk and branch-length rule and the evasive fallback the simulated robot
    (exact footprint) never touches them; the old settings (risk almost free in the selection,
    braking fallback) run into them in this very episode. The robot is the slow turner these rules
    were made for (1 rad/s, 1 m/s^2, 2 rad/s^2); the default one also escapes with the old ones.
    Written with the map-aware predictor (the default then), which it keeps; with today's default
    (learned) the new settings reach the goal too."""
    slow = RobotModel(w_max=1.0, a_max=1.0, alpha_max=2.0)
    m = OccupancyMap(np.ones((120, 200), dtype=bool))
    start, goal = np.array([1.0, 3.2, 0.0]), np.array([9.8, 3.2])
    crowd = TrajectoryCrowd([0], [(np.array([0.0, 9.0 / 1.4]), np.array([[9.8, 3.2], [0.8, 3.2]]))])
    old = {"fallback": "brake", "w_risk_near": 0.0, "min_branch_steps": 1, "dodge_steps": 0, "rest_unavoidable": 0.0}
    outcomes = {}
    aware = CrowdConfig(model="map_aware")
    for label, cfg, pred in (("old", old, aware), ("new", {}, aware), ("new, learned", {}, None)):
        p = build("risk_rrt", m, seed=0, robot=slow, crowd_config=pred, **cfg)
        outcomes[label] = run_episode(p, m, slow, crowd, start, goal, SimConfig(max_time=30.0)).outcome
    assert outcomes == {"old": Outcome.COLLISION_PEDESTRIAN, "new": Outcome.REACHED, "new, learned": Outcome.REACHED}


def test_time_budget_grows_for_the_given_wall_clock() -> None:
    m = OccupancyMap(np.ones((100, 100), dtype=bool))
    p = build("risk_rrt", m, budget="time", time_per_cycle=0.05, initial_iterations=0)
    start = np.array([0.5, 0.5, 0.0])
    p.reset(start, np.array([5.0, 5.0]))
    res = p.step(0.0, start, NO_PEDS)
    assert res.info.iterations > 0 and 0.05 <= res.info.compute_s < 1.0


def test_iteration_budget_is_deterministic() -> None:
    m, start, goal = random_map(7)
    runs = []
    for _ in range(2):
        p = build("namr_rrt", m, seed=11)
        p.reset(start, goal)
        status, results, poses = closed_loop(p, start, 15)
        runs.append((poses, [r.command for r in results], p.tree.size, p.inference_count))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1:] == runs[1][1:]


# ------------------------------------------------------------------ closed loop

DEFAULT_SEEDS = range(4)
SLOW_SEEDS = range(4, 44)


def _success_rate(name: str, seeds) -> tuple[float, list[int]]:
    reached, failures = 0, []
    for seed in seeds:
        m, start, goal = random_map(seed)
        p = build(name, m, seed=seed)
        assert p.reset(start, goal) is Status.RUNNING
        status, results, poses = closed_loop(p, start, 200)
        assert_commands_within_limits(results)
        assert_trajectories_free(m, results, poses)
        if status is Status.REACHED:
            reached += 1
            assert np.hypot(*(poses[-1, :2] - goal)) <= p.config.goal_tolerance
        else:
            failures.append(seed)
    return reached / len(seeds), failures


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_reaches_the_goal_on_seeded_static_maps(name: str) -> None:
    rate, failures = _success_rate(name, DEFAULT_SEEDS)
    assert rate >= 0.95, f"{name} failed on seeds {failures}"


@pytest.mark.slow
@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_reaches_the_goal_statistical_sweep(name: str) -> None:
    rate, failures = _success_rate(name, SLOW_SEEDS)
    assert rate >= 0.95, f"{name} success {rate:.2f}, failed on seeds {failures}"


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_limits_and_collisions_among_moving_people(name: str) -> None:
    """Property: commands within speed and acceleration limits, trajectories and the executed
    path collision-free, with people crossing the robot's way."""
    m, start, goal = random_map(100 + PLANNER_NAMES.index(name))
    rng = np.random.default_rng(5)
    p0 = rng.uniform(0.5, m.width_m - 0.5, size=(4, 2))
    vel = rng.normal(0.0, 0.6, size=(4, 2))

    def peds(t: float) -> np.ndarray:
        xy = p0 + vel * t
        xy = np.abs((xy - 0.0) % (2 * m.width_m))
        xy = np.where(xy > m.width_m, 2 * m.width_m - xy, xy)
        return np.column_stack([np.arange(4), xy])

    p = build(name, m, seed=9)
    assert p.reset(start, goal) is Status.RUNNING
    status, results, poses = closed_loop(p, start, 25, peds)
    assert_commands_within_limits(results)
    assert_trajectories_free(m, results, poses)
    assert {r.status for r in results} <= {Status.RUNNING, Status.STOPPED_NO_SAFE_TRAJECTORY, Status.REACHED}


# ------------------------------------------------------------------ introspection


def test_introspection_of_the_neural_adaptive_planner() -> None:
    m, start, goal = random_map(3)
    p = build("namr_rrt", m, seed=3)
    p.reset(start, goal)
    assert p.inference_count == 1 and p.region is not None and p.waypoints is not None
    np.testing.assert_allclose(p.waypoints[-1], goal)
    status, results, _ = closed_loop(p, start, 200)
    assert status is Status.REACHED
    pos, par = p.root_tree()
    assert pos.shape == (p.tree.size, 2) and par[0] == -1
    assert len(p.bias_history) > 0 and all(0.0 < b <= 1.0 for b in p.bias_history)
    assert p.inference_count > 1  # re-inference as the robot passed waypoints
    assert all(isinstance(s[0], np.ndarray) for s in p.subtrees())
    assert results[0].info.inference_count == 1


class _OnePoint(Sampler):
    """Always the same point; marked for the root tree or not."""

    def __init__(self, xy: tuple[float, float], for_root_tree: bool) -> None:
        self.xy, self.for_root_tree = np.array(xy), for_root_tree

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return self.xy.copy()


@pytest.mark.parametrize("for_root_tree", [False, True])
def test_a_sample_for_the_root_tree_skips_find_closest_tree(for_root_tree: bool) -> None:
    m = OccupancyMap(np.ones((120, 120), dtype=bool), resolution=0.05)  # 6 m x 6 m, open
    p = build("multi_risk_rrt", m, initial_iterations=0)
    assert p.reset(np.array([1.0, 1.0, 0.0]), np.array([5.0, 5.0])) is Status.RUNNING
    p.forest.multi_search(np.array([3.0, 1.0]))  # a sub-tree 2 m ahead of the robot
    root_nodes, subtree_nodes = p.tree.size, p.forest.size
    p.growth.sampler = _OnePoint((2.9, 1.0), for_root_tree)  # nearer to the sub-tree than to the root
    new = p.growth.grow_once()
    if for_root_tree:  # the root tree grows toward it
        assert new >= 0 and p.tree.size == root_nodes + 1 and p.forest.size == subtree_nodes
    else:  # findClosestTree: the sub-tree takes it
        assert new < 0 and p.tree.size == root_nodes and p.forest.size == subtree_nodes + 1
