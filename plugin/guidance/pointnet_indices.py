"""PointNet++ sampling and grouping indices, computed outside the network (numpy only).

Sampling and grouping depend only on point coordinates, so the same function feeds the network in
training (``model``), in export parity checks and at inference (``plugin.guidance.heuristic``); the graph
never runs farthest point sampling itself.

Level 0 is the input cloud (``N`` points). Level ``l = 1..L`` picks ``S_l`` centroids out of the
``S_{l-1}`` points of level ``l-1`` by farthest point sampling, groups up to ``K_l`` of them
around every centroid (ball query) and links every level ``l-1`` point back to its 3 nearest
level ``l`` centroids (feature propagation). All indices of level ``l`` are *local*: they index the
points of level ``l-1`` (``fps_l``, ``group_l``) or the centroids of level ``l`` (``interp_l``).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from typing import Any

import cv2
import numpy as np

from plugin.world import compiled

#: Number of nearest centroids every point interpolates from in feature propagation.
NUM_INTERP = 3

#: Added to squared distances before inverting them into interpolation weights.
_WEIGHT_EPS = 1e-8


def index_names(num_levels: int) -> list[str]:
    """Names of the arrays :func:`compute_indices` returns, in a fixed order.

    ``["fps_1", "group_1", "interp_1", "weight_1", "fps_2", ...]``; the ONNX graph takes its index
    inputs in this order after ``features``.
    """
    return [f"{kind}_{level}" for level in range(1, num_levels + 1) for kind in ("fps", "group", "interp", "weight")]


def validate_levels(levels: Sequence[Mapping[str, Any]], num_points: int | None = None) -> list[dict[str, Any]]:
    """Check a level list and return it as plain dicts ``{"npoint", "radius", "nsample"}``.

    Args:
        levels: one mapping per level with ``npoint`` (int >= NUM_INTERP), ``radius`` (float > 0,
            normalised units) and ``nsample`` (int >= 1); ``npoint`` must not grow between levels.
        num_points: cloud size N, when known: level 1 may not ask for more than N centroids.

    Raises:
        ValueError: naming the level and field that is wrong.
    """
    if len(levels) == 0:
        raise ValueError("levels must hold at least one level")
    out: list[dict[str, Any]] = []
    previous = num_points
    for number, level in enumerate(levels, start=1):
        missing = {"npoint", "radius", "nsample"} - set(level)
        if missing:
            raise ValueError(f"levels[{number - 1}] lacks {sorted(missing)}")
        npoint, radius, nsample = int(level["npoint"]), float(level["radius"]), int(level["nsample"])
        if npoint < NUM_INTERP:
            raise ValueError(f"levels[{number - 1}].npoint must be >= {NUM_INTERP}, got {npoint}")
        if previous is not None and npoint > previous:
            raise ValueError(f"levels[{number - 1}].npoint={npoint} exceeds the {previous} points of the level below")
        if not radius > 0.0:
            raise ValueError(f"levels[{number - 1}].radius must be > 0, got {radius}")
        if nsample < 1:
            raise ValueError(f"levels[{number - 1}].nsample must be >= 1, got {nsample}")
        out.append({"npoint": npoint, "radius": radius, "nsample": nsample})
        previous = npoint
    return out


class _Workspace(threading.local):
    """Scratch arrays reused between calls of one thread (fresh multi-MB arrays cost page faults
    on every call, ~1 ms per cloud); keyed by name and shape."""

    def __init__(self) -> None:
        self.arrays: dict[tuple[str, tuple[int, ...], str], np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        key = (name, shape, np.dtype(dtype).str)
        arr = self.arrays.get(key)
        if arr is None:
            if len(self.arrays) > 64:  # many cloud sizes: start over
                self.arrays.clear()
            arr = self.arrays[key] = np.empty(shape, dtype=dtype)
        return arr


_WORK = _Workspace()


def farthest_point_sampling(xy: np.ndarray, npoint: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic farthest point sampling starting at point 0.

    Args:
        xy: ``(M, 2)`` float32 coordinates.
        npoint: number of centroids S <= M.

    Returns:
        ``(fps, dist)``: ``(S,)`` int64 indices into ``xy`` (``fps[0] == 0``; ties go to the lowest
        index) and ``(S, M)`` float32 Euclidean distances from every centroid to every point (reused
        by the ball query and the interpolation, so no distance is computed twice).
    """
    dist = np.empty((npoint, xy.shape[0]), dtype=np.float32)
    return _fps(xy, dist)[0], dist


