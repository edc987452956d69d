"""Optimal grid A*: 8-connected, octile cost (1, sqrt 2), no corner cutting, clearance.

Compiled with numba (``njit(cache=True)``): interpreted, this search loop takes ~0.3 s of CPU on
a default 300x300 map, compiled ~1 ms, which is what makes a 10000-map dataset a one-minute job.
The open list is an indexed binary heap in one flat array of ``(f, g, cell)`` triples by slot
(decrease-key, no duplicates); ties on ``f`` go to the larger ``g`` (deeper node). Which of several
optimal paths is returned depends on how the heap orders entries of equal ``(f, g)``, so the heap
makes exactly the moves of the first implementation (``tests/datagen/test_astar_same_paths.py``
checks the cells against a plain-Python port of it): datagen labels are computed from them.
Cells within ``clearance`` of an obstacle are found by eroding with a disc (exact, and ~40x faster
than the distance transform at the default 3 px).

Costs are exact integers inside the search: a straight step costs ``_UNIT = 2**40`` and a
diagonal ``_DIAG = round(sqrt(2) * 2**40)``. Floating-point sums would make equal-cost paths
differ by rounding noise, which makes the tie-break arbitrary (on open ground every cell of the
parallelogram of optimal paths has the optimal ``f``). The integer order is the exact real order: two
paths of ``a`` straight and ``b`` diagonal steps have equal real cost only when ``(a, b)`` are
equal (sqrt 2 is irrational), and for ``b < 8e5`` the accumulated rounding (``< b / 2`` units) is
smaller than the least non-zero ``|a - a' + (b - b') sqrt 2| * 2**40``. The returned cost is the
float ``a + b * sqrt(2)`` of the returned path.

Grid coordinates are ``(x, y) = (column, row)`` pixels; ``free[y, x]`` is True when passable.
"""

from __future__ import annotations

import math

import cv2
import numba
import numpy as np

from plugin.guidance.features import clearance_map

SQRT2 = math.sqrt(2.0)
_UNIT = 1 << 40
_DIAG = round(SQRT2 * _UNIT)
_INF = 1 << 62

# The 8 moves (dx, dy), in the order _astar tries them; diagonal moves are the last four.
MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))
_MX = tuple(dx for dx, _ in MOVES)
_MY = tuple(dy for _, dy in MOVES)


def passable_mask(free: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """Cells A* may enter: free cells farther than ``clearance`` px from every obstacle.

    Args:
        free: ``(H, W)`` bool, True = free.
        clearance: pixels, >= 0. A cell is blocked when its Euclidean distance to the nearest
            obstacle cell (:func:`plugin.guidance.features.clearance_map`) is <= ``clearance``; 0 keeps
            exactly the free cells.

    Returns:
        ``(H, W)`` bool, True = passable.
    """
    free = _check_free(free)
    if not clearance >= 0.0:
        raise ValueError(f"clearance must be >= 0 px, got {clearance}")
    if clearance == 0.0:
        return free.copy()
    # Distances between cell centres are square roots of integers k, so "distance <= clearance"
    # is "k <= floor(clearance^2)": a cell is blocked exactly when an obstacle cell lies in the
    # disc of offsets dx^2 + dy^2 <= floor(clearance^2) around it.
    radius_sq = math.floor(clearance * clearance)
    if radius_sq <= _ERODE_MAX_RADIUS_SQ:
        return _erode_disc(free, radius_sq)
    # Large discs: from the distance transform. The threshold sqrt(floor(clearance^2) + 1/2) lies
    # strictly between the two neighbouring sqrt(k), far beyond the ~1e-6 float32 noise of the
    # distance transform (which in OpenCV even depends on the input's memory alignment).
    threshold = math.sqrt(radius_sq + 0.5)
    return free & (clearance_map(free) > threshold)


#: Largest ``floor(clearance^2)`` done by erosion: up to clearance ~12 px the disc erosion is
#: faster than the distance transform (300 px map, clearance 3: 0.06 ms against 2.7 ms; clearance
#: 20: 3.7 ms against 3.2 ms, measured in one run on this machine).
_ERODE_MAX_RADIUS_SQ = 144


def _erode_disc(free: np.ndarray, radius_sq: int) -> np.ndarray:
    """``free`` eroded by the disc ``dx^2 + dy^2 <= radius_sq``: the cells with no obstacle cell in it.

    Outside the map is free (not an obstacle), as in :func:`plugin.guidance.features.clearance_map`,
    except on a map without any obstacle, where that transform measures the distance to the
    border (the cells just outside count as obstacles): the same is done here.
    """
    r = math.isqrt(radius_sq)
    d = np.arange(-r, r + 1)
    kernel = (d[:, None] ** 2 + d[None, :] ** 2 <= radius_sq).astype(np.uint8)
    grid = np.ascontiguousarray(free).view(np.uint8)
    if grid.all():
        padded = cv2.erode(np.pad(grid, 1), kernel, borderType=cv2.BORDER_CONSTANT, borderValue=1)
        return padded[1:-1, 1:-1].astype(bool)
    return cv2.erode(grid, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=1).view(np.bool_)


def shortest_path(
    free: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    clearance: float = 0.0,
) -> tuple[np.ndarray, float] | None:
    """Optimal 8-connected path from ``start`` to ``goal``.

    Straight steps cost 1, diagonal steps sqrt(2); a diagonal step needs both side cells
    passable (no corner cutting); cells within ``clearance`` px of an obstacle are blocked
    (see :func:`passable_mask`).

    Args:
        free: ``(H, W)`` bool, True = free.
        start, goal: ``(x, y)`` int pixels inside the map.
        clearance: pixels, >= 0.

    Returns:
        ``(path, cost)``: ``path`` is ``(K, 2)`` int64 ``(x, y)`` cells from start to goal inclusive,
        ``cost`` its octile length in pixels (float); ``None`` when the goal is unreachable,
        including when start or goal is itself blocked.
    """
    if clearance == 0.0:  # the mask would be a copy of free; the search only reads it
        return shortest_path_masked(_check_free(free), start, goal)
    return shortest_path_masked(passable_mask(free, clearance), start, goal)


def shortest_path_masked(
    passable: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
) -> tuple[np.ndarray, float] | None:
    """:func:`shortest_path` on an already computed :func:`passable_mask` (no clearance step)."""
    passable = _check_free(passable, name="passable")
    height, width = passable.shape
    sx, sy = _check_cell(start, "start", width, height)
    gx, gy = _check_cell(goal, "goal", width, height)
    if not (passable[sy, sx] and passable[gy, gx]):
        return None
    path, cost = _astar(np.ascontiguousarray(passable), sx, sy, gx, gy, *_workspace(passable.size))
    if path.shape[0] == 0:
        return None
    return path, float(cost)


def _check_free(free: np.ndarray, name: str = "free") -> np.ndarray:
    arr = np.asarray(free)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} must be a non-empty (H, W) array, got shape {arr.shape}")
    if arr.dtype != np.bool_:
        if not np.isin(arr, (0, 1)).all():
            raise ValueError(f"{name} must be bool (or 0/1), got dtype {arr.dtype} with other values")
        arr = arr.astype(bool)
    return arr


