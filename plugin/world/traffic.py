"""Where people walk: a decaying map of observed pedestrian presence (a simple map of dynamics).

People who do not see the robot walk into whatever stands on their way; short-horizon
prediction (:mod:`plugin.world.crowd`) says where each person will be in the next seconds, not
where people *tend* to walk. This map accumulates, per cell, the person-seconds observed there,
with exponential forgetting, from nothing but the robot's own observations (the positions passed
to ``step``). ``density`` is then the expected number of people per square metre at a place, the
"occupancy" layer of a map of dynamics (Kucner et al., "Probabilistic Mapping of Spatial Motion
Patterns for Mobile Robots", 2020). The planners may use it as a branch cost so the robot waits
and passes out of the people's lanes (``w_traffic`` in the planner config).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TrafficMap"]


class TrafficMap:
    """Decaying person-seconds per cell over a rectangle of the world.

    Args:
        bounds_m: ``(x_min, x_max, y_min, y_max)`` metres covered (``OccupancyMap.bounds_m``).
        cell_m: cell side, metres (> 0).
        half_life_s: seconds after which an observation counts half (> 0).
    """

    def __init__(self, bounds_m: tuple[float, float, float, float], cell_m: float = 0.5, half_life_s: float = 60.0) -> None:
        if not (math.isfinite(cell_m) and cell_m > 0):
            raise ValueError(f"cell_m must be > 0 metres, got {cell_m}")
        if not (math.isfinite(half_life_s) and half_life_s > 0):
            raise ValueError(f"half_life_s must be > 0 seconds, got {half_life_s}")
        x0, x1, y0, y1 = (float(v) for v in bounds_m)
        self.origin = np.array([x0, y0])
        self.cell_m = float(cell_m)
        self.half_life_s = float(half_life_s)
        self.shape = (max(1, math.ceil((y1 - y0) / cell_m)), max(1, math.ceil((x1 - x0) / cell_m)))
        self.reset()

    def reset(self) -> None:
        """Forget every observation (a new episode)."""
        self._seconds = np.zeros(self.shape)  # decayed person-seconds per cell
        self._weight = 0.0  # decayed seconds observed (the normaliser)
        self._last: float | None = None
        self._smooth: np.ndarray | None = None

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ij = np.floor((np.asarray(xy, dtype=np.float64).reshape(-1, 2) - self.origin) / self.cell_m).astype(np.int64)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < self.shape[1]) & (ij[:, 1] >= 0) & (ij[:, 1] < self.shape[0])
        return ij[:, 1], ij[:, 0], inside

    def update(self, now: float, xy: np.ndarray) -> None:
        """Add one observation of the people at ``xy`` ``(M, 2)`` metres, made at ``now`` seconds.

        The observation stands for the time since the previous one (the first counts as none
        elapsed, so a map of one observation is all zeros until the next).
        """
        dt = 0.0 if self._last is None else max(0.0, float(now) - self._last)
        self._last = float(now)
        if dt <= 0.0:
            return
        keep = 0.5 ** (dt / self.half_life_s)
        self._seconds *= keep
        self._weight = self._weight * keep + dt
        rows, cols, inside = self._cells(xy)
        np.add.at(self._seconds, (rows[inside], cols[inside]), dt)
        self._smooth = None

    def density(self, xy: np.ndarray) -> np.ndarray:
        """``(K,)`` expected people per square metre at ``xy`` ``(K, 2)`` metres (0 off the map).

        The mean over the 3 x 3 cells around the query's cell of the time-averaged count of people
        per cell, divided by the cell area.
        """
        rows, cols, inside = self._cells(xy)
        out = np.zeros(rows.shape[0])
        if self._weight <= 0.0 or not inside.any():
            return out
        smooth = self._smooth
        if smooth is None:
            padded = np.pad(self._seconds, 1)
            h, w = self.shape
            box = np.zeros(self.shape)
            for i in range(3):
                for j in range(3):
                    box += padded[i : i + h, j : j + w]
            smooth = self._smooth = box / (9.0 * self._weight * self.cell_m * self.cell_m)
        out[inside] = smooth[rows[inside], cols[inside]]
        return out
