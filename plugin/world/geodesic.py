"""Static-map analysis shared by the planners and the stand-in heuristic.

* :func:`inflated_free`: cells whose robot disc is free (distance field >= radius).
* :func:`connected`: start and goal in one 8-connected component of the inflated map (a cv2
  flood fill from the start), the cheap reset-time test behind ``Status.GOAL_UNREACHABLE``.
* :func:`cost_to_go` / :func:`descend`: octile Dijkstra from the goal and steepest descent on it;
  :func:`shortcut` shortens a route by line of sight.
* :class:`GoalDistance`: the cost-to-go in metres looked up at world points, used to rank branch
  ends (``selection: geodesic``); one field per (map, radius, goal), memoised.

The Dijkstra is vectorised (numpy, no compiled extension) and settles the search front in
*bands*: with every edge costing at least 1, all open cells whose tentative cost is below
``m + 1`` (``m`` the smallest open cost) are final together, so one numpy round settles a whole
band and the number of rounds is about the largest cost (in cells), not the number of cells. Each
cell's cost is the same float64 sum, in the same order along the same paths, as in a one-cell-at-a-
time heap Dijkstra: the result is bit-identical to the pure-Python implementation it replaced
(tested on random grids). It only touches the goal's connected component and needs ~10 bytes per
map cell (the float64 field, a byte of allowed moves, the padded mask). A round costs ~20 numpy
calls on front-sized arrays, so their constant matters: ``intp`` indices with ``take`` /
``compress`` (int32 fancy indices are cast on every call), all 8 moves of a band cell laid out
move-major with ``inf`` for the moves it may not make (no mask to compress), and the allowed moves
packed by one OpenCV 3 x 3 filter and a table (issue 13: 2000 x 2000 reset 0.53 -> 0.34 s).
Where numba imports (``[fast]`` or ``[full]``, not a plugin dependency), the rounds run compiled
instead (:func:`compiled_search`, :mod:`plugin.world.compiled`): the same sums, several times
faster (docs/heuristic.md, docs/world.md).
"""

from __future__ import annotations

import hashlib
import weakref
from collections import OrderedDict
from typing import Any, Literal

import cv2
import numpy as np

from plugin.world import compiled
from plugin.world.occupancy import OccupancyMap

__all__ = [
    "GoalDistance",
    "compiled_search",
    "connected",
    "cost_to_go",
    "cost_to_go_pair",
    "descend",
    "inflated_free",
    "nearest_cell",
    "shortcut",
]


def inflated_free(occupancy_map: OccupancyMap, radius: float) -> np.ndarray:
    """``(H, W)`` bool: free cells with distance field >= ``radius`` metres."""
    return occupancy_map.free & (occupancy_map.distance_field_m >= radius)


def nearest_cell(
    mask: np.ndarray, occupancy_map: OccupancyMap, xy: np.ndarray, reach: int = 2
) -> tuple[int, int] | None:
    """The True cell of ``mask`` nearest to the cell of ``xy`` within ``reach`` cells, or None."""
    c = occupancy_map.world_to_cell(np.asarray(xy, float))
    h, w = mask.shape
    x0, x1 = max(int(c[0]) - reach, 0), min(int(c[0]) + reach + 1, w)
    y0, y1 = max(int(c[1]) - reach, 0), min(int(c[1]) + reach + 1, h)
    if x0 >= x1 or y0 >= y1:
        return None
    ys, xs = np.nonzero(mask[y0:y1, x0:x1])
    if xs.size == 0:
        return None
    k = int(np.argmin((xs + x0 - c[0]) ** 2 + (ys + y0 - c[1]) ** 2))
    return int(xs[k] + x0), int(ys[k] + y0)


def connected(occupancy_map: OccupancyMap, radius: float, a: np.ndarray, b: np.ndarray) -> bool:
    """True when ``a`` and ``b`` (``(2,)`` metres) lie in one 8-connected component of
    :func:`inflated_free` (each snapped to the nearest inflated-free cell within 2 cells: the disc
    at a point can be free while its cell centre is not).

    A flood fill from ``a``'s cell (work and memory of that component only, one byte per cell).
    """
    mask = inflated_free(occupancy_map, radius)
    ca, cb = nearest_cell(mask, occupancy_map, a), nearest_cell(mask, occupancy_map, b)
    if ca is None or cb is None:
        return False
    if ca == cb:
        return True
    image = mask.view(np.uint8)  # a fresh array: filled in place
    cv2.floodFill(image, None, ca, 2, 0, 0, 8)
    return bool(image[cb[1], cb[0]] == 2)


