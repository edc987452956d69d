"""plugin.guidance.pointnet_indices against a frozen copy of the implementation before the netInfer
speed-up (issue 13): the same indices and weights, bit for bit, ties broken the same way. Every
test runs with the numpy farthest point sampling and, where numba imports, the compiled one."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from plugin.guidance import pointnet_indices as new
from plugin.world import compiled


pytestmark = pytest.mark.usefixtures("kernel_backend")  # every test compiled and in numpy


# ----------------------------------------------------------------- the old implementation, frozen


def old_fps(xy: np.ndarray, npoint: int) -> tuple[np.ndarray, np.ndarray]:
    z = np.empty(xy.shape[0], dtype=np.complex64)
    z.real = xy[:, 0]
    z.imag = xy[:, 1]
    fps = np.empty(npoint, dtype=np.int64)
    dist = np.empty((npoint, z.shape[0]), dtype=np.float32)
    nearest = np.full(z.shape[0], np.inf, dtype=np.float32)
    diff = np.empty_like(z)
    far = 0
    for i in range(npoint):
        fps[i] = far
        np.subtract(z, z[far], out=diff)
        np.abs(diff, out=dist[i])
        np.minimum(nearest, dist[i], out=nearest)
        far = int(nearest.argmax())
    return fps, dist


def old_ball_query(dist: np.ndarray, radius: float, nsample: int) -> np.ndarray:
    num_centroids, num_points = dist.shape
    hits = np.flatnonzero(dist <= np.float32(radius))
    rows = hits // num_points
    cols = hits - rows * num_points
    counts = np.bincount(rows, minlength=num_centroids)
    if (counts == 0).any():
        raise ValueError("ball_query: a centroid has no point within its radius (is it one of the points?)")
    starts = np.cumsum(counts) - counts
    rank = np.arange(hits.shape[0]) - starts[rows]
    keep = rank < nsample
    group = np.empty((num_centroids, nsample), dtype=np.int64)
    group[rows[keep], rank[keep]] = cols[keep]
    slots = np.arange(nsample)[None, :]
    return np.where(slots < counts[:, None], group, cols[starts][:, None])


def old_three_nn(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    per_point = np.ascontiguousarray(dist.T)
    rows = np.arange(per_point.shape[0])
    interp = np.empty((per_point.shape[0], 3), dtype=np.int64)
    near = np.empty((per_point.shape[0], 3), dtype=np.float32)
    for k in range(3):
        interp[:, k] = per_point.argmin(axis=1)
        near[:, k] = per_point[rows, interp[:, k]]
        per_point[rows, interp[:, k]] = np.inf
    recip = 1.0 / (near * near + np.float32(1e-8))
    weight = recip / recip.sum(axis=1, keepdims=True)
    return interp, weight.astype(np.float32, copy=False)


def old_compute_indices(xy: np.ndarray, levels: list[dict]) -> dict[str, np.ndarray]:
    current = np.ascontiguousarray(xy, dtype=np.float32)
    out: dict[str, np.ndarray] = {}
    for number, level in enumerate(levels, start=1):
        fps, dist = old_fps(current, level["npoint"])
        out[f"fps_{number}"] = fps
        out[f"group_{number}"] = old_ball_query(dist, level["radius"], level["nsample"])
        out[f"interp_{number}"], out[f"weight_{number}"] = old_three_nn(dist)
        current = current[fps]
    return out


# ------------------------------------------------------------------------------------ clouds

MODEL_LEVELS = [  # the shipped checkpoint's
    {"npoint": 256, "radius": 0.1, "nsample": 16},
    {"npoint": 64, "radius": 0.25, "nsample": 16},
    {"npoint": 16, "radius": 0.5, "nsample": 16},
]


def _clouds():
    rng = np.random.default_rng(13)
    for k in range(12):
        yield f"uniform{k}", rng.uniform(-1, 1, (2048, 2)).astype(np.float32)
    for k, size in enumerate((4, 8, 16, 64, 300, 300)):  # integer pixels: many exact ties
        pix = rng.integers(0, size, (2048, 2))
        yield f"grid{size}_{k}", (2.0 * pix / (size - 1) - 1.0).astype(np.float32)
    blob = rng.normal(0, 0.05, (2048, 2)).astype(np.float32)
    blob[::3] = blob[0]  # duplicates of point 0: zero distances tie
    yield "duplicates", blob
    corridor = np.stack([rng.uniform(-1, 1, 2048), rng.integers(0, 3, 2048) * 0.01], axis=1)
    yield "corridor", corridor.astype(np.float32)


@pytest.mark.parametrize(("name", "xy"), list(_clouds()))
def test_compute_indices_identical_to_the_old_code(name: str, xy: np.ndarray) -> None:
    got = new.compute_indices(xy, MODEL_LEVELS)
    expect = old_compute_indices(xy, MODEL_LEVELS)
    assert list(got) == list(expect)
    for key, value in expect.items():
        assert got[key].dtype == value.dtype and got[key].shape == value.shape, key
        np.testing.assert_array_equal(got[key], value, err_msg=f"{name}: {key}")


def test_public_functions_identical_on_random_shapes_and_radii() -> None:
    rng = np.random.default_rng(5)
    for trial in range(40):
        m = int(rng.integers(3, 700))
        s = int(rng.integers(3, m + 1))
        if trial % 2:
            xy = rng.uniform(-1, 1, (m, 2)).astype(np.float32)
        else:
            xy = (2.0 * rng.integers(0, 12, (m, 2)) / 11 - 1).astype(np.float32)
        fps, dist = new.farthest_point_sampling(xy, s)
        fps0, dist0 = old_fps(xy, s)
        np.testing.assert_array_equal(fps, fps0)
        np.testing.assert_array_equal(dist, dist0)
        for radius in (0.05, 0.2, float(dist0[min(1, s - 1), m // 2]), 3.0):
            for k in (1, 5, 32):
                np.testing.assert_array_equal(new.ball_query(dist, radius, k), old_ball_query(dist0, radius, k))
        for got, expect in zip(new.three_nn_weights(dist), old_three_nn(dist0)):
            np.testing.assert_array_equal(got, expect)
        # the public functions leave their input alone and return fresh arrays
        np.testing.assert_array_equal(dist, dist0)


def test_workspace_is_per_thread_and_results_are_not_overwritten() -> None:
    clouds = [xy for _, xy in list(_clouds())[:6]]
    expect = [old_compute_indices(xy, MODEL_LEVELS) for xy in clouds]
    first = new.compute_indices(clouds[0], MODEL_LEVELS)
    results: dict[int, list[dict[str, np.ndarray]]] = {}

    def work(tid: int) -> None:
        results[tid] = [new.compute_indices(xy, MODEL_LEVELS) for xy in clouds for _ in range(2)]

    threads = [threading.Thread(target=work, args=(t,)) for t in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for key, value in expect[0].items():  # later calls (other clouds, other threads) changed nothing
        np.testing.assert_array_equal(first[key], value)
    for got in results.values():
        for k, item in enumerate(got):
            for key, value in expect[k // 2].items():
                np.testing.assert_array_equal(item[key], value)


def test_a_compiled_sampling_that_differs_from_numpy_is_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    """The once-per-process probe: a kernel whose distances round otherwise (here one distance one
    float32 ulp off) is refused, and the numpy code runs."""

    def one_ulp_off(xs: np.ndarray, ys: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
        fps, cover = new._fps_numpy(np.stack([xs, ys], axis=1), dist)
        dist[1, 1] = np.nextafter(dist[1, 1], np.float32(np.inf))
        return fps, cover

    class Kernels:
        farthest_points = staticmethod(one_ulp_off)

    monkeypatch.setattr(compiled, "kernels", lambda: Kernels)
    monkeypatch.setattr(new, "_fps_kernel", new._KERNEL_UNSET)
    assert new._compiled_fps() is None
    xy = np.random.default_rng(2).uniform(-1, 1, (300, 2)).astype(np.float32)
    np.testing.assert_array_equal(new.farthest_point_sampling(xy, 20)[1], old_fps(xy, 20)[1])
