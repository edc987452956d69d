"""Collision risk of tree nodes (paper eqs. 3-4) and the transition cost (eq. 5).

All risks are probabilities in ``[0, 1]``:

- Static: ``P_static(d) = 1`` when the distance ``d`` from the robot's centre to the nearest
  obstacle is at most the robot radius ``r``, else ``exp(-(d - r) / static_decay)``.
- One pedestrian: with the robot at ``x``, the pedestrian predicted as an isotropic Gaussian
  ``N(mu, sigma^2 I)`` and contact distance ``R = r + r_ped``,
  ``P_moving(d_k) = 1`` when ``d_k = |x - mu| <= R``, else ``exp(-(d_k - R)^2 / (2 sigma^2))``.
  This is a conservative, continuous bound on the true overlap probability
  ``P(|x - p| < R)``: the robot's contact disc lies inside the half-plane beyond ``d_k - R``
  towards the robot, whose probability is ``Q((d_k - R) / sigma) <= exp(-(d_k - R)^2 / 2 sigma^2) / 2``.
- All pedestrians (eq. 4): ``P_moving = 1 - prod_k (1 - P_moving(d_k))``.
- Combined (eq. 3): ``P_collision = P_static + (1 - P_static) * P_moving``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plugin.params import param, validate
from plugin.world.occupancy import OccupancyMap


def static_risk(distance: np.ndarray, robot_radius: float, decay: float) -> np.ndarray:
    """``P_static`` from the distance to the nearest obstacle.

    Args:
        distance: ``(...)`` metres from the robot's centre to the nearest obstacle.
        robot_radius: metres; closer than this is a collision (risk 1).
        decay: metres; the risk falls by ``1/e`` for every ``decay`` of extra clearance, > 0.

    Returns:
        ``(...)`` float64 in ``[0, 1]``.
    """
    gap = np.asarray(distance, dtype=np.float64) - robot_radius
    return np.exp(-np.maximum(gap, 0.0) / decay)


def pedestrian_risk(
    robot_xy: np.ndarray,
    ped_xy: np.ndarray,
    sigma: np.ndarray,
    contact_radius: float,
) -> np.ndarray:
    """``P_moving(d_k)`` for each robot/pedestrian pair (broadcast).

    Args:
        robot_xy: ``(..., 2)`` robot positions, metres.
        ped_xy: ``(..., 2)`` predicted pedestrian means, metres (broadcast against ``robot_xy``).
        sigma: ``(...)`` prediction standard deviations, metres, >= 0 (0: exact position).
        contact_radius: robot radius + pedestrian radius, metres.

    Returns:
        ``(...)`` float64 in ``[0, 1]``.
    """
    diff = np.asarray(robot_xy, dtype=np.float64) - np.asarray(ped_xy, dtype=np.float64)
    gap = np.maximum(np.hypot(diff[..., 0], diff[..., 1]) - contact_radius, 0.0)
    s = np.asarray(sigma, dtype=np.float64)
    if (s < 0).any():
        raise ValueError("sigma must be >= 0 metres")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(gap > 0, np.exp(-0.5 * (gap / s) ** 2), 1.0)  # sigma 0: a hard disc


def combine_moving(pair_risk: np.ndarray, axis: int = -1) -> np.ndarray:
    """Eq. 4: ``1 - prod_k (1 - P_moving(d_k))`` over ``axis`` (0 for an empty axis)."""
    p = np.clip(np.asarray(pair_risk, dtype=np.float64), 0.0, 1.0)
    return 1.0 - np.prod(1.0 - p, axis=axis)


def combine_risk(p_static: np.ndarray, p_moving: np.ndarray) -> np.ndarray:
    """Eq. 3: ``P_static + (1 - P_static) * P_moving`` (in ``[0, 1]`` for inputs in ``[0, 1]``)."""
    ps = np.asarray(p_static, dtype=np.float64)
    return np.clip(ps + (1.0 - ps) * np.asarray(p_moving, dtype=np.float64), 0.0, 1.0)


@dataclass(frozen=True)
class RiskConfig:
    """Parameters of the risk model.

    Attributes:
        static_decay: clearance beyond the robot radius over which ``P_static`` falls by ``1/e``, m.
    """

    static_decay: float = param(0.05, hi=100.0, above=0.0, doc="clearance over which P_static falls by 1/e, m")

    def __post_init__(self) -> None:
        validate(self)


class RiskModel:
    """``P_collision`` of robot positions against a static map and a predicted crowd.

    Args:
        occupancy_map: the static map (its distance field gives ``P_static``).
        robot_radius: robot disc radius, m (``RobotModel.radius``).
        pedestrian_radius: pedestrian disc radius, m (``CrowdConfig.pedestrian_radius``).
        config: see :class:`RiskConfig`.
    """

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        robot_radius: float,
        pedestrian_radius: float,
        config: RiskConfig | None = None,
    ) -> None:
        if not (math.isfinite(robot_radius) and robot_radius > 0):
            raise ValueError(f"robot_radius must be > 0 metres, got {robot_radius}")
        if not (math.isfinite(pedestrian_radius) and pedestrian_radius >= 0):
            raise ValueError(f"pedestrian_radius must be >= 0 metres, got {pedestrian_radius}")
        self.map = occupancy_map
        self.robot_radius = float(robot_radius)
        self.pedestrian_radius = float(pedestrian_radius)
        self.config = config or RiskConfig()

    @property
    def contact_radius(self) -> float:
        """Robot radius + pedestrian radius, m."""
        return self.robot_radius + self.pedestrian_radius

    def static(self, xy: np.ndarray) -> np.ndarray:
        """``(...)`` ``P_static`` of positions ``(..., 2)`` metres (1 off the map)."""
        return static_risk(self.map.distance_m(xy), self.robot_radius, self.config.static_decay)

    def moving(self, xy: np.ndarray, ped_means: np.ndarray, ped_sigmas: np.ndarray) -> np.ndarray:
        """Eq. 4 for K positions against M predicted pedestrians.

        Args:
            xy: ``(K, 2)`` robot positions, metres.
            ped_means: ``(K, M, 2)`` pedestrian means at each position's time, metres.
            ped_sigmas: ``(K, M)`` their standard deviations, metres.

        Returns:
            ``(K,)`` float64 in ``[0, 1]``.
        """
        pos = np.asarray(xy, dtype=np.float64)
        means = np.asarray(ped_means, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"xy must have shape (K, 2), got {pos.shape}")
        if means.ndim != 3 or means.shape[0] != pos.shape[0] or means.shape[2] != 2:
            raise ValueError(f"ped_means must have shape (K={pos.shape[0]}, M, 2), got {means.shape}")
        sig = np.asarray(ped_sigmas, dtype=np.float64)
        if sig.shape != means.shape[:2]:
            raise ValueError(f"ped_sigmas must have shape {means.shape[:2]}, got {sig.shape}")
        pair = pedestrian_risk(pos[:, None, :], means, sig, self.contact_radius)
        return combine_moving(pair, axis=1)

    def collision(
        self,
        xy: np.ndarray,
        time_index: np.ndarray,
        means: np.ndarray,
        sigmas: np.ndarray,
    ) -> np.ndarray:
        """Eq. 3 for K tree nodes, each at one of the T prediction times.

        Args:
            xy: ``(K, 2)`` node positions, metres.
            time_index: ``(K,)`` int, index into the prediction times of each node (its depth
                ``n`` when predictions are at ``now + n * dt``), clipped to ``[0, T - 1]``.
            means: ``(M, T, 2)`` metres and ``sigmas``: ``(M, T)`` metres, as returned by
                :meth:`plugin.world.crowd.CrowdTracker.predict`.

        Returns:
            ``(K,)`` float64 ``P_collision`` in ``[0, 1]``.
        """
        pos = np.asarray(xy, dtype=np.float64)
        mu = np.asarray(means, dtype=np.float64)
        sig = np.asarray(sigmas, dtype=np.float64)
        if mu.ndim != 3 or mu.shape[2] != 2 or sig.shape != mu.shape[:2]:
            raise ValueError(f"means must be (M, T, 2) and sigmas (M, T), got {mu.shape} and {sig.shape}")
        idx = np.asarray(time_index, dtype=np.int64)
        if idx.shape != pos.shape[:1]:
            raise ValueError(f"time_index must have shape ({pos.shape[0]},), got {idx.shape}")
        p_static = self.static(pos)
        if mu.shape[0] == 0:
            return p_static
        idx = np.clip(idx, 0, mu.shape[1] - 1)
        p_moving = self.moving(pos, np.swapaxes(mu[:, idx], 0, 1), sig[:, idx].T)
        return combine_risk(p_static, p_moving)


def transition_cost(x1: np.ndarray, x2: np.ndarray, w1: float, w2: float) -> np.ndarray:
    """Eq. 5: ``w1 |x1 - x2| + w2 * arccos(v1 . x1x2 / (|v1| |x1x2|))``.

    ``v1`` is the heading direction ``(cos theta1, sin theta1)`` of ``x1``; the angle term is 0
    when ``x2`` coincides with ``x1``.

    Args:
        x1: ``(..., 3)`` poses ``(x, y, theta)``, metres and radians.
        x2: ``(..., 2)`` or ``(..., 3)`` target positions (theta ignored), broadcast with ``x1``.
        w1: weight of the distance term, per metre (the planner's config holds it).
        w2: weight of the heading term, per radian.

    Returns:
        ``(...)`` float64 cost.
    """
    a = np.asarray(x1, dtype=np.float64)
    b = np.asarray(x2, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"x1 must have shape (..., 3) (x, y, theta), got {a.shape}")
    if b.ndim == 0 or b.shape[-1] not in (2, 3):
        raise ValueError(f"x2 must have shape (..., 2) or (..., 3), got {b.shape}")
    d = b[..., :2] - a[..., :2]
    length = np.hypot(d[..., 0], d[..., 1])
    dot = np.cos(a[..., 2]) * d[..., 0] + np.sin(a[..., 2]) * d[..., 1]
    cos_angle = np.divide(dot, length, out=np.ones_like(length), where=length > 0)
    return w1 * length + w2 * np.arccos(np.minimum(np.maximum(cos_angle, -1.0), 1.0))  # np.clip, cheaper


#: Below this many target x node pairs :func:`least_cost_nodes` computes every cost (the bound's
#: extra steps cost more than they save there; docs/planners.md, issue 26).
PRUNE_MIN_PAIRS = 1024
#: Relative and absolute slack of :func:`least_cost_nodes`' pruning bound: far above float64
#: rounding (~1e-16 relative), so a pruned node's cost is always strictly above the least one.
_PRUNE_SLACK = 1e-9


def least_cost_nodes(poses: np.ndarray, eligible: np.ndarray, targets: np.ndarray, w1: float, w2: float) -> np.ndarray:
    """For each target, the eligible node of least eq.-5 cost (:func:`transition_cost`), the first
    such node among equal costs (``np.argmin``); -1 when no node is eligible.

    The same index as ``argmin`` over the full ``(b, n)`` cost with ineligible nodes at ``inf``,
    computed for fewer pairs: a node's cost is at least ``w1`` times its distance, and the nearest
    eligible node's is at most ``w1`` times its distance + ``w2 * pi``, so a node farther than that
    bound (with :data:`_PRUNE_SLACK`) cannot be the least and its cost is not computed. The pairs
    that are computed take exactly the operations of :func:`transition_cost`. Below
    :data:`PRUNE_MIN_PAIRS` pairs, or without a distance term, every cost is computed.

    Args:
        poses: ``(n, 3)`` node poses ``(x, y, theta)``, metres and radians.
        eligible: ``(n,)`` bool, the nodes that may be returned.
        targets: ``(b, 2)`` metres.
        w1, w2: eq. 5's distance (per metre) and angle (per radian) weights, >= 0.

    Returns:
        ``(b,)`` int64 node indices.
    """
    b = targets.shape[0]
    cols = np.flatnonzero(eligible)
    if cols.size == 0:
        return np.full(b, -1, dtype=np.int64)
    if w1 <= 0.0 or b * cols.size < PRUNE_MIN_PAIRS:  # no distance bound, or too few pairs to pay
        cost = transition_cost(poses[None, :, :], targets[:, None, :], w1, w2)  # (b, n)
        cost[:, ~eligible] = np.inf
    else:
        dx = targets[:, 0, None] - poses[cols, 0][None, :]  # (b, m)
        dy = targets[:, 1, None] - poses[cols, 1][None, :]
        dist_sq = dx * dx + dy * dy
        reach = w1 * np.sqrt(dist_sq.min(axis=1)) + w2 * math.pi  # >= the nearest node's cost
        reach = reach * (1.0 + _PRUNE_SLACK) + _PRUNE_SLACK
        rows, keep = np.nonzero(w1 * w1 * dist_sq * (1.0 - _PRUNE_SLACK) <= (reach * reach)[:, None])
        cost = np.full((b, poses.shape[0]), np.inf)
        nodes = cols[keep]
        cost[rows, nodes] = transition_cost(poses[nodes], targets[rows], w1, w2)
    best = np.argmin(cost, axis=1)
    return np.where(np.isfinite(cost[np.arange(b), best]), best, -1)
