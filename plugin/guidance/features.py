"""The one point sampler and per-point feature encoding that the network sees.

Training data (``datagen``) and inference (``plugin.guidance.heuristic``) both call these functions, so
the features can never drift apart between the two (train/inference skew).

Conventions: grid coordinates are ``(x, y) = (column, row)`` in pixels; ``free`` is an ``(H, W)``
bool array, True = passable.
"""

from __future__ import annotations

import numpy as np

from plugin.world.distance import clearance_map  # re-exported: datagen and model import it from here

#: Bumped whenever the sampler or the feature layout changes; stored in datasets, checkpoints, ONNX.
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
        flat = np.flatnonzero(free.ravel())
        flat = flat[(flat != start[1] * width + start[0]) & (flat != goal[1] * width + goal[0])]
    else:
        if cells.ndim != 1 or cells.shape[0] != np.count_nonzero(free):
            raise ValueError("cells must be free_cells(free) of this map")
        # the same array as the filter above: start and goal are free, so each is in the sorted list once
        at = np.searchsorted(cells, [start[1] * width + start[0], goal[1] * width + goal[0]])
        flat = np.delete(cells, np.unique(at))
    want = num_points - 2
    if flat.size == 0:
        chosen = np.full(want, start[1] * width + start[0], dtype=np.int64)
    else:
        chosen = rng.choice(flat, size=want, replace=flat.size < want)
    points = np.empty((num_points, 2), dtype=np.int32)
    points[START_INDEX] = start
    points[GOAL_INDEX] = goal
    points[2:, 0] = chosen % width
    points[2:, 1] = chosen // width
    return points


def featurise(
    free: np.ndarray,
    points: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    clearance: np.ndarray | None = None,
) -> np.ndarray:
    """Per-point input features of the network (layout in :data:`FEATURE_NAMES`).

    Args:
        free: ``(H, W)`` bool map the points were drawn from.
        points: ``(N, 2)`` ``(x, y)`` pixels (int or float).
        start, goal: ``(x, y)`` pixels the region should connect.
        clearance: optional precomputed :func:`clearance_map` of ``free``.

    Returns:
        ``(N, NUM_FEATURES)`` float32. Columns 0-1 are the normalised coordinates that farthest
        point sampling and ball queries use.
    """
    free = np.asarray(free, dtype=bool)
    height, width = free.shape
    scale = float(max(height, width))
    if clearance is None:
        clearance = clearance_map(free)
    pts = np.asarray(points, dtype=np.float32)
    cols = np.clip(np.rint(pts[:, 0]).astype(np.int64), 0, width - 1)
    rows = np.clip(np.rint(pts[:, 1]).astype(np.int64), 0, height - 1)
    feats = np.empty((pts.shape[0], NUM_FEATURES), dtype=np.float32)
    feats[:, 0] = 2.0 * pts[:, 0] / max(width - 1, 1) - 1.0
    feats[:, 1] = 2.0 * pts[:, 1] / max(height - 1, 1) - 1.0
    to_start = (np.asarray(start, dtype=np.float32)[None, :] - pts) / scale
    to_goal = (np.asarray(goal, dtype=np.float32)[None, :] - pts) / scale
    feats[:, 2:4] = to_start
    feats[:, 4:6] = to_goal
    feats[:, 6] = np.hypot(to_start[:, 0], to_start[:, 1])
    feats[:, 7] = np.hypot(to_goal[:, 0], to_goal[:, 1])
    feats[:, 8] = clearance[rows, cols] / scale
    return feats
