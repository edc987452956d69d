"""studies.escape_loss names the check and level that cut the tree's ways off the robot's spot."""

from __future__ import annotations

import numpy as np

from plugin import make_planner
from plugin.world.occupancy import OccupancyMap
from studies.escape_loss import away, can_grow, cut_reason, deepest


def test_a_person_standing_on_the_branches_cuts_them_by_risk_past_the_committed_levels() -> None:
    p = make_planner("risk_rrt", OccupancyMap(np.ones((100, 200), dtype=bool)), rng=0)  # 10 x 5 m
    p.reset(np.array([2.0, 2.5, 0.0]), np.array([9.0, 2.5]))
    p.step(0.0, np.array([2.0, 2.5, 0.0]), np.zeros((0, 3)))
    tree = p.tree
    out = away(tree)
    assert not out[0] and deepest(tree, out) >= 10  # it grew ways off the spot
    _, _, risk, rest = p.recheck_failures()
    assert not risk.any() and not rest.any()  # nobody predicted: nothing to prune

    steps = p.config.horizon_steps + 1
    p._means = np.tile([5.0, 2.5], (1, steps, 1))  # someone standing 3 m ahead, on the way to the goal
    p._sigmas = np.full((1, steps), 0.1)
    p.checker.prepare_crowd(p._means, p._sigmas)
    _, _, risk, rest = p.recheck_failures()
    ahead = np.flatnonzero(out & (tree.depths >= 10) & (tree.states[:, 0] > 5.5))  # leaves past the person
    assert ahead.size
    cut = cut_reason(tree, ahead, risk, rest)
    assert cut is not None and cut.startswith("risk@") and int(cut.split("@")[1]) > p.config.rest_steps
    assert not rest.any()  # the committed levels can still stop short of them
    assert cut_reason(tree, ahead, np.zeros_like(risk), rest) is None  # nothing fails: nothing cut


def test_can_grow_tells_a_branch_end_with_a_way_on_from_one_surrounded() -> None:
    p = make_planner("risk_rrt", OccupancyMap(np.ones((100, 200), dtype=bool)), rng=0)
    p.reset(np.array([2.0, 2.5, 0.0]), np.array([9.0, 2.5]))
    p.step(0.0, np.array([2.0, 2.5, 0.0]), np.zeros((0, 3)))
    tree = p.tree
    leaf = int(np.flatnonzero((tree.depths == 10) & ~np.isin(np.arange(tree.size), tree.parents))[0])
    assert can_grow(p, 0) and can_grow(p, leaf)

    steps = p.config.horizon_steps + 1
    means = np.tile(tree.states[leaf, :2], (1, steps, 1))  # someone standing on that branch end
    sigmas = np.full((1, steps), 0.1)
    p.checker.prepare_crowd(means, sigmas)
    p.growth.set_prediction(means, sigmas)
    assert not can_grow(p, leaf) and can_grow(p, 0)  # the root still has its children
