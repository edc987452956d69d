"""datagen.astar returns the very cells of the search it replaced (datagen labels come from them).

The reference below is that search, in plain Python: an indexed binary heap with top-down sifts,
a closed set, g by cell, the moves in :data:`datagen.astar.MOVES` order. Of several optimal paths
the heap's handling of equal keys picks one, so any other queue (a 4-ary heap changed 18 of 2028
paths on such maps) fails here even though its paths are optimal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from datagen.astar import _DIAG, _UNIT, MOVES, _octile, passable_mask, shortest_path
from plugin.guidance.features import clearance_map


def reference_path(passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    h, w = passable.shape
    inf = 1 << 62
    g = [inf] * (h * w)
    parent = [-1] * (h * w)
    closed = [False] * (h * w)
    pos = [-1] * (h * w)
    heap: list[int] = []
    hf: list[int] = []
    hg: list[int] = []

    def better(f1: int, g1: int, f2: int, g2: int) -> bool:
        return f1 < f2 or (f1 == f2 and g1 > g2)

    def put(i: int, node: int, fv: int, gv: int) -> None:
        heap[i], hf[i], hg[i] = node, fv, gv
        pos[node] = i

    def sift_up(i: int) -> None:
        node, fv, gv = heap[i], hf[i], hg[i]
        while i > 0 and better(fv, gv, hf[(i - 1) >> 1], hg[(i - 1) >> 1]):
            up = (i - 1) >> 1
            put(i, heap[up], hf[up], hg[up])
            i = up
        put(i, node, fv, gv)

    def sift_down(size: int) -> None:
        node, fv, gv = heap[0], hf[0], hg[0]
        i = 0
        while 2 * i + 1 < size:
            c = 2 * i + 1
            if c + 1 < size and better(hf[c + 1], hg[c + 1], hf[c], hg[c]):
                c += 1
            if not better(hf[c], hg[c], fv, gv):
                break
            put(i, heap[c], hf[c], hg[c])
            i = c
        put(i, node, fv, gv)

    sx, sy = start
    gx, gy = goal
    s, t = sy * w + sx, gy * w + gx
    g[s] = 0
    heap.append(s), hf.append(_octile(sx - gx, sy - gy)), hg.append(0)
    pos[s] = 0
    while heap:
        cur = heap[0]
        pos[cur] = -1
        last = (heap.pop(), hf.pop(), hg.pop())
        if heap:
            heap[0], hf[0], hg[0] = last
            sift_down(len(heap))
        if cur == t:
            break
        closed[cur] = True
        cy, cx = divmod(cur, w)
        for k, (dx, dy) in enumerate(MOVES):
            nx, ny = cx + dx, cy + dy
            if not (0 <= nx < w and 0 <= ny < h and passable[ny, nx]):
                continue
            if k >= 4 and not (passable[cy, nx] and passable[ny, cx]):
                continue
            nb = ny * w + nx
            cand = g[cur] + (_DIAG if k >= 4 else _UNIT)
            if closed[nb] or cand >= g[nb]:
                continue
            g[nb] = cand
            parent[nb] = cur
            slot = pos[nb]
            if slot < 0:
                slot = len(heap)
                heap.append(0), hf.append(0), hg.append(0)
            put(slot, nb, cand + _octile(nx - gx, ny - gy), cand)
            sift_up(slot)
    else:
        return None
    cells = [t]
    while cells[-1] != s:
        cells.append(parent[cells[-1]])
    return [(c % w, c // w) for c in reversed(cells)]


@pytest.mark.parametrize("clearance", [0.0, 1.5])
def test_same_cells_as_the_binary_heap_search_on_random_grids(clearance: float) -> None:
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(5, 36, size=2))
        free = rng.random((h, w)) > rng.uniform(0.0, 0.35)
        if rng.random() < 0.3:  # open ground: the most ties of equal keys
            free[:] = True
            free[rng.integers(h), rng.integers(w)] = False
        passable = passable_mask(free, clearance)
        start = (int(rng.integers(w)), int(rng.integers(h)))
        goal = (int(rng.integers(w)), int(rng.integers(h)))
        got = shortest_path(free, start, goal, clearance=clearance)
        expected = (
            reference_path(passable, start, goal)
            if passable[start[1], start[0]] and passable[goal[1], goal[0]]
            else None
        )
        assert (got is None) == (expected is None)
        if got is not None:
            assert [tuple(c) for c in got[0].tolist()] == expected
            compared += 1
    assert compared >= 100


@pytest.mark.parametrize("clearance", [0.5, 1.0, 2.0, 3.0, 4.5, 7.9, 12.0, 12.1, 20.0])
def test_disc_erosion_equals_the_distance_transform_threshold(clearance: float) -> None:
    """Up to floor(clearance^2) = 144 the mask is an erosion, beyond from the distance transform."""
    rng = np.random.default_rng(int(clearance * 10))
    threshold = math.sqrt(math.floor(clearance * clearance) + 0.5)
    for trial in range(12):
        h, w = (int(v) for v in rng.integers(1, 90, size=2))
        free = rng.random((h, w)) > rng.uniform(0.0, 0.05)
        if trial == 0:
            free[:] = True  # no obstacle: the distance to the border counts
        np.testing.assert_array_equal(passable_mask(free, clearance), free & (clearance_map(free) > threshold))
