"""Compiled kernels (numba): imported only through :func:`plugin.world.compiled.kernels`.

numba is not a plugin dependency (``pip install 'namr-rrt[fast]'`` or ``[full]`` adds it). Each
kernel is the numpy code's algorithm written element by element, with the same floating-point
operations in the same order, so the results are bit-identical (the tests run both):

- :func:`band_search`: the banded Dijkstra's rounds of :mod:`plugin.world.geodesic` (the numpy
  loop pays ~25 calls a round, one round per cell of the largest cost;
  ``tests/plugin/test_geodesic_reference.py``);
- :func:`farthest_points`: the farthest point sampling of :mod:`plugin.guidance.pointnet_indices`,
  with numpy's float32 complex ``abs`` reproduced (``tests/plugin/test_pointnet_indices_reference.py``);
- :func:`close_pairs`, :func:`segments_to_sample`, :func:`segments_clear` and :func:`lazy_bfs`:
  the candidate links, the link tests and the search of :func:`plugin.guidance.region.region_bfs`
  (``tests/plugin/test_region_reference.py``).
- :func:`crowd_walk`: the crowd's map-aware walk of :mod:`plugin.world.crowd`, every planning
  cycle's prediction (``tests/plugin/test_crowd_walk_compiled.py``).

All release the GIL (``nogil``), so the heuristic's background inference runs beside the
planning cycle.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "band_search",
    "close_pairs",
    "crowd_walk",
    "farthest_points",
    "lazy_bfs",
    "segments_clear",
    "segments_to_sample",
]


@numba.njit(cache=True, nogil=True)
def band_search(bits: np.ndarray, dist: np.ndarray, offsets: np.ndarray, steps: np.ndarray, seeds: np.ndarray) -> None:
    """The banded Dijkstra over a padded grid of ``P`` cells, filling ``dist`` in place.

    Args:
        bits: ``(P,)`` uint8, the allowed moves of every cell (bit ``k`` = move ``k``; 0 on the ring).
        dist: ``(P,)`` float64, inf everywhere on entry; the cost (cells) to the nearest seed on exit.
        offsets: ``(8,)`` int64, the flat index step of move ``k``.
        steps: ``(8,)`` float64, the cost of move ``k`` (1 or sqrt 2).
        seeds: ``(S,)`` int64, the source cells (cost 0).
    """
    open_cells = np.empty(max(seeds.size, 256), np.int64)
    band = np.empty(open_cells.size, np.int64)
    rest = np.empty(open_cells.size, np.int64)
    n_open = 0
    for s in seeds:
        if dist[s] != 0.0:
            dist[s] = 0.0
            open_cells[n_open] = s
            n_open += 1
    while n_open > 0:
        # every open cell below m + 1 is final (moves cost >= 1): relax that band, keep the rest open
        lowest = np.inf
        for i in range(n_open):
            lowest = min(lowest, dist[open_cells[i]])
        limit = lowest + 1.0
        n_band = 0
        n_rest = 0
        for i in range(n_open):
            c = open_cells[i]
            if dist[c] < limit:
                band[n_band] = c
                n_band += 1
            else:
                rest[n_rest] = c
                n_rest += 1
        if n_rest + 8 * n_band > rest.size:  # room for every move of the band: none is checked below
            rest = _grown(rest, n_rest, n_rest + 8 * n_band)
        for i in range(n_band):
            c = band[i]
            cost = dist[c]
            allowed = bits[c]
            for k in range(8):
                if (allowed >> k) & 1:
                    t = c + offsets[k]
                    value = cost + steps[k]  # >= limit: never lowers a band cell
                    if value < dist[t]:
                        if dist[t] == np.inf:  # reached for the first time: opened once
                            rest[n_rest] = t
                            n_rest += 1
                        dist[t] = value
        if rest.size > band.size:
            band = np.empty(rest.size, np.int64)
            open_cells = np.empty(rest.size, np.int64)
        open_cells, rest = rest, open_cells
        n_open = n_rest


@numba.njit(cache=True, nogil=True)
def _grown(a: np.ndarray, n: int, need: int) -> np.ndarray:  # pragma: no cover - compiled
    """``a`` with room for at least ``need`` entries (twice that), its first ``n`` kept."""
    b = np.empty(2 * need, a.dtype)
    b[:n] = a[:n]
    return b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def farthest_points(xs: np.ndarray, ys: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.float32]:
    """Farthest point sampling from point 0 (ties to the lowest index), writing every centroid's
    distances into ``dist``.

    The distance is numpy's float32 complex ``abs`` of the coordinate difference (its SIMD loop:
    ``larger * sqrt(fma(ratio, ratio, 1))`` with ``ratio = smaller / larger``; the fused multiply-add
    is exact here in float64), so the rows equal the numpy code's bit for bit where numpy computes
    it so (:func:`plugin.guidance.pointnet_indices._compiled_fps` checks that once per process).

    Args:
        xs, ys: ``(M,)`` float32 coordinates.
        dist: ``(S, M)`` float32, filled with the centroid -> point distances.

    Returns:
        ``(fps, cover)``: ``(S,)`` int64 indices and the largest distance from any point to its
        nearest centroid.
    """
    n = xs.shape[0]
    fps = np.empty(dist.shape[0], np.int64)
    nearest = np.full(n, np.inf, np.float32)
    tiny = np.float32(1e-30)  # larger == 0 gives ratio 0 and distance 0, as numpy's
    far = 0
    for i in range(dist.shape[0]):
        fps[i] = far
        x0, y0 = xs[far], ys[far]
        row = dist[i]
        for j in range(n):  # no branch: the loop vectorises
            dx, dy = abs(xs[j] - x0), abs(ys[j] - y0)
            larger, smaller = max(dx, dy), min(dx, dy)
            ratio = smaller / max(larger, tiny)
            row[j] = larger * np.sqrt(np.float32(np.float64(ratio) * np.float64(ratio) + 1.0))
        best = np.float32(-1.0)
        for j in range(n):
            m = min(nearest[j], row[j])
            nearest[j] = m
            if m > best:  # the first maximum, as argmax
                best = m
                far = j
    return fps, nearest[far]


#: The links of :class:`plugin.guidance.region._SegmentPlan` as the kernels take them:
#: ``(flat_free, width, height, ax, ay, dx, dy, t, half)``, the ``(H * W,)`` row-major bool map and
#: its size, ``(E,)`` float64 segment starts and extents (px), ``(T,)`` float64 sample positions
#: in [0, 1] and half the side of the square tested around a sample (px).
Segments = tuple


@numba.njit(cache=True, nogil=True)
def segments_clear(segments: Segments, sel: np.ndarray) -> np.ndarray:
    """Whether each segment ``sel`` of ``segments`` (see :data:`Segments`) keeps the square around
    every sample on free cells: :class:`plugin.guidance.region._SegmentPlan`'s samples, one segment
    at a time, stopping at its first blocked sample. Returns ``(len(sel),)`` bool."""
    out = np.empty(sel.size, np.bool_)
    for i in range(sel.size):
        out[i] = _segment_clear(segments, sel[i])
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _segment_clear(segments: Segments, e: int) -> bool:  # pragma: no cover - compiled
    """:func:`segments_clear` of segment ``e``."""
    flat_free, width, height, ax, ay, dx, dy, t, half = segments
    for k in range(t.size):
        x = ax[e] + t[k] * dx[e]
        y = ay[e] + t[k] * dy[e]
        x0 = int(min(max(np.rint(x - half), 0.0), width - 1.0))
        x1 = int(min(max(np.rint(x + half), 0.0), width - 1.0))
        y0 = int(min(max(np.rint(y - half), 0.0), height - 1.0)) * width
        y1 = int(min(max(np.rint(y + half), 0.0), height - 1.0)) * width
        if not (flat_free[y0 + x0] and flat_free[y0 + x1] and flat_free[y1 + x0] and flat_free[y1 + x1]):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def lazy_bfs(
    num_nodes: int,
    nbr: np.ndarray,
    edge_of: np.ndarray,
    indptr: np.ndarray,
    root: int,
    target: int,
    known: np.ndarray,
    segments: Segments,
) -> np.ndarray:
    """:func:`plugin.guidance.region._bfs_parents` compiled: the same level-synchronous BFS, links
    tested when reached (:func:`_segment_clear`), the last frontier node of a level linking a node
    its parent.

    Args:
        num_nodes: nodes.
        nbr, edge_of: ``(2E,)`` int64, every node's neighbours and their links, node by node.
        indptr: ``(num_nodes + 1,)`` int64, where each node's entries start.
        root, target: the BFS's start and goal.
        known: ``(E,)`` int8, 1 = free, 2 = blocked, 0 = to be sampled (updated in place).
        segments: the links' samples (:data:`Segments`).

    Returns:
        ``(num_nodes,)`` int64 parents, -1 = unreached, the root its own.
    """
    parent = np.full(num_nodes, -1, np.int64)
    level_of = np.full(num_nodes, -1, np.int64)
    parent[root] = root
    level_of[root] = 0
    frontier = np.array([root], np.int64)
    level = 0
    while frontier.size and parent[target] < 0:
        level += 1
        reached = np.empty(num_nodes, np.int64)
        n_reached = 0
        for u in frontier:
            for p in range(indptr[u], indptr[u + 1]):
                c = nbr[p]
                if parent[c] >= 0 and level_of[c] != level:  # reached before this level
                    continue
                e = edge_of[p]
                if known[e] == 0:
                    known[e] = 1 if _segment_clear(segments, e) else 2
                if known[e] == 1:
                    if level_of[c] != level:
                        reached[n_reached] = c
                        n_reached += 1
                    parent[c] = u  # the last frontier node to link it wins
                    level_of[c] = level
        frontier = np.sort(reached[:n_reached])
    return parent


@numba.njit(cache=True, nogil=True)
def close_pairs(
    xy: np.ndarray, cell: np.ndarray, ncx: int, ncy: int, order: np.ndarray, first: np.ndarray, r2: float
) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of :func:`plugin.guidance.region._close_pairs`, in its order: for each of the
    offsets (0, 0), (1, 0), (-1, 1), (0, 1), (1, 1), every point ``i`` in index order against the
    points ``j`` of the offset cell in ``order``; kept when ``|xy[j] - xy[i]|^2 <= r2`` (and ``j > i``
    in the own cell).

    Args:
        xy: ``(P, 2)`` float64 points.
        cell: ``(P, 2)`` int64 bucket of each point.
        ncx, ncy: buckets along x and y.
        order: ``(P,)`` int64 points sorted by bucket id (stably).
        first: ``(ncx * ncy + 1,)`` int64, where each bucket's points start in ``order``.
        r2: the squared radius.

    Returns:
        ``(src, dst)`` int64.
    """
    n = xy.shape[0]
    src = np.empty(4 * n + 16, np.int64)
    dst = np.empty(4 * n + 16, np.int64)
    count = 0
    for offset in range(5):
        ox = (0, 1, -1, 0, 1)[offset]
        oy = (0, 0, 1, 1, 1)[offset]
        for i in range(n):
            nx, ny = cell[i, 0] + ox, cell[i, 1] + oy
            if nx < 0 or nx >= ncx or ny >= ncy:
                continue
            target = ny * ncx + nx
            for p in range(first[target], first[target + 1]):
                j = order[p]
                d0 = xy[j, 0] - xy[i, 0]
                d1 = xy[j, 1] - xy[i, 1]
                if d0 * d0 + d1 * d1 <= r2 and (offset > 0 or j > i):
                    if count == src.size:
                        src = _grown(src, count, count + 1)
                        dst = _grown(dst, count, count + 1)
                    src[count] = i
                    dst[count] = j
                    count += 1
    return src[:count].copy(), dst[:count].copy()


