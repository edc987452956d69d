"""A deterministic stand-in for the neural heuristic: the region is a band around a shortest path.

:class:`ShortestPathHeuristic` implements :class:`plugin.interfaces.RegionHeuristic` without any
network, so the NMR-RRT / NAMR-RRT planners can be tested and benchmarked alone. It computes the
octile cost-to-go to the goal once per goal (Dijkstra over the grid inflated by the robot radius,
8-connected, no corner cutting) and, for each query, walks down it from the query point:

* ``region``: every inflated-free cell centre within ``band_m`` of that path (capped at
  ``max_points``, thinned deterministically);
* ``waypoints``: path cells every ``waypoint_spacing_m`` metres, the goal last;
* ``request`` stores the query and ``poll`` computes and returns it (results appear at the next
  poll, deterministically), ``close`` makes later calls raise ``RuntimeError``.
"""

from __future__ import annotations

import cv2
import numpy as np

from plugin.interfaces import RegionResult
from plugin.world.occupancy import OccupancyMap
from plugin.world.geodesic import cost_to_go, descend, inflated_free, nearest_cell

__all__ = ["ShortestPathHeuristic"]


class ShortestPathHeuristic:
    """Stand-in :class:`plugin.interfaces.RegionHeuristic` built from a shortest path on the map.

    Args:
        occupancy_map: the static map.
        robot_radius: metres; cells with less clearance are impassable.
        band_m: half-width of the region band around the path, metres (> 0).
        waypoint_spacing_m: distance between consecutive waypoints along the path, metres (> 0).
        max_points: cap on the region size (>= 1).
    """

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        robot_radius: float,
        band_m: float = 0.54,
        waypoint_spacing_m: float = 1.0,
        max_points: int = 2048,
    ) -> None:
        if not band_m > 0:
            raise ValueError(f"band_m must be > 0, got {band_m}")
        if not waypoint_spacing_m > 0:
            raise ValueError(f"waypoint_spacing_m must be > 0, got {waypoint_spacing_m}")
        if max_points < 1:
            raise ValueError(f"max_points must be >= 1, got {max_points}")
        self.map = occupancy_map
        self.passable = inflated_free(occupancy_map, robot_radius)
        self.band_px = band_m / occupancy_map.resolution
        self.spacing_px = waypoint_spacing_m / occupancy_map.resolution
        self.max_points = int(max_points)
        self._goal_cell: tuple[int, int] | None = None
        self._cost: np.ndarray | None = None
        self._pending: tuple[np.ndarray, np.ndarray] | None = None
        self._closed = False
        self.calls = 0

    def stats(self) -> dict[str, float]:
        """``network_passes``: regions computed (``infer`` calls; the stand-in's counterpart of the
        network's passes, :class:`plugin.interfaces.HeuristicStats`)."""
        return {"network_passes": float(self.calls)}

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("ShortestPathHeuristic is closed")

    def infer(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> RegionResult:
        """Region and waypoints from ``from_xy`` to ``goal_xy`` (both ``(2,)`` metres)."""
        self._check_open()
        from_xy = np.asarray(from_xy, float).reshape(2)
        goal_xy = np.asarray(goal_xy, float).reshape(2)
        self.calls += 1
        goal_cell = nearest_cell(self.passable, self.map, goal_xy, reach=10)
        empty = RegionResult(np.zeros((0, 2)), goal_xy[None, :].copy(), False, 1, from_xy, goal_xy)
        if goal_cell is None:
            return empty
        if goal_cell != self._goal_cell:
            self._cost = cost_to_go(self.passable, goal_cell)
            self._goal_cell = goal_cell
        assert self._cost is not None
        start = nearest_cell(np.isfinite(self._cost), self.map, from_xy, reach=10)
        if start is None:
            return empty
        path = descend(self._cost, start)
        mask = np.ones(self.passable.shape, np.uint8)
        mask[path[:, 1], path[:, 0]] = 0
        near = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) <= self.band_px
        rows, cols = np.nonzero(near & self.passable)
        cells = np.stack([cols, rows], axis=1)
        if cells.shape[0] > self.max_points:
            cells = cells[np.linspace(0, cells.shape[0] - 1, self.max_points).astype(np.int64)]
        steps = np.hypot(*np.diff(path, axis=0).T) if path.shape[0] > 1 else np.zeros(0)
        arclen = np.concatenate([[0.0], np.cumsum(steps)])
        marks = np.arange(self.spacing_px, arclen[-1], self.spacing_px)
        idx = np.searchsorted(arclen, marks)
        waypoints = np.concatenate([self.map.grid_to_world(path[idx].astype(float)), goal_xy[None, :]])
        return RegionResult(
            region=self.map.grid_to_world(cells.astype(float)),
            waypoints=waypoints,
            connected=True,
            iterations=1,
            from_xy=from_xy,
            goal_xy=goal_xy,
        )

    def request(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> None:
        """Queue a query; the next :meth:`poll` answers it (a newer request replaces a pending one)."""
        self._check_open()
        self._pending = (np.asarray(from_xy, float).copy(), np.asarray(goal_xy, float).copy())

    def poll(self) -> RegionResult | None:
        """The answer to the pending request, or None when nothing is pending."""
        self._check_open()
        if self._pending is None:
            return None
        q, self._pending = self._pending, None
        return self.infer(*q)

    def close(self) -> None:
        """Later calls raise ``RuntimeError``."""
        self._closed = True
