"""Heuristic region on the grid: BFS over region points and ``netInfer`` (paper Algorithm 3).

Everything here works in grid pixels ``(x, y) = (column, row)`` on an ``(H, W)`` bool ``free``
map (True = passable) and is pure: the network comes in as a ``predict`` callable, randomness as
a ``numpy.random.Generator``. :mod:`plugin.guidance.heuristic` wraps it in world metres, ONNX and a
background thread; ``model.evaluate`` calls it directly.

Graph used by BFS: the nodes are the region points (``mask``), the start point and the goal; two
nodes are linked when they are at most ``link_radius_px`` apart and the straight segment between
them crosses only free cells (sampled every :data:`SEGMENT_STEP_PX` pixels). BFS finds the path
with the fewest links.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from plugin.world import compiled

from plugin.guidance.features import GOAL_INDEX, START_INDEX, clearance_map, featurise, free_cells, sample_points

#: Spacing of the points tested along a segment, in pixels. Each tested point stands for the
#: ``SEGMENT_STEP_PX``-wide square around it, so the test sweeps a half-pixel-wide segment with no
#: holes: it cannot slip between two diagonal obstacle cells through their shared corner.
SEGMENT_STEP_PX = 0.5

#: ``predict(features (N, F) float32, points (N, 2) px) -> (N,) float`` region-class probability.
Predictor = Callable[[np.ndarray, np.ndarray], np.ndarray]

_SEGMENT_CHUNK = 1 << 18  # segment samples tested at once
_SQRT2 = float(np.sqrt(2.0))


@dataclass(frozen=True)
class BfsResult:
    """Outcome of :func:`region_bfs`.

    Attributes:
        waypoints: ``(W, 2)`` float64 px: the path's region points after the start, then the goal
            (last row = goal); just the goal (``W = 1``) when not connected.
        connected: True when the goal was reached.
        reached_idx: index into ``points`` of the reached point closest to the goal (Euclidean):
            where BFS stopped, the origin for re-inference. When connected, the last region point
            on the path (the one linked to the goal).
        path_idx: ``(K,)`` int64 indices into ``points`` of the BFS path from ``start_idx`` to
            ``reached_idx`` (both included).
        num_visited: number of region points (start included) reached by BFS.
    """

    waypoints: np.ndarray
    connected: bool
    reached_idx: int
    path_idx: np.ndarray
    num_visited: int


@dataclass(frozen=True)
class GridRegion:
    """Outcome of :func:`net_infer`, in grid pixels.

    Attributes:
        points: ``(M, 2)`` int32 px, every sampled point of every iteration (``M = iterations *
            num_points``); point 0 is ``from_px``, the first point of each later cloud its origin.
        probs: ``(M,)`` float32 region-class probability of each point.
        mask: ``(M,)`` bool, the region: ``probs >= threshold`` plus the origin of every cloud.
        waypoints: ``(W, 2)`` float64 px from near ``from_px`` to the goal (last row = goal); just
            the goal when BFS did not connect within ``max_iter`` inferences.
        connected: True when BFS over the region connected ``from_px`` to the goal.
        iterations: number of network inferences used (1..max_iter).
        timings: seconds spent per stage, summed over iterations: ``"featurise"`` (sampling +
            features), ``"predict"`` (the network, indices included), ``"bfs"``.
    """

    points: np.ndarray
    probs: np.ndarray
    mask: np.ndarray
    waypoints: np.ndarray
    connected: bool
    iterations: int
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def region(self) -> np.ndarray:
        """``(P, 2)`` int32 px of the region points (``points[mask]``)."""
        return self.points[self.mask]


def _ends_on_grid(
    ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray, width: int, height: int
) -> np.ndarray:
    """Whether both ends ``(ax, ay)`` and ``(bx, by)`` (cell units) lie on a ``width`` x ``height`` grid."""
    on_a = (ax >= -0.5) & (ax < width - 0.5) & (ay >= -0.5) & (ay < height - 0.5)
    return on_a & (bx >= -0.5) & (bx < width - 0.5) & (by >= -0.5) & (by < height - 0.5)


def segments_free(
    free: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    step: float = SEGMENT_STEP_PX,
    clearance: np.ndarray | None = None,
) -> np.ndarray:
    """Whether each straight segment ``a[i] -> b[i]`` crosses only free cells.

    Args:
        free: ``(H, W)`` bool map, True = passable.
        a, b: ``(E, 2)`` float ``(x, y)`` px endpoints.
        step: spacing of the tested points along a segment, px (> 0); also the width of the
            swept segment (see :data:`SEGMENT_STEP_PX`).
        clearance: optional :func:`plugin.guidance.features.clearance_map` of ``free``; a segment covered
            by the two obstacle-free discs around its endpoints is free without sampling it (the
            result is the same).

    Returns:
        ``(E,)`` bool; a segment with an endpoint off the map is not free.
    """
    plan = _SegmentPlan(free, a, b, step, clearance)
    for lo in range(0, plan.todo.size, plan.chunk):
        sel = plan.todo[lo : lo + plan.chunk]
        plan.out[sel] = plan.sample(sel)
    return plan.out


def _segments_to_sample(
    ax: np.ndarray,
    ay: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    width: int,
    height: int,
    clearance: np.ndarray | None,
    margin: float,
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(out, todo, longest)`` of :class:`_SegmentPlan` in numpy (the reference of
    :func:`plugin.world.kernels.segments_to_sample`): ``(E,)`` bool both ends on the map; the
    indices of those segments that need samples; the longest of them (-1 when none).

    The tested squares within s of end a miss every obstacle cell when s < clearance_a - |a -
    cell_a| - margin, ``margin = (half + 0.5) * sqrt(2)`` (an obstacle cell reaches sqrt(0.5) px
    from its centre): the two discs cover the segment when their radii add up to its length.
    """
    bx, by = ax + dx, ay + dy
    out: np.ndarray = _ends_on_grid(ax, ay, bx, by, width, height)
    length = np.sqrt(dx * dx + dy * dy)
    todo = np.flatnonzero(out)
    if clearance is not None and todo.size:
        reach = np.zeros(todo.size)
        for px, py in ((ax[todo], ay[todo]), (bx[todo], by[todo])):
            cx, cy = np.rint(px), np.rint(py)
            off = np.sqrt((px - cx) ** 2 + (py - cy) ** 2)
            reach += np.maximum(clearance[cy.astype(np.int64), cx.astype(np.int64)] - off - margin, 0.0)
        todo = todo[reach <= length[todo]]
    return out, todo, float(length[todo].max()) if todo.size else -1.0