def _check_cell(cell: tuple[int, int], name: str, width: int, height: int) -> tuple[int, int]:
    try:
        x, y = (int(v) for v in cell)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be an (x, y) pair of ints, got {cell!r}") from err
    if (x, y) != tuple(cell):
        raise ValueError(f"{name} must be integer pixels, got {cell!r}")
    if not (0 <= x < width and 0 <= y < height):
        raise ValueError(f"{name} {(x, y)} is outside the {width}x{height} map")
    return x, y


@numba.njit(cache=True, inline="always")
def _octile(dx: int, dy: int) -> int:
    """Exact integer octile distance of an offset (the cost on an obstacle-free grid)."""
    dx = abs(dx)
    dy = abs(dy)
    return _UNIT * max(dx, dy) + (_DIAG - _UNIT) * min(dx, dy)


def _workspace(n: int) -> tuple[np.ndarray, ...]:
    """Per-process search arrays for ``n`` cells, kept clean between calls.

    Fresh multi-megabyte allocations cost ~0.7 ms per call in page faults, more than a whole
    search on an open 300x300 map; :func:`_astar` resets only the entries it touched.
    """
    ws = _WORKSPACES.get(n)
    if ws is None:
        ws = (
            np.full(n, _UNSEEN, dtype=np.int32),  # by cell: heap slot, _UNSEEN or _CLOSED
            np.zeros(n, dtype=np.uint8),  # by cell: the move (index in MOVES) that reached it
            np.empty(3 * n, dtype=np.int64),  # heap: f, g, cell by slot
            np.empty(n, dtype=np.int32),  # cells whose state was changed
        )
        _WORKSPACES.clear()
        _WORKSPACES[n] = ws
    return ws


_WORKSPACES: dict[int, tuple[np.ndarray, ...]] = {}
_UNSEEN = -1
_CLOSED = -2