def _fps(xy: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
    """:func:`farthest_point_sampling` writing the distances into ``dist`` ``(S, M)`` float32:
    compiled where :func:`_compiled_fps` gives a kernel, else :func:`_fps_numpy` (the same result).

    Returns ``(fps, cover)``: the indices and the covering radius, the largest distance from any
    point to its nearest centroid (the distance the next centroid would have had).
    """
    kernel = _compiled_fps()
    if kernel is None:
        return _fps_numpy(xy, dist)
    xy = np.asarray(xy, dtype=np.float32)
    fps, cover = kernel(np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]), dist)
    return fps, float(cover)


_KERNEL_UNSET: Any = object()
_fps_kernel: Any = _KERNEL_UNSET


def _compiled_fps() -> Any:
    """:func:`plugin.world.kernels.farthest_points` where numba imports and, checked once per
    process on a probe cloud (ties and duplicate points included), it reproduces
    :func:`_fps_numpy` bit for bit (numpy's complex ``abs`` is its SIMD loop, which a CPU without
    fused multiply-add would round otherwise); else None."""
    global _fps_kernel
    if _fps_kernel is _KERNEL_UNSET:
        _fps_kernel = None
        module = compiled.kernels()
        if module is not None:
            rng = np.random.default_rng(0)
            probe = rng.uniform(-1.0, 1.0, (1031, 2)).astype(np.float32)
            probe[:200] = np.round(probe[:200] * 8.0) / 8.0  # ties
            probe[200:260] = probe[0]  # duplicates of the first centroid
            want = np.empty((64, probe.shape[0]), np.float32)
            got = np.empty_like(want)
            fps_want, cover_want = _fps_numpy(probe, want)
            fps_got, cover_got = module.farthest_points(probe[:, 0].copy(), probe[:, 1].copy(), got)
            if np.array_equal(fps_want, fps_got) and np.array_equal(want, got) and cover_want == float(cover_got):
                _fps_kernel = module.farthest_points
    return _fps_kernel


