"""Safety measurements of the simulator on hand-made crowds and scripted planners: contacts with
the robot moving or at rest, how long the contacting person had been in view, the smallest gap,
the time near people, and ``continue_after_contact``; default-mode outcomes unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.recorded import TrajectoryCrowd
from bench.sim import Outcome, SimConfig, run_episode
from plugin.interfaces import Status, StepResult
from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel

RES = 0.054
ROBOT = RobotModel()  # 0.45 m x 0.45 m: the front face is 0.225 m ahead of the centre
R_PED = 0.3  # SimConfig's pedestrian radius
CONTACT = 0.225 + R_PED  # centre distance of a contact with a person straight ahead or beside


class Command:
    """A scripted planner: the same command ``(v, w)`` every cycle."""

    def __init__(self, v: float = 0.0, w: float = 0.0) -> None:
        self.command = (v, w)
        self.calls = 0

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        return Status.RUNNING

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        self.calls += 1
        return StepResult(Status.RUNNING, self.command, np.zeros((0, 3)), np.zeros(0))


def open_map() -> OccupancyMap:
    return OccupancyMap(np.ones((100, 200), bool), resolution=RES)


def crowd(*tracks: tuple[list[float], list[tuple[float, float]]]) -> TrajectoryCrowd:
    return TrajectoryCrowd(list(range(len(tracks))), [(np.array(t), np.array(xy)) for t, xy in tracks])


FAR_GOAL = np.array([9.0, 4.0])


def test_a_person_walking_into_the_robot_at_rest():
    # robot still at (2, 2) facing +x; a person present from t = 0 walks at it along y = 2 at 1 m/s
    people = crowd(([0.0, 10.0], [(5.0, 2.0), (-5.0, 2.0)]))
    res = run_episode(
        Command(), open_map(), ROBOT, people, np.array([2.0, 2.0, 0.0]), FAR_GOAL, SimConfig(max_time=10.0)
    )
    # contact when 3 - t < 0.525 m: first check instant (0.05 s apart) after 2.475 s is 2.5 s
    assert res.outcome is Outcome.COLLISION_PEDESTRIAN
    assert res.execution_time == pytest.approx(2.5)
    assert (res.contacts, res.contacts_moving, res.contacts_sudden) == (1, 0, 0)
    assert res.contact_moving is False and res.contact_speed == 0.0
    assert res.contact_in_view == pytest.approx(2.5) and res.contact_sudden is False
    assert res.min_gap == 0.0
    # surface gap 3 - t - 0.525 < 0.5 m from t > 1.975 s: the 11 instants 2.0 ... 2.5 s, 0.05 s each
    assert res.near_time == pytest.approx(0.55)
    s = res.summary()
    assert s["contact_robot_moving"] is False and s["contacts"] == 1 and s["contact_in_view_s"] == pytest.approx(2.5)
    assert s["final_outcome"] == "collision_pedestrian" and s["final_time_s"] == pytest.approx(2.5)
    assert s["min_gap_m"] == 0.0 and s["near_time_s"] == pytest.approx(0.55)


def test_a_person_appearing_beside_the_robot_is_a_sudden_contact():
    # present from t = 1.99 s (first seen at the 2.0 s check) 0.9 m beside the robot, then walking
    # into it at 1 m/s: contact when 0.9 - (t - 2) < 0.525, at the 2.4 s check
    people = crowd(([1.99, 2.0, 4.0], [(2.0, 2.9), (2.0, 2.9), (2.0, 0.9)]))
    res = run_episode(
        Command(), open_map(), ROBOT, people, np.array([2.0, 2.0, 0.0]), FAR_GOAL, SimConfig(max_time=10.0)
    )
    assert res.outcome is Outcome.COLLISION_PEDESTRIAN
    assert res.execution_time == pytest.approx(2.4)
    assert res.contact_in_view == pytest.approx(0.4)
    assert res.contact_sudden is True and res.contacts_sudden == 1
    assert res.contact_moving is False
    # the threshold is a setting: with 0.3 s the same contact is not sudden
    late = run_episode(
        Command(),
        open_map(),
        ROBOT,
        people,
        np.array([2.0, 2.0, 0.0]),
        FAR_GOAL,
        SimConfig(max_time=10.0, short_view_s=0.3),
    )
    assert late.contact_sudden is False and late.contacts_sudden == 0


def test_the_robot_driving_into_a_person_is_a_contact_with_the_robot_moving():
    # robot from x = 1 at 0.5 m/s; a person standing at x = 3.01: the front face reaches 2.71 m
    # after 2.97 s, so the contact is at the 3.0 s check
    people = crowd(([0.0, 20.0], [(3.01, 2.0), (3.01, 2.0)]))
    res = run_episode(
        Command(0.5), open_map(), ROBOT, people, np.array([1.0, 2.0, 0.0]), FAR_GOAL, SimConfig(max_time=10.0)
    )
    assert res.outcome is Outcome.COLLISION_PEDESTRIAN
    assert res.execution_time == pytest.approx(3.0)
    assert res.contact_moving is True and res.contact_speed == pytest.approx(0.5)
    assert (res.contacts, res.contacts_moving) == (1, 1)
    assert res.contact_in_view == pytest.approx(3.0) and res.contact_sudden is False
    # surface gap 2.71 - (1.225 + 0.5 t) < 0.5 m from t > 1.97 s: 21 instants 2.0 ... 3.0 s
    assert res.near_time == pytest.approx(1.05)
    # the moving threshold is a setting too: at 0.6 m/s "at rest" the same contact is at rest
    slow = run_episode(
        Command(0.5),
        open_map(),
        ROBOT,
        people,
        np.array([1.0, 2.0, 0.0]),
        FAR_GOAL,
        SimConfig(max_time=10.0, rest_speed=0.6),
    )
    assert slow.contact_moving is False and slow.contacts_moving == 0


def test_min_gap_and_time_near_a_passing_person():
    # robot still at (2, 2) facing +x; a person walks past along y = 3 at 1 m/s (x = t)
    people = crowd(([0.0, 4.0], [(0.0, 3.0), (4.0, 3.0)]))
    start = np.array([2.0, 2.0, 0.0])
    res = run_episode(Command(), open_map(), ROBOT, people, start, FAR_GOAL, SimConfig(max_time=4.0))
    assert res.outcome is Outcome.TIMEOUT and res.contacts == 0
    assert res.contact_moving is None and res.contact_in_view is None and res.contact_sudden is None
    # beside the square's side face: 1.0 - 0.225 - 0.3 = 0.475 m
    assert res.min_gap == pytest.approx(0.475)
    # gap < 0.5 m while hypot(|x - 2| - 0.225, 0.775) < 0.8, i.e. |x - 2| < 0.4234 m: instants
    # 1.60 ... 2.40 s, 17 of them
    assert res.near_time == pytest.approx(0.85)
    assert res.summary()["min_gap_m"] == pytest.approx(0.475)
    # the disc footprint: centre distance minus both radii
    disc = run_episode(Command(), open_map(), ROBOT, people, start, FAR_GOAL, SimConfig(max_time=4.0, footprint="disc"))
    assert disc.min_gap == pytest.approx(1.0 - ROBOT.radius - R_PED)
    # nobody present: no gap at all
    empty = run_episode(Command(), open_map(), ROBOT, crowd(), start, FAR_GOAL, SimConfig(max_time=1.0))
    assert empty.min_gap is None and empty.near_time == 0.0 and empty.summary()["min_gap_m"] is None


def test_continue_after_contact_counts_contacts_and_keeps_the_first_outcome():
    # robot still at (2, 2). Person 0 waits at x = 3 until t = 1, walks to 2.4 (contact), back to 3
    # (apart), to 2.4 again (a second contact) and leaves at t = 4; person 1 appears at t = 4.5 s
    # 0.9 m beside the robot and walks through it (a sudden contact).
    people = crowd(
        ([0.0, 1.0, 2.0, 3.0, 4.0], [(3.0, 2.0), (3.0, 2.0), (2.4, 2.0), (3.0, 2.0), (2.4, 2.0)]),
        ([4.49, 4.5, 6.5], [(2.0, 2.9), (2.0, 2.9), (2.0, 0.9)]),
    )
    start = np.array([2.0, 2.0, 0.0])
    cfg = SimConfig(max_time=6.0, continue_after_contact=True)
    res = run_episode(Command(), open_map(), ROBOT, people, start, FAR_GOAL, cfg)
    # contacts when 1 - 0.6 (t - 1) < 0.525 (t > 1.79), apart at 2.25 s, again from 3.8 s; person 1
    # from 4.9 s, 0.4 s after it appeared
    assert res.outcome is Outcome.COLLISION_PEDESTRIAN and not res.success
    assert res.execution_time == pytest.approx(1.8)
    assert "pedestrian 0" in res.message and "t=1.800" in res.message
    assert (res.contacts, res.contacts_moving, res.contacts_sudden) == (3, 0, 1)
    assert res.contact_moving is False and res.contact_in_view == pytest.approx(1.8) and res.contact_sudden is False
    assert res.final_outcome is Outcome.TIMEOUT and res.final_time == pytest.approx(6.0)
    s = res.summary()
    assert (s["outcome"], s["success"], s["final_outcome"], s["contacts"]) == (
        "collision_pedestrian",
        False,
        "timeout",
        3,
    )
    # the default mode ends the same episode at the first contact, with the same outcome fields
    first = run_episode(Command(), open_map(), ROBOT, people, start, FAR_GOAL, SimConfig(max_time=6.0))
    assert (first.outcome, first.message, first.contacts) == (res.outcome, res.message, 1)
    assert first.execution_time == res.execution_time and first.trajectory_length == res.trajectory_length
    assert first.final_outcome is Outcome.COLLISION_PEDESTRIAN and first.cycles < res.cycles


def test_continue_after_contact_drives_on_as_the_planner_commands():
    # robot at 0.5 m/s through a standing person (in contact from 3.0 s to 5.05 s: one contact)
    # and on to the goal at x = 4.99 (entered at x = 4.75, t = 7.5 s)
    people = crowd(([0.0, 20.0], [(3.01, 2.0), (3.01, 2.0)]))
    cfg = SimConfig(max_time=20.0, continue_after_contact=True)
    res = run_episode(Command(0.5), open_map(), ROBOT, people, np.array([1.0, 2.0, 0.0]), np.array([4.99, 2.0]), cfg)
    assert res.outcome is Outcome.COLLISION_PEDESTRIAN and not res.success
    assert res.execution_time == pytest.approx(3.0) and res.trajectory_length == pytest.approx(1.5)
    assert res.contact_speed == pytest.approx(0.5) and res.contact_moving is True
    assert (res.contacts, res.contacts_moving) == (1, 1)
    assert res.final_outcome is Outcome.REACHED and res.final_time == pytest.approx(7.5)
    assert res.trajectory[-1, 1] == pytest.approx(4.75)  # the recorded motion went on to the goal


# ------------------------------------------------------------------ default mode is unchanged


class Wander:
    """Turn towards the goal with seeded noise and drive (0.8 m/s for even seeds, 0.25 m/s for odd
    ones; 0.1 m/s when facing away): a deterministic stand-in planner."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.goal = np.zeros(2)
        self.speed = 0.8 if seed % 2 == 0 else 0.25

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        self.goal = np.asarray(goal_xy, float)
        return Status.RUNNING

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        dx, dy = self.goal - robot_pose[:2]
        err = (math.atan2(dy, dx) - robot_pose[2] + math.pi) % (2 * math.pi) - math.pi
        w = float(np.clip(2.0 * err + 1.5 * self.rng.normal(), -ROBOT.w_max, ROBOT.w_max))
        v = self.speed if abs(err) < 0.8 else 0.1
        return StepResult(Status.RUNNING, (v, w), np.zeros((0, 3)), np.zeros(0))


