"""Compiled kernels (numba) of :mod:`plugin.world.geodesic`: its banded Dijkstra's loop.

numba is not a plugin dependency (``pip install 'namr-rrt[fast]'`` or ``[full]`` adds it), so
nothing imports this module but :func:`plugin.world.geodesic.compiled_search`, on the first search
of a process, and only when numba imports. The kernel is the numpy loop's algorithm written cell by
cell, about 10 x faster on a 300 x 300 map (the numpy loop pays ~25 calls a round, one round per
cell of the largest cost). Both compute the same float64 sums along the same moves, so the fields
are bit-identical (``tests/plugin/test_geodesic_reference.py`` runs both). Loading numba and the
cached machine code takes ~0.5 s once per process (the first compile ~1.5 s, then cached on disk).
The kernel releases the GIL (``nogil``), so a search in the heuristic's background thread runs
beside the planning cycle.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["band_search"]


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