def _fps_numpy(xy: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
    """:func:`_fps` in numpy: the reference."""
    # complex coordinates: |z - z0| is one subtraction and one abs per step (the loop is call-bound:
    # four ufunc calls per centroid into preallocated rows, the ufuncs bound to locals)
    num_points = xy.shape[0]
    z = np.empty(num_points, dtype=np.complex64)
    z.real = xy[:, 0]
    z.imag = xy[:, 1]
    fps = np.empty(dist.shape[0], dtype=np.int64)
    nearest = np.full(num_points, np.inf, dtype=np.float32)
    diff = np.empty_like(z)
    subtract, absolute, minimum = np.subtract, np.absolute, np.minimum
    far: Any = 0  # a numpy integer after the first step (no int() round trip)
    for i, row in enumerate(dist):
        fps[i] = far
        subtract(z, z[far], out=diff)
        absolute(diff, out=row)
        minimum(nearest, row, out=nearest)
        far = nearest.argmax()
    return fps, float(nearest[far])


def ball_query(dist: np.ndarray, radius: float, nsample: int) -> np.ndarray:
    """First ``nsample`` points (in index order) within ``radius`` of every centroid.

    Args:
        dist: ``(S, M)`` distances centroid -> point; every centroid is one of the points, so each
            row has at least one hit (distance 0).
        radius: ball radius (inclusive), same units as the distances.
        nsample: K, slots per centroid; rows with fewer hits are padded with their first hit.

    Returns:
        ``(S, K)`` int64 point indices.

    Raises:
        ValueError: a row without any point inside the ball.
    """
    return _ball_query(dist, radius, nsample, np.empty(dist.shape, dtype=bool))


def _ball_query(dist: np.ndarray, radius: float, nsample: int, inside: np.ndarray) -> np.ndarray:
    """:func:`ball_query` with a scratch ``(S, M)`` bool array."""
    num_centroids, num_points = dist.shape
    np.less_equal(dist, np.float32(radius), out=inside)
    hits = np.flatnonzero(inside)  # row-major: by centroid, then point index
    rows, cols = np.divmod(hits, num_points)
    return _groups(rows, cols, num_centroids, nsample)


def _groups(rows: np.ndarray, cols: np.ndarray, num_centroids: int, nsample: int) -> np.ndarray:
    """``(S, nsample)`` groups from the hits ``(rows, cols)`` = (centroid, point), sorted by
    centroid then point: each centroid's first ``nsample`` points, padded with its first one."""
    counts = np.bincount(rows, minlength=num_centroids)
    if not counts.all():
        raise ValueError("ball_query: a centroid has no point within its radius (is it one of the points?)")
    starts = np.cumsum(counts) - counts
    rank = np.arange(rows.shape[0]) - starts[rows]
    keep = rank < nsample
    group = np.empty((num_centroids, nsample), dtype=np.int64)
    group[rows[keep], rank[keep]] = cols[keep]
    slots = np.arange(nsample)[None, :]
    return np.where(slots < counts[:, None], group, cols[starts][:, None])


def three_nn_weights(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3 nearest centroids of every point and their inverse squared-distance weights.

    Args:
        dist: ``(S, M)`` distances centroid -> point, S >= 3.

    Returns:
        ``(interp, weight)``: ``(M, 3)`` int64 centroid indices ordered by distance (ties to the lower
        index) and ``(M, 3)`` float32 weights ``1 / (d^2 + 1e-8)`` normalised to sum to 1.
    """
    dist = np.ascontiguousarray(dist, dtype=np.float32)
    return _three_nn(dist, np.empty(dist.shape[::-1], dtype=np.float32))


def _three_nn(dist: np.ndarray, per_point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`three_nn_weights` of a C-contiguous float32 ``dist`` with a scratch ``(M, S)`` array."""
    num_centroids, num_points = dist.shape
    cv2.transpose(dist, per_point)  # (M, S): a contiguous copy, several times numpy's strided one
    flat = per_point.reshape(-1)
    row_start = np.arange(0, num_points * num_centroids, num_centroids)
    interp = np.empty((num_points, NUM_INTERP), dtype=np.int64)
    near = np.empty((num_points, NUM_INTERP), dtype=np.float32)
    for k in range(NUM_INTERP):
        nearest = per_point.argmin(axis=1)  # first minimum: ties to the lower index
        interp[:, k] = nearest
        at = row_start + nearest
        near[:, k] = flat[at]
        if k + 1 < NUM_INTERP:
            flat[at] = np.inf
    return interp, _weights(near)


def _weights(near: np.ndarray) -> np.ndarray:
    """``(M, 3)`` float32 interpolation weights from the 3 nearest distances ``near`` ``(M, 3)``
    float32: ``1 / (d^2 + 1e-8)``, normalised to sum to 1."""
    recip = 1.0 / (near * near + np.float32(_WEIGHT_EPS))
    weight = recip / recip.sum(axis=1, keepdims=True)
    return weight.astype(np.float32, copy=False)


#: Candidate reach of the fused neighbour search, in covering radii of the level's centroids
#: (a speed setting only: any value gives the same indices; 2 leaves almost no point with fewer
#: than three centroids in reach, see :func:`_neighbours`).
_REACH_COVERS = 2.0

#: Levels with fewer centroid-point pairs use the dense ball query and 3-NN passes (fewer numpy
#: calls; the same result).
_SPARSE_MIN_PAIRS = 1 << 16


def _neighbours(
    dist: np.ndarray, radius: float, nsample: int, reach: float, inside: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`ball_query` and :func:`three_nn_weights` of one level from one sparse pass over ``dist``.

    Both only need the small distances: the pairs within ``tau = max(radius, reach)`` are
    extracted once (row-major, so by centroid, then point index, as the ball query wants) and
    sorted by (point, distance, centroid) as one int64 key (non-negative float32 distances order
    like their bit patterns), so the first three entries of a point are its three nearest
    centroids with ties to the lower index, exactly as the dense argmin passes pick them: any
    centroid outside ``tau`` is farther than all three. A point with fewer than three centroids
    within ``tau`` gets the dense passes over its own column. The result does not depend on
    ``reach``; the float values come from ``dist`` unchanged, so the weights are the same floats.

    Args:
        dist: ``(S, M)`` C-contiguous float32 centroid -> point distances.
        radius, nsample: the ball query's.
        reach: candidate distance for the 3-NN (e.g. a multiple of the covering radius).
        inside: scratch ``(S, M)`` bool.

    Returns:
        ``(group (S, K), interp (M, 3), weight (M, 3))`` as the two public functions return them.
    """
    num_centroids, num_points = dist.shape
    centroid_bits = max((num_centroids - 1).bit_length(), 1)
    if dist.size < _SPARSE_MIN_PAIRS or (num_points - 1).bit_length() + 31 + centroid_bits > 63:
        # small levels: the dense passes are fewer calls; huge ones: the key does not fit
        group = _ball_query(dist, radius, nsample, inside)
        return (group, *_three_nn(dist, _WORK.get("per_point", dist.shape[::-1], np.float32)))
    r32 = np.float32(radius)
    tau = max(r32, np.float32(reach))
    np.less_equal(dist, tau, out=inside)
    hits = np.flatnonzero(inside)  # row-major: by centroid, then point index
    values = dist.reshape(-1)[hits]
    if num_points & (num_points - 1) == 0:  # a power of two (the usual cloud sizes): shift and mask
        shift = num_points.bit_length() - 1
        rows, cols = hits >> shift, hits & (num_points - 1)
    else:
        rows, cols = np.divmod(hits, num_points)

    # ball query: the hits within the radius, in the same order
    if tau > r32:
        in_ball = np.flatnonzero(values <= r32)
        ball_rows, ball_cols = rows[in_ball], cols[in_ball]
    else:
        ball_rows, ball_cols = rows, cols
    group = _groups(ball_rows, ball_cols, num_centroids, nsample)

    # three nearest centroids of every point: sort the hits by (point, distance bits, centroid)
    key = (cols << (31 + centroid_bits)) | (values.view(np.int32).astype(np.int64) << centroid_bits) | rows
    key.sort()
    per_point = np.bincount(cols, minlength=num_points)
    first = np.cumsum(per_point) - per_point
    interp = np.empty((num_points, NUM_INTERP), dtype=np.int64)
    near = np.empty((num_points, NUM_INTERP), dtype=np.float32)
    short = per_point < NUM_INTERP
    if short.any():
        full = np.flatnonzero(~short)
        chosen = key[first[full][:, None] + np.arange(NUM_INTERP)]
        interp[full] = chosen & ((1 << centroid_bits) - 1)
        near[full] = ((chosen >> centroid_bits) & 0x7FFFFFFF).astype(np.int32).view(np.float32)
        lone = np.flatnonzero(short)
        columns = np.ascontiguousarray(dist[:, lone].T)  # (F, S)
        at = np.arange(lone.shape[0])
        for k in range(NUM_INTERP):
            nearest = columns.argmin(axis=1)  # first minimum: ties to the lower index
            interp[lone, k] = nearest
            near[lone, k] = columns[at, nearest]
            columns[at, nearest] = np.inf
    else:
        chosen = key[first[:, None] + np.arange(NUM_INTERP)]
        np.bitwise_and(chosen, (1 << centroid_bits) - 1, out=interp)
        near[:] = ((chosen >> centroid_bits) & 0x7FFFFFFF).astype(np.int32).view(np.float32)
    return group, interp, _weights(near)


def compute_indices(xy: np.ndarray, levels: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """Sampling, grouping and interpolation indices of every set abstraction level.

    Args:
        xy: ``(N, 2)`` float32 normalised point coordinates (``featurise`` columns 0-1, in [-1, 1]).
        levels: ``[{"npoint": S_l, "radius": r_l, "nsample": K_l}, ...]``, radius in normalised units.

    Returns:
        For every level ``l = 1..L`` (no batch dimension):

        - ``fps_l``    ``(S_l,)``        int64, farthest point sampling over level l-1 points, ``fps_l[0] == 0``
        - ``group_l``  ``(S_l, K_l)``    int64, ball query into level l-1 points, padded with the first hit
        - ``interp_l`` ``(S_{l-1}, 3)``  int64, 3 nearest level l centroids of every level l-1 point
        - ``weight_l`` ``(S_{l-1}, 3)``  float32, inverse squared-distance weights, rows sum to 1

    Raises:
        ValueError: bad ``xy`` shape or bad ``levels`` (see :func:`validate_levels`).
    """
    xy = np.asarray(xy)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"xy must have shape (N, 2), got {xy.shape}")
    if not np.isfinite(xy).all():
        raise ValueError("xy holds non-finite coordinates")
    checked = validate_levels(levels, xy.shape[0])
    current = np.ascontiguousarray(xy, dtype=np.float32)
    out: dict[str, np.ndarray] = {}
    for number, level in enumerate(checked, start=1):
        shape = (level["npoint"], current.shape[0])
        dist = _WORK.get("dist", shape, np.float32)
        fps, cover = _fps(current, dist)
        out[f"fps_{number}"] = fps
        out[f"group_{number}"], out[f"interp_{number}"], out[f"weight_{number}"] = _neighbours(
            dist, level["radius"], level["nsample"], _REACH_COVERS * cover, _WORK.get("inside", shape, bool)
        )
        current = current[fps]
    return out


def compute_indices_batch(xy: np.ndarray, levels: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """:func:`compute_indices` over a batch, stacked.

    Args:
        xy: ``(B, N, 2)`` float32 normalised coordinates.
        levels: as in :func:`compute_indices`.

    Returns:
        The same names with a leading batch dimension, e.g. ``group_1`` ``(B, S_1, K_1)``.
    """
    xy = np.asarray(xy)
    if xy.ndim != 3 or xy.shape[2] != 2:
        raise ValueError(f"xy must have shape (B, N, 2), got {xy.shape}")
    per_cloud = [compute_indices(cloud, levels) for cloud in xy]
    return {name: np.stack([item[name] for item in per_cloud]) for name in index_names(len(levels))}
