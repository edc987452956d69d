"""NAMR-RRT planner plugin: numpy + onnxruntime (+ opencv for map files and pictures), never torch.

Downstream planners install and import only this package.
"""

from plugin.features import FEATURE_SCHEMA_VERSION, featurise, sample_points
from plugin.heuristic import NeuralHeuristic, OnnxRegionModel

# world model
from plugin.crowd import CrowdConfig, CrowdTracker
from plugin.occupancy import OccupancyMap
from plugin.risk import RiskConfig, RiskModel
from plugin.robot import RobotModel
from plugin.scenarios import make_crowd, make_scenario, make_scenario_map
from plugin.trajectories import TrajectoryCrowd, load_eth_ucy

__all__ = ["FEATURE_SCHEMA_VERSION", "NeuralHeuristic", "OnnxRegionModel", "featurise", "sample_points"]
__all__ += [
    "CrowdConfig",
    "CrowdTracker",
    "OccupancyMap",
    "RiskConfig",
    "RiskModel",
    "RobotModel",
    "TrajectoryCrowd",
    "load_eth_ucy",
    "make_crowd",
    "make_scenario",
    "make_scenario_map",
]

# planners
from plugin.planners import PLANNER_NAMES, make_planner  # noqa: E402
from plugin.standin import ShortestPathHeuristic  # noqa: E402

__all__ += ["PLANNER_NAMES", "ShortestPathHeuristic", "make_planner"]

# episode simulator (the benchmark itself is plugin.bench)
from plugin.sim import EpisodeResult, Outcome, SimConfig, run_episode  # noqa: E402

__all__ += ["EpisodeResult", "Outcome", "SimConfig", "run_episode"]