@numba.njit(cache=True)
def _astar(
    passable: np.ndarray,
    sx: int,
    sy: int,
    gx: int,
    gy: int,
    state: np.ndarray,
    move: np.ndarray,
    hk: np.ndarray,
    touched: np.ndarray,
) -> tuple[np.ndarray, float]:
    """Returns ``(path (K, 2) int64, cost)``; K = 0 when unreachable. Start/goal must be passable.

    The workspace arrays (see :func:`_workspace`) must be clean on entry and are clean on return.

    A cell is unseen, in the heap (``state`` = its slot; its ``g`` is the slot's) or closed. The
    octile heuristic is consistent in these integer costs, so a closed cell has its optimal ``g``
    and is never offered a smaller one (the search that also compared offers against closed
    cells expanded the same cells in the same order). The moves are tried in the order of
    :data:`MOVES`: the order of the pushes decides which of equal keys the heap gives first,
    hence which of several optimal paths is returned, so the heap must make exactly the moves
    of the indexed binary heap it replaced. It does: slot ``i`` holds ``f, g, cell`` at
    ``hk[3 i : 3 i + 3]`` (one cache line for two siblings), and a pop takes the hole down the
    better children to a leaf, then the last entry up while its parent is not strictly better
    (Floyd's bottom-up sift-down: along that path the strictly better entries are a prefix, so
    the entry lands where the top-down sift-down, which stops at the first child not strictly
    better, puts it). Sifts are written out in the loop (a call per push cost more than the move).
    """
    height, width = passable.shape
    free = passable.ravel()
    start = sy * width + sx
    goal = gy * width + gx
    touched[0] = start
    num_touched = 1
    hk[0] = _octile(sx - gx, sy - gy)
    hk[1] = 0
    hk[2] = start
    state[start] = 0
    size = 1
    found = False
    while size > 0:
        cur = hk[2]
        gc = hk[1]
        state[cur] = _CLOSED
        size -= 1
        if size > 0:
            last = 3 * size
            fv, gv, node = hk[last], hk[last + 1], hk[last + 2]
            i = 0
            child = 1
            while child < size:
                c = 3 * child
                cf, cg = hk[c], hk[c + 1]
                if child + 1 < size:
                    rf, rg = hk[c + 3], hk[c + 4]
                    if rf < cf or (rf == cf and rg > cg):
                        child += 1
                        c += 3
                        cf, cg = rf, rg
                j = 3 * i
                hk[j], hk[j + 1] = cf, cg
                moved = hk[c + 2]
                hk[j + 2] = moved
                state[moved] = i
                i = child
                child = 2 * i + 1
            while i > 0:  # up past entries of equal key too (not like the push's sift-up)
                above = (i - 1) >> 1
                a3 = 3 * above
                uf, ug = hk[a3], hk[a3 + 1]
                if uf < fv or (uf == fv and ug > gv):
                    break
                j = 3 * i
                hk[j], hk[j + 1] = uf, ug
                moved = hk[a3 + 2]
                hk[j + 2] = moved
                state[moved] = i
                i = above
            j = 3 * i
            hk[j], hk[j + 1], hk[j + 2] = fv, gv, node
            state[node] = i
        if cur == goal:
            found = True
            break
        cy = cur // width
        cx = cur - cy * width
        right = cx + 1 < width and free[cur + 1]
        left = cx > 0 and free[cur - 1]
        down = cy + 1 < height and free[cur + width]
        up = cy > 0 and free[cur - width]
        moves = 0
        if right:
            moves |= 1
        if left:
            moves |= 2
        if down:
            moves |= 4
        if up:
            moves |= 8
        if right and down and free[cur + width + 1]:
            moves |= 16
        if right and up and free[cur - width + 1]:
            moves |= 32
        if left and down and free[cur + width - 1]:
            moves |= 64
        if left and up and free[cur - width - 1]:
            moves |= 128
        for k in range(8):
            if not (moves >> k) & 1:
                continue
            nx = cx + _MX[k]
            ny = cy + _MY[k]
            nb = ny * width + nx
            slot = state[nb]
            if slot == _CLOSED:
                continue
            cand = gc + (_UNIT if k < 4 else _DIAG)
            if slot == _UNSEEN:
                touched[num_touched] = nb
                num_touched += 1
                slot = size
                size += 1
            elif cand >= hk[3 * slot + 1]:
                continue
            move[nb] = k
            fv = cand + _octile(nx - gx, ny - gy)
            i = slot
            while i > 0:  # up while strictly better than the entry above
                above = (i - 1) >> 1
                a3 = 3 * above
                uf = hk[a3]
                if not (fv < uf or (fv == uf and cand > hk[a3 + 1])):
                    break
                j = 3 * i
                hk[j], hk[j + 1] = uf, hk[a3 + 1]
                moved = hk[a3 + 2]
                hk[j + 2] = moved
                state[moved] = i
                i = above
            j = 3 * i
            hk[j], hk[j + 1], hk[j + 2] = fv, cand, nb
            state[nb] = i
    path = np.empty((0, 2), dtype=np.int64)
    cost = np.inf
    if found:
        length = 1
        node = goal
        while node != start:
            k = move[node]
            node -= _MY[k] * width + _MX[k]
            length += 1
        path = np.empty((length, 2), dtype=np.int64)
        node = goal
        diagonals = 0
        for j in range(length - 1, -1, -1):
            y = node // width
            path[j, 0] = node - y * width
            path[j, 1] = y
            if j > 0:
                k = move[node]
                diagonals += k >= 4
                node -= _MY[k] * width + _MX[k]
        cost = (length - 1 - diagonals) + diagonals * SQRT2
    for j in range(num_touched):
        state[touched[j]] = _UNSEEN
    return path, cost