def passage_radius(
    occupancy_map: OccupancyMap, lo: float, hi: float, a: np.ndarray, b: np.ndarray, tolerance: float = 1e-3
) -> float | None:
    """The widest inflation in ``[lo, hi]`` metres at which ``a`` and ``b`` (``(2,)`` metres) are
    still :func:`connected`: the clearance the narrowest passage between them leaves (to within
    ``tolerance``, rounded down); ``hi`` when they connect at ``hi``, None when not even at ``lo``.

    One flood fill when they connect at ``hi`` (an open map), a bisection of
    ``log2((hi - lo) / tolerance)`` more otherwise.
    """
    if connected(occupancy_map, hi, a, b):
        return float(hi)
    if not connected(occupancy_map, lo, a, b):
        return None
    lo, hi = float(lo), float(hi)
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if connected(occupancy_map, mid, a, b):
            lo = mid
        else:
            hi = mid
    return lo


_SQRT2 = float(np.sqrt(2.0))
_MOVES = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy]
_STEPS = np.array([_SQRT2 if dx and dy else 1.0 for dx, dy in _MOVES])

#: Most recent fields kept (:func:`cost_to_go` and :class:`GoalDistance`: a benchmark repeats map
#: and goal for every run) ...
COST_CACHE_SIZE = 8
#: ... and the bytes they may hold together besides the most recent one (always kept: its owner
#: holds it anyway, so keeping it costs nothing; 10000 x 10000 cells take 800 MB).
COST_CACHE_BYTES = 1 << 30
_cost_cache: OrderedDict[tuple[object, ...], tuple[np.ndarray, np.ndarray | None]] = OrderedDict()


def _digest(mask: np.ndarray) -> bytes:
    return hashlib.blake2b(np.ascontiguousarray(mask).view(np.uint8).data, digest_size=16).digest()


_map_digests: weakref.WeakKeyDictionary[OccupancyMap, bytes] = weakref.WeakKeyDictionary()


def _map_digest(occupancy_map: OccupancyMap) -> bytes:
    """Digest of a map's grid (read-only, so computed once per map object)."""
    digest = _map_digests.get(occupancy_map)
    if digest is None:
        digest = _map_digests[occupancy_map] = _digest(occupancy_map.free)
    return digest


def _cache_get(key: tuple[object, ...]) -> tuple[np.ndarray, np.ndarray | None] | None:
    hit = _cost_cache.get(key)
    if hit is not None:
        _cost_cache.move_to_end(key)
    return hit


def _cache_trim(incoming: int) -> None:
    """Drop the oldest entries until one more entry of ``incoming`` bytes fits."""
    while _cost_cache and (
        len(_cost_cache) >= COST_CACHE_SIZE
        or sum(field.nbytes for field, _ in _cost_cache.values()) + incoming > COST_CACHE_BYTES
    ):
        _cost_cache.popitem(last=False)


def _field_bytes(shape: tuple[int, ...]) -> int:
    return 8 * (shape[0] + 2) * (shape[1] + 2)


def _cost_key(mask: np.ndarray, goal: tuple[int, int]) -> tuple[object, ...]:
    """The memo key of :func:`cost_to_go`'s field of ``mask`` (contiguous bool) toward ``goal``."""
    return ("cost", mask.shape, _digest(mask), (int(goal[0]), int(goal[1])))


def cost_to_go(passable: np.ndarray, goal: tuple[int, int], memo: bool = True) -> np.ndarray:
    """Octile shortest-path cost (pixels) from every cell to ``goal``; inf where unreachable.

    8-connected, diagonal moves cost sqrt 2 and need both side cells passable (no corner cutting).
    The result is a read-only float64 ``(H, W)`` view (of a padded array), memoised for the last
    :data:`COST_CACHE_SIZE` fields (keyed by a digest of the mask and the goal).

    Args:
        passable: ``(H, W)`` bool.
        goal: ``(x, y)`` cell; must be passable.
        memo: False = neither look up nor store the field (one that will not be asked for again,
            e.g. from a robot's current cell: it would only push useful fields out of the memo).
    """
    mask = np.ascontiguousarray(passable, dtype=bool)
    if not memo:
        padded = _dijkstra_padded(mask, goal)
        padded.setflags(write=False)
        return padded[1:-1, 1:-1]
    key = _cost_key(mask, goal)
    hit = _cache_get(key)
    if hit is None:
        _cache_trim(_field_bytes(mask.shape))
        padded = _dijkstra_padded(mask, goal)
        padded.setflags(write=False)
        hit = (padded[1:-1, 1:-1], None)
        _cost_cache[key] = hit
    return hit[0]


