"""Compiled kernels (numba): imported only through :func:`plugin.world.compiled.kernels`.

numba is not a plugin dependency (``pip install 'namr-rrt[fast]'`` or ``[full]`` adds it). Each
kernel is the numpy code's algorithm written element by element, with the same floating-point
operations in the same order, so the results are bit-identical (the tests run both):

- :func:`band_search`: the banded Dijkstra's rounds of :mod:`plugin.world.geodesic`, about 10 x
  the numpy loop on a 300 x 300 map (that loop pays ~25 calls a round, one round per cell of the
  largest cost; ``tests/plugin/test_geodesic_reference.py``);
- :func:`farthest_points`: the farthest point sampling of :mod:`plugin.guidance.pointnet_indices`,
  with numpy's float32 complex ``abs`` reproduced (``tests/plugin/test_pointnet_indices_reference.py``).

Both release the GIL (``nogil``), so the heuristic's background inference runs beside the
planning cycle.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["band_search", "farthest_points"]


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


@numba.njit(cache=True, nogil=True)
def segments_clear(
    flat_free: np.ndarray,
    width: int,
    height: int,
    ax: np.ndarray,
    ay: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    t: np.ndarray,
    half: float,
) -> np.ndarray:
    """Whether each segment ``(ax, ay) + t * (dx, dy)`` keeps the step-wide square around every
    sample ``t`` on free cells: :class:`plugin.guidance.region._SegmentPlan`'s samples, one segment
    at a time, stopping at its first blocked sample.

    Args:
        flat_free: ``(H * W,)`` bool map, row-major.
        width, height: the map's size.
        ax, ay, dx, dy: ``(E,)`` float64 segment starts and extents, px.
        t: ``(T,)`` float64 sample positions in [0, 1].
        half: half the square's side, px.

    Returns:
        ``(E,)`` bool.
    """
    out = np.empty(ax.size, np.bool_)
    for e in range(ax.size):
        ok = True
        for k in range(t.size):
            x = ax[e] + t[k] * dx[e]
            y = ay[e] + t[k] * dy[e]
            x0 = int(min(max(np.rint(x - half), 0.0), width - 1.0))
            x1 = int(min(max(np.rint(x + half), 0.0), width - 1.0))
            y0 = int(min(max(np.rint(y - half), 0.0), height - 1.0)) * width
            y1 = int(min(max(np.rint(y + half), 0.0), height - 1.0)) * width
            if not (flat_free[y0 + x0] and flat_free[y0 + x1] and flat_free[y1 + x0] and flat_free[y1 + x1]):
                ok = False
                break
        out[e] = ok
    return out
