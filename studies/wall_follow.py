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
        h = float(occupancy_map.resolution)
        self._probe = np.array([[0.0, 0.0], [h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]])

    def _field(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance ``(K,)`` m (:meth:`OccupancyMap.distance_m`, 0 off the map) and its unit gradient
        ``(K, 2)`` away from obstacles (central differences one cell apart; zero where flat) at
        ``xy`` ``(K, 2)`` m."""
        d = self.map.distance_m(xy[:, None, :] + self._probe)  # (K, 5)
        g = np.stack([d[:, 1] - d[:, 2], d[:, 3] - d[:, 4]], axis=1)
        norm = np.hypot(g[:, 0], g[:, 1])
        return d[:, 0], np.where((norm > 1e-9)[:, None], g / np.maximum(norm, 1e-9)[:, None], 0.0)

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

    def walk(self, start: np.ndarray, vel: np.ndarray, times: np.ndarray) -> np.ndarray:
        """``(K, T, 2)`` m: the level-line walks from ``start`` ``(K, 2)`` m at the speed and in the
        sense of ``vel`` ``(K, 2)`` m/s, ``times`` ``(T,)`` s ahead (ascending, >= 0).

        Each substep (at most :data:`SUBSTEP_S`) moves along the level line's tangent, turned toward
        the current heading, plus :data:`KEEP_GAIN` times the distance lost or gained since the
        start along the gradient, normalised, at the walking speed.
        """
        p = np.array(start, dtype=np.float64)
        speed = np.hypot(vel[:, 0], vel[:, 1])
        u = vel / np.maximum(speed, 1e-9)[:, None]
        keep, _ = self._field(p)
        out = np.empty((p.shape[0], len(times), 2))
        done = 0.0
        for j, t in enumerate(times):
            n_sub = int(np.ceil(max(t - done, 0.0) / SUBSTEP_S - 1e-9))
            for _ in range(n_sub):
                d, g = self._field(p)
                tangent = np.stack([-g[:, 1], g[:, 0]], axis=1)
                tangent *= np.where((tangent * u).sum(axis=1) >= 0.0, 1.0, -1.0)[:, None]
                direction = tangent + KEEP_GAIN * (keep - d)[:, None] * g
                norm = np.hypot(direction[:, 0], direction[:, 1])
                u = np.where((norm < 1e-9)[:, None], u, direction / np.maximum(norm, 1e-9)[:, None])  # flat: on
                p = p + (speed * (t - done) / n_sub)[:, None] * u
            done = max(done, t)
            out[:, j] = p
        return out
