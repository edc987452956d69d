"""NAMR-RRT planner plugin: numpy + onnxruntime + opencv (+ pyyaml), never torch, tqdm or matplotlib.

Downstream planners install and import only this package. Rooms (docs/ARCHITECTURE.md):
``plugin.world`` (map, robot, crowd prediction, risk), ``plugin.guidance`` (features, indices,
region, ONNX heuristic, samplers) and ``plugin.planners`` (tree, sub-trees, the five planners). Names are loaded lazily (PEP 562), so
``import plugin.guidance.features`` (as every datagen worker does) does not pull in onnxruntime or the
planners.

Front door::

    import plugin
    occ = plugin.OccupancyMap.from_ros_yaml("map.yaml")
    heuristic = plugin.NeuralHeuristic(plugin.OnnxRegionModel(plugin.MAP_AWARE_MODEL), occ)
    planner = plugin.make_planner("namr_rrt", occ, heuristic=heuristic, rng=0)
    planner.reset(start_pose, goal_xy)
    result = planner.step(now, robot_pose, pedestrians)   # -> plugin.StepResult
"""

from __future__ import annotations

import importlib

__version__ = "0.2.0"
from typing import TYPE_CHECKING, Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # shared featurisation
    "FEATURE_SCHEMA_VERSION": "plugin.guidance.features",
    "featurise": "plugin.guidance.features",
    "sample_points": "plugin.guidance.features",
    # contracts
    "Status": "plugin.interfaces",
    "StepResult": "plugin.interfaces",
    "CycleInfo": "plugin.interfaces",
    "RegionResult": "plugin.interfaces",
    "RegionHeuristic": "plugin.interfaces",
    "PositionSampler": "plugin.interfaces",
    "GuideIntrospection": "plugin.interfaces",
    "HeuristicStats": "plugin.interfaces",
    # neural heuristic
    "NeuralHeuristic": "plugin.guidance.heuristic",
    "OnnxRegionModel": "plugin.guidance.onnx_model",
    # world model
    "CrowdConfig": "plugin.world.crowd",
    "CrowdTracker": "plugin.world.crowd",
    "OccupancyMap": "plugin.world.occupancy",
    "RiskConfig": "plugin.world.risk",
    "RiskModel": "plugin.world.risk",
    "RobotModel": "plugin.world.robot",
    # planners
    "PLANNER_NAMES": "plugin.planners",
    "make_planner": "plugin.planners",
    "ShortestPathHeuristic": "plugin.guidance.standin",
    # shipped networks
    "PAPER_MODEL": "plugin.models",
    "MAP_AWARE_MODEL": "plugin.models",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'plugin' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # static checkers see the real names
    from plugin.world.crowd import CrowdConfig, CrowdTracker
    from plugin.guidance.features import FEATURE_SCHEMA_VERSION, featurise, sample_points
    from plugin.guidance.heuristic import NeuralHeuristic
    from plugin.guidance.onnx_model import OnnxRegionModel
    from plugin.interfaces import (
        CycleInfo,
        GuideIntrospection,
        HeuristicStats,
        PositionSampler,
        RegionHeuristic,
        RegionResult,
        Status,
        StepResult,
    )
    from plugin.world.occupancy import OccupancyMap
    from plugin.planners import PLANNER_NAMES, make_planner
    from plugin.world.risk import RiskConfig, RiskModel
    from plugin.world.robot import RobotModel
    from plugin.guidance.standin import ShortestPathHeuristic
    from plugin.models import MAP_AWARE_MODEL, PAPER_MODEL