@numba.njit(cache=True, nogil=True)
def segments_to_sample(
    ax: np.ndarray,
    ay: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    width: int,
    height: int,
    clearance: np.ndarray,
    margin: float,
) -> tuple[np.ndarray, np.ndarray, float]:
    """What :class:`plugin.guidance.region._SegmentPlan` decides before sampling, with the same
    float operations: ``(out, todo, longest)``, ``(E,)`` bool whether both ends lie on the map,
    the int64 indices of those not covered by the two clearance discs of their ends (every one
    when ``clearance`` is empty), and the longest of those (-1 when none).

    Args:
        ax, ay, dx, dy: ``(E,)`` float64 segment starts and extents, px.
        width, height: the map's size.
        clearance: ``(H, W)`` the map's clearance, px, or ``(0, 0)`` for none.
        margin: the discs' margin, px.
    """
    n = ax.size
    out = np.empty(n, np.bool_)
    todo = np.empty(n, np.int64)
    count = 0
    longest = -1.0
    use_discs = clearance.shape[0] > 0
    for e in range(n):
        bx, by = ax[e] + dx[e], ay[e] + dy[e]
        on = (ax[e] >= -0.5) and (ax[e] < width - 0.5) and (ay[e] >= -0.5) and (ay[e] < height - 0.5)
        on = on and (bx >= -0.5) and (bx < width - 0.5) and (by >= -0.5) and (by < height - 0.5)
        out[e] = on
        if not on:
            continue
        length = np.sqrt(dx[e] * dx[e] + dy[e] * dy[e])
        if use_discs:
            reach = 0.0
            for px, py in ((ax[e], ay[e]), (bx, by)):
                cx, cy = np.rint(px), np.rint(py)
                off = np.sqrt((px - cx) ** 2 + (py - cy) ** 2)
                reach += max(clearance[int(cy), int(cx)] - off - margin, 0.0)
            if reach > length:
                continue
        todo[count] = e
        count += 1
        longest = max(longest, length)
    return out, todo[:count].copy(), longest