def _move_tables() -> tuple[np.ndarray, np.ndarray]:
    """The 3 x 3 kernel that gives bit ``k`` to neighbour ``_MOVES[k]`` and the ``(256,)`` uint8
    table from those 8 neighbour bits to the moves they allow (the neighbour passable, and for a
    diagonal both side cells too: no corner cutting)."""
    kernel = np.zeros((3, 3), np.float32)
    for k, (dx, dy) in enumerate(_MOVES):
        kernel[1 + dy, 1 + dx] = 1 << k
    bit = {move: k for k, move in enumerate(_MOVES)}
    codes = np.arange(256)
    table = np.zeros(256, np.uint8)
    for k, (dx, dy) in enumerate(_MOVES):
        ok = (codes >> k) & 1
        if dx and dy:
            ok &= (codes >> bit[(dx, 0)]) & (codes >> bit[(0, dy)]) & 1
        table |= (ok << k).astype(np.uint8)
    return kernel, table


_NEIGHBOUR_KERNEL, _ALLOWED_TABLE = _move_tables()


def _allowed_moves(padded: np.ndarray) -> np.ndarray:
    """``(H + 2, W + 2)`` uint8: bit ``k`` set when move ``_MOVES[k]`` from the cell is allowed
    (both cells passable, and for a diagonal both side cells: no corner cutting); 0 on the ring.

    Two OpenCV passes: a 3 x 3 filter packs the 8 neighbours' passability into a byte (sums of
    distinct powers of two, exact), a table maps it to the allowed moves; 0 where the cell is
    blocked.
    """
    cells = np.ascontiguousarray(padded, dtype=bool).view(np.uint8)
    code = cv2.filter2D(cells, cv2.CV_8U, _NEIGHBOUR_KERNEL, borderType=cv2.BORDER_CONSTANT)
    bits = cv2.LUT(code, _ALLOWED_TABLE)
    del code
    np.multiply(bits, cells, out=bits)
    return np.asarray(bits)


