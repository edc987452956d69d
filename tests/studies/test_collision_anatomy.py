"""studies.collision_anatomy.root_checks names the check that rejects each of the root's candidates."""

from __future__ import annotations

import numpy as np

from plugin import make_planner
from plugin.planners import TreePlanner
from plugin.world.occupancy import OccupancyMap
from studies.collision_anatomy import escape_probe, root_checks


def _planner(free: np.ndarray) -> TreePlanner:
    return make_planner("risk_rrt", OccupancyMap(free), rng=0, config={"initial_iterations": 0})


def test_open_ground_passes_every_candidate_and_a_wall_ahead_fails_the_fast_ones() -> None:
    free = np.ones((100, 200), dtype=bool)  # 10 x 5 m
    p = _planner(free)
    p.reset(np.array([2.0, 2.5, 0.0]), np.array([9.0, 2.5]))
    p.step(0.0, np.array([2.0, 2.5, 0.0]), np.zeros((0, 3)))
    open_ground = root_checks(p)
    assert open_ground.pop("deepest_away") > open_ground.pop("deepest_near") >= 1  # it drives off
    assert open_ground["ok"] == sum(open_ground.values()) > 0

    walled = free.copy()
    walled[:, 60:] = False  # a wall 0.6 m ahead of a robot moving at 1 m/s
    q = _planner(walled)
    q.reset(np.array([2.4, 2.5, 0.0]), np.array([1.0, 2.5]))
    q.tree.controls[0] = (1.0, 0.0)  # as if it arrived at full speed
    counts = root_checks(q)
    assert counts.pop("deepest_away") == counts.pop("deepest_near") == -1  # nothing grown yet
    assert counts["static"] > 0 and counts["ok"] > 0  # braking in time passes, holding the speed does not


def test_a_person_on_the_robot_fails_the_risk_check() -> None:
    p = _planner(np.ones((100, 200), dtype=bool))
    p.reset(np.array([2.0, 2.5, 0.0]), np.array([9.0, 2.5]))
    person = np.array([[7.0, 2.2, 2.5]])  # id 7, 0.2 m ahead: every candidate ends in them
    p.step(0.0, np.array([2.0, 2.5, 0.0]), person)
    p.step(0.2, np.array([2.0, 2.5, 0.0]), person)
    counts = root_checks(p)
    del counts["deepest_away"], counts["deepest_near"]
    assert counts["risk"] == sum(counts.values())


def test_escape_probe_names_the_first_level_a_way_off_the_spot_fails() -> None:
    free = np.ones((100, 200), dtype=bool)  # 10 x 5 m
    p = _planner(free)
    p.reset(np.array([2.0, 2.5, 0.0]), np.array([9.0, 2.5]))
    p.step(0.0, np.array([2.0, 2.5, 0.0]), np.zeros((0, 3)))
    assert escape_probe(p) == {"left": "ok", "straight": "ok", "right": "ok"}

    walled = free.copy()
    walled[:, 60:] = False  # a wall 1 m ahead
    q = _planner(walled)
    q.reset(np.array([2.0, 2.5, 0.0]), np.array([1.0, 2.5]))
    verdict = escape_probe(q)["straight"]
    assert verdict.startswith("static@") and 1 < int(verdict.split("@")[1]) <= 10

    r = _planner(free)
    r.reset(np.array([2.0, 2.5, 0.0]), np.array([9.0, 2.5]))
    standing = np.array([[3.0, 3.6, 2.5]])  # 1.6 m straight ahead, standing
    r.step(0.0, np.array([2.0, 2.5, 0.0]), standing)
    r.step(0.2, np.array([2.0, 2.5, 0.0]), standing)
    verdict = escape_probe(r)["straight"]
    assert verdict.split("@")[0] in ("risk", "rest", "speed")  # the speed limit near people comes first here


def test_contact_person_reads_the_id_the_message_names() -> None:
    from studies.collision_anatomy import contact_person

    assert contact_person("robot hits pedestrian 35 (0.271 m from the footprint) at t=37.680 s") == 35
    assert contact_person("reached the goal") is None
