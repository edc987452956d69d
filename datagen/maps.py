"""Random obstacle maps (NIRRT*-style rectangles and circles) and start/goal draws.

Sizes are given in pixels at ``reference_size`` and scaled by ``map_size / reference_size``, so a
500 px map has the structure of a 300 px one, scaled; counts do not scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class MapSpec:
    """What a random map contains (validated by :mod:`datagen.config`).

    Attributes:
        map_size: side H = W, pixels.
        num_rects, num_circles: inclusive ``(low, high)`` ranges of obstacle counts.
        rect_side: inclusive ``(low, high)`` side lengths at ``reference_size`` px (width and
            height drawn independently).
        circle_diameter: inclusive ``(low, high)`` diameters at ``reference_size`` px.
        reference_size: map size (px) the sizes are given for.
        min_start_goal_dist: minimum Euclidean start-goal distance at ``reference_size`` px.
    """

    map_size: int
    num_rects: tuple[int, int]
    num_circles: tuple[int, int]
    rect_side: tuple[float, float]
    circle_diameter: tuple[float, float]
    reference_size: int
    min_start_goal_dist: float

    @property
    def scale(self) -> float:
        """Pixels of this map per pixel at ``reference_size``."""
        return self.map_size / self.reference_size


def random_map(spec: MapSpec, rng: np.random.Generator) -> np.ndarray:
    """Draw one map of axis-aligned rectangles and discs placed uniformly inside the map.

    Returns:
        ``(map_size, map_size)`` bool, True = free.
    """
    size = spec.map_size
    free = np.ones((size, size), dtype=bool)
    n_rects = int(rng.integers(spec.num_rects[0], spec.num_rects[1] + 1))
    n_circles = int(rng.integers(spec.num_circles[0], spec.num_circles[1] + 1))
    lo, hi = (max(1, round(v * spec.scale)) for v in spec.rect_side)
    sides = rng.integers(lo, hi + 1, size=(n_rects, 2))
    corners = rng.random((n_rects, 2))
    _paint_rects(free, sides, corners)
    lo, hi = (max(1, round(v * spec.scale)) for v in spec.circle_diameter)
    diameters = rng.integers(lo, hi + 1, size=n_circles)
    centres = rng.random((n_circles, 2))
    _paint_discs(free, diameters, centres)
    return free


@numba.njit(cache=True)
def _paint_rects(free: np.ndarray, sides: np.ndarray, corners: np.ndarray) -> None:
    """Block the rectangle ``(w, h) = sides[k]`` at ``corners[k]`` (fractions of the free range)."""
    size = free.shape[0]
    for k in range(sides.shape[0]):
        w, h = sides[k, 0], sides[k, 1]
        x0 = int(corners[k, 0] * (size - w + 1))
        y0 = int(corners[k, 1] * (size - h + 1))
        for y in range(_bound(y0, size), _bound(y0 + h, size)):
            for x in range(_bound(x0, size), _bound(x0 + w, size)):
                free[y, x] = False


@numba.njit(cache=True, inline="always")
def _bound(index: int, size: int) -> int:
    """A slice bound as Python reads it (negative from the end, clipped to ``[0, size]``): a side
    longer than the map gives a negative corner, which the NumPy slicing this replaces read so."""
    if index < 0:
        index += size
    return min(max(index, 0), size)


@numba.njit(cache=True)
def _paint_discs(free: np.ndarray, diameters: np.ndarray, centres: np.ndarray) -> None:
    """Block the disc of diameter ``diameters[k]`` at ``centres[k]``: cells whose centre is
    strictly inside the circle (the float operations of the NumPy expression they replace,
    ``(x + 0.5 - cx) ** 2 + (y + 0.5 - cy) ** 2 > r * r`` keeps a cell, in the same order)."""
    size = free.shape[0]
    for k in range(diameters.shape[0]):
        d = diameters[k]
        r = d / 2.0
        cx = r + centres[k, 0] * (size - d)
        cy = r + centres[k, 1] * (size - d)
        x0, x1 = max(0, int(cx - r)), min(size, int(cx + r) + 1)
        y0, y1 = max(0, int(cy - r)), min(size, int(cy + r) + 1)
        rr = r * r
        for y in range(y0, y1):
            dy = y + 0.5 - cy
            dy2 = dy * dy
            for x in range(x0, x1):
                dx = x + 0.5 - cx
                if not (dx * dx + dy2 > rr):
                    free[y, x] = False


def draw_start_goal(
    passable: np.ndarray, min_dist: float, rng: np.random.Generator, max_tries: int = 1000
) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """Draw start and goal uniformly among passable cells at least ``min_dist`` px apart.

    Rejection sampling: the start is a uniform passable cell, the goal a uniform passable cell
    at distance >= ``min_dist`` from it (each within ``max_tries`` uniform draws of a cell).

    Args:
        passable: ``(H, W)`` bool cells a path may use.
        min_dist: minimum Euclidean distance, pixels.
        rng: the generator to draw from.
        max_tries: uniform cell draws allowed for each of start and goal.

    Returns:
        ``((sx, sy), (gx, gy))``, or None when the draws failed (the caller redraws the map).
    """
    height, width = passable.shape
    cells = rng.integers(0, (width, height), size=(2 * max_tries, 2))
    ok = passable[cells[:, 1], cells[:, 0]]
    first = np.flatnonzero(ok[:max_tries])
    if first.size == 0:
        return None
    sx, sy = (int(v) for v in cells[first[0]])
    rest = cells[max_tries:]
    far = ok[max_tries:] & ((rest[:, 0] - sx) ** 2 + (rest[:, 1] - sy) ** 2 >= min_dist * min_dist)
    second = np.flatnonzero(far)
    if second.size == 0:
        return None
    gx, gy = (int(v) for v in rest[second[0]])
    return (sx, sy), (gx, gy)
