"""Which branch the robot follows: the best branch end of the time-based tree (eq. 5 family)."""

from __future__ import annotations

import numpy as np

from plugin.planners.config import RiskRRTConfig
from plugin.planners.tree import TimeTree
from plugin.world.geodesic import GoalDistance

__all__ = ["ancestors_at", "near_survival", "select_branch"]


def select_branch(
    tree: TimeTree,
    goal: np.ndarray,
    goal_distance: GoalDistance | None,
    cfg: RiskRRTConfig,
    extra: np.ndarray | None = None,
) -> int:
    """The best branch end: least ``d_goal + w_risk (1 - survival) + w_risk_near (1 - survival
    of the first risk_near_steps levels) + w_time * t_branch`` (+ ``extra`` ``(n,)`` metres per
    node, e.g. the soft passive-safety cost).

    ``d_goal`` is the distance to ``goal`` ``(2,)`` m (``goal_distance``: shortest path in the
    inflated static map; None: straight line) less the goal tolerance, 0 inside the goal region;
    only nodes of depth >= 1 qualify; -1 when the tree has none (no safe trajectory).
    """
    if tree.size < 2:
        return -1
    xy = tree.states[1:, :2]
    euclid = np.hypot(*(xy - goal).T)
    if goal_distance is not None:
        geo = goal_distance(xy)
        # a node whose cell is off the inflated map ranks behind every node on it
        d = np.where(
            np.isfinite(geo), geo, euclid + float(np.nanmax(np.where(np.isfinite(geo), geo, 0.0), initial=0.0))
        )
        d = np.where(euclid <= cfg.goal_tolerance, 0.0, d)
    else:
        d = euclid
    d_goal = np.maximum(d - cfg.goal_tolerance, 0.0)
    depths = tree.depths[1:]
    score = (
        d_goal
        + cfg.w_risk * (1.0 - tree.survival[1:])
        + cfg.w_risk_near * (1.0 - near_survival(tree, cfg.risk_near_steps)[1:])
        + cfg.w_time * cfg.dt * depths
    )
    if extra is not None:
        score = score + extra[1:]
    # a short branch may end just before an unavoidable meeting: prefer branches that show
    # a safe continuation for min_branch_steps (the deepest ones when the tree is shallower)
    deep_enough = (depths >= min(cfg.min_branch_steps, int(depths.max()))) | (euclid <= cfg.goal_tolerance)
    return 1 + int(np.argmin(np.where(deep_enough, score, np.inf)))


def ancestors_at(tree: TimeTree, depth: int) -> np.ndarray:
    """``(n,)`` each node's ancestor at ``depth`` (the node itself when it is not deeper)."""
    depths, parents = tree.depths, tree.parents
    idx = np.arange(tree.size)
    for _ in range(int(depths.max(initial=0)) - depth):
        deep = depths[idx] > depth
        if not deep.any():
            break
        idx = np.where(deep, parents[idx], idx)
    return idx


def near_survival(tree: TimeTree, near: int) -> np.ndarray:
    """``(n,)`` survival of each node's branch over its first ``near`` levels: the survival of its
    ancestor at that depth (its own for shallower nodes)."""
    return tree.survival[ancestors_at(tree, near)]