def _dijkstra_padded(passable: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """:func:`cost_to_go` without the memo, on the grid padded by one impassable ring:
    ``(H + 2, W + 2)`` float64 (inf on the ring)."""
    return _search(passable, goal)[0]


#: ``(256, 8)`` bool: the moves (bits of :func:`_allowed_moves`) one byte allows.
_MOVE_BITS = np.unpackbits(np.arange(256, dtype=np.uint8)[:, None], axis=1, count=8, bitorder="little").view(bool)
#: ``(8, 256)`` float64: each move's step where the byte allows it, inf where it does not.
_STEP_OR_INF = np.ascontiguousarray(np.where(_MOVE_BITS, _STEPS, np.inf).T)


def cost_to_go_pair(passable: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """``(cost_to_go(passable, a, memo=False), cost_to_go(passable, b))`` at the cost of about one.

    When ``b``'s field is not memoised, both come from one banded search over the grid laid out
    twice side by side (a blocked column between the copies), seeded at ``a`` in the left copy and
    ``b`` in the right: a round's numpy calls serve both fronts, and the rounds, not the cells,
    dominate the search on small grids. The copies do not touch, and every cell's cost is the
    minimum over its neighbours' final costs plus the step whatever the order of the rounds, so
    each field is bit-identical to its own search (tested). ``b``'s field is then memoised.

    Args:
        passable: ``(H, W)`` bool.
        a, b: ``(x, y)`` passable cells.

    Returns:
        Two read-only float64 ``(H, W)`` fields (pixels; inf where unreachable).
    """
    mask = np.ascontiguousarray(passable, dtype=bool)
    key = _cost_key(mask, b)
    hit = _cache_get(key)
    if hit is not None:
        return cost_to_go(mask, a, memo=False), hit[0]
    h, w = mask.shape
    twice = np.zeros((h, 2 * w + 1), dtype=bool)
    twice[:, :w] = mask
    twice[:, w + 1 :] = mask
    padded = _search(twice, a, (int(b[0]) + w + 1, int(b[1])))[0]
    padded.setflags(write=False)
    from_a = padded[1:-1, 1 : w + 1]
    own = np.full((h + 2, w + 2), np.inf)  # b's field in cost_to_go's padded layout, for the memo
    own[1:-1, 1:-1] = padded[1:-1, w + 2 : -1]
    own.setflags(write=False)
    to_b = own[1:-1, 1:-1]
    _cache_trim(_field_bytes(mask.shape))
    _cost_cache[key] = (to_b, None)
    return from_a, to_b


def compiled_search() -> Any:
    """:func:`plugin.world.kernels.band_search` where numba imports (:func:`plugin.world.compiled.kernels`),
    else None (the numpy rounds run)."""
    module = compiled.kernels()
    return None if module is None else module.band_search


def _search(passable: np.ndarray, goal: tuple[int, int], *more: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The banded Dijkstra: ``(field, bits)``, the padded ``(H + 2, W + 2)`` float64 cost-to-go
    (inf on the ring and wherever unreachable) and the flat ``(H + 2) * (W + 2)`` uint8
    :func:`_allowed_moves` of the padded grid (the relaxation sweeps start from its cells).

    Every open cell below ``m + 1`` (``m`` the cheapest open cost) is final, as moves cost >= 1: one
    round settles that band and relaxes its allowed moves, compiled (:func:`compiled_search`) or
    in numpy (:func:`_band_loop`), with the same result.
    """
    h, w = passable.shape
    for gx, gy in (goal, *more):
        if not (0 <= int(gx) < w and 0 <= int(gy) < h) or not passable[int(gy), int(gx)]:
            raise ValueError(f"goal cell {(gx, gy)} is not passable")
    padded = np.zeros((h + 2, w + 2), bool)
    padded[1:-1, 1:-1] = passable
    wp = w + 2
    bits = _allowed_moves(padded).ravel()
    del padded
    dist = np.full(bits.size, np.inf)
    offsets = np.array([dy * wp + dx for dx, dy in _MOVES], dtype=np.intp)[:, None]
    seeds = np.unique(np.array([(int(gy) + 1) * wp + int(gx) + 1 for gx, gy in (goal, *more)], dtype=np.intp))
    kernel = compiled_search()
    if kernel is not None:
        kernel(bits, dist, offsets.ravel(), _STEPS, seeds)
    else:
        _band_loop(bits, dist, offsets, seeds)
    return dist.reshape(h + 2, w + 2), bits


def _band_loop(bits: np.ndarray, dist: np.ndarray, offsets: np.ndarray, seeds: np.ndarray) -> None:
    """:func:`_search`'s rounds in numpy, filling the flat ``dist`` (inf on entry) in place: the
    reference the compiled :func:`plugin.world.kernels.band_search` matches bit for bit.

    Args:
        bits: flat uint8 :func:`_allowed_moves` of the padded grid.
        dist: flat float64, the same size.
        offsets: ``(8, 1)`` intp, the flat index step of every move.
        seeds: sorted distinct intp source cells.

    The index arrays are ``intp`` and the gathers ``take`` / ``compress`` (numpy casts int32
    indices on every fancy index: ~1.5 us a call over ~3000 rounds at 2000 x 2000); front-sized,
    so the width costs no memory.
    """
    dist[seeds] = 0.0  # several sources: every cell's cost to the nearest of them
    open_cells = seeds
    open_cost = np.zeros(seeds.size)
    while open_cells.size:
        # every open cell below m + 1 is final (edges cost >= 1): settle the band, relax it
        band = open_cost < open_cost.min() + 1.0
        cells = open_cells.compress(band)
        cost = open_cost.compress(band)
        open_cells = open_cells.compress(~band)
        # all 8 moves of every band cell, move-major; a move the cell may not make costs inf
        nbr = (offsets + cells).ravel()
        cand = _STEP_OR_INF.take(bits.take(cells), axis=1)
        cand += cost
        cand = cand.ravel()
        cur = dist.take(nbr)
        # only the moves that lower their target (never a settled one: it costs < m + 1 <= cand;
        # never a move the cell may not make: inf)
        lower = cand < cur
        nbr = nbr.compress(lower)
        np.minimum.at(dist, nbr, cand.compress(lower))
        new = nbr.compress(cur.compress(lower) == np.inf)  # reached for the first time, duplicates too
        if new.size:
            # the open list stays sorted and duplicate-free: one merge sort of its few sorted runs
            # (the gathers then walk the grid in order: 8 % less time at 2000 x 2000)
            open_cells = _unique_sorted(np.concatenate([open_cells, new]), kind="stable")
        open_cost = dist.take(open_cells)


def _dijkstra(passable: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """:func:`cost_to_go` without the memo: ``(H, W)`` float64 (a view of the padded field)."""
    return _dijkstra_padded(passable, goal)[1:-1, 1:-1]


def descend(cost: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Steepest descent on a :func:`cost_to_go` field: ``(K, 2)`` int cells from ``start`` to the goal.

    Returns an empty ``(0, 2)`` array when ``start`` is unreachable.
    """
    h, w = cost.shape
    x, y = int(start[0]), int(start[1])
    if not np.isfinite(cost[y, x]):
        return np.zeros((0, 2), dtype=np.int64)
    path = [(x, y)]
    while cost[y, x] > 0:
        best, bx, by = cost[y, x], x, y
        for dx, dy in _MOVES:
            nx, ny = x + dx, y + dy
            if 0 <= nx < w and 0 <= ny < h and cost[ny, nx] < best - 1e-9:
                best, bx, by = cost[ny, nx], nx, ny
        if (bx, by) == (x, y):
            break
        x, y = bx, by
        path.append((x, y))
    return np.array(path, dtype=np.int64)


def shortcut(
    occupancy_map: OccupancyMap, pts: np.ndarray, radius: float, step: float, window: int | None = None
) -> np.ndarray:
    """A route ``pts`` ``(K, 2)`` m shortened by line of sight: from each kept point on, jump to the
    farthest later point (of the next ``window``, or of all) whose straight segment keeps a disc of
    ``radius`` m free (:meth:`OccupancyMap.segment_free_m`, sampled every ``step`` m or closer).
    The next point is always kept (neighbouring route points are clear by construction).

    Returns:
        ``(K', 2)`` the kept points, ends included, in route order.
    """
    pts = np.asarray(pts, dtype=np.float64)
    last = pts.shape[0] - 1
    if last < 1:
        return pts[:1]
    sizes = np.minimum(np.arange(last, 0, -1), last if window is None else window)  # (last,) later points per row
    # every row at once when few samples: no segment is longer than the route's bounding box
    span = float(np.hypot(*np.ptp(pts, axis=0)))
    rows = np.arange(last) if sizes.sum() * (np.ceil(span / step) + 2) <= SHORTCUT_BATCH_SAMPLES else np.zeros(0, int)
    seen = _sight(occupancy_map, pts, rows, sizes, radius, step)
    keep = [0]
    i = 0
    while i < last:
        if i not in seen:  # a long route: the rows one at a time, as the walk reaches them
            seen.update(_sight(occupancy_map, pts, np.array([i]), sizes, radius, step))
        later, visible = seen[i]
        i = int(later[np.flatnonzero(visible)[-1]])
        keep.append(i)
    return pts[keep]


#: Most samples :func:`shortcut` tests in one call for every row of a route at once; a longer
#: route's rows are tested one at a time, as the greedy walk reaches them.
SHORTCUT_BATCH_SAMPLES = 20_000


def _sight(
    occupancy_map: OccupancyMap, pts: np.ndarray, rows: np.ndarray, sizes: np.ndarray, radius: float, step: float
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """For each row ``i`` of ``rows``, the later points :func:`shortcut` considers from point ``i``
    (the next ``sizes[i]``) and which of them it sees, in one
    :meth:`OccupancyMap.segment_groups_free_m` call, each row sampled as its own
    :meth:`OccupancyMap.segment_free_m` call would be. The first is always seen: neighbouring route
    points are clear."""
    if rows.size == 0:
        return {}
    counts = sizes[rows]
    starts = np.cumsum(counts) - counts
    first = np.repeat(rows, counts)
    second = np.arange(first.size) - np.repeat(starts, counts) + first + 1
    clear = occupancy_map.segment_groups_free_m(pts[first], pts[second], starts, radius, step)
    out = {}
    for i, lo, m in zip(rows.tolist(), starts.tolist(), counts.tolist()):
        visible = clear[lo : lo + m].copy()
        visible[0] = True
        out[i] = (second[lo : lo + m], visible)
    return out


#: Relaxation sweeps that extend the cost-to-go to free cells just outside the inflated map.
_SWEEPS = 3


def _unique_sorted(a: np.ndarray, kind: Literal["stable"] | None = None) -> np.ndarray:
    """Sorted distinct values of ``a`` (``np.unique`` without its hashing, several times faster);
    ``kind="stable"``: a merge sort, for an ``a`` made of a few sorted runs."""
    a = np.sort(a, kind=kind)
    if a.size > 1:
        first = np.empty(a.size, bool)
        first[0] = True
        np.not_equal(a[1:], a[:-1], out=first[1:])
        a = a.compress(first)
    return a


def _extend_to_free(cost: np.ndarray, free: np.ndarray, inflated: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """:data:`_SWEEPS` Jacobi sweeps ``cost = where(free, min(cost, min over the 8 moves of
    (neighbour + step)), inf)`` (no corner rule) in place on the padded ``cost`` ``(H + 2, W + 2)``.

    The same values as full-map sweeps, pushed from the only cells whose value can lower a
    neighbour's. The Dijkstra's field already satisfies every move it allows, so in the first sweep
    only a finite cell of ``inflated`` along a move it does not allow (``bits``: to a cell outside
    ``inflated``, or across a corner it may not cut) can lower a neighbour; in a later sweep only a
    cell the previous sweep lowered, along any move. Each sweep gathers its sources' values first
    and then lowers their free neighbours to ``value + step`` where that is less
    (``minimum.at``): a Jacobi sweep, as on the whole map.

    Args:
        cost: ``(H + 2, W + 2)`` float64, the Dijkstra's padded field (changed in place).
        free: ``(H, W)`` bool, the map's free cells.
        inflated: ``(H, W)`` bool, the Dijkstra's passable cells.
        bits: flat ``(H + 2) * (W + 2)`` uint8, their :func:`_allowed_moves`.

    Returns:
        Sorted flat indices (into the padded field) of the cells of ``inflated`` that the sweeps made
        finite (the Dijkstra did not reach them; cells outside ``inflated`` are left out).
    """
    hp, wp = cost.shape
    w = wp - 2
    flat = cost.reshape(-1)
    free_p = np.zeros((hp, wp), bool)
    free_p[1:-1, 1:-1] = free  # False on the ring
    free_flat = free_p.reshape(-1)
    edge = np.not_equal(bits.reshape(hp, wp)[1:-1, 1:-1], 255)
    edge &= inflated
    src = np.flatnonzero(edge)
    del edge
    src += 2 * (src // w) + wp + 1  # (r, c) -> (r + 1, c + 1) of the padded grid
    val = flat.take(src)
    finite = np.isfinite(val)
    src, val = src.compress(finite), val.compress(finite)
    offsets = np.array([dy * wp + dx for dx, dy in _MOVES], dtype=np.intp)[:, None]
    steps = _STEPS[:, None]
    first: np.ndarray | None = np.invert(bits.take(src))  # the moves the Dijkstra did not make
    lowered = np.zeros(flat.size, bool)  # the cells one sweep lowers, deduplicated by a dense scan
    # sources a chunk at a time into buffers made once (fresh pages fault in slowly on big maps)
    chunk = min(_SWEEP_CHUNK, max(src.size, 1))
    at_buf = np.empty((8, chunk), np.intp)
    cand_buf = np.empty((8, chunk))
    now_buf = np.empty((8, chunk))
    lower_buf = np.empty((8, chunk), bool)
    gained = []
    for sweep in range(_SWEEPS):
        for c0 in range(0, src.size, chunk):
            s, v = src[c0 : c0 + chunk], val[c0 : c0 + chunk]
            n = s.size
            at, cand = at_buf[:, :n], cand_buf[:, :n]
            np.add(offsets, s, out=at)  # move-major: (8, n)
            np.add(steps, v, out=cand)  # from the values before the sweep: a Jacobi sweep
            if first is not None:  # the first sweep: only the moves the Dijkstra did not make
                allowed = _MOVE_BITS.T.take(first[c0 : c0 + chunk], axis=1).ravel()
                at, cand = at.compress(allowed), cand.compress(allowed)
            else:
                at, cand = at.ravel(), cand.ravel()
            now = np.take(flat, at, out=now_buf.reshape(-1)[: at.size])
            lower = np.less(cand, now, out=lower_buf.reshape(-1)[: at.size])
            lower &= free_flat.take(at)
            hit = at.compress(lower)
            was_inf = hit.compress(now.compress(lower) == np.inf)
            if was_inf.size:  # before this sweep (an earlier chunk of it only lowers what it finds)
                r, c = np.divmod(was_inf, wp)
                gained.append(was_inf.compress(inflated[r - 1, c - 1]))
            np.minimum.at(flat, hit, cand.compress(lower))
            if sweep + 1 < _SWEEPS:
                lowered.put(hit, True)
        first = None
        if sweep + 1 < _SWEEPS:
            src = np.flatnonzero(lowered)  # sorted, distinct: the next sweep's sources
            lowered.put(src, False)
            val = flat.take(src)
    return _unique_sorted(np.concatenate(gained)) if gained else np.zeros(0, np.intp)


#: Sources per chunk of :func:`_extend_to_free` (8 moves each: 256 kB buffers).
_SWEEP_CHUNK = 1 << 12


class GoalDistance:
    """Shortest-path distance to the goal in the inflated static map, in metres.

    Dijkstra (as :func:`cost_to_go`) once at construction; free cells just outside the inflated map
    (where nodes with a free disc can sit) get their neighbours' value plus the step, by a few
    relaxation sweeps; points anywhere else get ``inf``.

    The map is inflated by ``radius`` (the clearance tree nodes actually need); when that
    disconnects ``start_xy`` from the goal, by ``fallback_radius`` (the robot radius) instead.
    Fields are memoised with :func:`cost_to_go`'s (per map grid and resolution, radius and goal
    cell), so a reset to the same goal on the same map costs one inflated mask.

    Args:
        occupancy_map: the static map.
        radius: clearance of the inflation, metres.
        goal_xy: ``(2,)`` metres.
        start_xy: ``(2,)`` metres.
        fallback_radius: metres, <= ``radius``.
    """

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        radius: float,
        goal_xy: np.ndarray,
        start_xy: np.ndarray,
        fallback_radius: float,
    ) -> None:
        field = None
        free = occupancy_map.free
        free_digest = _map_digest(occupancy_map)
        for rad in (radius, fallback_radius):
            mask = inflated_free(occupancy_map, rad)
            goal = nearest_cell(mask, occupancy_map, goal_xy)
            start = nearest_cell(mask, occupancy_map, start_xy)
            if goal is None or start is None:
                continue
            # the grid, the resolution and the radius determine the mask (and the distance field)
            key = ("goal", mask.shape, free_digest, occupancy_map.resolution, float(rad), goal)
            hit = _cache_get(key)
            if hit is None:
                _cache_trim(_field_bytes(mask.shape))
                padded, bits = _search(mask, goal)
                swept = _extend_to_free(padded, free, mask, bits)
                del bits
                padded.setflags(write=False)
                hit = (padded, swept)
                _cost_cache[key] = hit
            field, gained = hit[0], hit[1]
            # reachable in the Dijkstra itself (before the sweeps)
            at = (start[1] + 1) * field.shape[1] + start[0] + 1
            swept_in = np.asarray(gained)
            k = int(np.searchsorted(swept_in, at))
            if np.isfinite(field[start[1] + 1, start[0] + 1]) and not (k < swept_in.size and swept_in[k] == at):
                break
        if field is None:
            raise ValueError(f"goal_xy {np.asarray(goal_xy).tolist()} has no inflated-free cell nearby")
        self.radius = rad
        self.map = occupancy_map
        self._cost_px = field[1:-1, 1:-1]
        self.goal = np.asarray(goal_xy, float).copy()

    @property
    def cost_m(self) -> np.ndarray:
        """``(H, W)`` float64 metres to the goal (inf where unreachable); a new array per call."""
        return self._cost_px * self.map.resolution

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """``(...)`` metres from points ``(..., 2)`` to the goal (the value of their cell; inf off the map)."""
        cell = self.map.world_to_cell(xy)
        h, w = self._cost_px.shape
        inside = (cell[..., 0] >= 0) & (cell[..., 0] < w) & (cell[..., 1] >= 0) & (cell[..., 1] < h)
        val = self._cost_px[np.clip(cell[..., 1], 0, h - 1), np.clip(cell[..., 0], 0, w - 1)] * self.map.resolution
        return np.where(inside, val, np.inf)
