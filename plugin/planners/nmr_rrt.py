"""NMR-RRT: Multi-Risk-RRT + a neural region inferred once at reset, sampled with a fixed bias.

What it adds to :mod:`plugin.planners.multi_risk_rrt`: the sampler slot holds a
:class:`plugin.guidance.neural.NeuralGuide` (a region point plus jitter with probability
``region_bias``, else the whole free map) fed by the injected region heuristic.
"""

from __future__ import annotations

import numpy as np

from plugin.guidance.neural import NeuralGuide
from plugin.interfaces import CrowdPredictor, PositionSampler, RegionHeuristic
from plugin.planners.config import NeuralConfig, NMRRRTConfig
from plugin.planners.multi_risk_rrt import MultiRiskRRT
from plugin.world.crowd import CrowdConfig
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import RiskConfig
from plugin.world.robot import RobotModel

__all__ = ["NMRRRT", "NeuralPlanner"]


class NeuralPlanner(MultiRiskRRT):
    """:class:`MultiRiskRRT` that takes a region heuristic for its sampler (NMR / NAMR-RRT).

    Args:
        heuristic: the region source (e.g. :class:`plugin.guidance.heuristic.NeuralHeuristic`).
        others: as :class:`plugin.planners.core.TreePlanner`.
    """

    config_class = NeuralConfig
    config: NeuralConfig

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        robot: RobotModel,
        config: NeuralConfig,
        rng: np.random.Generator,
        heuristic: RegionHeuristic,
        crowd_config: CrowdConfig | None = None,
        risk_config: RiskConfig | None = None,
        crowd: CrowdPredictor | None = None,
    ) -> None:
        if not isinstance(heuristic, RegionHeuristic):
            raise ValueError(f"heuristic must implement RegionHeuristic for neural guidance, got {heuristic!r}")
        super().__init__(occupancy_map, robot, config, rng, crowd_config, risk_config, crowd)
        self.heuristic = heuristic


class NMRRRT(NeuralPlanner):
    """NMR-RRT: :class:`MultiRiskRRT` with a fixed neural region in the sampler slot."""

    config_class = NMRRRTConfig
    config: NMRRRTConfig

    def make_base_sampler(self) -> PositionSampler:
        return NeuralGuide(self.heuristic, self._uniform, self.goal, self.config.region_jitter, self.config.region_bias)
