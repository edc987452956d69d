"""Position-space sub-trees of Multi-Risk-RRT / NAMR-RRT (paper Algorithms 3-4) and Bi-Risk-RRT's goal tree.

Sub-trees live in the static map only (pedestrians are transient; the root tree handles them):
their nodes are ``(x, y)`` metres in cells whose centre has clearance >= the robot radius, their
edges straight segments whose cells (sampled every half cell) all pass that test, a cheap lookup
in the inflated grid. A goal sub-tree rooted at the goal exists from the start.

* :class:`SubTreeForest` holds every sub-tree in one set of arrays (node positions, parent, tree
  label, alive flag) and implements ``multiSearch`` (Algorithm 3: a sample near exactly one
  sub-tree extends it, near several merges them, near none seeds a new one), the goal-tree RRT
  extension used by Bi-Risk-RRT, ``findClosestTree`` distances and ``Meet`` (a root-tree node
  within ``meet_radius`` of a sub-tree node, found through a coarse lookup grid). Its nodes are
  also kept in square buckets of side 1.01 ``connect_radius``, so the near nodes of a sample and
  (when the buckets around it prove it) its nearest node come from a few buckets instead of a
  scan of every node: the same nodes, distances and ties as the scan (issue 13).
* :class:`SubTreeGuide` is ``subTreeSample`` (Algorithm 4) as a state machine the planner's
  growth loop drives one ``Extend`` at a time: when the met sub-tree holds the goal, its nodes
  along the path to the goal are targets with up to ``omega`` tries each; otherwise each of its
  nodes is a target once. A target is deleted from its sub-tree once used.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from plugin.world.occupancy import OccupancyMap

__all__ = ["SearchAction", "SubTreeForest", "SubTreeGuide"]

_NEIGHBOURS = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)])


class SearchAction(enum.Enum):
    """What :meth:`SubTreeForest.multi_search` did with a sample."""

    EXTENDED = "extended"  #: the sample joined the one sub-tree near it
    MERGED = "merged"  #: the sample joined and merged several sub-trees near it
    SEEDED = "seeded"  #: no sub-tree near: the sample seeded a new sub-tree
    REJECTED = "rejected"  #: the sample is not free for the robot disc, or the forest is full


class SubTreeForest:
    """All position-space sub-trees of one planning problem.

    Args:
        occupancy_map: the static map.
        goal_xy: ``(2,)`` metres; node 0 is the goal, root of the goal sub-tree (label 0).
        robot_radius: metres; nodes and edges keep this clearance.
        connect_radius: metres; a sample is "near" a sub-tree when that sub-tree has a node within
            this distance joined to it by a free straight segment (see the module docstring).
        meet_radius: metres; ``Meet`` holds when a root-tree node is this close to a sub-tree node.
        max_nodes: cap on the number of nodes (dead ones included); samples beyond it are rejected.
    """

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        goal_xy: np.ndarray,
        robot_radius: float,
        connect_radius: float,
        meet_radius: float,
        max_nodes: int = 2000,
    ) -> None:
        if not connect_radius > 0 or not meet_radius > 0:
            raise ValueError(f"connect_radius and meet_radius must be > 0, got {connect_radius}, {meet_radius}")
        if max_nodes < 1:
            raise ValueError(f"max_nodes must be >= 1, got {max_nodes}")
        self.map = occupancy_map
        self.radius = float(robot_radius)
        self.connect_radius = float(connect_radius)
        self.meet_radius = float(meet_radius)
        self.max_nodes = int(max_nodes)
        self._pos = np.zeros((self.max_nodes, 2))
        self._parent = np.full(self.max_nodes, -1, dtype=np.int64)
        self._label = np.zeros(self.max_nodes, dtype=np.int64)
        self._alive = np.zeros(self.max_nodes, dtype=bool)
        self._n = 0
        self._next_label = 0
        x0, x1, y0, y1 = occupancy_map.bounds_m
        self._grid_origin = np.array([x0, y0])
        self._grid_x0, self._grid_y0 = float(x0), float(y0)
        self._grid_shape = (
            int(np.ceil((y1 - y0) / self.meet_radius)) + 1,
            int(np.ceil((x1 - x0) / self.meet_radius)) + 1,
        )
        self._grid = np.full(self._grid_shape, -1, dtype=np.int64)
        self._grid_max = np.array([self._grid_shape[1] - 1, self._grid_shape[0] - 1])
        self.merges = 0
        # free cells with clearance >= the robot radius, inside a border of blocked cells that every
        # point off the map is clamped onto (no bounds tests); _inflated is the map part
        h, w = occupancy_map.shape
        padded = np.zeros((h + 2, w + 2), dtype=bool)
        self._inflated = padded[1:-1, 1:-1]
        np.greater_equal(occupancy_map.distance_field_m, self.radius, out=self._inflated)
        self._inflated &= occupancy_map.free
        self._free_flat = padded.reshape(-1)
        self._ox, self._oy = occupancy_map.origin
        self._res = occupancy_map.resolution
        self._ts: dict[int, np.ndarray] = {}
        self._cell_origin = np.array([self._ox, self._oy])[:, None]
        self._cell_sign = np.array([1.0, -1.0])[:, None]
        self._cell_offset = np.array([-0.5, h - 0.5])[:, None]
        self._cell_max = np.array([w + 1, h + 1])[:, None]
        # nearest-node buckets: every node ever added, by square cell of side 1.01 connect_radius
        self._bucket = 1.01 * self.connect_radius
        self._buckets: dict[tuple[int, int], list[int]] = {}
        self._deletes = 0
        # the last 3 x 3 bucket query (x, y, nodes, deletes, alive nodes, their distances)
        self._last_near: tuple[float, float, int, int, np.ndarray, np.ndarray] | None = None
        self._new_node(np.asarray(goal_xy, float), -1, self._fresh_label())

    # ------------------------------------------------------------- internals
    def _node_free(self, xy: np.ndarray) -> bool:
        """The cell of ``xy`` is free with clearance >= the robot radius (cheap lookup; the cell of
        ``OccupancyMap.world_to_cell``, in Python float arithmetic)."""
        h, w = self._inflated.shape
        x, y = float(xy[0]), float(xy[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        col = math.floor((x - self._ox) / self._res - 0.5 + 0.5)
        row = math.floor(h - 0.5 - (y - self._oy) / self._res + 0.5)
        return bool(0 <= col < w and 0 <= row < h and self._inflated[row, col])

    def _segments_free(self, a: np.ndarray, b: np.ndarray, length: np.ndarray | None = None) -> np.ndarray:
        """``(K,)`` bool: every cell along ``a[k] -> b`` (sampled each half cell) passes :meth:`_node_free`.

        Args:
            a: ``(K, 2)`` metres; b: ``(2,)`` metres.
            length: ``np.hypot(a[:, 0] - b[0], a[:, 1] - b[1])`` when the caller has it.
        """
        if length is None:
            length = np.hypot(a[:, 0] - b[0], a[:, 1] - b[1])
        n = max(int(np.ceil(float(length.max(initial=0.0)) / (0.5 * self.map.resolution))) + 1, 2)
        t = self._ts.get(n)
        if t is None:
            t = self._ts[n] = np.linspace(0.0, 1.0, n)
        h, w = self._inflated.shape
        # OccupancyMap.world_to_cell of the points a + t (b - a), x and y stacked ((K, 2, n)):
        # column floor((x - ox) / res - 0.5 + 0.5), row floor((h - 0.5 - (y - oy) / res) + 0.5)
        # (the minus as a factor -1, exact), then the padded grid (no bounds tests)
        pts = a[:, :, None] + t * (b - a)[:, :, None]
        g = (pts - self._cell_origin) / self._res * self._cell_sign + self._cell_offset
        cell = np.floor(g + 0.5).astype(np.int64)
        np.minimum(np.maximum(cell + 1, 0, out=cell), self._cell_max, out=cell)
        return self._free_flat[cell[:, 1] * (w + 2) + cell[:, 0]].all(axis=1)

    def _fresh_label(self) -> int:
        self._next_label += 1
        return self._next_label - 1

    def _cells(self, xy: np.ndarray) -> np.ndarray:
        c = np.floor((np.asarray(xy, float) - self._grid_origin) / self.meet_radius).astype(np.int64)
        return np.minimum(np.maximum(c, 0), self._grid_max)  # np.clip is slow on small arrays

    def _new_node(self, xy: np.ndarray, parent: int, label: int) -> int:
        i = self._n
        self._pos[i] = xy
        self._parent[i] = parent
        self._label[i] = label
        self._alive[i] = True
        self._n += 1
        x, y = float(self._pos[i, 0]), float(self._pos[i, 1])
        if math.isfinite(x) and math.isfinite(y):  # _cells in Python float arithmetic
            cx = min(max(math.floor((x - self._grid_x0) / self.meet_radius), 0), self._grid_shape[1] - 1)
            cy = min(max(math.floor((y - self._grid_y0) / self.meet_radius), 0), self._grid_shape[0] - 1)
        else:
            cx, cy = self._cells(self._pos[i])
        self._grid[cy, cx] = i
        self._buckets.setdefault(self._bucket_of(self._pos[i]), []).append(i)
        return i

    def _bucket_of(self, xy: np.ndarray) -> tuple[int, int]:
        x, y = float(xy[0]), float(xy[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            return (2**62, 2**62)  # never searched (a query there falls back to the full scan)
        return (
            math.floor((x - float(self._grid_origin[0])) / self._bucket),
            math.floor((y - float(self._grid_origin[1])) / self._bucket),
        )

    def _near_nodes(self, xy: np.ndarray, rings: int, label: int | None = None) -> np.ndarray:
        """Ascending indices of the alive nodes (of sub-tree ``label``, or any) in the buckets at
        most ``rings`` cells from the bucket of ``xy``: every node closer than ``rings`` bucket
        sides (1.01 ``connect_radius`` each) is among them."""
        cx, cy = self._bucket_of(xy)
        get = self._buckets.get
        found: list[int] = []
        for i in range(cx - rings, cx + rings + 1):
            for j in range(cy - rings, cy + rings + 1):
                nodes = get((i, j))
                if nodes:
                    found.extend(nodes)
        found.sort()
        idx = np.array(found, dtype=np.int64)
        keep = self._alive[idx] if label is None else self._alive[idx] & (self._label[idx] == label)
        return idx[keep]

    def _near_distances(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_near_nodes` of the 3 x 3 buckets around ``xy`` and their distances to it, kept
        for the next query at the same point while no node is added or deleted (a sample's
        ``findClosestTree`` and ``multiSearch`` ask the same)."""
        x, y = float(xy[0]), float(xy[1])
        last = self._last_near
        if last is not None and last[0] == x and last[1] == y and last[2] == self._n and last[3] == self._deletes:
            return last[4], last[5]
        idx = self._near_nodes(xy, 1)
        p = self._pos[idx]
        d = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1])
        self._last_near = (x, y, self._n, self._deletes, idx, d)
        return idx, d

    def _nearest_near(self, xy: np.ndarray, label: int | None = None) -> tuple[np.ndarray, np.ndarray, int] | None:
        """The alive node (of ``label``) nearest to ``xy`` from the buckets around it, when it is
        provably the nearest of all (closer than any node outside the searched buckets can be):
        ``(candidates, their distances, position of the nearest)``, the nearest being the first
        of the candidates (ascending indices) at the least distance; None otherwise."""
        if self._n <= self.FULL_SCAN:
            return None
        for rings in (1, 3):
            if rings == 1 and label is None:
                idx, d = self._near_distances(xy)
            else:
                idx = self._near_nodes(xy, rings, label)
                p = self._pos[idx]
                d = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1])
            if idx.size:
                k = int(np.argmin(d))
                if d[k] <= rings * self._bucket * (1.0 - 1e-9):
                    return idx, d, k
        return None

    def _rebuild_grid(self) -> None:
        self._grid.fill(-1)
        idx = np.flatnonzero(self.alive)
        if idx.size:
            c = self._cells(self._pos[idx])
            self._grid[c[:, 1], c[:, 0]] = idx

    # ------------------------------------------------------------- views
    @property
    def size(self) -> int:
        """Number of nodes ever added (dead ones included)."""
        return self._n

    @property
    def positions(self) -> np.ndarray:
        """``(n, 2)`` float64 metres of every node (dead ones included)."""
        return self._pos[: self._n]

    @property
    def parents(self) -> np.ndarray:
        """``(n,)`` int64 parent node, -1 for a sub-tree root."""
        return self._parent[: self._n]

    @property
    def labels(self) -> np.ndarray:
        """``(n,)`` int64 sub-tree label of each node; label 0 is the goal sub-tree."""
        return self._label[: self._n]

    @property
    def alive(self) -> np.ndarray:
        """``(n,)`` bool: False for nodes deleted by :class:`SubTreeGuide`."""
        return self._alive[: self._n]

    @property
    def full(self) -> bool:
        return self._n >= self.max_nodes

    @property
    def goal_label(self) -> int:
        """Label of the sub-tree that holds the goal (node 0)."""
        return int(self._label[0])

    def tree_labels(self) -> np.ndarray:
        """Sorted labels of the sub-trees with at least one alive node."""
        return np.unique(self.labels[self.alive])

    def holds_goal(self, label: int) -> bool:
        """True when the sub-tree ``label`` contains the goal node."""
        return int(label) == self.goal_label

    # ------------------------------------------------------------- queries
    #: forests of at most this many nodes are searched by a scan of every node
    FULL_SCAN = 64

    def nearest(self, xy: np.ndarray) -> tuple[int, float]:
        """``(node, distance_m)`` of the alive node nearest to ``xy`` (``(-1, inf)`` when none; the
        lowest index among equally near ones)."""
        found = self._nearest_near(xy)
        if found is not None:
            idx, d, k = found
            return int(idx[k]), float(d[k])
        n = self._n
        p = self._pos[:n]
        d = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1])
        d[~self._alive[:n]] = np.inf
        k = int(np.argmin(d))
        return (k, float(d[k])) if np.isfinite(d[k]) else (-1, float("inf"))

    def near_trees(self, xy: np.ndarray) -> dict[int, int]:
        """Sub-trees "near" ``xy``: ``{label: node}`` with, per label, its nearest alive node within
        ``connect_radius`` that a free straight segment joins to ``xy``."""
        xy = np.asarray(xy, float)
        if self._n > self.FULL_SCAN:  # the nodes within connect_radius are in the buckets around xy
            idx, d = self._near_distances(xy)
            close = d <= self.connect_radius
            idx, d = idx[close], d[close]
        else:
            p = self._pos[: self._n]
            d = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1])
            idx = np.flatnonzero(self.alive & (d <= self.connect_radius))
            d = d[idx]
        if idx.size == 0:
            return {}
        ok = self._segments_free(self._pos[idx], xy, d)  # d: the segments' lengths
        nodes = idx[ok][np.argsort(d[ok], kind="stable")]  # nearest first
        out: dict[int, int] = {}
        for label, node in zip(self._label[nodes].tolist(), nodes.tolist()):
            out.setdefault(label, node)
        return out

    def meet(self, points: np.ndarray) -> tuple[int, int]:
        """``Meet``: the first ``(point index, sub-tree node)`` with the node within ``meet_radius``.

        Args:
            points: ``(k, 2)`` metres (root-tree node positions).

        Returns:
            ``(-1, -1)`` when no point meets a sub-tree. Only one representative node per lookup
            cell (``meet_radius`` wide) is tested, so a meet is found as soon as a point is within
            ``meet_radius`` of a representative.
        """
        pts = np.asarray(points, float).reshape(-1, 2)
        if pts.shape[0] == 0:
            return -1, -1
        c = self._cells(pts)
        cells = np.minimum(np.maximum(c[:, None, :] + _NEIGHBOURS[None], 0), self._grid_max)  # (k, 9, 2)
        node = self._grid[cells[..., 1], cells[..., 0]]
        hit_p, hit_k = np.nonzero(node >= 0)
        if hit_p.size == 0:
            return -1, -1
        cand = node[hit_p, hit_k]
        d = np.hypot(*(self._pos[cand] - pts[hit_p]).T)
        j = int(np.argmin(d))
        if d[j] > self.meet_radius:
            return -1, -1
        return int(hit_p[j]), int(cand[j])

    def path_to_root(self, node: int) -> np.ndarray:
        """``(k,)`` alive node indices from ``node`` along parents to its sub-tree root (inclusive)."""
        out = []
        seen = 0
        i = int(node)
        while i >= 0 and seen <= self._n:
            if self._alive[i]:
                out.append(i)
            i = int(self._parent[i])
            seen += 1
        return np.array(out, dtype=np.int64)

    def tree_nodes(self, label: int) -> np.ndarray:
        """Alive node indices of sub-tree ``label``."""
        return np.flatnonzero(self.alive & (self.labels == label))

    # ------------------------------------------------------------- growth
    def multi_search(self, xy: np.ndarray) -> SearchAction:
        """Algorithm 3 ``multiSearch``: extend, merge or seed sub-trees with the sample ``xy``."""
        xy = np.asarray(xy, float)
        if self.full or not self._node_free(xy):
            return SearchAction.REJECTED
        near = self.near_trees(xy)
        if not near:
            self._new_node(xy, -1, self._fresh_label())
            return SearchAction.SEEDED
        labels = list(near)
        main = self.goal_label if self.goal_label in near else labels[0]
        new = self._new_node(xy, near[main], main)
        if len(near) == 1:
            return SearchAction.EXTENDED
        for lab in labels:
            if lab != main:
                self._graft(near[lab], new, main)
        self.merges += 1
        return SearchAction.MERGED

    def _graft(self, q: int, new_parent: int, main: int) -> None:
        """Re-root the sub-tree holding ``q`` at ``q``, hang it below ``new_parent`` and relabel it."""
        old = int(self._label[q])
        chain = [q]
        p = int(self._parent[q])
        while p >= 0:
            chain.append(p)
            p = int(self._parent[p])
        for child, par in zip(chain[1:], chain[:-1]):
            self._parent[child] = par
        self._parent[q] = new_parent
        n = self._n
        self._label[:n][self._label[:n] == old] = main

    def extend_goal_tree(self, xy: np.ndarray, step: float) -> int:
        """Bi-Risk-RRT goal tree: RRT step of at most ``step`` metres from the goal tree's nearest
        alive node toward ``xy``; returns the new node or -1 (blocked, not free, or full)."""
        if self.full:
            return -1
        xy = np.asarray(xy, float)
        found = self._nearest_near(xy, self.goal_label)
        if found is not None:
            idx, d, k = found
        else:
            idx = self.tree_nodes(self.goal_label)
            if idx.size == 0:
                return -1
            d = np.hypot(*(self._pos[idx] - xy).T)
            k = int(np.argmin(d))
        near = self._pos[idx[k]]
        new = xy if d[k] <= step else near + (xy - near) * (step / d[k])
        if d[k] < 1e-9 or not bool(self._segments_free(near[None, :], new)[0]):
            return -1
        return self._new_node(new, int(idx[k]), self.goal_label)

    def delete(self, node: int) -> None:
        """Mark ``node`` dead: no longer a target, a nearest node or a meet point (structure kept)."""
        self._alive[node] = False
        self._deletes += 1
        cx, cy = self._cells(self._pos[node])
        if self._grid[cy, cx] == node:
            self._rebuild_grid()