@numba.njit(cache=True, nogil=True)
def crowd_walk(
    x: np.ndarray,
    y: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    steps: np.ndarray,
    code: np.ndarray,
    field: np.ndarray,
    origin_x: float,
    origin_y: float,
    resolution: float,
    out: np.ndarray,
) -> None:
    """:meth:`plugin.world.crowd.MapFlow.walk`'s steps compiled, person by person within each step
    (whoever would end blocked stops only in a step where anyone moving is near an obstacle, as
    there), with the same float operations. ``x, y, vx, vy`` ``(M,)`` float64 are updated in
    place; ``steps`` ``(M, T)`` s; ``code`` the flat padded cell codes; ``field`` ``(H, W)``
    float32 the distance field, m; ``out`` ``(M, T, 2)`` is filled."""
    m, t = steps.shape
    h, w = field.shape
    wp = w + 2
    speed = np.empty(m)
    for i in range(m):
        speed[i] = np.hypot(vx[i], vy[i])
    nx = np.empty(m)
    ny = np.empty(m)
    cell = np.empty(m, np.int64)
    for k in range(t):
        any_near = False
        for i in range(m):
            nx[i] = x[i] + vx[i] * steps[i, k]
            ny[i] = y[i] + vy[i] * steps[i, k]
            cell[i] = _padded_cell(nx[i], ny[i], origin_x, origin_y, resolution, h, w)
            if (code[cell[i]] & 1) and speed[i] > 0:
                any_near = True
                row, col = cell[i] // wp - 1, cell[i] % wp - 1
                c0, c1 = max(col - 1, 0), min(col + 1, w - 1)
                r0, r1 = max(row - 1, 0), min(row + 1, h - 1)
                d_col = (field[row, c1] - field[row, c0]) / max(c1 - c0, 1)
                d_row = (field[r1, col] - field[r0, col]) / max(r1 - r0, 1)
                g0, g1 = d_col, -d_row
                norm = max(np.hypot(g0, g1), 1e-6)
                n0, n1 = g0 / norm, g1 / norm
                vn = vx[i] * n0 + vy[i] * n1
                if vn < 0:
                    vx[i] -= vn * n0
                    vy[i] -= vn * n1
                    along = np.hypot(vx[i], vy[i])
                    if along > 0.3 * speed[i]:
                        scale = speed[i] / max(along, 1e-9)
                        vx[i] *= scale
                        vy[i] *= scale
                    nx[i] = x[i] + vx[i] * steps[i, k]
                    ny[i] = y[i] + vy[i] * steps[i, k]
                    cell[i] = _padded_cell(nx[i], ny[i], origin_x, origin_y, resolution, h, w)
        for i in range(m):
            if any_near and code[cell[i]] >= 2:
                nx[i], ny[i] = x[i], y[i]
                vx[i] = 0.0
                vy[i] = 0.0
            x[i], y[i] = nx[i], ny[i]
            out[i, k, 0] = x[i]
            out[i, k, 1] = y[i]


@numba.njit(cache=True, nogil=True, inline="always")
def _padded_cell(x: float, y: float, ox: float, oy: float, res: float, h: int, w: int) -> int:  # pragma: no cover
    """:meth:`plugin.world.crowd.MapFlow._padded_cells` of one point."""
    col = np.rint((x - ox) / res - 0.5)
    row = np.rint(h - 0.5 - (y - oy) / res)
    col = min(max(col + 1.0, 0.0), w + 1.0)
    row = min(max(row + 1.0, 0.0), h + 1.0)
    return int(row * (w + 2) + col)
