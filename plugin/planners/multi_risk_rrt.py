"""Multi-Risk-RRT: Risk-RRT + random sub-trees that grow, merge and seed (Algorithms 3-4).

What it adds to :mod:`plugin.planners.risk_rrt`: a :class:`SubTreeForest` (a goal sub-tree from
the start, more seeded by samples near no tree) grown by ``multiSearch``: a sample near exactly
one sub-tree extends it, near several merges them, near none seeds a new one; and the
:class:`SubTreeGuide` (Algorithm 4) that feeds a met sub-tree's nodes to the root tree.
"""

from __future__ import annotations

import numpy as np

from plugin.planners.config import MultiRiskRRTConfig
from plugin.planners.core import TreePlanner
from plugin.planners.subtrees import SearchAction, SubTreeForest, SubTreeGuide

__all__ = ["MultiRiskRRT"]


class MultiRiskRRT(TreePlanner):
    """Multi-Risk-RRT: :class:`TreePlanner` + random sub-trees (the base of NMR / NAMR-RRT)."""

    config_class = MultiRiskRRTConfig
    config: MultiRiskRRTConfig

    def make_forest(self) -> tuple[SubTreeForest, SubTreeGuide]:
        cfg = self.config
        forest = SubTreeForest(
            self.map, self.goal, self.robot.radius, cfg.connect_radius, cfg.meet_radius, cfg.max_subtree_nodes
        )
        return forest, SubTreeGuide(forest, cfg.omega, cfg.reach_radius)

    def grow_subtree(self, xy: np.ndarray) -> int:
        """``multiSearch`` with the sample ``xy`` ``(2,)`` m; the new sub-tree node or -1."""
        assert self.forest is not None
        action = self.forest.multi_search(xy)
        return self.forest.size - 1 if action is not SearchAction.REJECTED else -1
