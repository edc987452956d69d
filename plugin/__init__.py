"""NAMR-RRT planner plugin: numpy + onnxruntime (+ opencv for map files and pictures), never torch.

Downstream planners install and import only this package. Names are loaded lazily (PEP 562), so
``import plugin.features`` (as every datagen worker does) does not pull in onnxruntime or the
planners.

Front door::

    import plugin
    occ = plugin.OccupancyMap.from_ros_yaml("map.yaml")
    heuristic = plugin.NeuralHeuristic(plugin.OnnxRegionModel("checkpoints/namr_pointnet2.onnx"), occ)
    planner = plugin.make_planner("namr_rrt", occ, heuristic=heuristic, rng=0)
    planner.reset(start_pose, goal_xy)
    result = planner.step(now, robot_pose, pedestrians)   # -> plugin.StepResult
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # shared featurisation
    "FEATURE_SCHEMA_VERSION": "plugin.features",
    "featurise": "plugin.features",
    "sample_points": "plugin.features",
    # contracts
    "Status": "plugin.interfaces",
    "StepResult": "plugin.interfaces",
    "RegionResult": "plugin.interfaces",
    "RegionHeuristic": "plugin.interfaces",
    "PositionSampler": "plugin.interfaces",
    # neural heuristic
    "NeuralHeuristic": "plugin.heuristic",
    "OnnxRegionModel": "plugin.heuristic",
    # world model
    "CrowdConfig": "plugin.crowd",
    "CrowdTracker": "plugin.crowd",
    "OccupancyMap": "plugin.occupancy",
    "RiskConfig": "plugin.risk",
    "RiskModel": "plugin.risk",
    "RobotModel": "plugin.robot",
    "make_crowd": "plugin.scenarios",
    "make_scenario": "plugin.scenarios",
    "make_scenario_map": "plugin.scenarios",
    "TrajectoryCrowd": "plugin.trajectories",
    "load_eth_ucy": "plugin.trajectories",
    # planners
    "PLANNER_NAMES": "plugin.planners",
    "make_planner": "plugin.planners",
    "ShortestPathHeuristic": "plugin.standin",
    # episode simulator (the benchmark itself is plugin.bench)
    "EpisodeResult": "plugin.sim",
    "Outcome": "plugin.sim",
    "SimConfig": "plugin.sim",
    "run_episode": "plugin.sim",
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
    from plugin.crowd import CrowdConfig, CrowdTracker
    from plugin.features import FEATURE_SCHEMA_VERSION, featurise, sample_points
    from plugin.heuristic import NeuralHeuristic, OnnxRegionModel
    from plugin.interfaces import PositionSampler, RegionHeuristic, RegionResult, Status, StepResult
    from plugin.occupancy import OccupancyMap
    from plugin.planners import PLANNER_NAMES, make_planner
    from plugin.risk import RiskConfig, RiskModel
    from plugin.robot import RobotModel
    from plugin.scenarios import make_crowd, make_scenario, make_scenario_map
    from plugin.sim import EpisodeResult, Outcome, SimConfig, run_episode
    from plugin.standin import ShortestPathHeuristic
    from plugin.trajectories import TrajectoryCrowd, load_eth_ucy
