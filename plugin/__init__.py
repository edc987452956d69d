"""NAMR-RRT planner plugin: numpy + onnxruntime (+ opencv for map files and pictures), never torch.

Downstream planners install and import only this package.
"""

from plugin.features import FEATURE_SCHEMA_VERSION, featurise, sample_points
from plugin.heuristic import NeuralHeuristic, OnnxRegionModel

__all__ = ["FEATURE_SCHEMA_VERSION", "NeuralHeuristic", "OnnxRegionModel", "featurise", "sample_points"]
