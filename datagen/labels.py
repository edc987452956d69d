"""Per-point labels: 1 when a point lies within ``label_radius`` px of an A* path cell."""

from __future__ import annotations

import functools

import numba
import numpy as np


def label_points(points: np.ndarray, path: np.ndarray, radius: float, shape: tuple[int, int]) -> np.ndarray:
    """Label the points near a path.

    Args:
        points: ``(N, 2)`` int ``(x, y)`` pixels inside the map.
        path: ``(K, 2)`` int ``(x, y)`` path cells.
        radius: label radius, pixels, >= 0; a point at Euclidean distance <= radius of some path
            cell gets label 1.
        shape: map ``(H, W)``.

    Returns:
        ``(N,)`` uint8 labels (1 = near the path).
    """
    if not radius >= 0:
        raise ValueError(f"radius must be >= 0 px, got {radius}")
    near = _stamp(np.asarray(path, dtype=np.int64), _disc(float(radius)), shape[0], shape[1])
    pts = np.asarray(points, dtype=np.int64)
    return near[pts[:, 1], pts[:, 0]].view(np.uint8)


@functools.lru_cache(maxsize=8)
def _disc(radius: float) -> np.ndarray:
    """``(M, 2)`` int64 offsets ``(dx, dy)`` with ``dx^2 + dy^2 <= radius^2``."""
    r = int(np.floor(radius))
    d = np.arange(-r, r + 1)
    dx, dy = np.meshgrid(d, d)
    keep = dx * dx + dy * dy <= radius * radius
    return np.stack([dx[keep], dy[keep]], axis=1).astype(np.int64)


@numba.njit(cache=True)
def _stamp(path: np.ndarray, offsets: np.ndarray, height: int, width: int) -> np.ndarray:
    """``(H, W)`` bool mask of the cells within the disc ``offsets`` of some path cell."""
    near = np.zeros((height, width), dtype=np.bool_)
    for k in range(path.shape[0]):
        px = path[k, 0]
        py = path[k, 1]
        for j in range(offsets.shape[0]):
            x = px + offsets[j, 0]
            y = py + offsets[j, 1]
            if 0 <= x < width and 0 <= y < height:
                near[y, x] = True
    return near
