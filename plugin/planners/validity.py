"""Extend's checks of candidate motions (OMPL's validity-checker role) for the time-based tree.

A candidate is one control held for ``dt`` from a tree node. :class:`MotionChecker` rejects it
when a pose along its arc comes closer to an obstacle than the robot radius + margin, when braking
straight ahead at ``a_max`` from its end would leave the braking clearance (``braking_check``),
when its ``P_static`` exceeds ``max(risk_threshold, parent's P_static)`` or its eq.-3
``P_collision`` at its timestamp exceeds ``max(people_risk_threshold, parent's P_static)``
(:meth:`MotionChecker.risk_ok`; where the only way from start to goal is narrower than the
braking clearance, a door, ``reset`` lowers the braking clearance and ``risk_threshold`` to what
that passage leaves, for that problem only, :meth:`MotionChecker.fit_passage`; the hard clearance,
robot radius + ``clearance_margin``, never changes), and, among people:

* **passive safety** (``rest_check: hard``): the robot must be able to come to rest from every node it
  may commit to before it replans (depth <= ``rest_steps``) before a predicted contact: the
  pedestrian risk (eq. 4) of the braking stop (half way, at rest, and at rest ``rest_hold``
  seconds later) must stay within ``people_risk_threshold``
  (:meth:`MotionChecker.rest_risk`; the per-cycle re-check applies it again with the new
  prediction); ``rest_check: off`` drops it;
* **slowing down near people** (``slow_gap``, ``slow_speed``): a node whose predicted surface
  gap to the nearest person is below ``slow_gap`` may be no faster than a limit that falls
  linearly to ``slow_speed`` at contact, unless it brakes at ``a_max`` (so a robot caught fast
  can always slow down);
* **where stopping cannot help** (``rest_unavoidable`` > 0): both rules above leave out, for one
  cycle, the people who would reach the robot at rest within ``rest_unavoidable`` seconds even
  if it braked now (:meth:`MotionChecker.unavoidable_at_rest`): someone walking up from behind
  or across its spot, who does not see it. Against them only the risk check holds: the tree may
  keep its speed and leave their way instead of stopping in it.

The evasive fallback (:mod:`plugin.planners.fallback`) uses the same static checks.

Speed (issue 13): Extend runs once per growth iteration, so :meth:`MotionChecker.check_motions`
is the planners' hot path. It computes exactly what the composition of :meth:`static_ok`,
:meth:`node_risk`, :meth:`risk_ok`, :meth:`speed_ok` and :meth:`rest_risk` computes (the same
floating-point operations on every element, so bit-identical results;
``tests/plugin/test_fast_paths.py`` checks it against frozen copies of the old code), with fewer
array operations: the arc geometry of each control set is computed once and memoised
(:class:`MotionTable`), the clearance lookups read a distance field padded by a border of zeros
(no bounds tests), the crowd prediction is laid out per time step once per cycle
(:meth:`MotionChecker.prepare_crowd`), and a node's risk, its speed limit and its braking stop
share one robot x person distance computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plugin.planners.config import RiskRRTConfig
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import RiskModel, pedestrian_risk, static_risk
from plugin.world.robot import RobotModel, wrap_angle

__all__ = ["MotionChecker", "MotionTable", "Motions"]


@dataclass(frozen=True)
class Motions:
    """Candidate motions of b parents, K controls each, as the arrays Extend's checks need.

    Attributes:
        controls: ``(b, K, 2)`` ``(v, w)``.
        half_turn: ``(b, K, S)`` half the heading change ``w t / 2`` at the S arc times.
        chord: ``(b, K, S)`` chord length ``v t sinc(w t / 2)`` from the parent at those times, m.
        turn_end: ``(b, K)`` heading change over ``dt``, rad.
        brake: ``(b, K, 2)`` half and full braking distance ``v^2 / (2 a_max)``, m.
        rest_steps: ``(b, K, 3)`` int64 prediction steps after the node of the braking stop's
            three checked instants (half way, at rest, ``rest_hold`` later).
    """

    controls: np.ndarray
    half_turn: np.ndarray
    chord: np.ndarray
    turn_end: np.ndarray
    brake: np.ndarray
    rest_steps: np.ndarray


def motion_arrays(controls: np.ndarray, robot: RobotModel, config: RiskRRTConfig) -> Motions:
    """:class:`Motions` of controls ``(..., K, 2)``: the operations :func:`plugin.world.robot.propagate`,
    :meth:`MotionChecker.braking_points` and :meth:`MotionChecker.rest_risk` apply per control."""
    cfg = config
    u = np.asarray(controls, dtype=np.float64)
    v, w = u[..., 0, None], u[..., 1, None]
    times = cfg.dt * np.arange(1, cfg.arc_samples + 1) / cfg.arc_samples
    turn = w * times
    chord = v * times * np.sinc(turn / (2.0 * np.pi))
    speed = np.maximum(u[..., 0], 0.0)
    dist = speed**2 / (2.0 * robot.a_max)
    stop = speed / robot.a_max
    taus = (stop * (1.0 - 1.0 / math.sqrt(2.0)), stop, stop + cfg.rest_hold)
    steps = np.stack([np.ceil(tau / cfg.dt - 1e-9).astype(np.int64) for tau in taus], axis=-1)
    return Motions(u, 0.5 * turn, chord, turn[..., -1], dist[..., None] * np.array([0.5, 1.0]), steps)


class MotionTable:
    """:class:`Motions` of the control set reachable from each parent control, memoised.

    Controls repeat across nodes (they come from a few control sets), so the arc geometry of
    ``RobotModel.control_set(v, w, dt)`` is computed once per distinct ``(v, w)`` and gathered by
    index; the table starts over when it would hold more than ``capacity`` sets.
    """

    def __init__(self, robot: RobotModel, config: RiskRRTConfig, capacity: int = 4096) -> None:
        self.robot = robot
        self.config = config
        self.capacity = max(int(capacity), 1)
        self._index: dict[tuple[float, float], int] = {}
        self._arrays: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._index)

    def _add(self, keys: list[tuple[float, float]]) -> None:
        """Compute and index the sets of ``keys`` (new, distinct) in one vectorised pass."""
        n = len(self._index)
        v, w = np.array(keys, dtype=np.float64).T
        m = motion_arrays(self.robot.control_set(v, w, self.config.dt), self.robot, self.config)
        fields = (m.controls, m.half_turn, m.chord, m.turn_end, m.brake, m.rest_steps)
        if not self._arrays or n + len(keys) > self._arrays[0].shape[0]:
            cap = max(64, 2 * (n + len(keys)))
            grown = [np.empty((cap,) + f.shape[1:], dtype=f.dtype) for f in fields]
            for new, old in zip(grown, self._arrays):
                new[:n] = old[:n]
            self._arrays = grown
        for arr, f in zip(self._arrays, fields):
            arr[n : n + len(keys)] = f
        self._index.update((key, n + i) for i, key in enumerate(keys))

    def gather(self, parent_controls: np.ndarray) -> Motions:
        """:class:`Motions` ``(b, K, ...)`` of the sets reachable from ``parent_controls`` ``(b, 2)``
        (``RobotModel.control_set`` is vectorised: the sets computed together are the sets
        computed one by one)."""
        keys = [(v, w) for v, w in np.asarray(parent_controls, dtype=np.float64).reshape(-1, 2).tolist()]
        index = self._index
        new = [key for key in dict.fromkeys(keys) if key not in index]
        if new:
            if len(index) + len(new) > self.capacity:
                index.clear()  # start over (rows are overwritten from 0)
                new = list(dict.fromkeys(keys))
            self._add(new)
        sel = np.array([index[key] for key in keys], dtype=np.int64)
        a = self._arrays
        return Motions(a[0][sel], a[1][sel], a[2][sel], a[3][sel], a[4][sel], a[5][sel])


class MotionChecker:
    """Static and risk checks of motions; shapes in each method, metres and radians throughout.

    Args:
        occupancy_map: the static map (its distance field).
        robot: footprint (``radius``) and ``a_max`` for the braking distance.
        config: the planner's parameters (``clearance_margin``, ``risk_threshold``,
            ``braking_check``, ``arc_samples``, ``dt``).
        risk: the planner's risk model (static decay, contact radius).

    Attributes:
        clearance: robot radius + ``clearance_margin``: every arc pose keeps at least this, m.
        braking_clearance: the clearance at which ``P_static`` equals ``risk_threshold`` (at
            least :attr:`clearance`): braking must end beyond it, m. Lowered for one problem by
            :meth:`fit_passage` when a passage the robot must use is narrower.
        static_threshold: ``P_static`` allowance of a node (``risk_threshold``, or that of the
            narrowest passage after :meth:`fit_passage`).
        people_threshold: ``P_collision`` allowance, ``max(people_risk_threshold,
            static_threshold)``.
        motions: the memoised arc geometry of the control sets (:class:`MotionTable`).
    """

    def __init__(self, occupancy_map: OccupancyMap, robot: RobotModel, config: RiskRRTConfig, risk: RiskModel) -> None:
        self.robot = robot
        self.config = config
        self.risk = risk
        self.clearance = robot.radius + config.clearance_margin
        decay = risk.config.static_decay
        self.default_braking_clearance = max(
            self.clearance, robot.radius + decay * math.log(1.0 / config.risk_threshold)
        )
        self.braking_clearance = self.default_braking_clearance
        self.static_threshold = config.risk_threshold
        self.people_threshold = config.people_risk_threshold
        self._h, self._w = occupancy_map.shape
        self._ox, self._oy = occupancy_map.origin
        self._inv_res = 1.0 / occupancy_map.resolution
        # max(distance field - half a cell diagonal, 0), inside a border of 0 that every point off
        # the map is clamped onto (no bounds tests in the lookups); _field is the map part
        field = occupancy_map.distance_field_m
        padded = np.zeros((self._h + 2, self._w + 2), dtype=field.dtype)
        self._field = padded[1:-1, 1:-1]
        np.subtract(field, occupancy_map.resolution / math.sqrt(2.0), out=self._field)
        np.maximum(self._field, 0.0, out=self._field)
        self._field_flat = padded.reshape(-1)
        #: the rest check's hold, s (``config.rest_hold``)
        self.rest_hold = config.rest_hold
        self.motions = MotionTable(robot, config)
        self._crowd_key: tuple[np.ndarray, np.ndarray] | None = None
        self._crowd: tuple[np.ndarray, ...] | None = None
        #: the rest check's crowd arrays this cycle: ``_crowd`` itself, those of the people it does
        #: not leave out (``rest_unavoidable``), or None when it leaves out everyone
        self._rest_crowd: tuple[np.ndarray, ...] | None = None
        #: ``(M,)`` bool: the people the rest check leaves out this cycle
        self.rest_exempt = np.zeros(0, dtype=bool)

    # ------------------------------------------------------------ static map
    def fit_passage(self, passage: float) -> None:
        """Set the static limits for one problem whose narrowest passage leaves ``passage`` metres
        of (conservative) clearance: braking may end at ``min(default braking clearance,
        passage)`` and nodes may carry the ``P_static`` of that clearance, never below
        :attr:`clearance` (the hard limit, unchanged). ``passage`` >= the default braking
        clearance restores the defaults (what an open map gets)."""
        self.braking_clearance = max(self.clearance, min(self.default_braking_clearance, float(passage)))
        if self.braking_clearance >= self.default_braking_clearance:
            self.static_threshold = self.config.risk_threshold
        else:
            # wherever the conservative clearance is >= braking_clearance, the bilinear distance
            # P_static reads is too, so its P_static is at most this
            at = static_risk(np.array(self.braking_clearance), self.robot.radius, self.risk.config.static_decay)
            self.static_threshold = max(self.config.risk_threshold, float(at))
        self.people_threshold = max(self.config.people_risk_threshold, self.static_threshold)

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Lower bound on the distance to the nearest obstacle of points ``(..., 2)`` metres.

        The distance field at the point's cell centre minus half a cell diagonal (the field is
        1-Lipschitz, so this never overestimates); 0 off the map. Cheaper than the bilinear
        ``OccupancyMap.distance_m`` in the Extend hot loop, and conservative for collision checks.
        """
        return self._clearance(xy[..., 0], xy[..., 1])

    def _clearance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """:meth:`clearance_at` of points ``x``, ``y`` (same shape)."""
        col = np.floor((x - self._ox) * self._inv_res).astype(np.int64)
        row = np.floor((y - self._oy) * self._inv_res).astype(np.int64)
        np.add(col, 1, out=col)
        np.subtract(self._h, row, out=row)  # (h - 1 - row) + 1 on the padded grid
        np.minimum(np.maximum(col, 0, out=col), self._w + 1, out=col)
        np.minimum(np.maximum(row, 0, out=row), self._h + 1, out=row)
        np.multiply(row, self._w + 2, out=row)
        np.add(row, col, out=row)
        return self._field_flat[row]

    def braking_points(self, ends: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``(..., 2, 2)`` points at half and full braking distance ``v^2 / (2 a_max)`` straight ahead
        of end poses ``(..., 3)`` moving at ``v`` ``(...)``.

        With every checked pose at clearance >= robot radius, no obstacle fits between them while
        the braking distance is at most twice the radius, so braking from the end pose stays free.
        """
        dist = np.maximum(v, 0.0) ** 2 / (2.0 * self.robot.a_max)
        heading = np.stack([np.cos(ends[..., 2]), np.sin(ends[..., 2])], axis=-1)
        frac = np.array([0.5, 1.0])[:, None]
        return ends[..., None, :2] + (dist[..., None, None] * frac) * heading[..., None, :]

    def static_ok(self, arc_xy: np.ndarray, end_pose: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Static checks of motions: ``arc_xy`` ``(..., S, 2)`` poses along each arc, ``end_pose``
        ``(..., 3)`` its end, ``v`` ``(...)`` its linear speed. Returns ``ok`` ``(...)`` (every arc
        pose keeps :attr:`clearance` and, with ``braking_check``, braking straight ahead keeps
        :attr:`braking_clearance`) and the end pose's clearance ``(...)`` metres."""
        s = arc_xy.shape[-2]
        pts = arc_xy
        if self.config.braking_check:
            pts = np.concatenate([arc_xy, self.braking_points(end_pose, v)], axis=-2)
        dist = self.clearance_at(pts)  # one lookup for arcs and braking points
        ok = dist[..., :s].min(axis=-1) >= self.clearance
        if self.config.braking_check:
            ok &= dist[..., s:].min(axis=-1) >= self.braking_clearance
        return ok, dist[..., s - 1]

    # ------------------------------------------------------------- people
    def prepare_crowd(
        self, means: np.ndarray, sigmas: np.ndarray, root: np.ndarray | None = None, root_speed: float = 0.0
    ) -> None:
        """Make ``means`` ``(M, T, 2)`` / ``sigmas`` ``(M, T)`` the cycle's prediction: the risk
        methods called with these very arrays reuse their per-time-step layout. The arrays must
        not be changed in place afterwards. With ``rest_unavoidable`` > 0 and the robot's pose
        ``root`` ``(3,)`` and speed ``root_speed`` m/s, the rest check of this prediction leaves
        out the people :meth:`unavoidable_at_rest` finds (:attr:`rest_exempt`)."""
        self._crowd = self._crowd_arrays(means, sigmas)
        self._crowd_key = (means, sigmas)
        self._rest_crowd = self._crowd
        self.rest_exempt = np.zeros(means.shape[0], dtype=bool)
        window = self.config.rest_unavoidable
        if window > 0 and root is not None and means.shape[0]:
            self.rest_exempt = self.unavoidable_at_rest(root, root_speed, means, sigmas, window)
            if self.rest_exempt.all():
                self._rest_crowd = None
            elif self.rest_exempt.any():
                keep = ~self.rest_exempt
                self._rest_crowd = self._crowd_arrays(means[keep], sigmas[keep])

    def unavoidable_at_rest(
        self, pose: np.ndarray, v: float, means: np.ndarray, sigmas: np.ndarray, window: float
    ) -> np.ndarray:
        """``(M,)`` bool: the people whose own pair risk (eq. 4's term) on the robot at rest, braked
        now from ``pose`` ``(3,)`` at ``v`` m/s at ``a_max`` straight ahead, exceeds
        ``people_risk_threshold`` at some prediction step from the stop to ``window`` s after it.
        Stopping cannot keep the robot clear of them, so passive safety against them is void."""
        dt = self.config.dt
        last = means.shape[1] - 1
        k0 = min(int(math.ceil(max(v, 0.0) / self.robot.a_max / dt - 1e-9)), last)
        ks = np.arange(k0, min(k0 + int(math.ceil(window / dt - 1e-9)), last) + 1)
        point = self.braking_points(np.asarray(pose, dtype=np.float64), np.asarray(float(v)))[1]
        pair = pedestrian_risk(point, means[:, ks], sigmas[:, ks], self.risk.contact_radius)  # (M, len(ks))
        return np.asarray(pair.max(axis=1) > self.people_threshold)

    def _rest_arrays(
        self, means: np.ndarray, sigmas: np.ndarray, crowd: tuple[np.ndarray, ...]
    ) -> tuple[np.ndarray, ...] | None:
        """The rest check's crowd arrays for the prediction ``means`` / ``sigmas`` whose arrays are
        ``crowd``: the cycle's leave people out (None: everybody), any other is checked whole."""
        key = self._crowd_key
        if key is not None and key[0] is means and key[1] is sigmas:
            return self._rest_crowd
        return crowd

    def _crowd_arrays(self, means: np.ndarray, sigmas: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(x, y, sigma, far)`` of the prediction per time step, each ``(T, M)``; ``far``: see :meth:`_pairs`."""
        key = self._crowd_key
        if key is not None and key[0] is means and key[1] is sigmas and self._crowd is not None:
            return self._crowd
        mu = np.asarray(means, dtype=np.float64)
        sig = np.ascontiguousarray(np.asarray(sigmas, dtype=np.float64).T)  # (T, M)
        if (sig < 0).any():
            raise ValueError("sigma must be >= 0 metres")
        far = self.risk.contact_radius + np.maximum(9.0 * sig, max(self.config.slow_gap, 0.0)) + 1e-6
        return np.ascontiguousarray(mu[..., 0].T), np.ascontiguousarray(mu[..., 1].T), sig, far

    #: below this many robot x person pairs :meth:`_pairs` evaluates every pair
    DENSE_PAIRS = 2048

    def _pairs(
        self, x: np.ndarray, y: np.ndarray, k: np.ndarray, crowd: tuple[np.ndarray, ...]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Robot x person terms of points ``x``, ``y`` ``(R,)`` at prediction steps ``k`` ``(R,)``
        (in range): the distance to the nearest person's centre ``(R,)`` and eq. 4 ``P_moving``
        ``(R,)``, the operations of :meth:`plugin.world.risk.RiskModel.moving` (the clip of its pair
        risks dropped: they lie in [0, 1] for sigma >= 0).

        For many pairs only the pairs that can matter are evaluated: a pair whose larger coordinate
        difference (a lower bound on the distance) is at least ``far`` (contact radius + the larger
        of 9 sigma and ``slow_gap``, + 1 um) has a pair risk below ``exp(-40.5)``, so its factor
        ``1 - risk`` is exactly 1.0 (skipping it leaves the product as it is), and it is beyond the
        speed limit's reach (the limit is ``v_max`` at any distance from ``slow_gap`` on). The other
        pairs are evaluated as above and multiplied in the same order: bit for bit the same."""
        mx, my, sg, far = crowd
        dx = x[:, None] - mx[k]
        dy = y[:, None] - my[k]
        r = self.risk.contact_radius
        if dx.size < self.DENSE_PAIRS:
            d = np.hypot(dx, dy)
            gap = np.maximum(d - r, 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                pair = np.where(gap > 0, np.exp(-0.5 * (gap / sg[k]) ** 2), 1.0)  # sigma 0: a hard disc
            return d.min(axis=1), 1.0 - np.prod(1.0 - pair, axis=1)
        rows, cols = np.nonzero(np.maximum(np.abs(dx), np.abs(dy)) < far[k])
        nearest = np.full(x.shape[0], np.inf)
        product = np.ones(x.shape[0])
        if rows.size:
            d = np.hypot(dx[rows, cols], dy[rows, cols])
            gap = np.maximum(d - r, 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                pair = np.where(gap > 0, np.exp(-0.5 * (gap / sg[k[rows], cols]) ** 2), 1.0)
            starts = np.flatnonzero(np.concatenate(([True], rows[1:] != rows[:-1])))
            at = rows[starts]
            nearest[at] = np.minimum.reduceat(d, starts)
            product[at] = np.multiply.reduceat(1.0 - pair, starts)
        return nearest, 1.0 - product

    @staticmethod
    def _combine(p_static: np.ndarray, p_moving: np.ndarray) -> np.ndarray:
        """Eq. 3 as :func:`plugin.world.risk.combine_risk` (clip as minimum / maximum)."""
        return np.minimum(np.maximum(p_static + (1.0 - p_static) * p_moving, 0.0), 1.0)

    def node_risk(
        self, xy: np.ndarray, depth: np.ndarray, means: np.ndarray, sigmas: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 3 ``(P_collision, P_static)`` of K nodes ``(K, 2)`` metres at tree depths ``depth``
        ``(K,)`` against the crowd prediction ``means`` ``(M, T, 2)`` / ``sigmas`` ``(M, T)`` at
        ``now + n dt``: the one node-risk function of Extend and of the per-cycle re-check.

        ``P_static`` uses the bilinear distance field (:meth:`plugin.world.risk.RiskModel.static`):
        a risk is an estimate, while the collision checks (:meth:`static_ok`) use the
        conservative :meth:`clearance_at`.
        """
        p_static = self.risk.static(xy)
        if means.shape[0] == 0 or xy.shape[0] == 0:
            return p_static, p_static
        k = np.minimum(depth, means.shape[1] - 1)
        _, moving = self._pairs(xy[:, 0], xy[:, 1], k, self._crowd_arrays(means, sigmas))
        return self._combine(p_static, moving), p_static

    def risk_ok(self, risk: np.ndarray, p_static: np.ndarray, parent_static: np.ndarray) -> np.ndarray:
        """Whether nodes with ``P_collision`` ``risk`` and ``P_static`` ``p_static`` (broadcast with
        their parents' ``parent_static``) are within the thresholds (module docstring)."""
        return (p_static <= np.maximum(self.static_threshold, parent_static)) & (
            risk <= np.maximum(self.people_threshold, parent_static)
        )

    def rest_risk(
        self, poses: np.ndarray, v: np.ndarray, depth: np.ndarray, means: np.ndarray, sigmas: np.ndarray
    ) -> np.ndarray:
        """``(K,)`` the largest pedestrian risk (eq. 4) on the braking stop of K nodes: poses
        ``(K, 3)`` at depths ``depth`` ``(K,)`` moving at ``v`` ``(K,)`` m/s, braking at ``a_max``
        straight ahead. Checked: half the braking distance (reached after ``(1 - 1/sqrt 2) v / a``),
        the rest point when the robot stops (``v / a``) and ``rest_hold`` seconds later. 0 when
        nobody is predicted."""
        if means.shape[0] == 0 or poses.shape[0] == 0:
            return np.zeros(poses.shape[0])
        cfg = self.config
        stop = np.maximum(v, 0.0) / self.robot.a_max  # seconds to rest
        pts = self.braking_points(poses, v)  # (K, 2, 2): half and full braking distance
        taus = (stop * (1.0 - 1.0 / math.sqrt(2.0)), stop, stop + self.rest_hold)
        steps = np.stack([np.ceil(tau / cfg.dt - 1e-9).astype(np.int64) for tau in taus], axis=-1)
        crowd = self._rest_arrays(means, sigmas, self._crowd_arrays(means, sigmas))
        if crowd is None:
            return np.zeros(poses.shape[0])
        return self._rest_worst(pts, depth, steps, crowd)

    def _rest_worst(
        self, pts: np.ndarray, depth: np.ndarray, steps: np.ndarray, crowd: tuple[np.ndarray, ...]
    ) -> np.ndarray:
        """:meth:`rest_risk` of braking points ``pts`` ``(Q, 2, 2)`` of nodes at ``depth`` ``(Q,)``
        with the stop's step offsets ``steps`` ``(Q, 3)``: the three instants in one pass."""
        q = depth.shape[0]
        last = crowd[0].shape[0] - 1
        x = np.concatenate([pts[:, 0, 0], pts[:, 1, 0], pts[:, 1, 0]])
        y = np.concatenate([pts[:, 0, 1], pts[:, 1, 1], pts[:, 1, 1]])
        k = np.minimum((depth[:, None] + steps).T.reshape(-1), last)
        _, moving = self._pairs(x, y, k, crowd)
        worst = np.maximum(np.zeros(q), moving[:q])
        worst = np.maximum(worst, moving[q : 2 * q])
        return np.maximum(worst, moving[2 * q :])

    def speed_ok(
        self, xy: np.ndarray, v: np.ndarray, v_parent: np.ndarray, depth: np.ndarray, means: np.ndarray
    ) -> np.ndarray:
        """``(K,)`` whether K nodes ``(K, 2)`` at speed ``v`` ``(K,)`` m/s keep the speed limit near
        people (module docstring): ``v <= slow_speed + (v_max - slow_speed) * gap / slow_gap`` for
        a predicted surface gap below ``slow_gap``, or braking at ``a_max`` from ``v_parent``."""
        cfg = self.config
        if cfg.slow_gap <= 0 or means.shape[0] == 0 or xy.shape[0] == 0:
            return np.ones(xy.shape[0], dtype=bool)
        key = self._crowd_key
        if key is not None and key[0] is means and self.rest_exempt.any():
            means = means[~self.rest_exempt]  # the people passive safety leaves out this cycle
            if means.shape[0] == 0:
                return np.ones(xy.shape[0], dtype=bool)
        k = np.minimum(depth, means.shape[1] - 1)
        mu = means[:, k]  # (M, K, 2)
        gap = np.hypot(mu[..., 0] - xy[:, 0], mu[..., 1] - xy[:, 1]).min(axis=0)
        return self._speed_rule(gap, v, v_parent)

    def _speed_rule(self, centre_gap: np.ndarray, v: np.ndarray, v_parent: np.ndarray) -> np.ndarray:
        """:meth:`speed_ok` from each node's distance to the nearest predicted person's centre."""
        cfg = self.config
        gap = centre_gap - self.risk.contact_radius
        frac = np.minimum(np.maximum(gap / cfg.slow_gap, 0.0), 1.0)
        limit = cfg.slow_speed + (self.robot.v_max - cfg.slow_speed) * frac
        braking = v <= v_parent - 0.99 * self.robot.a_max * cfg.dt
        return (v <= limit + 1e-9) | braking

    # ---------------------------------------------------------- candidates
    def candidates(
        self,
        parent_states: np.ndarray,
        parent_depths: np.ndarray,
        parent_static: np.ndarray,
        parent_speed: np.ndarray,
        controls: np.ndarray,
        means: np.ndarray,
        sigmas: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Extend's checks for children of b parents (states ``(b, 3)``, depths ``(b,)``, their
        ``P_static`` ``(b,)`` and speeds ``(b,)`` m/s) with ``controls`` ``(b, K, 2)``: end poses
        ``(b, K, 3)``, ``ok`` ``(b, K)`` (arc clearance, braking, risk allowance, passive safety,
        speed near people), ``P_collision`` ``(b, K)`` (inf where a static check failed) and
        ``P_static`` ``(b, K)`` (see :meth:`check_motions`)."""
        motions = motion_arrays(controls, self.robot, self.motions.config)
        return self.check_motions(parent_states, parent_depths, parent_static, parent_speed, motions, means, sigmas)

    def check_motions(
        self,
        parent_states: np.ndarray,
        parent_depths: np.ndarray,
        parent_static: np.ndarray,
        parent_speed: np.ndarray,
        motions: Motions,
        means: np.ndarray,
        sigmas: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`candidates` with the controls' :class:`Motions` (``motions.gather`` of the
        parents' controls in Extend): the same results as :meth:`static_ok` on the arcs of
        :func:`plugin.world.robot.propagate`, then :meth:`node_risk` and :meth:`risk_ok`, then
        :meth:`speed_ok` and :meth:`rest_risk` on the candidates that passed."""
        cfg = self.config
        b, k_cand, s = motions.chord.shape
        th = parent_states[:, 2, None, None]
        mid = th + motions.half_turn
        ax = parent_states[:, 0, None, None] + motions.chord * np.cos(mid)  # (b, K, S)
        ay = parent_states[:, 1, None, None] + motions.chord * np.sin(mid)
        end_th = wrap_angle(th[..., 0] + motions.turn_end)
        ends = np.stack([ax[..., -1], ay[..., -1], end_th], axis=-1)
        if cfg.braking_check:
            bx = ends[..., 0, None] + motions.brake * np.cos(end_th)[..., None]  # (b, K, 2)
            by = ends[..., 1, None] + motions.brake * np.sin(end_th)[..., None]
            dist = self._clearance(np.concatenate([ax, bx], axis=-1), np.concatenate([ay, by], axis=-1))
            ok = (dist[..., :s].min(axis=-1) >= self.clearance) & (dist[..., s:].min(axis=-1) >= self.braking_clearance)
        else:
            ok = self._clearance(ax, ay).min(axis=-1) >= self.clearance
        risk_full = np.full(ok.shape, np.inf)
        static_full = np.zeros(ok.shape)
        sel = np.flatnonzero(ok)
        if sel.size == 0:
            return ends, ok, risk_full, static_full
        rows = sel // k_cand
        end = ends.reshape(-1, 3)[sel]
        depth = parent_depths[rows] + 1
        p_static = self.risk.static(end[:, :2])
        if means.shape[0] == 0:
            risk = p_static
            good = self.risk_ok(risk, p_static, parent_static[rows])
        else:
            crowd = self._crowd_arrays(means, sigmas)
            last = crowd[0].shape[0] - 1
            n = sel.size
            x, y, k = end[:, 0], end[:, 1], np.minimum(depth, last)
            shallow = (
                np.flatnonzero(depth <= cfg.rest_steps) if cfg.rest_check == "hard" else np.zeros(0, dtype=np.int64)
            )
            rest_crowd = self._rest_arrays(means, sigmas, crowd)
            apart = rest_crowd is not crowd  # the rest check leaves people out: its own pass
            if shallow.size:  # the braking stops' points go through the same pass
                at = sel[shallow]
                pts = (
                    np.stack([bx.reshape(-1, 2)[at], by.reshape(-1, 2)[at]], axis=-1)
                    if cfg.braking_check
                    else self.braking_points(end[shallow], motions.controls[..., 0].reshape(-1)[at])
                )
                rest_k = np.minimum((depth[shallow, None] + motions.rest_steps.reshape(-1, 3)[at]).T.reshape(-1), last)
                rest_x = np.concatenate([pts[:, 0, 0], pts[:, 1, 0], pts[:, 1, 0]])
                rest_y = np.concatenate([pts[:, 0, 1], pts[:, 1, 1], pts[:, 1, 1]])
                if not apart:
                    x, y, k = np.concatenate([x, rest_x]), np.concatenate([y, rest_y]), np.concatenate([k, rest_k])
            nearest, moving = self._pairs(x, y, k, crowd)
            if shallow.size and apart:
                rest_moving = (
                    np.zeros(rest_x.shape[0])
                    if rest_crowd is None
                    else self._pairs(rest_x, rest_y, rest_k, rest_crowd)[1]
                )
                moving = np.concatenate([moving, rest_moving])
            if apart and cfg.slow_gap > 0:  # the speed limit leaves the same people out
                nearest = np.full(n, np.inf) if rest_crowd is None else self._pairs(x[:n], y[:n], k[:n], rest_crowd)[0]
            risk = self._combine(p_static, moving[:n])
            good = self.risk_ok(risk, p_static, parent_static[rows])
            if cfg.slow_gap > 0:
                v = motions.controls[..., 0].reshape(-1)[sel]
                good &= self._speed_rule(nearest[:n], v, parent_speed[rows])
            if shallow.size:
                q = shallow.size
                worst = np.maximum(np.zeros(q), moving[n : n + q])
                worst = np.maximum(worst, moving[n + q : n + 2 * q])
                worst = np.maximum(worst, moving[n + 2 * q :])
                good[shallow] &= worst <= cfg.people_risk_threshold
        ok.reshape(-1)[sel] = good
        risk_full.reshape(-1)[sel] = risk
        static_full.reshape(-1)[sel] = p_static
        return ends, ok, risk_full, static_full
