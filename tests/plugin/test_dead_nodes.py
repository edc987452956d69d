"""Dead nodes: while nobody is predicted, a root-tree node Extend can add nothing to is passed over
by the nearest-node search; among people it stays eligible."""

from __future__ import annotations

import numpy as np

from plugin import make_planner
from plugin.planners.core import TreePlanner
from plugin.world.occupancy import OccupancyMap
from studies.tree_starvation import candidates_left


def _planner_after_one_cycle(people: np.ndarray | None = None) -> TreePlanner:
    """Risk-RRT after one 5-iteration cycle on an open 4 x 3 m map (``people`` ``(M, 3)``: none)."""
    m = OccupancyMap(np.ones((60, 80), bool), 0.05)
    planner = make_planner("risk_rrt", m, rng=0, config={"initial_iterations": 0, "iterations_per_cycle": 5})
    assert isinstance(planner, TreePlanner)
    planner.reset(np.array([0.5, 1.5, 0.0]), np.array([3.5, 1.5]))
    planner.step(0.0, np.array([0.5, 1.5, 0.0]), np.zeros((0, 3)) if people is None else people)
    return planner


def test_samples_at_an_exhausted_node_go_to_a_node_that_can_grow() -> None:
    planner = _planner_after_one_cycle()
    growth, tree = planner.growth, planner.tree
    at_root = tree.states[0, :2].copy()  # the root is every node's nearest here (cost 0)
    left = candidates_left(planner.growth, 0)
    assert left > 0 and not growth._candidates.dead[0]
    added = [growth.extend(at_root) for _ in range(left)]
    assert min(added) >= 0 and tree.parents[added].tolist() == [0] * left  # the root takes its remaining controls first
    assert growth.extend(at_root) == -1  # the next sample finds it full and marks it dead
    assert candidates_left(planner.growth, 0) == 0 and growth._candidates.dead[0]
    later = [growth.extend(at_root) for _ in range(3)]
    assert min(later) >= 0 and 0 not in tree.parents[later]  # without dead nodes: -1, -1, -1


def test_a_new_prediction_revives_the_dead() -> None:
    planner = _planner_after_one_cycle()
    growth, tree = planner.growth, planner.tree
    for _ in range(candidates_left(planner.growth, 0) + 1):
        growth.extend(tree.states[0, :2])
    assert growth._candidates.dead[0]
    growth.set_prediction(growth.means.copy(), growth.sigmas.copy())  # new arrays: a new prediction
    assert int(growth._nearest(tree.states[None, 0, :2])[0]) == 0


def test_among_people_a_dead_node_stays_the_nearest() -> None:
    planner = _planner_after_one_cycle(np.array([[0.0, 3.5, 0.3]]))  # someone far ahead
    growth, tree = planner.growth, planner.tree
    assert growth.means.shape[0] == 1
    at_root = tree.states[0, :2].copy()
    added = [growth.extend(at_root) for _ in range(candidates_left(planner.growth, 0))]
    assert added and min(added) >= 0 and set(tree.parents[added].tolist()) == {0}
    assert growth.extend(at_root) == -1 and growth._candidates.dead[0]
    assert growth.extend(at_root) == -1  # the root is still every such sample's nearest node
