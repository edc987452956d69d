"""Recorded walkers on a map their scene did not have: each stretch through an obstacle becomes a
walk around it.

The ETH/UCY scenes are open squares; the benchmark's maps are full of blocks. A recorded walker
whose path crosses a block is, by the issue's first rule (``obstacles: cut``), left out for that
stretch, so they vanish at one side of the block and step out of its other side as someone new:
no real person does that, and no robot can see it coming. ``obstacles: detour`` (the default)
keeps the walker instead: between the last clear point before a blocked stretch and the first
clear point after it they walk the shortest way round (a coarse-grid route with the walker's
clearance, shortened by line of sight), at their own recorded speed over that stretch, and the
rest of their track follows later by the extra time the detour takes. What cannot be walked round
within ``max_ratio`` times the straight distance (plus ``slack_m``) is cut as before. A track that
starts or ends inside an obstacle keeps that cut (the walker enters or leaves at the block's edge).

:class:`Detours` holds the route grid of one map and reroutes tracks; ``docs/crowds.md``
("Recorded crowds") gives the rule and the measured counts.
"""

from __future__ import annotations

import numpy as np

from bench.routes import CoarseRouter
from plugin.world.occupancy import OccupancyMap


def clear_knots(occ: OccupancyMap, xy: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Which knots of a track ``xy`` ``(N, 2)`` m keep a disc of ``radius`` m clear of obstacles and
    on the map, ``(N,)`` bool, and which segments between them do (both knots too), ``(N - 1,)``."""
    knot_ok = np.asarray(occ.is_free_m(xy, radius), dtype=np.bool_).reshape(-1)
    if knot_ok.size < 2:
        return knot_ok, np.zeros(0, dtype=bool)
    seg_ok = np.asarray(occ.segment_free_m(xy[:-1], xy[1:], radius), dtype=np.bool_).reshape(-1)
    return knot_ok, seg_ok & knot_ok[:-1] & knot_ok[1:]


def blocked_runs(knot_ok: np.ndarray, seg_ok: np.ndarray) -> list[tuple[int, int]]:
    """Maximal blocked stretches of a track as ``(a, b)`` knot pairs: knot ``a`` (or -1 when the
    track starts blocked) is the last clear knot before the stretch and ``b`` (or ``N`` when it ends
    blocked) the first clear knot after it.

    Args:
        knot_ok: ``(N,)`` bool, the knot is clear.
        seg_ok: ``(N - 1,)`` bool, the segment from knot ``k`` to ``k + 1`` is clear (and both knots).
    """
    n = knot_ok.size
    runs: list[tuple[int, int]] = []
    k = 0
    while k < n:
        if not knot_ok[k]:
            a = k - 1
            while k < n and not knot_ok[k]:
                k += 1
            runs.append((a, k))
        elif k + 1 < n and knot_ok[k + 1] and not seg_ok[k]:
            runs.append((k, k + 1))
            k += 1
        else:
            k += 1
    return runs


def _distinct(path: np.ndarray) -> np.ndarray:
    """``path`` ``(K, 2)`` without points that repeat the one before (its ends kept)."""
    legs = np.hypot(*np.diff(path, axis=0).T)
    keep = np.concatenate([[True], legs > 1e-9])
    if not keep[-1]:  # the end repeats the point before it: keep the end, drop that point
        keep[-1], keep[-2] = True, path.shape[0] == 2
    return path[keep]


class Detours:
    """Walks round obstacles for recorded walkers on one map.

    Args:
        occ: the map.
        radius: a walker's disc radius, m (the detour keeps at least this from obstacles).
        spacing: route grid spacing, m.
        margin: extra clearance of the route grid's nodes, m (with ``spacing`` 0.25 m, 0.1 m keeps
            every point between two nodes at least ``radius`` from obstacles; ``bench.routes``).
        max_ratio, slack_m: a detour longer than ``max_ratio * straight + slack_m`` metres is not
            walked (the stretch is cut instead).
        min_speed: a walker who stood or crept over the blocked stretch walks its detour at least
            this fast, m/s, or over the stretch's own duration, whichever is longer.
    """

    def __init__(
        self,
        occ: OccupancyMap,
        radius: float,
        spacing: float = 0.25,
        margin: float = 0.1,
        max_ratio: float = 3.0,
        slack_m: float = 4.0,
        min_speed: float = 0.5,
    ) -> None:
        self.occ = occ
        self.radius = float(radius)
        self.router = CoarseRouter(occ, self.radius + margin, spacing)
        self.max_ratio = float(max_ratio)
        self.slack_m = float(slack_m)
        self.min_speed = float(min_speed)
        rows, cols = np.nonzero(self.router.ok)
        self._cells = np.stack([rows, cols], axis=1)
        self._centres = self.router.nodes[rows, cols]  # (K, 2) metres of the clear nodes

    def _node_near(self, p: np.ndarray, reach: float = 1.0) -> tuple[int, int] | None:
        """The nearest clear node within ``reach`` metres whose straight line to ``p`` is clear."""
        if not self._centres.size:
            return None
        d = np.hypot(*(self._centres - p).T)
        near = np.flatnonzero(d <= reach)
        if not near.size:
            return None
        near = near[np.argsort(d[near], kind="stable")][:12]
        ok = self.occ.segment_free_m(np.repeat(p[None], near.size, 0), self._centres[near], self.radius)
        hit = np.flatnonzero(ok)
        return None if not hit.size else (int(self._cells[near[hit[0]], 0]), int(self._cells[near[hit[0]], 1]))

    def around(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """``(K, 2)`` metres of a clear walk from point ``a`` to point ``b`` (ends included), or None
        when none fits within the length limit."""
        limit = self.max_ratio * float(np.hypot(*(b - a))) + self.slack_m
        na, nb = self._node_near(a), self._node_near(b)
        if na is None or nb is None:
            return None
        nodes = self.router.local_route(na, nb, max_hops=int(limit / self.router.spacing) + 1)
        if nodes is None:
            return None
        path = _distinct(self.router.shorten(np.vstack([a, nodes, b])))
        if float(np.hypot(*np.diff(path, axis=0).T).sum()) > limit:
            return None
        return path

    def reroute(self, t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, int]:
        """A track with every blocked inner stretch replaced by a detour.

        Args:
            t: ``(N,)`` seconds, ascending.
            xy: ``(N, 2)`` metres.

        Returns:
            ``(t', xy', detoured, failed)``: the new track (knots after a detour later by the time
            it adds; blocked stretches that could not be walked round, and blocked ends, are kept
            as they were, for the caller to cut), the number of stretches walked round and the
            number that could not be.
        """
        runs = [(a, b) for a, b in blocked_runs(*clear_knots(self.occ, xy, self.radius)) if a >= 0 and b < t.size]
        if not runs:
            return t, xy, 0, 0
        times: list[np.ndarray] = []
        points: list[np.ndarray] = []
        shift = 0.0
        done = failed = 0
        prev = 0  # first knot not yet copied
        for a, b in runs:
            times.append(t[prev : a + 1] + shift)
            points.append(xy[prev : a + 1])
            path = self.around(xy[a], xy[b])
            if path is None:  # keep the blocked stretch: the caller cuts it
                failed += 1
                times.append(t[a + 1 : b] + shift)
                points.append(xy[a + 1 : b])
                prev = b
                continue
            span = float(t[b] - t[a])
            walked = float(np.hypot(*np.diff(xy[a : b + 1], axis=0).T).sum())
            legs = np.hypot(*np.diff(path, axis=0).T)
            speed = max(walked / span if span > 0 else 0.0, self.min_speed)
            duration = max(float(legs.sum()) / speed, span)
            along = np.cumsum(legs) / max(float(legs.sum()), 1e-12)
            times.append(t[a] + shift + duration * along[:-1])  # inner detour points (b follows)
            points.append(path[1:-1])
            shift += duration - span
            done += 1
            prev = b
        times.append(t[prev:] + shift)
        points.append(xy[prev:])
        return np.concatenate(times), np.concatenate(points), done, failed
