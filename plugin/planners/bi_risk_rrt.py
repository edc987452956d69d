"""Bi-Risk-RRT: Risk-RRT + one goal tree in position space that guides the root tree once they meet.

What it adds to :mod:`plugin.planners.risk_rrt`: a :class:`SubTreeForest` holding only the goal
tree, grown RRT-style (a step of ``goal_tree_step`` toward each sample routed to it), and the
:class:`SubTreeGuide` (Algorithm 4) that feeds its nodes to the root tree after ``Meet``.
"""

from __future__ import annotations

import numpy as np

from plugin.planners.config import BiRiskRRTConfig
from plugin.planners.core import TreePlanner
from plugin.planners.subtrees import SubTreeForest, SubTreeGuide

__all__ = ["BiRiskRRT"]


class BiRiskRRT(TreePlanner):
    """Bi-Risk-RRT: :class:`TreePlanner` + a goal tree."""

    config_class = BiRiskRRTConfig
    config: BiRiskRRTConfig

    def make_forest(self) -> tuple[SubTreeForest, SubTreeGuide]:
        cfg = self.config
        forest = SubTreeForest(
            self.map, self.goal, self.robot.radius, cfg.goal_tree_step, cfg.meet_radius, cfg.max_subtree_nodes
        )
        return forest, SubTreeGuide(forest, cfg.omega, cfg.reach_radius)

    def grow_subtree(self, xy: np.ndarray) -> int:
        """The goal-tree RRT step toward ``xy`` ``(2,)`` m; the new node or -1."""
        assert self.forest is not None
        return self.forest.extend_goal_tree(xy, self.config.goal_tree_step)