class _SegmentPlan:
    """:func:`segments_free` in two parts, so that a caller can sample only the segments it needs.

    The constructor decides what needs no sampling (``out``: False for a segment with an end off the
    map, True otherwise; ``todo``: the segments that still need their samples, the ones not covered
    by the clearance discs) and fixes the sample spacing of the whole batch (``t``, from the longest
    of ``todo``, as :func:`segments_free` does). :meth:`sample` then tests any subset of ``todo``:
    each segment's answer is the one the whole batch's call gives it.
    """

    def __init__(
        self, free: np.ndarray, a: np.ndarray, b: np.ndarray, step: float, clearance: np.ndarray | None
    ) -> None:
        if step <= 0:
            raise ValueError(f"step must be > 0, got {step}")
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        if a.shape != b.shape:
            raise ValueError(f"a and b must have the same shape, got {a.shape} and {b.shape}")
        height, width = free.shape
        ax, ay = np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1])
        dx, dy = b[:, 0] - ax, b[:, 1] - ay
        half = 0.5 * step
        margin = (half + 0.5) * _SQRT2 + 1e-6
        module = compiled.kernels()
        if module is not None:  # the same decisions, one pass without the temporaries
            discs = np.zeros((0, 0)) if clearance is None else np.asarray(clearance)
            out, todo, longest = module.segments_to_sample(ax, ay, dx, dy, width, height, discs, margin)
        else:
            out, todo, longest = _segments_to_sample(ax, ay, dx, dy, width, height, clearance, margin)
        self.out, self.todo = out, todo
        samples = int(np.ceil(longest / step)) + 1 if todo.size else 2
        self.t = np.linspace(0.0, 1.0, max(samples, 2))[:, None]
        flat_free = np.ascontiguousarray(free, dtype=bool).ravel()
        #: the links as the compiled kernels take them (:data:`plugin.world.kernels.Segments`)
        self.segments = (flat_free, width, height, ax, ay, dx, dy, self.t[:, 0], half)
        #: segments per :meth:`sample` call that keep its arrays within ``_SEGMENT_CHUNK`` samples
        self.chunk = max(1, _SEGMENT_CHUNK // self.t.size)

    def sample(self, sel: np.ndarray) -> np.ndarray:
        """``(len(sel),)`` bool: whether segments ``sel`` (indices into ``todo``'s batch) are free.
        Compiled where numba imports (:func:`plugin.world.kernels.segments_clear`: the same
        samples, each segment up to its first blocked one), else in numpy."""
        module = compiled.kernels()
        if module is not None:
            return np.asarray(module.segments_clear(self.segments, np.asarray(sel, dtype=np.int64)))
        flat_free, width, height, ax, ay, dx, dy, _, half = self.segments
        t = self.t
        x = ax[sel] + t * dx[sel]  # (samples, E): reductions run over the long axis
        y = ay[sel] + t * dy[sel]
        # cells overlapped by the step-wide square around each sample: columns x0..x1, rows y0..y1
        x0 = np.clip(np.rint(x - half), 0, width - 1).astype(np.int64)
        x1 = np.clip(np.rint(x + half), 0, width - 1).astype(np.int64)
        y0 = np.clip(np.rint(y - half), 0, height - 1).astype(np.int64) * width
        y1 = np.clip(np.rint(y + half), 0, height - 1).astype(np.int64) * width
        ok = flat_free[y0 + x0] & flat_free[y0 + x1] & flat_free[y1 + x0] & flat_free[y1 + x1]
        return np.asarray(np.logical_and.reduce(ok, axis=0))


def segment_groups_free(free: np.ndarray, a: np.ndarray, b: np.ndarray, step: float = SEGMENT_STEP_PX) -> np.ndarray:
    """``segments_free(free, a[e], b[e], step).all()`` for every group ``e``, in one vectorised pass.

    Each group is a batch of its own: its ``G`` segments are sampled at the spacing that
    :func:`segments_free` picks for that batch alone (from the group's longest segment), so the
    answer is exactly that of one :func:`segments_free` call per group, without the per-call cost.

    Args:
        free: ``(H, W)`` bool map, True = passable.
        a, b: ``(E, G, 2)`` float ``(x, y)`` px endpoints, ``G`` segments per group.
        step: as in :func:`segments_free`.

    Returns:
        ``(E,)`` bool.
    """
    if step <= 0:
        raise ValueError(f"step must be > 0, got {step}")
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 2 or a.shape != b.shape:
        raise ValueError(f"a and b must both have shape (E, G, 2), got {a.shape} and {b.shape}")
    height, width = free.shape
    ax, ay = a[..., 0], a[..., 1]
    dx, dy = b[..., 0] - ax, b[..., 1] - ay  # as segments_free: the far end is a + (b - a)
    bx, by = ax + dx, ay + dy
    inside = _ends_on_grid(ax, ay, bx, by, width, height)
    out: np.ndarray = np.asarray(inside.all(axis=1))
    todo = np.flatnonzero(out)
    if todo.size == 0:
        return out
    group_size = a.shape[1]
    length = np.sqrt(dx[todo] * dx[todo] + dy[todo] * dy[todo])
    samples = np.maximum(np.ceil(length.max(axis=1) / step).astype(np.int64) + 1, 2)  # per group
    per_segment = np.repeat(samples, group_size)
    total = int(per_segment.sum())
    segment = np.repeat(np.arange(per_segment.shape[0]), per_segment)
    k = np.arange(total) - np.repeat(np.cumsum(per_segment) - per_segment, per_segment)
    # np.linspace(0, 1, n): k * (1 / (n - 1)), the last sample exactly 1
    t = k * np.repeat(1.0 / (per_segment - 1), per_segment)
    t[k == per_segment[segment] - 1] = 1.0
    sx, sy = ax[todo].reshape(-1)[segment], ay[todo].reshape(-1)[segment]
    x = sx + t * dx[todo].reshape(-1)[segment]
    y = sy + t * dy[todo].reshape(-1)[segment]
    half = 0.5 * step
    flat_free = np.ascontiguousarray(free, dtype=bool).ravel()
    x0 = np.clip(np.rint(x - half), 0, width - 1).astype(np.int64)
    x1 = np.clip(np.rint(x + half), 0, width - 1).astype(np.int64)
    y0 = np.clip(np.rint(y - half), 0, height - 1).astype(np.int64) * width
    y1 = np.clip(np.rint(y + half), 0, height - 1).astype(np.int64) * width
    ok = flat_free[y0 + x0] & flat_free[y0 + x1] & flat_free[y1 + x0] & flat_free[y1 + x1]
    blocked = np.bincount(segment[~ok] // group_size, minlength=todo.size) > 0
    out[todo[blocked]] = False
    return out


def _close_pairs(xy: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """All unordered index pairs of ``xy (P, 2)`` at most ``radius`` apart (``i < j`` in a cell).

    Points are bucketed in square cells of side ``radius``; each point meets the points of its
    own cell and of the four "forward" neighbour cells, so every pair is produced once.
    """
    n = xy.shape[0]
    cell = np.floor((xy - xy.min(axis=0)) / radius).astype(np.int64)
    ncx = int(cell[:, 0].max()) + 1
    ncy = int(cell[:, 1].max()) + 1
    cid = cell[:, 1] * ncx + cell[:, 0]
    order = _stable_order(cid, ncx * ncy)
    sorted_cid = cid[order]
    r2 = radius * radius
    module = compiled.kernels()
    if module is not None:  # the same pairs in the same order, without the per-offset arrays
        first = np.searchsorted(sorted_cid, np.arange(ncx * ncy + 1), side="left")
        return module.close_pairs(
            np.ascontiguousarray(xy, dtype=np.float64), np.ascontiguousarray(cell), ncx, ncy, order, first, r2
        )  # type: ignore[no-any-return]
    src: list[np.ndarray] = []
    dst: list[np.ndarray] = []
    for dx, dy in ((0, 0), (1, 0), (-1, 1), (0, 1), (1, 1)):
        nx, ny = cell[:, 0] + dx, cell[:, 1] + dy
        target = ny * ncx + nx
        lo = np.searchsorted(sorted_cid, target, side="left")
        hi = np.searchsorted(sorted_cid, target, side="right")
        counts = np.where((nx >= 0) & (nx < ncx) & (ny < ncy), hi - lo, 0)
        total = int(counts.sum())
        if total == 0:
            continue
        i = np.repeat(np.arange(n), counts)
        j = order[np.arange(total) + np.repeat(lo - np.cumsum(counts) + counts, counts)]
        d = xy[j] - xy[i]
        keep = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= r2
        if dx == 0 and dy == 0:
            keep &= j > i
        src.append(i[keep])
        dst.append(j[keep])
    if not src:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(src), np.concatenate(dst)


def _stable_order(keys: np.ndarray, upper: int) -> np.ndarray:
    """``argsort(keys, kind="stable")`` for integer keys in ``[0, upper)``; radix sort when small."""
    if upper < 2**15:
        keys = keys.astype(np.int16)
    return np.argsort(keys, kind="stable")


def _bfs_parents(
    num_nodes: int, src: np.ndarray, dst: np.ndarray, root: int, target: int, links: _SegmentPlan
) -> np.ndarray:
    """Level-synchronous BFS over the undirected candidate links ``src[e] - dst[e]`` of which only
    the free ones (``links``: their :func:`segments_free` answers) exist; ``(num_nodes,)`` parent,
    -1 = unreached. The root is its own parent. Stops once ``target`` is reached.

    A link is tested only when the BFS reaches it: from a node of the frontier to a node not yet
    reached (a link between two reached nodes, or beyond the level that reaches ``target``, can
    change nothing). The links of a node come in the order of the full edge list, so the result is
    that of a BFS over the free links alone.
    """
    edges = np.arange(src.size, dtype=np.int64)
    both_src = np.concatenate([src, dst])
    order = _stable_order(both_src, num_nodes)
    nbr = np.concatenate([dst, src])[order]
    edge_of = np.concatenate([edges, edges])[order]
    indptr = np.zeros(num_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(both_src, minlength=num_nodes), out=indptr[1:])
    module = compiled.kernels()
    if module is not None:  # the same search compiled, each link sampled when reached
        known = np.where(links.out, 1, 2).astype(np.int8)
        known[links.todo] = 0
        return np.asarray(module.lazy_bfs(num_nodes, nbr, edge_of, indptr, root, target, known, links.segments))
    free = links.out.copy()  # decided: off the map (False) or covered by the clearance discs (True)
    pending = np.zeros(src.size, dtype=bool)
    pending[links.todo] = True  # to be sampled when first needed
    parent = np.full(num_nodes, -1, dtype=np.int64)
    parent[root] = root
    frontier = np.array([root], dtype=np.int64)
    while frontier.size and parent[target] < 0:
        starts = indptr[frontier]
        counts = indptr[frontier + 1] - starts
        total = int(counts.sum())
        if total == 0:
            break
        ends = np.cumsum(counts)
        at = np.arange(total) + np.repeat(starts - ends + counts, counts)
        cand, edge = nbr[at], edge_of[at]
        from_node = np.repeat(frontier, counts)
        fresh = parent[cand] < 0
        cand, edge, from_node = cand[fresh], edge[fresh], from_node[fresh]
        test = np.unique(edge[pending[edge]])
        for lo in range(0, test.size, links.chunk):
            sel = test[lo : lo + links.chunk]
            free[sel] = links.sample(sel)
        pending[test] = False
        keep = free[edge]
        cand, from_node = cand[keep], from_node[keep]
        # any frontier node is a shortest-path parent; with repeated candidates the last one wins
        parent[cand] = from_node
        frontier = np.flatnonzero(np.bincount(cand, minlength=num_nodes))
    return parent


def region_bfs(
    points: np.ndarray,
    mask: np.ndarray,
    start_idx: int,
    goal_xy: np.ndarray | tuple[float, float],
    free: np.ndarray,
    link_radius_px: float,
    clearance: np.ndarray | None = None,
) -> BfsResult:
    """BFS over the region points from ``points[start_idx]`` to the goal.

    Args:
        points: ``(N, 2)`` ``(x, y)`` px of the cloud (int or float).
        mask: ``(N,)`` bool, the region points; ``start_idx`` is a node whatever its mask.
        start_idx: index into ``points`` of the start.
        goal_xy: ``(2,)`` px of the goal (a node of its own).
        free: ``(H, W)`` bool map, True = passable.
        link_radius_px: longest link between two nodes, px (> 0).
        clearance: optional :func:`plugin.guidance.features.clearance_map` of ``free`` (a speed-up only:
            the result is the same).

    Returns:
        A :class:`BfsResult`.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must be (N, 2), got shape {pts.shape}")
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (pts.shape[0],):
        raise ValueError(f"mask must be ({pts.shape[0]},) bool, got shape {mask.shape}")
    if not 0 <= start_idx < pts.shape[0]:
        raise ValueError(f"start_idx {start_idx} out of range for {pts.shape[0]} points")
    goal = np.asarray(goal_xy, dtype=np.float64).reshape(-1)
    if goal.shape != (2,) or not np.all(np.isfinite(goal)):
        raise ValueError(f"goal_xy must be a finite (2,) point, got {goal_xy!r}")
    free = np.asarray(free, dtype=bool)
    if free.ndim != 2:
        raise ValueError(f"free must be an (H, W) bool map, got shape {free.shape}")
    if not link_radius_px > 0:
        raise ValueError(f"link_radius_px must be > 0, got {link_radius_px}")

    region = np.flatnonzero(mask)
    nodes = np.concatenate([[start_idx], region[region != start_idx]]).astype(np.int64)
    xy = np.vstack([pts[nodes], goal[None, :]])  # node k < len(nodes) is points[nodes[k]]; last = goal
    goal_node = xy.shape[0] - 1
    src, dst = _close_pairs(xy, float(link_radius_px))
    if clearance is not None and clearance.shape != free.shape:
        raise ValueError(f"clearance must have the map's shape {free.shape}, got {clearance.shape}")
    # links are tested as the BFS reaches them (the spacing of the whole batch's segments_free call)
    plan = _SegmentPlan(free, xy[src], xy[dst], SEGMENT_STEP_PX, clearance)
    parent = _bfs_parents(xy.shape[0], src, dst, 0, goal_node, plan)

    connected = bool(parent[goal_node] >= 0)
    if connected:
        end = int(parent[goal_node])
    else:
        reached = np.flatnonzero(parent[:goal_node] >= 0)
        end = int(reached[np.argmin(np.hypot(*(xy[reached] - goal).T))])
    chain = [end]
    while chain[-1] != 0:
        chain.append(int(parent[chain[-1]]))
    path_idx = nodes[np.array(chain[::-1], dtype=np.int64)]
    if connected:
        waypoints = np.vstack([pts[path_idx[1:]], goal[None, :]])
    else:
        waypoints = goal[None, :].copy()
    return BfsResult(
        waypoints=waypoints,
        connected=connected,
        reached_idx=int(nodes[end]),
        path_idx=path_idx,
        num_visited=int(np.count_nonzero(parent[:goal_node] >= 0)),
    )


def _check_cell(free: np.ndarray, name: str, xy: tuple[int, int]) -> tuple[int, int]:
    x, y = (int(v) for v in xy)
    height, width = free.shape
    if (x, y) != tuple(xy) or not (0 <= x < width and 0 <= y < height):
        raise ValueError(f"{name} {tuple(xy)} must be integer (x, y) px inside the {width}x{height} map")
    if not free[y, x]:
        raise ValueError(f"{name} {(x, y)} is an obstacle cell")
    return x, y


def net_infer(
    predict: Predictor,
    free: np.ndarray,
    from_px: tuple[int, int],
    goal_px: tuple[int, int],
    *,
    num_points: int,
    threshold: float,
    max_iter: int,
    link_radius_px: float,
    rng: np.random.Generator,
    clearance: np.ndarray | None = None,
    cells: np.ndarray | None = None,
    relaxed_threshold: float | None = None,
    feature_set: str = "paper",
) -> GridRegion:
    """Infer a heuristic region and its waypoints (paper Algorithm 3, iterative generation).

    Each iteration samples a cloud with :func:`plugin.guidance.features.sample_points` (point 0 = the
    origin, point 1 = the goal), featurises it, runs ``predict``, adds the points with probability
    ``>= threshold`` to the region (the union over iterations) and runs :func:`region_bfs` from
    ``from_px``. While BFS does not reach the goal, the next cloud starts at the reached region
    point closest to the goal, up to ``max_iter`` inferences. With ``relaxed_threshold``, a pass
    whose region does not connect is tried again, before the next inference, with the points of
    probability ``>= relaxed_threshold`` (over all passes so far): no network call, one more BFS;
    when that connects, the relaxed points are the region.

    Args:
        predict: ``(features (N, F) float32, points (N, 2) int32 px) -> (N,)`` probabilities.
        free: ``(H, W)`` bool map, True = passable (the map the network was trained at).
        from_px, goal_px: ``(x, y)`` integer px, both free cells.
        num_points: cloud size N (>= 2).
        threshold: region-class probability threshold, in [0, 1].
        max_iter: most network inferences (>= 1).
        link_radius_px: longest BFS link, px (> 0).
        rng: generator for the point clouds.
        clearance: optional precomputed :func:`plugin.guidance.features.clearance_map` of ``free``.
        cells: optional precomputed :func:`plugin.guidance.features.free_cells` of ``free``
            (computed once per call otherwise; the clouds are the same either way).
        relaxed_threshold: optional lower threshold in ``[0, threshold]`` for the retry above
            (None: no retry, the paper's Algorithm 3).
        feature_set: the network's features (``paper`` or ``geodesic``,
            :func:`plugin.guidance.features.featurise`).

    Returns:
        A :class:`GridRegion`.
    """
    free = np.asarray(free, dtype=bool)
    if free.ndim != 2:
        raise ValueError(f"free must be an (H, W) bool map, got shape {free.shape}")
    origin = _check_cell(free, "from_px", from_px)
    goal = _check_cell(free, "goal_px", goal_px)
    if num_points < 2:
        raise ValueError(f"num_points must be >= 2, got {num_points}")
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"threshold must be in [0, 1], got {threshold}")
    if max_iter < 1:
        raise ValueError(f"max_iter must be >= 1, got {max_iter}")
    if not link_radius_px > 0:
        raise ValueError(f"link_radius_px must be > 0, got {link_radius_px}")
    if relaxed_threshold is not None and not 0.0 <= relaxed_threshold <= threshold:
        raise ValueError(f"relaxed_threshold must be in [0, threshold={threshold}], got {relaxed_threshold}")
    if clearance is None:
        clearance = clearance_map(free)
    elif clearance.shape != free.shape:
        raise ValueError(f"clearance must have the map's shape {free.shape}, got {clearance.shape}")
    if cells is None:
        cells = free_cells(free)  # once for all passes

    timings = {"featurise": 0.0, "predict": 0.0, "bfs": 0.0}
    clouds: list[np.ndarray] = []
    probs_list: list[np.ndarray] = []
    masks: list[np.ndarray] = []
    result: BfsResult | None = None
    iterations = 0
    while iterations < max_iter:
        t0 = time.perf_counter()
        cloud = sample_points(free, num_points, origin, goal, rng, cells)
        feats = featurise(free, cloud, origin, goal, clearance, feature_set)
        t1 = time.perf_counter()
        probs = np.asarray(predict(feats, cloud), dtype=np.float32).reshape(-1)
        t2 = time.perf_counter()
        if probs.shape != (num_points,):
            raise ValueError(f"predict returned shape {probs.shape}, expected ({num_points},)")
        mask = probs >= threshold
        mask[START_INDEX] = True
        clouds.append(cloud)
        probs_list.append(probs)
        masks.append(mask)
        iterations += 1
        points = np.concatenate(clouds) if len(clouds) > 1 else cloud
        union = np.concatenate(masks) if len(masks) > 1 else mask
        result = region_bfs(points, union, START_INDEX, cloud[GOAL_INDEX], free, link_radius_px, clearance)
        if not result.connected and relaxed_threshold is not None and relaxed_threshold < threshold:
            loose = np.concatenate(probs_list) >= relaxed_threshold
            loose[np.concatenate(masks)] = True  # the start points of every pass stay nodes
            retry = region_bfs(points, loose, START_INDEX, cloud[GOAL_INDEX], free, link_radius_px, clearance)
            if retry.connected or retry.num_visited > result.num_visited:
                result = retry
                if retry.connected:
                    masks = np.split(loose, np.cumsum([m.size for m in masks])[:-1])
        timings["featurise"] += t1 - t0
        timings["predict"] += t2 - t1
        timings["bfs"] += time.perf_counter() - t2
        if result.connected:
            break
        x, y = points[result.reached_idx]
        origin = (int(x), int(y))

    assert result is not None
    return GridRegion(
        points=np.concatenate(clouds),
        probs=np.concatenate(probs_list),
        mask=np.concatenate(masks),
        waypoints=result.waypoints,
        connected=result.connected,
        iterations=iterations,
        timings=timings,
    )