def golden_args(seed: int) -> tuple:
    """Map, robot, crowd, start and goal of an episode among 6 random walkers (two of them
    appearing later) on a map with a block."""
    rng = np.random.default_rng(100 + seed)
    free = np.ones((100, 200), bool)
    free[10:30, 90:110] = False  # a 1.08 m block off the straight line
    m = OccupancyMap(free, resolution=RES)
    tracks = []
    for i in range(6):
        t0 = 0.0 if i < 4 else float(rng.uniform(2.0, 8.0))
        p0 = rng.uniform([2.0, 0.5], [10.0, 4.9])
        vel = rng.uniform(-0.6, 0.6, 2)
        tracks.append(([t0, t0 + 30.0], [tuple(p0), tuple(p0 + 30.0 * vel)]))
    return m, ROBOT, crowd(*tracks), np.array([0.8, 2.7, 0.0]), np.array([10.0, 2.7])


def golden_episode(seed: int, footprint: str) -> tuple:
    res = run_episode(Wander(seed), *golden_args(seed), SimConfig(max_time=30.0, footprint=footprint))
    return (
        res.outcome.value,
        res.message,
        round(res.execution_time, 9),
        round(res.trajectory_length, 9),
        res.cycles,
        None if res.contact_speed is None else round(res.contact_speed, 9),
    )