class SubTreeGuide:
    """Algorithm 4 ``subTreeSample`` driven one ``Extend`` at a time.

    Usage per growth iteration: ``xy = guide.target()``; when not None, extend the root tree toward
    it and call ``guide.report(dist)`` with the distance of the new root node to the target (inf
    when Extend failed). A target counts as reached within ``reach_radius``.

    Args:
        forest: the sub-trees.
        omega: tries per node along the goal sub-tree's path (>= 1).
        reach_radius: metres.
    """

    def __init__(self, forest: SubTreeForest, omega: int, reach_radius: float) -> None:
        if omega < 1:
            raise ValueError(f"omega must be >= 1, got {omega}")
        self.forest = forest
        self.omega = int(omega)
        self.reach_radius = float(reach_radius)
        self._queue: list[int] = []
        self._tries = 0
        self._tries_allowed = 1
        self.goal_mode = False
        self.meets = 0

    @property
    def active(self) -> bool:
        """True while targets remain."""
        return bool(self._queue)

    @property
    def queue(self) -> list[int]:
        """Remaining target nodes, next first."""
        return list(self._queue)

    def start(self, met_node: int) -> None:
        """Begin guidance after the root tree met sub-tree node ``met_node``."""
        f = self.forest
        label = int(f.labels[met_node])
        self.goal_mode = f.holds_goal(label)
        if self.goal_mode:
            self._queue = [int(i) for i in f.path_to_root(met_node)]
            self._tries_allowed = self.omega
        else:
            nodes = f.tree_nodes(label)
            d = np.hypot(*(f.positions[nodes] - f.positions[met_node]).T)
            self._queue = [int(i) for i in nodes[np.argsort(d, kind="stable")]]
            self._tries_allowed = 1
        self._tries = 0
        self.meets += 1

    def stop(self) -> None:
        """Drop the remaining targets (e.g. when the planner resets)."""
        self._queue = []

    def target(self) -> np.ndarray | None:
        """``(2,)`` metres of the current target, or None when guidance is over."""
        while self._queue and not self.forest.alive[self._queue[0]]:
            self._queue.pop(0)
        if not self._queue:
            return None
        return self.forest.positions[self._queue[0]].copy()

    def report(self, distance: float) -> bool:
        """Record one Extend toward the current target; True when the target was reached.

        A reached target, or one that used up its tries, is deleted from its sub-tree and the next
        one becomes current. The goal node itself is never deleted.
        """
        if not self._queue:
            raise RuntimeError("report() without an active target")
        self._tries += 1
        reached = distance <= self.reach_radius
        if reached or self._tries >= self._tries_allowed:
            node = self._queue.pop(0)
            if node != 0:
                self.forest.delete(node)
            self._tries = 0
        return reached
