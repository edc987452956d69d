"""The one point sampler and per-point feature encoding that the network sees.

Training data (``datagen``) and inference (``plugin.guidance.heuristic``) both call these functions, so
the features can never drift apart between the two (train/inference skew).

Conventions: grid coordinates are ``(x, y) = (column, row)`` in pixels; ``free`` is an ``(H, W)``
bool array, True = passable.

Two feature sets share the sampler (so one dataset trains either):

* ``paper`` (:data:`FEATURE_NAMES`, 9 columns): coordinates, offsets and straight-line distances
  to start and goal, clearance. The shipped network's.
* ``geodesic`` (:data:`GEODESIC_FEATURE_NAMES`, 12 columns): the paper's plus the shortest-path
  distances from the start and to the goal through the map and the *detour* of a point (how much
  longer the shortest path through it is than the start-goal one): topology the straight-line
  columns do not carry (which side of a wall a door is on). :func:`geodesic_fields` computes them.

A model stores its set in its config (``model_config.features``; absent = ``paper``).
"""

from __future__ import annotations

import numpy as np

from plugin.world.distance import clearance_map  # re-exported: datagen and model import it from here
from plugin.world.geodesic import cost_to_go, cost_to_go_pair

#: Bumped whenever the sampler or the paper feature layout changes; stored in datasets,
#: checkpoints, ONNX. Feature sets (below) that only append columns keep it.
FEATURE_SCHEMA_VERSION = 1

#: Names of the columns returned by :func:`featurise`, in order.
FEATURE_NAMES = (
    "x",  # point x, normalised to [-1, 1] by the map width
    "y",  # point y, normalised to [-1, 1] by the map height
    "dx_start",  # (start_x - x) / map_size
    "dy_start",
    "dx_goal",  # (goal_x - x) / map_size
    "dy_goal",
    "dist_start",  # |start - p| / map_size
    "dist_goal",  # |goal - p| / map_size
    "clearance",  # distance to the nearest obstacle / map_size
)
NUM_FEATURES = len(FEATURE_NAMES)

#: Columns the ``geodesic`` set appends to :data:`FEATURE_NAMES` (all / map_size, see :func:`geodesic_fields`).
GEODESIC_COLUMNS = (
    "geo_start",  # shortest-path distance from the start
    "geo_goal",  # shortest-path distance to the goal
    "detour",  # geo_start + geo_goal - geo_start(goal): 0 on a shortest path
)
GEODESIC_FEATURE_NAMES = FEATURE_NAMES + GEODESIC_COLUMNS

#: Feature set name -> its column names, in order.
FEATURE_SETS: dict[str, tuple[str, ...]] = {"paper": FEATURE_NAMES, "geodesic": GEODESIC_FEATURE_NAMES}

#: Cells (at the network's map size) whose clearance the geodesic fields require: the labels'
#: A* clearance (``datagen`` default 3 px).
GEODESIC_CLEARANCE_PX = 3.0
#: The fields are computed on a grid coarser by this factor (4x fewer cells: ~4x faster).
GEODESIC_CELL_PX = 2
#: Feature value (after / map_size) of points the fields do not reach.
GEODESIC_UNREACHED = 2.0


def feature_names(feature_set: str = "paper") -> tuple[str, ...]:
    """Column names of ``feature_set`` (``paper`` or ``geodesic``); ValueError naming the valid ones."""
    try:
        return FEATURE_SETS[feature_set]
    except KeyError:
        raise ValueError(f"unknown feature set {feature_set!r}; valid: {sorted(FEATURE_SETS)}") from None


def num_features(feature_set: str = "paper") -> int:
    """F, the columns of ``feature_set``."""
    return len(feature_names(feature_set))


#: Index of the start point and of the goal point inside every sampled cloud.
START_INDEX = 0
GOAL_INDEX = 1


def free_cells(free: np.ndarray) -> np.ndarray:
    """Row-major flat indices (int64) of the free cells of ``free``: the ``cells`` argument of
    :func:`sample_points`, computed once per map instead of once per cloud."""
    return np.flatnonzero(np.asarray(free, dtype=bool).ravel())


