"""The neural heuristic at run time: an ONNX region model and a background ``netInfer`` worker.

:class:`OnnxRegionModel` (:mod:`plugin.guidance.onnx_model`, re-exported here) runs an exported
PointNet++ with onnxruntime on the CPU; :class:`NeuralHeuristic` turns it into a
:class:`plugin.interfaces.RegionHeuristic` in world metres on an
:class:`plugin.world.occupancy.OccupancyMap`: it resamples the map to the size the network was trained
on, runs :func:`plugin.guidance.region.net_infer` there (synchronously or in one background thread) and maps
the region back to world coordinates.
"""

from __future__ import annotations

import threading
import time
from collections import deque

import cv2
import numpy as np

from plugin.guidance.features import clearance_map, free_cells
from plugin.guidance.onnx_model import REQUIRED_METADATA, ModelError, OnnxRegionModel

__all__ = [
    "DEFAULT_LINK_RADIUS_PX",
    "DEFAULT_MAX_ITER",
    "REQUIRED_METADATA",
    "ModelError",
    "NeuralHeuristic",
    "OnnxRegionModel",
    "resample_free",
]
from plugin.guidance.region import GridRegion, net_infer, segment_groups_free
from plugin.interfaces import RegionResult
from plugin.world.occupancy import OccupancyMap

#: Default longest BFS link between region points, in pixels of the training-size map (was 15
#: before 2026-12-15; 20 with the relaxed retry: connected 94.5 -> 97.5 % on 200 fresh random
#: maps, checkpoints/README.md "netInfer settings").
DEFAULT_LINK_RADIUS_PX = 20.0

#: Default lower threshold of the retry of a pass that does not connect (``net_infer``); capped
#: at the model's threshold.
DEFAULT_RELAXED_THRESHOLD = 0.3

#: Default cap on network inferences per ``netInfer`` call (iterative re-inference).
DEFAULT_MAX_ITER = 5


def resample_free(free: np.ndarray, size: int) -> tuple[np.ndarray, float]:
    """A map resampled to ``size x size`` cells for the network, and its scale.

    A non-square map is first padded with obstacles (bottom and right) to a square of side
    ``S = max(H, W)``. One pixel-centre convention is used both ways: small px ``u`` (its centre)
    sits at source px ``(u + 0.5) * scale - 0.5`` with ``scale = S / size``.

    * Shrinking (``S > size``) keeps passages: a cell is free when ANY source pixel it overlaps is
      free, so a corridor narrower than ``scale`` stays connected. Walls thinner than ``scale``
      can vanish at this size; :class:`NeuralHeuristic` therefore snaps every result back to free
      cells of the original map and checks the waypoint segments there.
    * Growing (``S < size``) takes the source pixel containing each small cell's centre,
      ``floor((u + 0.5) * scale)``, which is exactly the pixel ``(u + 0.5) * scale - 0.5`` rounds
      to, so a free small cell maps back onto a free source pixel.

    Args:
        free: ``(H, W)`` bool, True = passable.
        size: side of the training maps, px.

    Returns:
        ``(free_small (size, size) bool, scale)``.
    """
    free = np.asarray(free, dtype=bool)
    height, width = free.shape
    side = max(height, width)
    if (height, width) != (side, side):
        free = np.pad(free, ((0, side - height), (0, side - width)), constant_values=False)
    if side == size:
        return free.copy(), 1.0
    scale = side / size
    if side > size:
        frac = cv2.resize(free.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA)
        small = frac > 1e-6
    else:
        idx = np.minimum(np.floor((np.arange(size) + 0.5) * scale).astype(np.int64), side - 1)
        small = free[np.ix_(idx, idx)]
    return small, scale


def _nearest_free(free: np.ndarray, xy: np.ndarray) -> tuple[int, int]:
    """The free cell of ``free`` nearest to the float px ``xy`` (the cell itself when free)."""
    height, width = free.shape
    x, y = (int(v) for v in np.clip(np.rint(xy), 0, [width - 1, height - 1]))
    if free[y, x]:
        return x, y
    reach = 4
    while True:
        x0, y0 = max(0, x - reach), max(0, y - reach)
        rows, cols = np.nonzero(free[y0 : y + reach + 1, x0 : x + reach + 1])
        if rows.size or reach > max(height, width):
            break
        reach *= 2
    if rows.size == 0:
        rows, cols = np.nonzero(free)
        x0 = y0 = 0
    best = int(np.argmin((cols + x0 - xy[0]) ** 2 + (rows + y0 - xy[1]) ** 2))
    return int(cols[best] + x0), int(rows[best] + y0)


