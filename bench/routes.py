"""The crowds' route network: anchor points of a map's free space and collision-free routes between them.

Anchors are drawn once per map (32 by default, none near the robot's start or goal, so nobody
stands there at t = 0); routes are a coarse-grid BFS, then shortened by line of sight. The network
is memoised per map (:func:`route_network`), so the crowds of later seeds cost little. Both the
replay crowds (:mod:`bench.replay`) and the social-force crowds (:mod:`bench.pedestrians`) walk it.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import cv2
import numpy as np

from bench.routespec import RouteSpec
from plugin.world.geodesic import shortcut
from plugin.world.occupancy import OccupancyMap

_SHORTCUT_WINDOW = 48  # route points searched ahead for a line-of-sight shortcut
_MOVES = ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def _shift(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``out[r, c] = a[r - dr, c - dc]``, False where that falls outside."""
    out = np.zeros_like(a)
    h, w = a.shape
    out[max(dr, 0) : h + min(dr, 0), max(dc, 0) : w + min(dc, 0)] = a[
        max(-dr, 0) : h + min(-dr, 0), max(-dc, 0) : w + min(-dc, 0)
    ]
    return out


class CoarseRouter:
    """Collision-free routes for a disc of ``clearance`` metres: 8-connected BFS on a coarse grid.

    Nodes are points ``spacing`` metres apart whose ``clearance`` disc is free; a diagonal move
    needs both side nodes. Two neighbouring nodes are both ``clearance`` from every obstacle point,
    so by the parallelogram law every point between them keeps at least
    ``sqrt(clearance^2 - spacing^2 / 2)`` (0.36 m for the defaults 0.4 m and 0.25 m). Routes are
    then shortened by line of sight (segments checked on the fine map).
    """

    def __init__(self, occ: OccupancyMap, clearance: float, spacing: float) -> None:
        self.occ = occ
        self.clearance = clearance
        self.spacing = spacing
        x_min, x_max, y_min, y_max = occ.bounds_m
        xs = np.arange(x_min + spacing / 2, x_max, spacing)
        ys = np.arange(y_max - spacing / 2, y_min, -spacing)  # row 0 at the top, like the grid
        gx, gy = np.meshgrid(xs, ys)
        self.nodes = np.stack([gx, gy], axis=-1)  # (R, C, 2) metres
        self.ok = occ.is_free_m(self.nodes, clearance)
        # per move (dr, dc): node (r, c) may be entered from (r - dr, c - dc); no corner cutting
        self._moves = []
        for dr, dc in _MOVES:
            allowed = self.ok & _shift(self.ok, dr, dc)
            if dr and dc:
                allowed &= _shift(self.ok, dr, 0) & _shift(self.ok, 0, dc)
            self._moves.append((dr, dc, allowed))
        self._fields: dict[tuple[int, int], np.ndarray] = {}

    def hops_to(self, target: tuple[int, int]) -> np.ndarray:
        """BFS hop count from every node to ``target`` (-1 where unreachable), wavefront in numpy."""
        if target in self._fields:
            return self._fields[target]
        dist = np.full(self.ok.shape, -1, dtype=np.int32)
        dist[target] = 0
        front = np.zeros(self.ok.shape, dtype=bool)
        front[target] = True
        hop = 0
        while front.any():
            hop += 1
            grow = np.zeros_like(front)
            for dr, dc, allowed in self._moves:
                grow |= _shift(front, dr, dc) & allowed
            front = grow & (dist < 0)
            dist[front] = hop
        self._fields[target] = dist
        return dist

    def local_route(self, start: tuple[int, int], goal: tuple[int, int], max_hops: int) -> np.ndarray | None:
        """``(K, 2)`` node centres (metres) of a fewest-hops route from node ``start`` to node ``goal``
        (ends included, not shortened), or None when ``goal`` is more than ``max_hops`` hops away or
        unreachable. The wavefront grows from ``goal`` and stops as soon as it reaches ``start``
        (no memo: for many short, different routes)."""
        if not (self.ok[start] and self.ok[goal]):
            return None
        dist = np.full(self.ok.shape, -1, dtype=np.int32)
        dist[goal] = 0
        front = np.zeros(self.ok.shape, dtype=bool)
        front[goal] = True
        hop = 0
        while dist[start] < 0:
            hop += 1
            if hop > max_hops or not front.any():
                return None
            grow = np.zeros_like(front)
            for dr, dc, allowed in self._moves:
                grow |= _shift(front, dr, dc) & allowed
            front = grow & (dist < 0)
            dist[front] = hop
        return np.array([self.nodes[rc] for rc in self._descend(dist, start)])

    def _descend(self, dist: np.ndarray, start: tuple[int, int]) -> list[tuple[int, int]]:
        """Node cells from ``start`` down the hop counts ``dist`` to its zero (straight moves first)."""
        cells = [start]
        r, c = start
        rows, cols = dist.shape
        while dist[r, c] > 0:
            for dr, dc in _MOVES:  # straight moves first
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols) or dist[nr, nc] != dist[r, c] - 1:
                    continue
                if dr and dc and not (self.ok[r + dr, c] and self.ok[r, c + dc]):
                    continue
                r, c = nr, nc
                break
            cells.append((r, c))
        return cells

    def route(self, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
        """``(K, 2)`` metres from node ``start`` to node ``goal`` (``(row, col)``), ends included."""
        dist = self.hops_to(goal)
        if dist[start] < 0:
            raise ValueError(f"node {goal} is not reachable from node {start}")
        return self.shorten(np.array([self.nodes[rc] for rc in self._descend(dist, start)]))

    def shorten(self, pts: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight shortcut: from each kept point jump to the farthest visible one.

        Segments are sampled every ``spacing / 2`` against the route clearance; between samples the
        clearance drops by at most ``spacing / 4`` (the distance field is 1-Lipschitz). Candidates
        are looked for among the next :data:`_SHORTCUT_WINDOW` route points.
        """
        return shortcut(self.occ, pts, self.clearance, self.spacing / 2, _SHORTCUT_WINDOW)


class RouteNetwork:
    """Anchor points of one map and the collision-free routes between them (memoised).

    Args:
        occ: the map.
        clearance: obstacle clearance of the routes, m.
        spacing: coarse grid spacing of the route search, m.
        num_anchors: number of anchors, >= 2.
        anchor_seed: seed of the anchor draw.
        keep_clear: ``(P, 2)`` metres no anchor may come within ``keep_out`` of.
        keep_out: metres.

    Raises:
        ValueError: fewer than two mutually reachable anchors fit on the map.
    """

    def __init__(
        self,
        occ: OccupancyMap,
        clearance: float,
        spacing: float,
        num_anchors: int,
        anchor_seed: int = 0,
        keep_clear: np.ndarray | None = None,
        keep_out: float = 0.0,
    ) -> None:
        self.router = CoarseRouter(occ, clearance, spacing)
        clear = np.zeros((0, 2)) if keep_clear is None else np.asarray(keep_clear, np.float64).reshape(-1, 2)
        ok = self.router.ok
        # the route graph's components are the 4-connected components of the passable nodes
        # (a diagonal move needs both side nodes, i.e. it is two 4-moves); use the largest
        count, labels = cv2.connectedComponents(ok.astype(np.uint8), connectivity=4)
        sizes = np.bincount(labels[ok], minlength=count) if ok.any() else np.zeros(1, np.int64)
        candidate = ok & (labels == int(np.argmax(sizes)))
        if clear.size:
            gap = np.hypot(*(self.router.nodes[..., None, :] - clear).transpose(3, 0, 1, 2))  # (R, C, P)
            candidate &= (gap > keep_out).all(axis=-1)
        rows, cols = np.nonzero(candidate)
        if rows.size < 2:
            raise ValueError("too little free space for the crowd's anchor points")
        rng = np.random.default_rng([int(anchor_seed), 0])
        pick = rng.choice(rows.size, size=min(num_anchors, rows.size), replace=False)
        self.anchor_nodes = [(int(rows[k]), int(cols[k])) for k in pick]
        self.anchors = np.array([self.router.nodes[n] for n in self.anchor_nodes])
        self._routes: dict[tuple[int, int], np.ndarray] = {}

    def route(self, i: int, j: int) -> np.ndarray:
        """``(K, 2)`` metres from anchor ``i`` to anchor ``j`` (read-only, memoised).

        Always searched from the lower to the higher index (and reversed for the other way), so
        the memo cannot make a route depend on which direction was asked for first.
        """
        if (i, j) not in self._routes:
            lo, hi = min(i, j), max(i, j)
            path = self.router.route(self.anchor_nodes[lo], self.anchor_nodes[hi])
            path.flags.writeable = False
            self._routes[lo, hi] = path
            self._routes[hi, lo] = path[::-1]
        return self._routes[i, j]


_NETWORKS: OrderedDict[tuple[object, ...], RouteNetwork] = OrderedDict()
_NETWORKS_LOCK = threading.Lock()
_NETWORKS_KEPT = 8


def clear_route_cache() -> None:
    """Forget the memoised route networks (for timing cold starts; results never depend on it)."""
    with _NETWORKS_LOCK:
        _NETWORKS.clear()


def route_network(occ: OccupancyMap, spec: RouteSpec, keep_clear: np.ndarray | None = None) -> RouteNetwork:
    """The :class:`RouteNetwork` of a map for ``spec``, shared between calls (the last few are kept).

    The network depends only on the map, the route fields of ``spec`` and ``keep_clear``, so every
    seed of a scenario reuses it; the cache changes no result.
    """
    clear = np.zeros((0, 2)) if keep_clear is None else np.asarray(keep_clear, np.float64).reshape(-1, 2)
    digest = hashlib.blake2b(np.packbits(occ.free).tobytes(), digest_size=16).hexdigest()
    key = (
        digest,
        occ.shape,
        occ.resolution,
        occ.origin,
        spec.clearance,
        spec.spacing,
        spec.num_anchors,
        spec.anchor_seed,
        spec.keep_out,
        clear.tobytes(),
    )
    with _NETWORKS_LOCK:
        if key in _NETWORKS:
            _NETWORKS.move_to_end(key)
            return _NETWORKS[key]
    network = RouteNetwork(occ, spec.clearance, spec.spacing, spec.num_anchors, spec.anchor_seed, clear, spec.keep_out)
    with _NETWORKS_LOCK:
        _NETWORKS[key] = network
        while len(_NETWORKS) > _NETWORKS_KEPT:
            _NETWORKS.popitem(last=False)
    return network
