"""studies.tree_starvation: counting a tree's Extends changes nothing the planner computes."""

from __future__ import annotations

from typing import Any

import numpy as np

from plugin import make_planner
from plugin.planners.growth import Growth
from plugin.world.occupancy import OccupancyMap
from studies.tree_starvation import candidates_left, counting_extends


def _tree_after_two_cycles(counts: dict[str, Any] | None) -> np.ndarray:
    m = OccupancyMap(np.ones((60, 80), bool), 0.05)  # 4 x 3 m, open
    planner = make_planner("risk_rrt", m, rng=0, config={"initial_iterations": 0, "iterations_per_cycle": 40})
    planner.reset(np.array([0.5, 1.5, 0.0]), np.array([3.5, 1.5]))
    people = np.array([[1.0, 2.0, 1.5]])
    for now in (0.0, 0.2):
        if counts is None:
            planner.step(now, np.array([0.5, 1.5, 0.0]), people)
        else:
            with counting_extends(counts):
                planner.step(now, np.array([0.5, 1.5, 0.0]), people)
    return planner.tree.states.copy()


def test_counting_counts_every_extend_and_changes_nothing() -> None:
    methods = (Growth.extend_many, Growth.extend, Growth._nearest)
    counts: dict[str, Any] = {"tried": 0, "added": 0, "depths": []}
    counted = _tree_after_two_cycles(counts)
    assert (Growth.extend_many, Growth.extend, Growth._nearest) == methods  # restored on exit
    assert counts["tried"] == 80  # two cycles of 40 iterations, every one a root-tree Extend
    assert 0 < counts["added"] <= counts["tried"] and len(counts["depths"]) == counts["tried"]
    np.testing.assert_array_equal(counted, _tree_after_two_cycles(None))


def test_a_control_already_taken_by_a_child_is_no_candidate_left() -> None:
    m = OccupancyMap(np.ones((60, 80), bool), 0.05)
    planner = make_planner("risk_rrt", m, rng=0, config={"initial_iterations": 0, "iterations_per_cycle": 40})
    planner.reset(np.array([0.5, 1.5, 0.0]), np.array([3.5, 1.5]))
    planner.step(0.0, np.array([0.5, 1.5, 0.0]), np.zeros((0, 3)))
    growth, tree = planner.growth, planner.tree
    passing = int(growth.candidates(0)[2].sum())
    children = int((tree.parents == 0).sum())
    assert children > 0 and candidates_left(growth, 0) == passing - children