def sample_points(
    free: np.ndarray,
    num_points: int,
    start: tuple[int, int],
    goal: tuple[int, int],
    rng: np.random.Generator,
    cells: np.ndarray | None = None,
) -> np.ndarray:
    """Draw a point cloud in free space.

    Point 0 is ``start``, point 1 is ``goal``; the others are distinct free pixels drawn uniformly
    without replacement (with replacement only when the map has fewer free pixels than requested).

    Args:
        free: ``(H, W)`` bool, True = passable.
        num_points: cloud size N >= 2.
        start, goal: ``(x, y)`` pixels, both free.
        rng: the generator to draw from.
        cells: optional :func:`free_cells` of ``free`` (a speed-up only: the same points are drawn).

    Returns:
        ``(N, 2)`` int32 array of ``(x, y)`` pixels.
    """
    if num_points < 2:
        raise ValueError(f"num_points must be >= 2 (start and goal are points 0 and 1), got {num_points}")
    free = np.asarray(free, dtype=bool)
    height, width = free.shape
    for name, (px, py) in (("start", start), ("goal", goal)):
        if not (0 <= px < width and 0 <= py < height) or not free[py, px]:
            raise ValueError(f"{name} {(px, py)} is not a free cell of the {width}x{height} map")
    if cells is None:
        cells = np.flatnonzero(free.ravel())
    elif cells.ndim != 1 or cells.shape[0] != np.count_nonzero(free):
        raise ValueError("cells must be free_cells(free) of this map")
    # The candidates are the free cells less start and goal (each in the sorted list once). They
    # are not built: rng.choice(candidates, ...) is candidates[rng.choice(len(candidates), ...)]
    # (the same draws), and the i-th candidate is cells[i] shifted past the removed positions.
    removed = np.unique(np.searchsorted(cells, [start[1] * width + start[0], goal[1] * width + goal[0]]))
    count = cells.size - removed.size
    want = num_points - 2
    if count == 0:
        chosen = np.full(want, start[1] * width + start[0], dtype=np.int64)
    else:
        at = rng.choice(count, size=want, replace=count < want)
        for r in removed:  # ascending
            at += at >= r
        chosen = cells[at]
    points = np.empty((num_points, 2), dtype=np.int32)
    points[START_INDEX] = start
    points[GOAL_INDEX] = goal
    points[2:, 0] = chosen % width
    points[2:, 1] = chosen // width
    return points


