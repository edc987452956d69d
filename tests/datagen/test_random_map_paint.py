"""datagen.maps.random_map paints (in numba) the very cells of the NumPy slicing it replaced."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from datagen.maps import MapSpec, random_map
from datagen.sampling import sample_rng

SPEC = MapSpec(
    map_size=300,
    num_rects=(8, 12),
    num_circles=(8, 12),
    rect_side=(16.0, 24.0),
    circle_diameter=(16.0, 24.0),
    reference_size=224,
    min_start_goal_dist=90.0,
)


def reference_map(spec: MapSpec, rng: np.random.Generator) -> np.ndarray:
    """The NumPy version (the same draws in the same order)."""
    size = spec.map_size
    free = np.ones((size, size), dtype=bool)
    n_rects = int(rng.integers(spec.num_rects[0], spec.num_rects[1] + 1))
    n_circles = int(rng.integers(spec.num_circles[0], spec.num_circles[1] + 1))
    lo, hi = (max(1, round(v * spec.scale)) for v in spec.rect_side)
    sides = rng.integers(lo, hi + 1, size=(n_rects, 2))
    corners = rng.random((n_rects, 2))
    for (w, h), (u, v) in zip(sides, corners):
        x0 = int(u * (size - w + 1))
        y0 = int(v * (size - h + 1))
        free[y0 : y0 + h, x0 : x0 + w] = False
    lo, hi = (max(1, round(v * spec.scale)) for v in spec.circle_diameter)
    diameters = rng.integers(lo, hi + 1, size=n_circles)
    centres = rng.random((n_circles, 2))
    for d, (u, v) in zip(diameters, centres):
        r = d / 2.0
        cx = r + u * (size - d)
        cy = r + v * (size - d)
        x0, x1 = max(0, int(cx - r)), min(size, int(cx + r) + 1)
        y0, y1 = max(0, int(cy - r)), min(size, int(cy + r) + 1)
        xs = (np.arange(x0, x1) + 0.5 - cx) ** 2
        ys = (np.arange(y0, y1) + 0.5 - cy) ** 2
        free[y0:y1, x0:x1] &= xs[None, :] + ys[:, None] > r * r
    return free


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"map_size": 64},
        {"map_size": 301},
        {"map_size": 500},
        {"map_size": 20, "rect_side": (200.0, 400.0), "circle_diameter": (100.0, 300.0)},
    ],  # sides beyond the map
)
def test_same_cells_as_the_numpy_painting(changes: dict) -> None:
    spec = dataclasses.replace(SPEC, **changes)
    for i in range(120):
        np.testing.assert_array_equal(random_map(spec, sample_rng(5, i)), reference_map(spec, sample_rng(5, i)))
