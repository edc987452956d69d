"""The second predicted path of :mod:`studies.corner_turns`: a person who walks along an obstacle
walks on round its corner, at the distance they keep from it.

People who walk round a block keep close to it and turn at its corner: the shortest way round
hugs it (docs/crowds.md: the recorded walkers' detours keep 0.4 m from obstacles, as people in a
building pass a shelf's end). Their velocity says nothing of the turn until it has begun, so a
predictor that extends it (constant velocity, ``walk_round``) puts them straight on past the
corner. This path is the other guess: the person follows the level line of the map's distance
field they are on (a circle of that radius round a convex corner) at their walking speed.

A person qualifies when their centre is within ``reach`` m of an obstacle (and on the map), they
walk at least ``stop_speed``, and their velocity lies within 30 degrees of the wall's direction
(:data:`PARALLEL_COS`): one who walks at the wall is ``walk_round``'s case, not this one.

It was tried as a second predicted row per such person in the planners' tracker
(``CrowdConfig.wall_follow``) and not adopted: docs/results/wall_follow (the patch is there).
"""

from __future__ import annotations

import numpy as np

from plugin.world.occupancy import OccupancyMap

__all__ = ["KEEP_GAIN", "PARALLEL_COS", "SUBSTEP_S", "WallFollow"]

#: |cos| of the angle between a person's velocity and the distance field's gradient at most this
#: (their heading within 30 degrees of the wall's direction) for the second path
PARALLEL_COS = 0.5
#: 1/m: the path steers back toward the kept distance by this much per metre off it
KEEP_GAIN = 2.0
#: s: the walk is integrated in steps of at most this
SUBSTEP_S = 0.2


class WallFollow:
    """Level-line walks on one map's distance field.

    Args:
        occupancy_map: the static map (its bilinear distance field, :meth:`OccupancyMap.distance_m`).
        reach: a person farther than this from every obstacle gets no second path, m (> 0).
    """

    def __init__(self, occupancy_map: OccupancyMap, reach: float) -> None:
        if not reach > 0.0:
            raise ValueError(f"reach must be > 0 m, got {reach}")
        self.map = occupancy_map
        self.reach = float(reach)
        field = occupancy_map.distance_field_m
        self._shape = field.shape
        self._flat = np.asarray(field, dtype=np.float64).reshape(-1)
        self._res = float(occupancy_map.resolution)
        self._origin = (float(occupancy_map.origin[0]), float(occupancy_map.origin[1]))

    def _field(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance ``(K,)`` m and unit gradient ``(K, 2)`` (away from obstacles; zero where flat or
        off the map) at ``xy`` ``(K, 2)`` m: the bilinear field of :meth:`OccupancyMap.distance_m`
        (0 off the map) and its derivative inside the cell."""
        h, w = self._shape
        gx = (xy[:, 0] - self._origin[0]) / self._res - 0.5
        gy = h - 0.5 - (xy[:, 1] - self._origin[1]) / self._res
        inside = (gx >= -0.5) & (gx < w - 0.5) & (gy >= -0.5) & (gy < h - 0.5)
        gx = np.minimum(np.maximum(gx, 0.0), w - 1.0)
        gy = np.minimum(np.maximum(gy, 0.0), h - 1.0)
        x0 = np.minimum(gx.astype(np.int64), max(w - 2, 0))
        y0 = np.minimum(gy.astype(np.int64), max(h - 2, 0))
        fx, fy = gx - x0, gy - y0
        i00 = y0 * w + x0
        dx, dy = (1 if w > 1 else 0), (w if h > 1 else 0)
        f = self._flat
        f00, f01, f10, f11 = f[i00], f[i00 + dx], f[i00 + dy], f[i00 + dx + dy]  # f10: the row below
        d = (f00 * (1.0 - fx) + f01 * fx) * (1.0 - fy) + (f10 * (1.0 - fx) + f11 * fx) * fy
        d_col = (f01 - f00) * (1.0 - fy) + (f11 - f10) * fy
        d_row = (f10 - f00) * (1.0 - fx) + (f11 - f01) * fx
        g = np.stack([d_col, -d_row], axis=1)  # world x = column, world y = minus row
        norm = np.hypot(g[:, 0], g[:, 1])
        ok = inside & (norm > 1e-9)
        g = g / np.where(ok, norm, 1.0)[:, None] * ok[:, None]
        return np.where(inside, d, 0.0), g

    def select(self, positions: np.ndarray, velocities: np.ndarray, stop_speed: float) -> np.ndarray:
        """``(M,)`` bool: who gets a second path (see the module docstring), from their positions
        and velocities ``(M, 2)`` m, m/s."""
        if positions.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        d, g = self._field(positions)
        speed = np.hypot(velocities[:, 0], velocities[:, 1])
        cos = np.abs((velocities * g).sum(axis=1)) / np.maximum(speed, 1e-9)
        has_wall = np.hypot(g[:, 0], g[:, 1]) > 0.5
        return (d > 0.0) & (d <= self.reach) & has_wall & (speed >= max(stop_speed, 1e-9)) & (cos <= PARALLEL_COS)

    def walk(self, start: np.ndarray, vel: np.ndarray, ahead: np.ndarray) -> np.ndarray:
        """``(K, T, 2)`` m: the level-line walks from ``start`` ``(K, 2)`` m at the speed and in the
        sense of ``vel`` ``(K, 2)`` m/s, after ``ahead`` ``(K, T)`` s (ascending per row).

        Each substep moves along the level line's tangent (turned toward the current heading)
        plus :data:`KEEP_GAIN` times the distance lost or gained since the start along the
        gradient, normalised, at the walking speed.
        """
        k_n, t_n = ahead.shape
        out = np.empty((k_n, t_n, 2))
        if k_n == 0 or t_n == 0:
            return out
        p = np.array(start, dtype=np.float64)
        speed = np.hypot(vel[:, 0], vel[:, 1])
        u = vel / np.maximum(speed, 1e-9)[:, None]
        keep, _ = self._field(p)
        done = np.zeros(k_n)
        for j in range(t_n):
            left = ahead[:, j] - done
            n_sub = np.ceil(np.maximum(left, 0.0) / SUBSTEP_S - 1e-9)  # substeps per person
            for sub in range(int(n_sub.max(initial=0.0))):
                step = np.where(sub < n_sub, np.minimum(left, SUBSTEP_S), 0.0)
                d, g = self._field(p)
                tangent = np.stack([-g[:, 1], g[:, 0]], axis=1)
                tangent *= np.where((tangent * u).sum(axis=1) >= 0.0, 1.0, -1.0)[:, None]
                direction = tangent + KEEP_GAIN * (keep - d)[:, None] * g
                norm = np.hypot(direction[:, 0], direction[:, 1])
                flat = norm < 1e-9  # no gradient (far from everything): straight on
                direction = np.where(flat[:, None], u, direction / np.maximum(norm, 1e-9)[:, None])
                p = p + (speed * step)[:, None] * direction
                u = np.where((step > 0.0)[:, None], direction, u)
                left = left - step
            done = ahead[:, j].copy()
            out[:, j] = p
        return out
