"""Samplers for the planners' sampling slot: uniform, goal-biased and region samplers.

The neural guides (paper Algorithm 2) are in :mod:`plugin.guidance.neural`.

Every sampler implements :class:`plugin.interfaces.PositionSampler`: ``sample(rng) -> (2,)``
metres plus the hooks a guided sampler needs (``start`` at reset, ``begin_cycle`` once per
planning cycle, ``record_growth`` after each growth iteration); the neural guides also implement
:class:`plugin.interfaces.GuideIntrospection`. The planner calls the hooks on whatever fills its
slot and never tests which sampler it holds.
:class:`Sampler` gives the no-op hooks. The neural part is injected as a
:class:`plugin.interfaces.RegionHeuristic`; nothing here knows ONNX exists.

* :class:`UniformSampler`: uniform over the free cells whose clearance fits the robot disc.
* :class:`GoalBiasSampler`: the goal with probability ``goal_bias``, else another sampler.
* :class:`RegionSampler`: a region point plus Gaussian jitter.
The neural guides of NMR-RRT and NAMR-RRT are in :mod:`plugin.guidance.neural`.
"""

from __future__ import annotations

import numpy as np

from plugin.interfaces import PositionSampler
from plugin.world.occupancy import OccupancyMap

__all__ = ["GoalBiasSampler", "RegionSampler", "Sampler", "UniformSampler"]


class Sampler:
    """Base of the planners' samplers: the hooks of :class:`plugin.interfaces.PositionSampler` as
    no-ops; subclasses implement :meth:`sample` and the hooks they need (and, when they guide,
    :class:`plugin.interfaces.GuideIntrospection`)."""

    #: The last sample is for the root tree alone (see ``PositionSampler.for_root_tree``).
    for_root_tree: bool = False

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def start(self, from_xy: np.ndarray) -> None:
        """At reset, from the start position ``(2,)`` m."""

    def begin_cycle(self, robot_xy: np.ndarray, tree_xy: np.ndarray) -> bool:
        """Once per planning cycle, with the robot ``(2,)`` m and the root tree's nodes ``(n, 2)`` m
        (row 0 = root), before growth; True when it started a heuristic request."""
        return False

    def record_growth(self, new_xy: np.ndarray | None) -> None:
        """After each growth iteration: the new root-tree node ``(2,)`` m, or None."""


class UniformSampler(Sampler):
    """Uniform samples over the free area with clearance >= ``radius`` metres.

    A free cell is drawn uniformly, then a point uniformly inside it.

    Raises:
        ValueError: no cell has that clearance.
    """

    def __init__(self, occupancy_map: OccupancyMap, radius: float = 0.0) -> None:
        ok = occupancy_map.free & (occupancy_map.distance_field_m >= radius)
        # flat indices of the admissible cells (int32 where it fits: 4 bytes a cell on big maps)
        dtype = np.int32 if ok.size < 2**31 else np.int64
        self._cells = np.flatnonzero(ok).astype(dtype)
        if self._cells.size == 0:
            raise ValueError(f"no free cell has clearance >= radius={radius} m")
        self._map = occupancy_map
        self._width = ok.shape[1]
        self._half = 0.5 * occupancy_map.resolution

    @property
    def num_cells(self) -> int:
        """Number of admissible cells."""
        return int(self._cells.shape[0])

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        row, col = divmod(int(self._cells[rng.integers(self._cells.shape[0])]), self._width)
        c = self._map.grid_to_world(np.array([col, row], dtype=float))
        return c + rng.uniform(-self._half, self._half, size=2)


class GoalBiasSampler(Sampler):
    """The goal with probability ``goal_bias`` (in [0, 1]), else a draw from ``base``; the hooks
    are ``base``'s (the planner reads a guide's introspection from ``base`` itself)."""

    def __init__(self, base: PositionSampler, goal_xy: np.ndarray, goal_bias: float) -> None:
        if not 0.0 <= goal_bias <= 1.0:
            raise ValueError(f"goal_bias must be in [0, 1], got {goal_bias}")
        self.base = base
        self.goal = np.asarray(goal_xy, float).copy()
        self.goal_bias = float(goal_bias)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        self.for_root_tree = False
        if self.goal_bias > 0.0 and rng.random() < self.goal_bias:
            return self.goal.copy()
        out = self.base.sample(rng)
        self.for_root_tree = self.base.for_root_tree
        return out

    def start(self, from_xy: np.ndarray) -> None:
        self.base.start(from_xy)

    def begin_cycle(self, robot_xy: np.ndarray, tree_xy: np.ndarray) -> bool:
        return self.base.begin_cycle(robot_xy, tree_xy)

    def record_growth(self, new_xy: np.ndarray | None) -> None:
        self.base.record_growth(new_xy)


class RegionSampler:
    """A uniformly chosen region point plus ``N(0, jitter^2)`` noise per axis.

    Args:
        points: ``(P, 2)`` metres, P >= 1.
        jitter: standard deviation in metres, >= 0.
    """

    def __init__(self, points: np.ndarray, jitter: float) -> None:
        pts = np.asarray(points, float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0:
            raise ValueError(f"points must be a non-empty (P, 2) array, got shape {pts.shape}")
        if not jitter >= 0:
            raise ValueError(f"jitter must be >= 0 metres, got {jitter}")
        self.points = pts
        self.jitter = float(jitter)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        p = self.points[rng.integers(self.points.shape[0])]
        return p + rng.normal(0.0, self.jitter, size=2) if self.jitter > 0 else p.copy()
