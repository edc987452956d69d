"""The five planners behind one registry: ``make_planner(name, occupancy_map, ...)``.

Each planner is a short :class:`plugin.planners.core.TreePlanner` subclass in its own module
(``risk_rrt.py`` ... ``namr_rrt.py``) that composes the shared parts:

=================  ===========================  ==================  =========================
name               config                       sub-trees           sampler
=================  ===========================  ==================  =========================
``risk_rrt``       :class:`RiskRRTConfig`       none                uniform + goal bias
``bi_risk_rrt``    :class:`BiRiskRRTConfig`     goal tree (RRT)     uniform + goal bias
``multi_risk_rrt`` :class:`MultiRiskRRTConfig`  Algorithm 3         uniform
``nmr_rrt``        :class:`NMRRRTConfig`        Algorithm 3         fixed neural region
``namr_rrt``       :class:`NAMRRRTConfig`       Algorithm 3         adaptive region (Alg. 2)
=================  ===========================  ==================  =========================
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from plugin.world.crowd import CrowdConfig
from plugin.interfaces import CrowdPredictor, RegionHeuristic
from plugin.world.occupancy import OccupancyMap
from plugin.planners.config import (
    BiRiskRRTConfig,
    MultiRiskRRTConfig,
    NAMRRRTConfig,
    NeuralConfig,
    NMRRRTConfig,
    RiskRRTConfig,
    config_from_mapping,
)
from plugin.planners.bi_risk_rrt import BiRiskRRT
from plugin.planners.core import TreePlanner
from plugin.planners.multi_risk_rrt import MultiRiskRRT
from plugin.planners.namr_rrt import NAMRRRT
from plugin.planners.nmr_rrt import NeuralPlanner, NMRRRT
from plugin.planners.risk_rrt import RiskRRT
from plugin.world.risk import RiskConfig
from plugin.world.robot import RobotModel

__all__ = [
    "PLANNER_NAMES",
    "BiRiskRRT",
    "BiRiskRRTConfig",
    "MultiRiskRRT",
    "MultiRiskRRTConfig",
    "NAMRRRT",
    "NAMRRRTConfig",
    "NMRRRT",
    "NMRRRTConfig",
    "RiskRRT",
    "RiskRRTConfig",
    "TreePlanner",
    "config_class",
    "make_planner",
    "planner_class",
]


_REGISTRY: dict[str, type[TreePlanner]] = {
    "risk_rrt": RiskRRT,
    "bi_risk_rrt": BiRiskRRT,
    "multi_risk_rrt": MultiRiskRRT,
    "nmr_rrt": NMRRRT,
    "namr_rrt": NAMRRRT,
}

#: Registry names, in the paper's order.
PLANNER_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def planner_class(name: str) -> type[TreePlanner]:
    """The planner class registered as ``name``."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown planner name {name!r}; valid names: {list(PLANNER_NAMES)}")
    return _REGISTRY[name]


def config_class(name: str) -> type[RiskRRTConfig]:
    """The parameter dataclass of planner ``name``."""
    return planner_class(name).config_class


def make_planner(
    name: str,
    occupancy_map: OccupancyMap,
    robot: RobotModel | None = None,
    heuristic: RegionHeuristic | None = None,
    config: RiskRRTConfig | Mapping[str, Any] | None = None,
    rng: np.random.Generator | int | None = None,
    crowd_config: CrowdConfig | None = None,
    risk_config: RiskConfig | None = None,
    crowd: CrowdPredictor | None = None,
) -> TreePlanner:
    """Build planner ``name`` (one of :data:`PLANNER_NAMES`).

    Args:
        name: registry name.
        occupancy_map: the static map.
        robot: limits and footprint (default ``RobotModel()``).
        heuristic: region source; required by ``nmr_rrt`` and ``namr_rrt`` (e.g.
            :class:`plugin.guidance.heuristic.NeuralHeuristic`, or :class:`plugin.guidance.standin.ShortestPathHeuristic`).
        config: the planner's dataclass, or a mapping of some of its fields (e.g. a loaded
            ``conf/planner/<name>.yaml`` as Hydra composes it); None for the defaults.
        rng: generator or seed for every random draw (default seed 0, so runs are reproducible).
        crowd_config, risk_config: crowd tracker / risk model parameters (defaults when None).
        crowd: the crowd predictor (:class:`plugin.interfaces.CrowdPredictor`: an oracle, a
            learned model); None = a :class:`plugin.world.crowd.CrowdTracker` with ``crowd_config``.

    Raises:
        ValueError: unknown name (valid names listed), unknown or out-of-range config fields
            (named), a config of another planner, a missing heuristic.
        TypeError: wrong argument types.
    """
    cls = planner_class(name)
    if not isinstance(occupancy_map, OccupancyMap):
        raise TypeError(f"occupancy_map must be an OccupancyMap, got {type(occupancy_map).__name__}")
    robot = RobotModel() if robot is None else robot
    if not isinstance(robot, RobotModel):
        raise TypeError(f"robot must be a RobotModel, got {type(robot).__name__}")
    if config is None:
        cfg = cls.config_class()
    elif isinstance(config, RiskRRTConfig):
        if type(config) is not cls.config_class:
            raise ValueError(f"config for {name!r} must be a {cls.config_class.__name__}, got {type(config).__name__}")
        cfg = config
    elif isinstance(config, Mapping):
        cfg = config_from_mapping(cls.config_class, config)
    else:
        raise TypeError(f"config must be None, a mapping or a {cls.config_class.__name__}, got {type(config).__name__}")
    neural = issubclass(cls, NeuralPlanner)
    if neural and heuristic is None:
        raise ValueError(f"planner {name!r} needs a heuristic (a RegionHeuristic); got None")
    if heuristic is not None and not isinstance(heuristic, RegionHeuristic):
        raise TypeError(f"heuristic must implement RegionHeuristic, got {type(heuristic).__name__}")
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)):
            raise TypeError(f"rng must be a numpy Generator or an integer seed, got {type(rng).__name__}")
        rng = np.random.default_rng(int(rng))
    if neural:
        assert heuristic is not None and issubclass(cls, NeuralPlanner) and isinstance(cfg, NeuralConfig)
        return cls(
            occupancy_map, robot, cfg, rng, heuristic, crowd_config=crowd_config, risk_config=risk_config, crowd=crowd
        )
    return cls(occupancy_map, robot, cfg, rng, crowd_config=crowd_config, risk_config=risk_config, crowd=crowd)
