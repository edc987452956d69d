"""The netInfer speed-ups against the code they replace: same indices, same segment answers.

* ``compute_indices`` (level 1 through the fused sparse ball query + 3-NN of
  ``pointnet_indices._neighbours``) against the frozen pre-speed-up implementation of
  ``test_pointnet_indices_reference.py``, on random clouds of many sizes, radii and tie patterns,
  including clouds where points have fewer than three centroids in reach (the dense fallback);
* ``region.segment_groups_free`` against one ``segments_free`` call per group;
* ``features.sample_points`` with a precomputed free-cell list against the plain call (same draws).

Every test runs with the compiled kernels (where numba imports) and with the numpy code.
"""

from __future__ import annotations

import numpy as np
import pytest

from plugin.guidance import pointnet_indices
from plugin.guidance.features import free_cells, sample_points
from plugin.guidance.region import segment_groups_free, segments_free
from test_pointnet_indices_reference import MODEL_LEVELS, old_compute_indices

pytestmark = pytest.mark.usefixtures("kernel_backend")  # the clouds' sampling compiled, and in numpy


def _assert_same(got: dict[str, np.ndarray], expect: dict[str, np.ndarray], what: str) -> None:
    assert list(got) == list(expect)
    for key, value in expect.items():
        assert got[key].dtype == value.dtype and got[key].shape == value.shape, f"{what}: {key}"
        np.testing.assert_array_equal(got[key], value, err_msg=f"{what}: {key}")


def _random_cloud(rng: np.random.Generator, m: int, kind: int) -> np.ndarray:
    if kind == 0:  # continuous
        return rng.uniform(-1, 1, (m, 2)).astype(np.float32)
    if kind == 1:  # integer pixels of a small map: many exactly tied distances
        size = int(rng.integers(4, 40))
        return (2.0 * rng.integers(0, size, (m, 2)) / (size - 1) - 1.0).astype(np.float32)
    if kind == 2:  # clusters far apart: points with few centroids in reach
        centres = rng.uniform(-1, 1, (int(rng.integers(2, 6)), 2))
        pick = rng.integers(0, centres.shape[0], m)
        return (centres[pick] + rng.normal(0, 0.02, (m, 2))).astype(np.float32)
    blob = rng.normal(0, 0.1, (m, 2)).astype(np.float32)  # duplicates: zero distances
    blob[:: int(rng.integers(2, 5))] = blob[0]
    return blob


@pytest.mark.parametrize("seed", range(6))
def test_compute_indices_equals_the_reference_on_random_clouds(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    for trial in range(8):
        m = int(rng.choice([700, 1024, 2048, 3000]))
        low = -(-pointnet_indices._SPARSE_MIN_PAIRS // m)  # level 1 large enough for the sparse path
        s1 = int(rng.integers(low, max(low + 1, m // 2)))
        levels = [
            {"npoint": s1, "radius": float(rng.uniform(0.02, 0.4)), "nsample": int(rng.integers(1, 40))},
            {"npoint": max(3, s1 // 4), "radius": float(rng.uniform(0.1, 0.6)), "nsample": int(rng.integers(1, 20))},
        ]
        assert s1 * m >= pointnet_indices._SPARSE_MIN_PAIRS
        xy = _random_cloud(rng, m, trial % 4)
        _assert_same(
            pointnet_indices.compute_indices(xy, levels), old_compute_indices(xy, levels), f"seed {seed} trial {trial}"
        )


def test_compute_indices_equals_the_reference_on_map_clouds() -> None:
    rng = np.random.default_rng(7)
    free = np.ones((300, 300), dtype=bool)
    free[100:200, 140:160] = False
    free[20:40, :250] = False
    cells = free_cells(free)
    for k in range(10):
        pts = sample_points(free, 2048, (5, 5), (290, 290), rng, cells=cells)
        xy = (2.0 * pts / 299.0 - 1.0).astype(np.float32)
        _assert_same(
            pointnet_indices.compute_indices(xy, MODEL_LEVELS), old_compute_indices(xy, MODEL_LEVELS), f"map cloud {k}"
        )


@pytest.mark.parametrize("reach", [0.0, 1e-3, 0.05, 0.3, 5.0])
def test_neighbours_do_not_depend_on_the_reach(reach: float) -> None:
    """Any candidate reach gives the dense answer (small reaches take the fallback for most points)."""
    rng = np.random.default_rng(3)
    xy = _random_cloud(rng, 2048, 1)
    dist = np.empty((256, 2048), dtype=np.float32)
    pointnet_indices._fps(xy, dist)
    group, interp, weight = pointnet_indices._neighbours(dist, 0.1, 16, reach, np.empty(dist.shape, dtype=bool))
    np.testing.assert_array_equal(group, pointnet_indices.ball_query(dist, 0.1, 16))
    expect_interp, expect_weight = pointnet_indices.three_nn_weights(dist)
    np.testing.assert_array_equal(interp, expect_interp)
    np.testing.assert_array_equal(weight, expect_weight)


@pytest.mark.parametrize("seed", range(4))
def test_segment_groups_free_equals_one_call_per_group(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = np.ones((120, 90), dtype=bool)
    for x, y, w, h in rng.integers(0, 110, size=(25, 4)):
        free[y : y + h % 7 + 1, x : x + w % 7 + 1] = False
    free[rng.integers(0, 120, 300), rng.integers(0, 90, 300)] = False  # single-cell obstacles
    for group in (1, 3, 5):
        a = rng.uniform(-2, 95, size=(400, 1, 2)) + rng.normal(0, 1e-6, size=(400, group, 2))
        b = a + rng.normal(0, 15, size=(400, 1, 2)) + rng.normal(0, 1e-6, size=(400, group, 2))
        if seed % 2:
            a, b = np.rint(a) + 1e-6 * rng.standard_normal(a.shape), np.rint(b)
        expect = np.array([bool(segments_free(free, a[e], b[e]).all()) for e in range(a.shape[0])])
        np.testing.assert_array_equal(segment_groups_free(free, a, b), expect)
        assert 0.05 < expect.mean() < 0.95
    assert segment_groups_free(free, np.zeros((0, 5, 2)), np.zeros((0, 5, 2))).shape == (0,)


def test_sample_points_with_a_free_cell_list_draws_the_same_points() -> None:
    rng_map = np.random.default_rng(0)
    free = rng_map.random((150, 170)) > 0.3
    free[5, 7] = free[100, 160] = True
    cells = free_cells(free)
    for seed in range(5):
        plain = sample_points(free, 2048, (7, 5), (160, 100), np.random.default_rng(seed))
        cached = sample_points(free, 2048, (7, 5), (160, 100), np.random.default_rng(seed), cells=cells)
        np.testing.assert_array_equal(cached, plain)
    tiny = np.zeros((4, 4), dtype=bool)
    tiny[0, 0] = tiny[3, 3] = tiny[1, 2] = True
    for n in (2, 3, 10):
        np.testing.assert_array_equal(
            sample_points(tiny, n, (0, 0), (3, 3), np.random.default_rng(1), cells=free_cells(tiny)),
            sample_points(tiny, n, (0, 0), (3, 3), np.random.default_rng(1)),
        )
    with pytest.raises(ValueError, match="cells"):
        sample_points(free, 10, (7, 5), (160, 100), np.random.default_rng(0), cells=cells[:-1])
