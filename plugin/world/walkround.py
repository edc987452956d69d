"""Predicted walks round obstacles: a person keeps their heading and, where a block stands in it,
walks the shortest way round to where their line comes out on its far side.

This is the ``model: walk_round`` predictor of :class:`plugin.world.crowd.CrowdTracker`. People
in a room full of blocks do not walk into a block, and they rarely slide along its face as
``map_aware`` predicts: they pass it by the nearer side and carry on where they were going. The
person's goal is unknown, so the line of their current velocity stands for it:

1. the straight line from the person along their velocity is tested every :data:`RAY_STEP_M`
   against the map (a disc of the person's radius, :meth:`OccupancyMap.is_free_m`; points off the
   map count as clear: the person walks off it);
2. no block within the look-ahead: they walk straight on (constant velocity);
3. a block: from the last clear point before it (``a``) to the first clear point behind it
   (``b``, searched up to ``exit_search_m`` beyond the look-ahead) they walk the shortest way round
   on a coarse grid (``spacing`` m, nodes with the person's radius free: :func:`cost_to_go` /
   :func:`descend` of :mod:`plugin.world.geodesic`; the node route shortened by line of sight,
   joined straight to ``a`` and ``b``), then straight on along their line, at their estimated
   speed throughout;
4. no clear point behind the block within reach, or a way round longer than ``max_ratio`` times
   the straight distance plus ``slack_m``: the person is not covered and stays at constant
   velocity (:meth:`WalkRound.predict` says which).

Routes are memoised per (``a`` node, ``b`` node), the passable node nearest a point within 2
nodes. A person who walks on changes their node pair now and then, and each new pair costs a
descent and a shortening: in a 60-cycle closed loop with 20 people, 332 of 572 queries missed
(docs/planners.md, "The cycle with the walk-round prediction").
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from plugin.world.geodesic import cost_to_go, descend, shortcut
from plugin.world.occupancy import OccupancyMap

#: metres between the tested points of a person's line
RAY_STEP_M = 0.2
#: routes kept in the memo, and at most as many cost-to-go fields (one per target node) ...
ROUTE_MEMO = 256
#: ... within this many bytes (a 16 m map's 0.4 m grid: 13 KB a field; 100 m: 0.5 MB)
FIELD_MEMO_BYTES = 32 << 20


def _nearest_within(passable: np.ndarray, reach: int) -> np.ndarray:
    """``(R, C, 2)`` int ``(row, col)`` of the passable cell nearest each cell within ``reach``
    cells (the first of equally near ones in row-major offset order), ``-1`` where none is."""
    rows, cols = passable.shape
    best = np.full((rows, cols), np.inf)
    out = np.full((rows, cols, 2), -1, dtype=np.int64)
    r_idx, c_idx = np.indices((rows, cols))
    offsets = [(dr, dc) for dr in range(-reach, reach + 1) for dc in range(-reach, reach + 1)]
    for dr, dc in sorted(offsets, key=lambda o: o[0] ** 2 + o[1] ** 2):
        rr, cc = r_idx + dr, c_idx + dc
        inside = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        ok = inside & passable[np.clip(rr, 0, rows - 1), np.clip(cc, 0, cols - 1)]
        take = ok & (dr * dr + dc * dc < best)
        best[take] = dr * dr + dc * dc
        out[take, 0], out[take, 1] = rr[take], cc[take]
    return out


class WalkRound:
    """Shortest walks round the blocks in people's way on one map (module docstring).

    Args:
        occupancy_map: the static map.
        radius: a person's disc radius, m (routes keep it from obstacles).
        spacing: coarse route grid spacing, m.
        exit_search_m: how far beyond the look-ahead a line is followed to find the block's far side, m.
        max_ratio, slack_m: a way round longer than ``max_ratio * |b - a| + slack_m`` is not predicted.
    """

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        radius: float,
        spacing: float = 0.4,
        exit_search_m: float = 6.0,
        max_ratio: float = 3.0,
        slack_m: float = 4.0,
    ) -> None:
        self._map = occupancy_map
        self.radius = float(radius)
        self.spacing = float(spacing)
        self.exit_search_m = float(exit_search_m)
        self.max_ratio = float(max_ratio)
        self.slack_m = float(slack_m)
        x_min, x_max, y_min, y_max = occupancy_map.bounds_m
        self._bounds = (x_min, x_max, y_min, y_max)
        cols = int(np.floor((x_max - x_min) / spacing))
        rows = int(np.floor((y_max - y_min) / spacing))
        xs = x_min + spacing * (np.arange(cols) + 0.5)
        ys = y_max - spacing * (np.arange(rows) + 0.5)  # row 0 at the top, like the map
        gx, gy = np.meshgrid(xs, ys)
        self._nodes = np.stack([gx, gy], axis=-1)  # (R, C, 2) metres
        self._passable = np.ascontiguousarray(occupancy_map.is_free_m(self._nodes, self.radius))
        self._nearest = _nearest_within(self._passable, 2)
        self._routes: OrderedDict[tuple[tuple[int, int], tuple[int, int]], np.ndarray | None] = OrderedDict()
        self._fields: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()  # cost-to-go per target node
        field_bytes = 8 * (rows + 2) * (cols + 2)  # a field is a view of its padded array
        self._max_fields = max(1, min(ROUTE_MEMO, FIELD_MEMO_BYTES // field_bytes))

    def forget_routes(self) -> None:
        """Empty the route and field memos (the next query for every way round searches afresh)."""
        self._routes.clear()
        self._fields.clear()

    def _blocked(self, pts: np.ndarray) -> np.ndarray:
        """``(...)`` bool: the point lies on the map and a person's disc there is not free."""
        x_min, x_max, y_min, y_max = self._bounds
        on = (pts[..., 0] >= x_min) & (pts[..., 0] < x_max) & (pts[..., 1] >= y_min) & (pts[..., 1] < y_max)
        return on & ~self._map.is_free_m(pts, self.radius)

    def _node(self, p: np.ndarray) -> tuple[int, int] | None:
        """``(col, row)`` of the passable node nearest ``p`` within 2 nodes (:attr:`_nearest`), or None."""
        x_min, _, _, y_max = self._bounds
        rows, cols = self._passable.shape
        c = int(np.floor((p[0] - x_min) / self.spacing))
        r = int(np.floor((y_max - p[1]) / self.spacing))
        if not (0 <= r < rows and 0 <= c < cols) or self._nearest[r, c, 0] < 0:
            return None
        return int(self._nearest[r, c, 1]), int(self._nearest[r, c, 0])

    def _route(self, na: tuple[int, int], nb: tuple[int, int]) -> np.ndarray | None:
        """``(K, 2)`` metres of the shortest node route from node ``na`` to node ``nb`` (``(col,
        row)``), shortened by line of sight, or None when unreachable (memoised)."""
        key = (na, nb)
        if key in self._routes:
            self._routes.move_to_end(key)
            return self._routes[key]
        field = self._fields.get(nb)
        if field is None:  # its own memo: the shared one (8 fields) would lose the planner's
            field = self._fields[nb] = cost_to_go(self._passable, nb, memo=False)
            if len(self._fields) > self._max_fields:
                self._fields.popitem(last=False)
        else:
            self._fields.move_to_end(nb)
        cells = descend(field, na)
        route = None
        if cells.shape[0]:
            route = shortcut(self._map, self._nodes[cells[:, 1], cells[:, 0]], self.radius, self.spacing / 2)
        self._routes[key] = route
        if len(self._routes) > ROUTE_MEMO:
            self._routes.popitem(last=False)
        return route

    def around(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """``(K, 2)`` metres of the shortest walk from ``a`` to ``b`` (``(2,)`` m, ends included)
        via the route between their nearest nodes, or None when there is none or it is longer than
        the limit (``max_ratio``, ``slack_m``)."""
        na, nb = self._node(a), self._node(b)
        if na is None or nb is None:
            return None
        route = self._route(na, nb)
        if route is None:
            return None
        path = np.vstack([a, route, b])
        length = float(np.hypot(*np.diff(path, axis=0).T).sum())
        if length > self.max_ratio * float(np.hypot(*(b - a))) + self.slack_m:
            return None
        return path

    def predict(self, start: np.ndarray, vel: np.ndarray, ahead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions after walking ``ahead`` seconds, straight on or round the block in the way.

        Args:
            start: ``(M, 2)`` metres.
            vel: ``(M, 2)`` m/s (zero: standing).
            ahead: ``(M, T)`` seconds, ascending per row.

        Returns:
            ``means (M, T, 2)`` metres and ``covered (M,)`` bool; rows not covered (a block without
            a predicted way round) are left at constant velocity (the tracker keeps them so).
        """
        start = np.asarray(start, dtype=np.float64).reshape(-1, 2)
        vel = np.asarray(vel, dtype=np.float64).reshape(-1, 2)
        means = start[:, None, :] + vel[:, None, :] * ahead[..., None]
        covered = np.ones(start.shape[0], dtype=bool)
        speed = np.hypot(vel[:, 0], vel[:, 1])
        moving = np.flatnonzero(speed > 0)
        if moving.size == 0 or ahead.shape[1] == 0:
            return means, covered
        reach = speed[moving] * ahead[moving, -1]  # (K,) metres walked by the last look-ahead
        far = reach + self.exit_search_m
        n = int(np.ceil(far.max() / RAY_STEP_M)) + 1
        s = np.arange(n) * RAY_STEP_M  # (n,) metres along the line
        unit = vel[moving] / speed[moving, None]
        pts = start[moving, None, :] + s[None, :, None] * unit[:, None, :]  # (K, n, 2)
        blocked = self._blocked(pts) & (s[None, :] <= far[:, None])
        hit = blocked & (s[None, :] <= reach[:, None] + self.radius)
        clear_from = np.argmax(~blocked, axis=1)  # a person grazing an obstacle now: from where they are clear
        for k in np.flatnonzero(hit.any(axis=1)):
            i = int(moving[k])
            c0 = int(clear_from[k])
            ahead_blocked = np.flatnonzero(blocked[k, c0:] & (s[c0:] <= reach[k] + self.radius))
            if ahead_blocked.size == 0:
                continue  # only the stretch they are leaving: straight on
            first = c0 + int(ahead_blocked[0])
            beyond = np.flatnonzero(~blocked[k, first:] & (s[first:] <= far[k]))
            if first == 0 or beyond.size == 0:
                covered[i] = False
                continue
            a, b = pts[k, first - 1], pts[k, first + int(beyond[0])]
            path = self.around(a, b)
            if path is None:
                covered[i] = False
                continue
            tail = b + unit[k] * (reach[k] + 1.0)  # then straight on along their line
            poly = np.vstack([start[i], path, tail])
            arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])
            walked = speed[i] * ahead[i]
            means[i, :, 0] = np.interp(walked, arc, poly[:, 0])
            means[i, :, 1] = np.interp(walked, arc, poly[:, 1])
        return means, covered