def _coarse_passable(clearance: np.ndarray, cell: int) -> np.ndarray:
    """``(ceil(H / cell), ceil(W / cell))`` bool: blocks holding a cell of clearance >=
    :data:`GEODESIC_CLEARANCE_PX`. Any (not all) keeps every passage the fine grid has, and cannot
    join two sides of a wall: such cells lie >= 2 * 3 + 1 px apart, adjacent blocks' cells < 4.3 px."""
    ok = clearance >= GEODESIC_CLEARANCE_PX
    height, width = ok.shape
    rows, cols = -(-height // cell), -(-width // cell)
    padded = np.zeros((rows * cell, cols * cell), dtype=bool)
    padded[:height, :width] = ok
    out = np.zeros((rows, cols), dtype=bool)
    for dy in range(cell):  # an OR of the cell * cell strided views: ~30x a 4-D any() reduction
        for dx in range(cell):
            out |= padded[dy::cell, dx::cell]
    return out


def _seed_cell(passable: np.ndarray, xy: tuple[int, int], reach: int = 4) -> tuple[int, int] | None:
    """The passable block nearest to block ``xy`` within ``reach`` blocks, or None."""
    x, y = xy
    if passable[y, x]:
        return x, y
    h, w = passable.shape
    y0, y1, x0, x1 = max(y - reach, 0), min(y + reach + 1, h), max(x - reach, 0), min(x + reach + 1, w)
    ys, xs = np.nonzero(passable[y0:y1, x0:x1])
    if xs.size == 0:
        return None
    k = int(np.argmin((xs + x0 - x) ** 2 + (ys + y0 - y) ** 2))
    return int(xs[k] + x0), int(ys[k] + y0)


def geodesic_fields(
    free: np.ndarray, start: tuple[float, float], goal: tuple[float, float], clearance: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Shortest-path distance fields from ``start`` and to ``goal`` through ``free``.

    Octile distances (no corner cutting) over cells of clearance >= :data:`GEODESIC_CLEARANCE_PX`,
    on blocks of :data:`GEODESIC_CELL_PX` px (:func:`_coarse_passable`), in pixels of ``free``. A
    start or goal off that grid (beside a wall) is moved to the nearest passable block within 4.
    When no such path joins start and goal (every door or corridor between them narrower than
    about ``2 * GEODESIC_CLEARANCE_PX`` px at this size, as on Moving AI rooms and mazes drawn at
    the network's input size), both fields are those through all free pixels instead
    (:func:`_narrow_fields`); a map whose start and goal the clearance grid joins is unchanged.
    The goal's field is memoised (:func:`plugin.world.geodesic.cost_to_go`): computed once for all
    inferences toward one goal; the start's is computed per call, in the same search as the goal's
    when that is not memoised yet (:func:`plugin.world.geodesic.cost_to_go_pair`).

    Args:
        free: ``(H, W)`` bool map.
        start, goal: ``(x, y)`` pixels.
        clearance: optional precomputed :func:`clearance_map` of ``free``.

    Returns:
        ``(from_start, to_goal, start_to_goal)``: two ``(ceil(H / c), ceil(W / c))`` float64 fields
        (px, inf where unreached; block ``(r, c)`` holds pixels ``(c * 2 + i, r * 2 + j)``) and the
        start-goal distance (px, inf when they are not connected).
    """
    free = np.asarray(free, dtype=bool)
    if clearance is None:
        clearance = clearance_map(free)
    cell = GEODESIC_CELL_PX
    passable = _coarse_passable(clearance, cell)
    seeds = [_seed_cell(passable, (int(round(x)) // cell, int(round(y)) // cell)) for x, y in (start, goal)]
    if seeds[0] is not None and seeds[1] is not None:
        pair = cost_to_go_pair(passable, seeds[0], seeds[1])  # one search for both unless the goal's is memoised
        from_start, to_goal = pair[0] * cell, pair[1] * cell
    else:
        fields = [
            np.full(passable.shape, np.inf) if seed is None else cost_to_go(passable, seed, memo) * cell
            for seed, memo in zip(seeds, (False, True))
        ]
        from_start, to_goal = fields
    gx, gy = int(round(goal[0])) // cell, int(round(goal[1])) // cell
    direct = float(from_start[gy, gx])
    if not np.isfinite(direct):  # every way passes closer to a wall than the clearance: through free cells
        narrow = _narrow_fields(free, start, goal, passable.shape)
        if narrow is not None:
            return narrow
    return from_start, to_goal, direct


def _narrow_fields(
    free: np.ndarray, start: tuple[float, float], goal: tuple[float, float], shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """:func:`geodesic_fields` for a start and goal that no path of clearance
    :data:`GEODESIC_CLEARANCE_PX` joins (a door or corridor narrower than the training maps' at the
    network's input size): the octile fields over all free pixels of ``free`` (no corner
    cutting, so no wall is crossed), each block of the coarse layout ``shape`` given its pixels'
    minimum. None when start and goal are not free or not connected there either."""
    cell = GEODESIC_CELL_PX
    height, width = free.shape
    seeds = [(min(max(int(round(x)), 0), width - 1), min(max(int(round(y)), 0), height - 1)) for x, y in (start, goal)]
    if not all(free[y, x] for x, y in seeds):
        return None
    fine = cost_to_go_pair(free, seeds[0], seeds[1])
    direct = float(fine[0][seeds[1][1], seeds[1][0]])
    if not np.isfinite(direct):
        return None
    rows, cols = shape
    coarse = []
    for field in fine:
        padded = np.full((rows * cell, cols * cell), np.inf)
        padded[:height, :width] = field
        coarse.append(padded.reshape(rows, cell, cols, cell).min(axis=(1, 3)))
    return coarse[0], coarse[1], direct


def featurise(
    free: np.ndarray,
    points: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    clearance: np.ndarray | None = None,
    feature_set: str = "paper",
) -> np.ndarray:
    """Per-point input features of the network (layout in :data:`FEATURE_SETS`).

    Args:
        free: ``(H, W)`` bool map the points were drawn from.
        points: ``(N, 2)`` ``(x, y)`` pixels (int or float).
        start, goal: ``(x, y)`` pixels the region should connect.
        clearance: optional precomputed :func:`clearance_map` of ``free``.
        feature_set: ``paper`` (9 columns) or ``geodesic`` (12: :func:`geodesic_fields` appended;
            points the fields do not reach get :data:`GEODESIC_UNREACHED`).

    Returns:
        ``(N, F)`` float32. Columns 0-1 are the normalised coordinates that farthest point
        sampling and ball queries use.
    """
    names = feature_names(feature_set)
    free = np.asarray(free, dtype=bool)
    height, width = free.shape
    scale = float(max(height, width))
    if clearance is None:
        clearance = clearance_map(free)
    pts = np.asarray(points, dtype=np.float32)
    cols = np.clip(np.rint(pts[:, 0]).astype(np.int64), 0, width - 1)
    rows = np.clip(np.rint(pts[:, 1]).astype(np.int64), 0, height - 1)
    feats = np.empty((pts.shape[0], len(names)), dtype=np.float32)
    feats[:, 0] = 2.0 * pts[:, 0] / max(width - 1, 1) - 1.0
    feats[:, 1] = 2.0 * pts[:, 1] / max(height - 1, 1) - 1.0
    to_start = (np.asarray(start, dtype=np.float32)[None, :] - pts) / scale
    to_goal = (np.asarray(goal, dtype=np.float32)[None, :] - pts) / scale
    feats[:, 2:4] = to_start
    feats[:, 4:6] = to_goal
    feats[:, 6] = np.hypot(to_start[:, 0], to_start[:, 1])
    feats[:, 7] = np.hypot(to_goal[:, 0], to_goal[:, 1])
    feats[:, 8] = clearance[rows, cols] / scale
    if feature_set == "geodesic":
        from_start, to_goal, direct = geodesic_fields(free, start, goal, clearance)
        g_start = from_start[rows // GEODESIC_CELL_PX, cols // GEODESIC_CELL_PX] / scale
        g_goal = to_goal[rows // GEODESIC_CELL_PX, cols // GEODESIC_CELL_PX] / scale
        detour = g_start + g_goal - direct / scale if np.isfinite(direct) else np.full_like(g_start, np.inf)
        for column, value in zip((9, 10, 11), (g_start, g_goal, detour)):
            feats[:, column] = np.where(np.isfinite(value), np.minimum(value, GEODESIC_UNREACHED), GEODESIC_UNREACHED)
    return feats
