"""The crowd's map-aware walk compiled (``plugin.world.kernels.crowd_walk``) against its numpy
steps: the same positions, bit for bit, on random maps and crowds (people walking into walls, off
the map, standing, in groups where one is near a wall and another is blocked)."""

from __future__ import annotations

import numpy as np
import pytest

from plugin.world import compiled
from plugin.world.crowd import _FreeSpace
from plugin.world.occupancy import OccupancyMap


def _map(rng: np.random.Generator) -> OccupancyMap:
    h, w = (int(v) for v in rng.integers(40, 160, 2))
    free = np.ones((h, w), bool)
    for _ in range(int(rng.integers(0, 30))):
        x, y = rng.integers(0, w), rng.integers(0, h)
        free[y : y + rng.integers(1, 20), x : x + rng.integers(1, 20)] = False
    return OccupancyMap(free, resolution=float(rng.choice([0.05, 0.054, 0.1])), origin=(float(rng.normal()), 0.3))


def test_compiled_walk_equals_the_numpy_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    if compiled.kernels() is None:
        pytest.skip("numba is not installed (or NAMR_NUMBA=0)")
    rng = np.random.default_rng(9)
    near_steps = 0
    for _ in range(40):
        occ = _map(rng)
        flow = _FreeSpace(occ)
        x0, x1, y0, y1 = occ.bounds_m
        m = int(rng.integers(1, 25))
        start = np.stack([rng.uniform(x0 - 0.5, x1 + 0.5, m), rng.uniform(y0 - 0.5, y1 + 0.5, m)], axis=1)
        vel = rng.normal(0, 1.0, (m, 2)) * (rng.random((m, 1)) > 0.2)  # some stand still
        ahead = np.cumsum(rng.uniform(0.05, 0.4, (m, 30)), axis=1)
        margin, radius = float(rng.uniform(0.1, 0.6)), float(rng.uniform(0.2, 0.6))
        got = flow.walk(start, vel, ahead, margin, radius)
        monkeypatch.setattr(compiled, "_module", None)
        want = flow.walk(start, vel, ahead, margin, radius)
        monkeypatch.undo()
        np.testing.assert_array_equal(got, want)
        near_steps += int((np.abs(np.diff(want, axis=1)).sum(axis=2) == 0).any())
    assert near_steps > 5  # stops happened
