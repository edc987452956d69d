"""The perfect-foresight bound (studies.foresight): its search and its replay in the simulator."""

from __future__ import annotations

import numpy as np

from bench.recorded import TrajectoryCrowd
from bench.sim import Outcome, SimConfig, run_episode
from studies.foresight import BeamSettings, OracleTracker, PredictingBeamPlanner, ReplayPlanner, foresight_plan
from plugin.world.crowd import CrowdConfig
from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel

ROBOT = RobotModel()
SIM = SimConfig(dt=0.2, goal_tolerance=0.25, max_time=30.0)
# a 10 m x 2 m corridor (0.05 m cells): one person fits beside the robot, barely
CORRIDOR = OccupancyMap(
    np.pad(np.ones((40, 200), dtype=bool), ((1, 1), (0, 0)), constant_values=False), resolution=0.05
)
START, GOAL = np.array([0.6, 1.05, 0.0]), np.array([9.4, 1.05])


def _plan(crowd: TrajectoryCrowd, max_time: float = 30.0):
    return foresight_plan(
        CORRIDOR,
        ROBOT,
        crowd,
        START,
        GOAL,
        dt=SIM.dt,
        goal_tolerance=SIM.goal_tolerance,
        max_time=max_time,
        pedestrian_radius=SIM.pedestrian_radius,
        settings=BeamSettings(beam=300, per_place=20),
    )


def test_foresight_passes_a_person_walking_head_on_and_the_simulator_agrees() -> None:
    # walks the corridor's centre line toward the robot at 1.3 m/s: a planner that knows it moves aside in time
    crowd = TrajectoryCrowd([0], [(np.array([0.0, 7.0]), np.array([[9.6, 1.05], [0.5, 1.05]]))])
    plan = _plan(crowd)
    assert plan.found and 8.8 / ROBOT.v_max <= plan.reach_time < 20.0
    result = run_episode(ReplayPlanner(plan, SIM.dt, ROBOT), CORRIDOR, ROBOT, crowd, START, GOAL, SIM)
    assert result.outcome is Outcome.REACHED
    assert abs(result.execution_time - plan.reach_time) <= SIM.dt


def test_foresight_reports_no_way_past_a_person_standing_on_the_goal() -> None:
    crowd = TrajectoryCrowd([0], [(np.array([0.0, 60.0]), np.array([GOAL, GOAL]))])
    plan = _plan(crowd, max_time=15.0)
    assert not plan.found and plan.controls.shape == (0, 2)
    result = run_episode(ReplayPlanner(plan, SIM.dt, ROBOT), CORRIDOR, ROBOT, crowd, START, GOAL, SIM)
    assert result.outcome is Outcome.TIMEOUT  # the replay stays at rest: no contact, no goal


def test_predicting_beam_planner_keeps_the_robot_limits_and_reaches_the_goal_alone() -> None:
    planner = PredictingBeamPlanner(
        CORRIDOR,
        ROBOT,
        CrowdConfig(),
        SIM.dt,
        SIM.goal_tolerance,
        horizon=2.0,
        settings=BeamSettings(beam=50, substeps=2, per_place=10),
    )
    empty = TrajectoryCrowd([0], [(np.array([0.0, 1.0]), np.array([[20.0, 20.0], [20.0, 20.0]]))])
    result = run_episode(
        planner, CORRIDOR, ROBOT, empty, START, GOAL, SIM
    )  # the simulator refuses commands off the limits
    assert result.outcome is Outcome.REACHED and result.execution_time < 12.0


def test_oracle_tracker_predicts_the_true_future_and_the_last_sighting_after_a_person_leaves() -> None:
    # person 0 walks along x at 1 m/s for 5 s; person 1 stands, then leaves the crowd at t = 2 s
    crowd = TrajectoryCrowd(
        [0, 1],
        [
            (np.array([0.0, 5.0]), np.array([[1.0, 1.0], [6.0, 1.0]])),
            (np.array([0.0, 2.0]), np.array([[3.0, 1.5], [3.0, 1.5]])),
        ],
    )
    tracker = OracleTracker(CrowdConfig(), CORRIDOR, crowd, sigma=0.1)
    tracker.update(1.0, crowd.positions(1.0))
    means, sigmas = tracker.predict(np.array([1.5, 3.0]))
    np.testing.assert_allclose(means[0], [[2.5, 1.0], [4.0, 1.0]])  # the truth, not p + v t from one sighting
    np.testing.assert_allclose(means[1], [[3.0, 1.5], [3.0, 1.5]])  # gone at 3 s: where last seen
    np.testing.assert_allclose(sigmas, 0.1)


def test_oracle_tracker_with_a_truth_horizon_walks_on_at_the_true_velocity() -> None:
    # the person walks +x at 1 m/s until t = 2 s, then turns to +y at 1 m/s
    crowd = TrajectoryCrowd([0], [(np.array([0.0, 2.0, 6.0]), np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 5.0]]))])
    tracker = OracleTracker(CrowdConfig(), CORRIDOR, crowd, sigma=0.1, truth_horizon=0.4)
    tracker.update(1.0, crowd.positions(1.0))
    means, _ = tracker.predict(1.0 + 0.2 * np.arange(11))  # 0 .. 2 s ahead
    np.testing.assert_allclose(means[0, :3], [[2.0, 1.0], [2.2, 1.0], [2.4, 1.0]])  # the truth up to 0.4 s
    np.testing.assert_allclose(means[0, -1], [4.0, 1.0])  # then on along x: the turn at 2 s is not known
    full, _ = OracleTracker(CrowdConfig(), CORRIDOR, crowd, sigma=0.1).predict(1.0 + 0.2 * np.arange(11))
    assert full.shape == (0, 11, 2)  # nobody observed yet: nobody predicted


def test_main_composes_the_shipped_config_and_reports_a_run(tmp_path, capsys) -> None:
    """The command line as the docs give it (from any folder: the configs come from ``namr_conf``)."""
    from studies.foresight import main

    out = tmp_path / "runs.jsonl"
    assert (
        main(
            [
                "--mode",
                "tree-truth",
                "--planner",
                "risk_rrt",
                "--maps",
                "map1",
                "--crowds",
                "static",
                "--runs",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    lines = out.read_text().splitlines()
    assert len(lines) == 1 and '"success"' in lines[0]
    assert "| map1 | static |" in capsys.readouterr().out