#: ``golden_episode(seed, footprint)`` as the simulator before the safety measurements gave it
#: (commit a46d884's bench/sim.py).
GOLDEN = {
    (0, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 3 (0.287 m from the footprint, radius 0.30 m) at t=9.200 s (v=0.80 m/s)",
        9.2,
        7.36,
        46,
        0.8,
    ),
    (1, "rectangle"): ("timeout", "goal not reached within 30 s", 30.0, 7.5, 150, None),
    (2, "rectangle"): ("reached", "", 12.085714286, 9.388571429, 61, None),
    (3, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 4 (0.293 m from the footprint, radius 0.30 m) at t=7.771 s (v=0.25 m/s)",
        7.771428571,
        1.942857143,
        39,
        0.25,
    ),
    (4, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 1 (0.295 m from the footprint, radius 0.30 m) at t=7.660 s (v=0.80 m/s)",
        7.66,
        6.128,
        39,
        0.8,
    ),
    (5, "rectangle"): ("timeout", "goal not reached within 30 s", 30.0, 7.5, 150, None),
    (6, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 4 (0.132 m from the footprint, radius 0.30 m) at t=6.286 s (v=0.80 m/s)",
        6.285714286,
        4.748571429,
        32,
        0.8,
    ),
    (7, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 2 (0.271 m from the footprint, radius 0.30 m) at t=3.550 s (v=0.25 m/s)",
        3.55,
        0.8875,
        18,
        0.25,
    ),
    (8, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 1 (0.296 m from the footprint, radius 0.30 m) at t=3.850 s (v=0.80 m/s)",
        3.85,
        2.8,
        20,
        0.8,
    ),
    (9, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 4 (0.205 m from the footprint, radius 0.30 m) at t=7.800 s (v=0.25 m/s)",
        7.8,
        1.92,
        39,
        0.25,
    ),
    (10, "rectangle"): ("reached", "", 12.0, 9.46, 60, None),
    (11, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 0 (0.299 m from the footprint, radius 0.30 m) at t=8.600 s (v=0.25 m/s)",
        8.6,
        2.12,
        43,
        0.25,
    ),
    (12, "rectangle"): ("reached", "", 12.872727273, 9.458181818, 65, None),
    (13, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 3 (0.286 m from the footprint, radius 0.30 m) at t=6.080 s (v=0.25 m/s)",
        6.08,
        1.43,
        31,
        0.25,
    ),
    (14, "rectangle"): (
        "collision_pedestrian",
        "robot hits pedestrian 0 (0.295 m from the footprint, radius 0.30 m) at t=7.818 s (v=0.80 m/s)",
        7.818181818,
        6.114545455,
        40,
        0.8,
    ),
    (15, "rectangle"): ("timeout", "goal not reached within 30 s", 30.0, 7.29, 150, None),
    (0, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 3 (0.294 m from the footprint, radius 0.30 m) at t=9.180 s (v=0.80 m/s)",
        9.18,
        7.344,
        46,
        0.8,
    ),
    (1, "disc"): ("timeout", "goal not reached within 30 s", 30.0, 7.5, 150, None),
    (2, "disc"): ("reached", "", 12.085714286, 9.388571429, 61, None),
    (3, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 4 (0.295 m from the footprint, radius 0.30 m) at t=7.686 s (v=0.25 m/s)",
        7.685714286,
        1.921428571,
        39,
        0.25,
    ),
    (4, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 1 (0.295 m from the footprint, radius 0.30 m) at t=7.660 s (v=0.80 m/s)",
        7.66,
        6.128,
        39,
        0.8,
    ),
    (5, "disc"): ("timeout", "goal not reached within 30 s", 30.0, 7.5, 150, None),
    (6, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 4 (0.039 m from the footprint, radius 0.30 m) at t=6.286 s (v=0.80 m/s)",
        6.285714286,
        4.748571429,
        32,
        0.8,
    ),
    (7, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 2 (0.271 m from the footprint, radius 0.30 m) at t=3.550 s (v=0.25 m/s)",
        3.55,
        0.8875,
        18,
        0.25,
    ),
    (8, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 1 (0.289 m from the footprint, radius 0.30 m) at t=3.825 s (v=0.80 m/s)",
        3.825,
        2.78,
        20,
        0.8,
    ),
    (9, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 4 (0.138 m from the footprint, radius 0.30 m) at t=7.800 s (v=0.25 m/s)",
        7.8,
        1.92,
        39,
        0.25,
    ),
    (10, "disc"): ("reached", "", 12.0, 9.46, 60, None),
    (11, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 2 (0.296 m from the footprint, radius 0.30 m) at t=6.450 s (v=0.25 m/s)",
        6.45,
        1.5825,
        33,
        0.25,
    ),
    (12, "disc"): ("reached", "", 12.872727273, 9.458181818, 65, None),
    (13, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 3 (0.284 m from the footprint, radius 0.30 m) at t=6.080 s (v=0.25 m/s)",
        6.08,
        1.43,
        31,
        0.25,
    ),
    (14, "disc"): (
        "collision_pedestrian",
        "robot hits pedestrian 0 (0.295 m from the footprint, radius 0.30 m) at t=7.818 s (v=0.80 m/s)",
        7.818181818,
        6.114545455,
        40,
        0.8,
    ),
    (15, "disc"): ("timeout", "goal not reached within 30 s", 30.0, 7.29, 150, None),
}


@pytest.mark.parametrize("seed, footprint", sorted(GOLDEN))
def test_default_mode_outcomes_are_those_of_the_simulator_before(seed, footprint):
    assert golden_episode(seed, footprint) == GOLDEN[(seed, footprint)]


def test_continue_mode_repeats_the_default_episode_up_to_the_first_contact():
    for seed in range(6):
        args = golden_args(seed)
        plain = run_episode(Wander(seed), *args, SimConfig(max_time=30.0))
        cont = run_episode(Wander(seed), *args, SimConfig(max_time=30.0, continue_after_contact=True))
        assert (plain.outcome, plain.message, plain.execution_time, plain.trajectory_length) == (
            cont.outcome,
            cont.message,
            cont.execution_time,
            cont.trajectory_length,
        )
        assert np.array_equal(cont.trajectory[: len(plain.trajectory) - 1], plain.trajectory[:-1])
        if plain.outcome is Outcome.COLLISION_PEDESTRIAN:
            assert cont.contacts >= 1 and cont.final_time >= plain.execution_time
        else:
            assert cont.cycles == plain.cycles and cont.final_outcome is plain.outcome