_JIGGLE = np.array([[0.0, 0.0], [1e-6, 1e-6], [1e-6, -1e-6], [-1e-6, 1e-6], [-1e-6, -1e-6]])


def _robust_segments_free(free: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`segments_free` of each segment on its own (its sample spacing follows the longest
    segment of a batch), holding also with both endpoints moved by 1e-6 px, so the rounding in
    px -> metres -> px cannot flip the answer at a wall's edge."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 1, 2)
    return segment_groups_free(free, a + _JIGGLE, b + _JIGGLE)  # one pass, as one call per segment


def _grid_path(free: np.ndarray, a: np.ndarray, b: np.ndarray, margin: int) -> np.ndarray | None:
    """``(K, 2)`` float px: a 4-connected path of free cell centres from cell ``a`` to the cell of
    ``b`` (then ``b`` itself) inside the box around the two grown by ``margin`` px; None if none."""
    height, width = free.shape
    ca = np.floor(a + 0.5).astype(np.int64)
    cb = np.clip(np.floor(b + 0.5).astype(np.int64), 0, [width - 1, height - 1])
    x0, y0 = (int(v) for v in np.maximum(np.minimum(ca, cb) - margin, 0))
    x1, y1 = (int(v) for v in np.minimum(np.maximum(ca, cb) + margin, [width - 1, height - 1]))
    win = free[y0 : y1 + 1, x0 : x1 + 1]
    h, w = win.shape
    sx, sy, gx, gy = int(ca[0]) - x0, int(ca[1]) - y0, int(cb[0]) - x0, int(cb[1]) - y0
    if not (win[sy, sx] and win[gy, gx]):
        return None
    parent = np.full(h * w, -1, dtype=np.int64)
    start, goal = sy * w + sx, gy * w + gx
    parent[start] = start
    queue = deque([start])
    while queue and parent[goal] < 0:
        k = queue.popleft()
        y, x = divmod(k, w)
        for ny, nx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
            if 0 <= ny < h and 0 <= nx < w and win[ny, nx] and parent[ny * w + nx] < 0:
                parent[ny * w + nx] = k
                queue.append(ny * w + nx)
    if parent[goal] < 0:
        return None
    cells = [goal]
    while cells[-1] != start:
        cells.append(int(parent[cells[-1]]))
    idx = np.asarray(cells[::-1])
    path = np.stack([idx % w + x0, idx // w + y0], axis=1).astype(np.float64)
    path[0] = a
    return np.vstack([path, b[None, :]]) if np.any(path[-1] != b) else path


class NeuralHeuristic:
    """``netInfer`` in world metres with parallel inference (a :class:`RegionHeuristic`).

    The map is resampled once to the network's training size (:func:`resample_free`); queries are
    snapped to the nearest free cell of that grid, inferred there and mapped back.

    ``request`` hands a query to one background thread and returns at once; a newer request
    replaces one that has not started. ``poll`` returns the newest finished result once (None
    otherwise), so the caller keeps its previous region until then. With ``deterministic=True``
    ``poll`` first waits for pending work, so a result applies at the next planning cycle and runs
    repeat exactly. Query ``k`` (counting ``infer`` and ``request`` calls) draws its clouds from
    ``numpy.random.default_rng(SeedSequence([seed, k]))``.

    Args:
        model: the region model.
        occupancy_map: the map to plan on (any size; world frame as in :class:`OccupancyMap`).
        threshold: region-class probability threshold; None = the model's metadata threshold.
        max_iter: most network inferences per query (>= 1).
        link_radius_px: longest BFS link, px of the training-size map (> 0).
        relaxed_threshold: a pass whose region does not connect is retried, without a network
            call, with the points above this lower threshold (``net_infer``; capped at
            ``threshold``); None = no retry (the paper's Algorithm 3).
        deterministic: see above.
        seed: seed of the per-query generators.
        clearance_m: metres, >= 0; the robot's radius: the network and the region's links see only
            the cells where a disc of this radius fits (``occupancy_map.distance_field_m >=
            clearance_m``), so that no waypoint leads through a gap the robot cannot pass; the
            result is snapped and checked on the map itself. 0: every free cell (the paper).

    Raises:
        ValueError: a bad argument, or a map without free cells (before or after resampling).
    """

    def __init__(
        self,
        model: OnnxRegionModel,
        occupancy_map: OccupancyMap,
        *,
        threshold: float | None = None,
        max_iter: int = DEFAULT_MAX_ITER,
        link_radius_px: float = DEFAULT_LINK_RADIUS_PX,
        relaxed_threshold: float | None = DEFAULT_RELAXED_THRESHOLD,
        deterministic: bool = True,
        seed: int = 0,
        clearance_m: float = 0.0,
    ) -> None:
        threshold = model.threshold if threshold is None else float(threshold)
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"threshold must be in [0, 1], got {threshold}")
        if int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter must be an integer >= 1, got {max_iter}")
        if not link_radius_px > 0:
            raise ValueError(f"link_radius_px must be > 0, got {link_radius_px}")
        if int(seed) != seed or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        if not (np.isfinite(clearance_m) and clearance_m >= 0.0):
            raise ValueError(f"clearance_m must be >= 0 metres, got {clearance_m}")
        if not occupancy_map.free.any():
            raise ValueError("occupancy_map has no free cell")
        self.clearance_m = float(clearance_m)
        # the network's map: where the robot's disc fits; results are snapped and checked on the
        # map itself (a goal nearer a wall than the radius stays reachable within its tolerance)
        net_free = occupancy_map.free
        if clearance_m > 0.0:
            net_free = net_free & (occupancy_map.distance_field_m >= clearance_m)
            if not net_free.any():
                raise ValueError(f"occupancy_map has no cell where a disc of clearance_m={clearance_m} m fits")
        small, scale = resample_free(net_free, model.map_size)
        if not small.any():
            raise ValueError(
                f"occupancy_map has no free cell left after resampling {occupancy_map.shape} to "
                f"{model.map_size} px (passages narrower than {scale:.1f} px close)"
            )
        self.model = model
        #: the network's input features (``OnnxRegionModel.feature_set``; paper for a model without it)
        self.feature_set: str = getattr(model, "feature_set", "paper")
        self.occupancy_map = occupancy_map
        self.threshold = threshold
        self.max_iter = int(max_iter)
        self.link_radius_px = float(link_radius_px)
        if relaxed_threshold is not None and not 0.0 <= float(relaxed_threshold) <= 1.0:
            raise ValueError(
                f"relaxed_threshold must be in [0, 1] (capped at the threshold {threshold}), got {relaxed_threshold}"
            )
        self.relaxed_threshold = None if relaxed_threshold is None else min(float(relaxed_threshold), threshold)
        self.deterministic = bool(deterministic)
        self.seed = int(seed)
        self.free_small = small
        self.scale = scale
        self._clearance = clearance_map(small)
        self._cells = free_cells(small)
        self._labels_small = cv2.connectedComponents(small.astype(np.uint8), connectivity=8)[1]
        self._labels_map = cv2.connectedComponents(occupancy_map.free.astype(np.uint8), connectivity=8)[1]

        self._cond = threading.Condition()
        self._pending: tuple[np.ndarray, np.ndarray, int] | None = None
        self._busy = False
        self._ready: RegionResult | None = None
        self._error: BaseException | None = None
        self._closed = False
        self._thread: threading.Thread | None = None
        self._queries = 0
        self._stats: dict[str, float] = {
            "infer_calls": 0,
            "requests": 0,
            "superseded": 0,
            "completed": 0,
            "network_passes": 0,
            "connected": 0,
            "total_s": 0.0,
            "last_s": 0.0,
            "featurise_s": 0.0,
            "predict_s": 0.0,
            "bfs_s": 0.0,
        }

    # ------------------------------------------------------------------ frames

    def world_to_small(self, xy: np.ndarray) -> np.ndarray:
        """``(..., 2)`` metres -> float px of the training-size grid."""
        return (self.occupancy_map.world_to_grid(xy) + 0.5) / self.scale - 0.5

    def small_to_world(self, px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` px of the training-size grid -> metres."""
        return self.occupancy_map.grid_to_world(self.small_to_grid(px))

    def small_to_grid(self, px: np.ndarray) -> np.ndarray:
        """``(..., 2)`` px of the training-size grid -> float px of the original map (the inverse of
        :func:`resample_free`'s convention)."""
        return (np.asarray(px, dtype=np.float64) + 0.5) * self.scale - 0.5

    def _snap(self, grid_px: np.ndarray) -> np.ndarray:
        """``(N, 2)`` float px of the original map -> centres of free cells of the original map: the
        containing cell when free, else the nearest free cell."""
        free = self.occupancy_map.free
        height, width = free.shape
        cells = np.floor(np.asarray(grid_px, dtype=np.float64).reshape(-1, 2) + 0.5).astype(np.int64)
        cells = np.clip(cells, 0, [width - 1, height - 1])
        for i in np.flatnonzero(~free[cells[:, 1], cells[:, 0]]):
            cells[i] = _nearest_free(free, cells[i].astype(np.float64))
        return cells.astype(np.float64)

    def _repair_chain(self, chain: np.ndarray) -> np.ndarray | None:
        """``(K, 2)`` px of the original map (row 0 = the query point, not returned) -> the chain
        without row 0 whose every segment crosses only free cells of the original map: a segment
        that does not is replaced by a 4-connected path of free cells in a window around it,
        thinned to the longest free hops. None
        when that fails (the low-res path went through a wall the resampling lost)."""
        free = self.occupancy_map.free
        ok = _robust_segments_free(free, chain[:-1], chain[1:])
        if ok.all():
            return chain[1:]
        out: list[np.ndarray] = []
        for k in range(chain.shape[0] - 1):
            a, b = chain[k], chain[k + 1]
            if ok[k]:
                out.append(b[None, :])
                continue
            dense = _grid_path(free, a, b, margin=int(np.ceil(2.0 * max(self.scale, 1.0))) + 2)
            if dense is None:
                return None
            i = 0
            while i < dense.shape[0] - 1:
                cand = dense[i + 1 :]
                hops = _robust_segments_free(free, np.repeat(dense[i][None, :], cand.shape[0], 0), cand)
                good = np.flatnonzero(hops)
                if good.size == 0:
                    return None
                i += 1 + int(good.max())
                out.append(dense[i][None, :])
        return np.vstack(out)

    def _check_query(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both points as ``(2,)`` float64 metres; RuntimeError after :meth:`close`, ValueError
        for a malformed point or one off the map."""
        if self._closed:
            raise RuntimeError("NeuralHeuristic is closed")
        out = []
        for name, value in (("from_xy", from_xy), ("goal_xy", goal_xy)):
            xy = np.asarray(value, dtype=np.float64).reshape(-1)
            if xy.shape != (2,) or not np.isfinite(xy).all():
                raise ValueError(f"{name} must be a finite (2,) point in metres, got {value!r}")
            if not self.occupancy_map.in_bounds(xy):
                x0, x1, y0, y1 = self.occupancy_map.bounds_m
                raise ValueError(f"{name} {tuple(xy)} m lies outside the map [{x0}, {x1}] x [{y0}, {y1}] m")
            out.append(xy)
        return out[0], out[1]

    # ------------------------------------------------------------------ inference

    def _compute(self, from_xy: np.ndarray, goal_xy: np.ndarray, query: int) -> RegionResult:
        t0 = time.perf_counter()
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, query]))
        start = _nearest_free(self.free_small, self.world_to_small(from_xy))
        goal = _nearest_free(self.free_small, self.world_to_small(goal_xy))
        grid: GridRegion = net_infer(
            self.model.predict,
            self.free_small,
            start,
            goal,
            num_points=self.model.num_points,
            threshold=self.threshold,
            max_iter=self.max_iter,
            link_radius_px=self.link_radius_px,
            rng=rng,
            clearance=self._clearance,
            cells=self._cells,
            relaxed_threshold=self.relaxed_threshold,
            feature_set=self.feature_set,
        )
        m = self.occupancy_map
        waypoints = goal_xy[None, :].copy()
        connected, reason = bool(grid.connected), ""
        if connected:
            from_px = self._snap(m.world_to_grid(from_xy))
            chain = np.vstack(
                [from_px, self._snap(self.small_to_grid(grid.waypoints[:-1])), m.world_to_grid(goal_xy)[None, :]]
            )
            # repair, then re-check what the caller sees (px -> metres -> px may move a point by
            # rounding, enough to flip a half-pixel-wide segment test at a wall)
            for _ in range(3):
                repaired = self._repair_chain(chain)
                if repaired is None:
                    break
                waypoints = np.vstack([m.grid_to_world(repaired[:-1]), goal_xy[None, :]])
                chain = np.vstack([from_px, m.world_to_grid(waypoints)])
                if _robust_segments_free(m.free, chain[:-1], chain[1:]).all():
                    break
            else:
                repaired = None
            if repaired is None:
                connected = False
                waypoints = goal_xy[None, :].copy()
                reason = "the waypoint path crosses an obstacle of the original map (a wall thinner than the resampling scale)"
        else:
            fc = np.floor(m.world_to_grid(np.vstack([from_xy, goal_xy])) + 0.5).astype(np.int64)
            if self._labels_map[fc[0, 1], fc[0, 0]] != self._labels_map[fc[1, 1], fc[1, 0]] or not (
                m.free[fc[0, 1], fc[0, 0]] and m.free[fc[1, 1], fc[1, 0]]
            ):
                reason = "start and goal are in different components of the map"
            elif self._labels_small[start[1], start[0]] != self._labels_small[goal[1], goal[0]]:
                reason = "start and goal are in different components at the network's input size"
            else:
                reason = f"netInfer passes exhausted ({grid.iterations} of {self.max_iter})"
        result = RegionResult(
            region=m.grid_to_world(self._snap(self.small_to_grid(grid.region))),
            waypoints=waypoints,
            connected=connected,
            iterations=grid.iterations,
            from_xy=from_xy.copy(),
            goal_xy=goal_xy.copy(),
            probabilities=grid.probs[grid.mask].copy(),
            reason=reason,
        )
        elapsed = time.perf_counter() - t0
        with self._cond:
            s = self._stats
            s["network_passes"] += grid.iterations
            s["connected"] += int(connected)
            s["total_s"] += elapsed
            s["last_s"] = elapsed
            for stage, seconds in grid.timings.items():
                s[f"{stage}_s"] += seconds
        return result

    def _next_query(self) -> int:
        with self._cond:
            if self._closed:
                raise RuntimeError("NeuralHeuristic is closed")
            query = self._queries
            self._queries += 1
            return query

    def infer(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> RegionResult:
        """Synchronous ``netInfer`` from ``from_xy`` to ``goal_xy`` (``(2,)`` metres each).

        Raises:
            RuntimeError: after :meth:`close`.
            ValueError: a point off the map or malformed.
        """
        from_xy, goal_xy = self._check_query(from_xy, goal_xy)
        query = self._next_query()
        with self._cond:
            self._stats["infer_calls"] += 1
        return self._compute(from_xy, goal_xy, query)

    def request(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> None:
        """Start ``netInfer`` in the background thread and return at once.

        Raises:
            RuntimeError: after :meth:`close`.
            ValueError: a point off the map or malformed.
        """
        from_xy, goal_xy = self._check_query(from_xy, goal_xy)
        with self._cond:
            if self._closed:
                raise RuntimeError("NeuralHeuristic is closed")
            if self._pending is not None:
                self._stats["superseded"] += 1
            self._pending = (from_xy, goal_xy, self._queries)
            self._queries += 1
            self._stats["requests"] += 1
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name="NeuralHeuristic", daemon=True)
                self._thread.start()
            self._cond.notify_all()

    def poll(self) -> RegionResult | None:
        """The newest finished result not yet returned, or None.

        In deterministic mode, waits first for a pending or running request.

        Raises:
            RuntimeError: after :meth:`close`, or when the background inference failed (chained).
        """
        with self._cond:
            if self._closed:
                raise RuntimeError("NeuralHeuristic is closed")
            if self.deterministic:
                self._cond.wait_for(lambda: self._closed or (self._pending is None and not self._busy))
                if self._closed:
                    raise RuntimeError("NeuralHeuristic is closed")
            if self._error is not None:
                error, self._error = self._error, None
                raise RuntimeError(f"background netInfer failed: {error}") from error
            result, self._ready = self._ready, None
            return result

    def _work(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._closed or self._pending is not None)
                if self._closed:
                    return
                assert self._pending is not None
                from_xy, goal_xy, query = self._pending
                self._pending = None
                self._busy = True
            result: RegionResult | None = None
            error: BaseException | None = None
            try:
                result = self._compute(from_xy, goal_xy, query)
            except Exception as exc:  # handed to the caller through poll()
                error = exc
            with self._cond:
                self._busy = False
                if error is None:
                    self._ready = result
                    self._stats["completed"] += 1
                else:
                    self._error = error
                self._cond.notify_all()

    def close(self) -> None:
        """Drop pending work and stop the background thread (waits for a running inference).

        Idempotent; ``infer``, ``request`` and ``poll`` raise ``RuntimeError`` afterwards.
        """
        with self._cond:
            self._closed = True
            self._pending = None
            thread, self._thread = self._thread, None
            self._cond.notify_all()
        if thread is not None and thread is not threading.current_thread():
            thread.join()

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed

    def stats(self) -> dict[str, float]:
        """Counters and seconds since construction.

        ``infer_calls``, ``requests``, ``superseded`` (replaced before they started),
        ``completed`` (background results), ``network_passes``, ``connected``; ``total_s`` /
        ``last_s`` wall time of netInfer calls and the per-stage sums ``featurise_s``,
        ``predict_s`` (indices + onnxruntime), ``bfs_s``.
        """
        with self._cond:
            return dict(self._stats)

    def __enter__(self) -> NeuralHeuristic:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"NeuralHeuristic(map={self.occupancy_map.shape}, train_size={self.model.map_size}, "
            f"threshold={self.threshold}, max_iter={self.max_iter}, deterministic={self.deterministic})"
        )
