"""Crowd tracking: observed pedestrian positions -> velocities -> predictions with uncertainty.

Observations are ``(M, 3)`` float arrays ``[id, x_m, y_m]`` in world metres at a time ``now`` in
seconds. The predictor uses only what a robot has: these observations and the static map.

* ``model: learned`` (issue 23; docs/prediction.md): a model fitted to recorded
  walkers (:mod:`plugin.world.learned`, the shipped ``plugin/models/walker_model.npz``) maps each
  person's last 3.2 s, resampled from the tracker's history, to their displacement up to 4.8 s
  ahead (interpolated between its horizons, constant velocity beyond); people tracked for less
  than its shortest input (0.8 s) are predicted at constant velocity (people slower than
  ``stop_speed`` standing). With a map, a predicted path stops where it would come within half
  a person's radius of an obstacle or leave the map: the person is predicted standing there
  (no turn along the wall, which is ``map_aware``'s; that walk costs more than the 1 ms budget).
* ``model: map_aware`` (needs the map): each person walks on at the estimated velocity,
  but people do not walk through walls or shelves: where the predicted position comes within
  ``wall_margin`` of an obstacle, the velocity component into the obstacle (along the distance
  field's gradient) is removed and the walking speed kept along it, so a person heading for a
  wall or a corridor's end follows the free space; a person whose way is blocked stands.
  People slower than ``stop_speed`` are predicted standing.
* ``model: walk_round`` (default; needs the map, without one it is constant velocity): each person
  keeps their heading, and where a block stands in it they walk the shortest way round to where
  their line comes out behind it (:mod:`plugin.world.walkround`); without a way round, straight
  on. People slower than ``stop_speed`` are predicted standing. On recorded walkers it is the
  closest of constant velocity, map-aware and walk-round at every look-ahead (docs/prediction.md,
  "The walk-round predictor").
* ``model: constant_velocity``: ``mean = p + v t`` (the paper's Risk-RRT predictor).

Either way the prediction is an isotropic Gaussian with ``sigma = sigma0 + sigma_growth t +
sigma_accel t^2`` for a look-ahead of ``t`` seconds (the quadratic term covers turns, starts and
stops, whose error grows faster than linearly); ``docs/prediction.md`` calibrates it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from plugin.params import param, validate
from plugin.world import compiled
from plugin.world.learned import WalkerModel, load_walker_model, predict_tracks
from plugin.world.occupancy import OccupancyMap
from plugin.world.walkround import WalkRound


#: ``2**63``: pedestrian ids must lie in ``[-2**63, 2**63)`` (int64), exact in float64.
_INT64_LIMIT = 2.0**63


def check_pedestrians(pedestrians: np.ndarray, name: str = "pedestrians") -> np.ndarray:
    """Validate an observation array and return it as ``(M, 3)`` float64.

    Ids are float64 values that must be integers in int64's range ``[-2**63, 2**63)`` (the
    tracker keeps them as int64); above ``2**53`` float64 cannot tell neighbouring integers apart,
    so keep ids below that.

    Raises:
        ValueError: not numbers, wrong shape, non-finite values, non-integer ids, ids outside
            int64 or repeated ids (one line naming ``name`` and the field).
    """
    if np.iscomplexobj(pedestrians):
        raise ValueError(f"{name} must be real numbers [id, x_m, y_m], got a complex array")
    try:
        arr = np.asarray(pedestrians, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (M, 3) array of numbers [id, x_m, y_m]") from None
    if arr.size == 0:
        return np.zeros((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (M, 3) [id, x_m, y_m], got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (row {int(np.flatnonzero(~np.isfinite(arr).all(1))[0])})")
    ids = arr[:, 0]
    if (ids != np.round(ids)).any():
        raise ValueError(f"{name}: ids (column 0) must be integers")
    outside = (ids < -_INT64_LIMIT) | (ids >= _INT64_LIMIT)
    if outside.any():
        row = int(np.flatnonzero(outside)[0])
        raise ValueError(
            f"{name}: ids (column 0) must be integers within int64 range [-2**63, 2**63), got {ids[row]:g} (row {row})"
        )
    if np.unique(ids).size != ids.size:
        raise ValueError(f"{name}: ids (column 0) must be unique within one observation")
    return arr


@functools.lru_cache(maxsize=1)
def _shipped_walker() -> WalkerModel:
    """The shipped walker model, read once per process."""
    return load_walker_model()


@dataclass(frozen=True)
class CrowdConfig:
    """Parameters of :class:`CrowdTracker`.

    Attributes:
        pedestrian_radius: disc radius of a person, m.
        sigma0: standard deviation of a prediction at zero look-ahead (observation noise), m.
        sigma_growth: growth of the standard deviation per second of look-ahead, m/s.
        window: velocity is the least-squares slope over the observations of the last
            ``window`` seconds (a smoothed finite difference), s.
        history: most observations kept per pedestrian, >= 2.
        forget_after: a pedestrian unseen for longer than this is dropped, s.
        max_speed: velocity estimates are clipped to this speed (outlier guard), m/s.
        model: ``learned``, ``map_aware``, ``walk_round`` or ``constant_velocity`` (see the module docstring).
        sigma_accel: quadratic growth of the standard deviation, m/s^2.
        wall_margin: the map-aware predictor turns a person along an obstacle this close, m.
        stop_speed: estimated speeds below this are predicted standing, m/s.
    """

    pedestrian_radius: float = param(0.3, 0.0, None, "disc radius of a person, m")
    sigma0: float = param(0.1, hi=100.0, above=0.0, doc="prediction std at zero look-ahead, m")
    sigma_growth: float = param(0.2, 0.0, None, "growth of the prediction std per second of look-ahead, m/s")
    window: float = param(0.8, 0.0, None, "velocity = least-squares slope over this many seconds, s")
    history: int = param(10, 2, 10_000, "most observations kept per pedestrian (learned: at least its past span)")
    forget_after: float = param(1.0, 0.0, None, "a pedestrian unseen this long is dropped, s")
    max_speed: float = param(3.0, 0.0, None, "velocity estimates are clipped to this speed, m/s")
    model: str = param(
        "walk_round", doc="prediction model", choices=("walk_round", "map_aware", "learned", "constant_velocity")
    )
    sigma_accel: float = param(0.0, 0.0, None, "quadratic growth of the prediction std, m/s^2")
    wall_margin: float = param(0.45, 0.0, None, "map-aware: turn a person along an obstacle this close, m")
    stop_speed: float = param(0.1, 0.0, None, "estimated speeds below this are predicted standing, m/s")

    def __post_init__(self) -> None:
        validate(self)


class CrowdTracker:
    """Keeps a short history per pedestrian id and predicts everyone at constant velocity.

    Tracked pedestrians are ordered by id in every array this class returns. A pedestrian missing
    from an observation is still predicted from its last sighting until ``forget_after`` passes.

    Args:
        config: see :class:`CrowdConfig`.
        occupancy_map: the static map, for ``model: map_aware`` (without it the prediction is
            constant-velocity).
        walker_model: for ``model: learned``, the model to use (default: the shipped weights,
            :func:`plugin.world.learned.load_walker_model`).
    """

    def __init__(
        self,
        config: CrowdConfig | None = None,
        occupancy_map: OccupancyMap | None = None,
        walker_model: WalkerModel | None = None,
    ) -> None:
        self.config = config or CrowdConfig()
        self._flow = (
            _FreeSpace(occupancy_map)
            if occupancy_map is not None and self.config.model in ("map_aware", "learned")
            else None
        )
        self._round = (
            WalkRound(occupancy_map, self.config.pedestrian_radius)
            if occupancy_map is not None and self.config.model == "walk_round"
            else None
        )
        self._walker: WalkerModel | None = None
        if self.config.model == "learned":
            self._walker = walker_model if walker_model is not None else _shipped_walker()
        self.reset()

    def reset(self) -> None:
        """Forget everyone (and the last update time)."""
        self._now: float | None = None
        self._tracks: dict[int, np.ndarray] = {}  # id -> (n, 3) [t, x, y], oldest first
        self._ids = np.zeros(0, dtype=np.int64)
        self._last = np.zeros((0, 3))  # [t, x, y] of the last sighting
        self._velocity = np.zeros((0, 2))
        # self-check: (target time, ids, positions then, predicted positions at the target time)

    def update(self, now: float, pedestrians: np.ndarray) -> None:
        """Add one observation.

        Args:
            now: observation time, s; not earlier than the previous update.
            pedestrians: ``(M, 3)`` float ``[id, x_m, y_m]`` (``M`` may be 0).

        Raises:
            ValueError: ``now`` not finite or earlier than the last update; bad ``pedestrians``.
                Nothing is changed in that case.
        """
        t = float(now)
        if not math.isfinite(t):
            raise ValueError(f"now must be finite, got {now}")
        if self._now is not None and t < self._now:
            raise ValueError(f"now={t} is earlier than the previous update ({self._now})")
        obs = check_pedestrians(pedestrians)
        cfg = self.config
        for pid, x, y in obs:
            key = int(pid)
            row = np.array([[t, x, y]])
            track = self._tracks.get(key)
            if track is None:
                track = row
            elif track[-1, 0] == t:
                track = np.concatenate([track[:-1], row])  # same instant: replace
            else:
                track = np.concatenate([track, row])
                keep = cfg.history
                if self._walker is not None:  # keep the model's past span (and one sighting before it)
                    keep = max(keep, int(np.count_nonzero(track[:, 0] > t - self._walker.past_span - 1e-9)) + 1)
                track = track[-keep:]
            self._tracks[key] = track
        self._tracks = {k: v for k, v in self._tracks.items() if t - v[-1, 0] <= cfg.forget_after}
        self._now = t
        ids = sorted(self._tracks)
        self._ids = np.array(ids, dtype=np.int64)
        self._last = np.array([self._tracks[k][-1] for k in ids]).reshape(-1, 3)
        self._velocity = np.array([self._estimate_velocity(self._tracks[k]) for k in ids]).reshape(-1, 2)

    def _estimate_velocity(self, track: np.ndarray) -> np.ndarray:
        recent = track[track[:, 0] >= track[-1, 0] - self.config.window]
        if recent.shape[0] < 2:
            return np.zeros(2)  # new pedestrian: no motion known yet
        dt = recent[:, 0] - recent[:, 0].mean()
        vel = (dt[:, None] * (recent[:, 1:] - recent[:, 1:].mean(axis=0))).sum(axis=0) / (dt @ dt)
        speed = float(np.hypot(*vel))
        if speed > self.config.max_speed:
            vel *= self.config.max_speed / speed
        return vel

    @property
    def now(self) -> float | None:
        """Time of the last update, s (None before the first)."""
        return self._now

    @property
    def ids(self) -> np.ndarray:
        """``(M,)`` int64 ids of the tracked pedestrians, ascending."""
        return self._ids.copy()

    @property
    def positions(self) -> np.ndarray:
        """``(M, 2)`` metres of each pedestrian's last sighting."""
        return self._last[:, 1:].copy()

    @property
    def velocities(self) -> np.ndarray:
        """``(M, 2)`` m/s estimated velocities (zero for pedestrians seen once)."""
        return self._velocity.copy()

    @property
    def radius(self) -> float:
        """Pedestrian disc radius, m."""
        return self.config.pedestrian_radius

    def __len__(self) -> int:
        return int(self._ids.size)

    def predict(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted positions with growing uncertainty (see the module docstring).

        For pedestrian ``i`` last seen at ``t_i`` (``t_i = now`` when in the latest observation)
        the look-ahead is ``max(t - t_i, 0)``.

        Args:
            times: ``(T,)`` seconds, ascending (usually ``now + n * dt``).

        Returns:
            ``means (M, T, 2)`` metres and ``sigmas (M, T)`` metres.
        """
        ts = np.asarray(times, dtype=np.float64)
        if ts.ndim != 1 or not np.isfinite(ts).all():
            raise ValueError(f"times must be a finite (T,) array, got shape {ts.shape}")
        cfg = self.config
        ahead = np.maximum(ts[None, :] - self._last[:, :1], 0.0)  # (M, T)
        vel = self._velocity.copy()
        vel[np.hypot(vel[:, 0], vel[:, 1]) < cfg.stop_speed] = 0.0
        if self._walker is not None and ts.size and self._ids.size:
            means, covered = predict_tracks(self._walker, [self._tracks[int(k)] for k in self._ids], ahead)
            rest = ~covered
            means[rest] = self._last[rest, None, 1:] + vel[rest, None, :] * ahead[rest, :, None]
            if self._flow is not None:  # nobody walks into an obstacle or off the map: they stand there
                means = self._flow.stop_at_obstacles(means, cfg.wall_margin, cfg.pedestrian_radius)
        elif self._round is not None and ts.size and self._ids.size:
            means, _ = self._round.predict(self._last[:, 1:], vel, ahead)
            # (no way round the block ahead: left at constant velocity, which is closer on recorded
            # walkers than map_aware's walk along the block, docs/prediction.md)
        elif self._flow is None or ts.size == 0:
            means = self._last[:, None, 1:] + vel[:, None, :] * ahead[..., None]
        else:
            means = self._flow.walk(self._last[:, 1:], vel, ahead, cfg.wall_margin, cfg.pedestrian_radius)
        sigmas = cfg.sigma0 + cfg.sigma_growth * ahead + cfg.sigma_accel * ahead**2
        return means, sigmas


class _FreeSpace:
    """Distance to obstacles and its unit gradient (pointing away from them) at world points.

    The gradient is a central difference of the map's distance field at the queried cells only,
    so nothing map-sized is allocated besides the field the map already holds.
    """

    def __init__(self, occupancy_map: OccupancyMap) -> None:
        self._field = occupancy_map.distance_field_m
        self._map = occupancy_map
        self._h, self._w = self._field.shape
        self._codes: dict[tuple[float, float], np.ndarray] = {}

    def _code(self, margin: float, radius: float) -> np.ndarray:
        """Flat ``(H + 2) * (W + 2)`` uint8 code per cell of the map padded by one cell: bit 1 the
        cell is within ``margin`` of an obstacle (the walk turns there), bit 2 within ``radius / 2``
        of one (blocked); the border, which every point off the map is clamped onto, is blocked
        and not near."""
        key = (margin, radius)
        code = self._codes.get(key)
        if code is None:
            grid = np.full((self._h + 2, self._w + 2), 2, dtype=np.uint8)
            inner = grid[1:-1, 1:-1]
            np.less(self._field, margin, out=inner, casting="unsafe")
            np.add(inner, 2, out=inner, where=self._field < 0.5 * radius)
            code = grid.reshape(-1)
            self._codes = {key: code}  # one margin / radius per tracker in practice
        return code

    def _padded_cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``(K,)`` flat index into the :meth:`_code` grid of the cells of points ``x``, ``y``
        ``(K,)``: ``OccupancyMap.world_to_grid`` rounded half to even (off-map points on the border)."""
        res, (ox, oy) = self._map.resolution, self._map.origin
        col = np.rint((x - ox) / res - 0.5)
        row = np.rint(self._h - 0.5 - (y - oy) / res)
        col = np.minimum(np.maximum(col + 1.0, 0.0), self._w + 1.0)
        row = np.minimum(np.maximum(row + 1.0, 0.0), self._h + 1.0)
        return (row * (self._w + 2) + col).astype(np.int64)

    def stop_at_obstacles(self, means: np.ndarray, margin: float, radius: float) -> np.ndarray:
        """``means`` ``(M, T, 2)`` m (paths ascending in time) held, from the first position within
        ``radius / 2`` of an obstacle or off the map on (the cells where :meth:`walk` stops a
        person), at the position before it (``margin`` only selects :meth:`_code`'s cached grid)."""
        m, t = means.shape[:2]
        if m == 0 or t == 0:
            return means
        flat = means.reshape(-1, 2)
        blocked = (self._code(margin, radius)[self._padded_cells(flat[:, 0], flat[:, 1])] >= 2).reshape(m, t)
        if not blocked.any():
            return means
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), t)
        hold = means[np.arange(m), np.maximum(first - 1, 0)]  # (M, 2)
        after = np.arange(t)[None, :] >= np.maximum(first, 1)[:, None]  # a blocked start is kept
        return np.where(after[..., None], hold[:, None, :], means)

    def _gradient(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """``(K, 2)`` unit world-frame gradient of the distance field at cells ``(row, col)``
        (``numpy.gradient``'s differences: central inside, one-sided at the border)."""
        f = self._field
        c0, c1 = np.maximum(col - 1, 0), np.minimum(col + 1, self._w - 1)
        r0, r1 = np.maximum(row - 1, 0), np.minimum(row + 1, self._h - 1)
        d_col = (f[row, c1] - f[row, c0]) / np.maximum(c1 - c0, 1)
        d_row = (f[r1, col] - f[r0, col]) / np.maximum(r1 - r0, 1)
        g = np.stack([d_col, -d_row], axis=1)  # world x = column, world y = minus row
        return g / np.maximum(np.hypot(g[:, 0], g[:, 1]), 1e-6)[:, None]

    def walk(self, start: np.ndarray, vel: np.ndarray, ahead: np.ndarray, margin: float, radius: float) -> np.ndarray:
        """``(M, T, 2)`` positions after walking ``ahead`` ``(M, T)`` s (ascending) from ``start``
        ``(M, 2)`` at ``vel`` ``(M, 2)`` m/s, turned along obstacles closer than ``margin``.

        Per step, a moving person whose next position lies within ``margin`` of an obstacle loses
        the velocity component into it (keeping the walking speed along it); once anyone is near,
        whoever would end off the map or within ``radius / 2`` of an obstacle stops. The cell
        tests are lookups in a padded grid (:meth:`_code`) and the gradient is evaluated for the
        near people only: the same values as testing every person's cell and gradient. Where
        numba imports, the steps run compiled (:func:`plugin.world.kernels.crowd_walk`, the same
        values: tested).
        """
        m, t = ahead.shape
        code = self._code(margin, radius)
        x, y = np.array(start[:, 0], dtype=np.float64), np.array(start[:, 1], dtype=np.float64)
        vx, vy = np.array(vel[:, 0], dtype=np.float64), np.array(vel[:, 1], dtype=np.float64)
        out = np.empty((m, t, 2))
        steps = np.diff(ahead, axis=1, prepend=0.0)  # ahead[:, k] - ahead[:, k - 1]
        module = compiled.kernels()
        if module is not None:  # the same steps compiled (plugin.world.kernels.crowd_walk)
            ox, oy = self._map.origin
            module.crowd_walk(
                x,
                y,
                vx,
                vy,
                np.ascontiguousarray(steps, dtype=np.float64),
                code,
                self._field,
                float(ox),
                float(oy),
                float(self._map.resolution),
                out,
            )
            return out
        wp = self._w + 2
        speed = np.hypot(vx, vy)
        moving = speed > 0
        for k in range(t):
            step = steps[:, k]
            nx, ny = x + vx * step, y + vy * step
            cell = self._padded_cells(nx, ny)
            c = code[cell]
            near = np.flatnonzero((c & 1).view(np.bool_) & moving)
            if near.size:
                row, col = np.divmod(cell[near], wp)
                n = self._gradient(row - 1, col - 1)
                vn = (np.stack([vx[near], vy[near]], axis=1) * n).sum(axis=1)
                bend = vn < 0
                if bend.any():
                    turn, nt, vt = near[bend], n[bend], vn[bend]
                    vx[turn] -= vt * nt[:, 0]
                    vy[turn] -= vt * nt[:, 1]
                    along = np.hypot(vx[turn], vy[turn])
                    # keep the walking speed along the obstacle unless the person walks straight at it
                    scale = np.where(along > 0.3 * speed[turn], speed[turn] / np.maximum(along, 1e-9), 1.0)
                    vx[turn] *= scale
                    vy[turn] *= scale
                    nx, ny = x + vx * step, y + vy * step
                    cell = self._padded_cells(nx, ny)
                blocked = code[cell] >= 2
                if blocked.any():
                    nx[blocked], ny[blocked] = x[blocked], y[blocked]
                    vx[blocked] = 0.0
                    vy[blocked] = 0.0
            x, y = nx, ny
            out[:, k, 0] = x
            out[:, k, 1] = y
        return out
