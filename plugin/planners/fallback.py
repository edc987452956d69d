"""What the robot does when no safe branch exists: brake, or the evasive manoeuvre.

Both return a control reachable from the last command within the robot's acceleration limits.
"""

from __future__ import annotations

import math
import numpy as np

from plugin.planners.validity import MotionChecker
from plugin.world.robot import RobotModel, propagate

__all__ = ["ESCAPE_STEPS", "brake_command", "escape_command", "evade_command", "evade_scores"]

#: look-ahead of the escape's roll-outs, in steps of dt (1 s at the planners' 0.2 s)
ESCAPE_STEPS = 5


def brake_command(robot: RobotModel, last_command: np.ndarray, dt: float) -> np.ndarray:
    """``(2,)`` the strongest deceleration toward ``(0, 0)`` allowed from ``last_command`` ``(v, w)``."""
    v, w = last_command
    dv, dw = robot.a_max * dt, robot.alpha_max * dt
    v_target = min(max(0.0, robot.v_min), robot.v_max)
    v_new = v_target if abs(v - v_target) <= dv else v - math.copysign(dv, v - v_target)
    w_new = 0.0 if abs(w) <= dw else w - math.copysign(dw, w)
    return np.array([v_new, w_new])


def evade_command(
    checker: MotionChecker,
    root: np.ndarray,
    controls: np.ndarray,
    means: np.ndarray,
    sigmas: np.ndarray,
    dt: float,
    steps: int,
) -> np.ndarray | None:
    """``(2,)`` the first control of the manoeuvre that stays clear of people longest, or None.

    Candidates: every control of ``controls`` ``(K, 2)`` (the set reachable from the last
    command) for the first step of ``dt``, then either held or braked at ``a_max`` / ``alpha_max``
    to rest, for ``steps`` steps in all from ``root`` ``(3,)``, scored by :func:`evade_scores`.
    Only candidates whose first step passes Extend's static checks are eligible. None when none
    is eligible or nobody is tracked (then braking is the stop).
    """
    if means.shape[0] == 0:
        return None
    s = checker.config.arc_samples
    arc_t = dt * np.arange(1, s + 1) / s
    first = propagate(root[None, None, :], controls[:, None, :], arc_t[None, :])  # (K, s, 3)
    ok, _ = checker.static_ok(first[..., :2], first[:, -1], controls[:, 0])
    if not ok.any():
        return None
    score, _ = evade_scores(checker, first[:, -1], controls, means, sigmas, dt, steps)
    eligible = np.concatenate([ok, ok])
    best = int(np.argmax(np.where(eligible, score, -np.inf)))
    return controls[best % controls.shape[0]].copy()  # held or braked, the first step is the same control


def evade_scores(
    checker: MotionChecker,
    after: np.ndarray,
    controls: np.ndarray,
    means: np.ndarray,
    sigmas: np.ndarray,
    dt: float,
    steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Scores of the evasive roll-outs: each control of ``controls`` ``(K, 2)``, whose first step of
    ``dt`` ends at ``after`` ``(K, 3)``, then held (rows ``0 .. K-1``) or braked at ``a_max`` /
    ``alpha_max`` to rest (rows ``K .. 2K-1``), for ``steps`` steps in all.

    At each step's end a roll-out's gap is the least of (distance to every predicted pedestrian
    mean ``means`` ``(M, T, 2)`` at that time minus the contact radius) and (clearance to
    obstacles minus the required clearance). Ranking: the most steps before the gap first goes
    negative; then, for a predicted contact, the lowest speed at it (passive safety: at rest when
    touched); then the widest mean gap less the prediction's sigma ``sigmas`` ``(M, T)`` (each
    capped to [-1, 1] m: far people do not matter).

    Returns:
        ``score (2K,)`` (higher is better) and ``contact (2K,)`` int: the steps before the first
        negative gap (``steps``: none within the look-ahead).
    """
    robot = checker.robot
    k_n = controls.shape[0]
    # two continuations per first control: hold it, or brake to rest
    u = np.concatenate([controls, controls])  # (2K, 2)
    hold = np.arange(2 * k_n) < k_n
    pose = np.concatenate([after, after])
    ends = np.empty((2 * k_n, steps, 2))
    speed = np.empty((2 * k_n, steps))
    ends[:, 0], speed[:, 0] = pose[:, :2], u[:, 0]
    for j in range(1, steps):
        brake_v = np.maximum(np.abs(u[:, 0]) - robot.a_max * dt, 0.0) * np.sign(u[:, 0])
        brake_w = np.sign(u[:, 1]) * np.maximum(np.abs(u[:, 1]) - robot.alpha_max * dt, 0.0)
        u = np.where(hold[:, None], u, np.stack([brake_v, brake_w], axis=1))
        pose = propagate(pose, u, dt)
        ends[:, j], speed[:, j] = pose[:, :2], u[:, 0]
    k = np.minimum(np.arange(1, steps + 1), means.shape[1] - 1)
    mu, sig = means[:, k], sigmas[:, k]  # (M, steps, 2), (M, steps)
    d = np.hypot(ends[:, None, :, 0] - mu[None, :, :, 0], ends[:, None, :, 1] - mu[None, :, :, 1])  # (2K, M, steps)
    d_ped = d.min(axis=1)
    soft = (d - sig[None]).min(axis=1)
    wall = checker.clearance_at(ends) - checker.clearance
    gap = np.minimum(d_ped - checker.risk.contact_radius, wall)
    touch = gap < 0.0
    hit = touch.any(axis=1)
    contact = np.where(hit, np.argmax(touch, axis=1), steps)  # steps before contact
    v_at = np.abs(speed[np.arange(2 * k_n), np.minimum(contact, steps - 1)])
    clear = np.clip(np.minimum(soft - checker.risk.contact_radius, wall), -1.0, 1.0).mean(axis=1)
    score = contact - np.where(hit, 0.5 * v_at / robot.v_max, 0.0) + 0.25 * clear
    return score, contact


def escape_command(
    checker: MotionChecker, root: np.ndarray, controls: np.ndarray, means: np.ndarray, dt: float, steps: int
) -> np.ndarray | None:
    """``(2,)`` the control that takes a robot parked too close to an obstacle away from it, or None.

    A root closer to an obstacle than the hard clearance (robot radius + ``clearance_margin`` on
    the conservative field) has no child: every arc from it fails that test. The escape holds each
    control of ``controls`` ``(K, 2)`` (the set reachable from the last command) for ``steps``
    steps of ``dt`` from ``root`` ``(3,)`` and keeps those whose every pose passes the test the
    start passed at ``reset`` (``OccupancyMap.is_free_m``: the robot's disc free, bilinear
    distance) and whose step ends keep the contact radius from every predicted person (``means``
    ``(M, T, 2)`` at ``now + n dt``); of these it takes the one that ends farthest from obstacles,
    the slower among equals. The first step is what is executed; the next cycle decides again, and once the root
    has the hard clearance the tree grows as usual. None when no control is eligible.
    """
    robot = checker.robot
    s = checker.config.arc_samples
    arc_t = dt * np.arange(1, s * steps + 1) / s
    poses = propagate(root[None, None, :], controls[:, None, :], arc_t[None, :])  # (K, s * steps, 3)
    occ = checker.risk.map
    ok = occ.is_free_m(poses[..., :2], robot.radius).all(axis=1)
    if means.shape[0]:
        ends = poses[:, s - 1 :: s, :2]  # (K, steps, 2) at now + dt, ..., now + steps dt
        mu = means[:, np.minimum(np.arange(1, steps + 1), means.shape[1] - 1)]  # (M, steps, 2)
        d = np.hypot(ends[:, None, :, 0] - mu[None, :, :, 0], ends[:, None, :, 1] - mu[None, :, :, 1])
        ok &= (d >= checker.risk.contact_radius).all(axis=(1, 2))
    if not ok.any():
        return None
    far = occ.distance_m(poses[:, -1, :2]) - 1e-3 * np.abs(controls[:, 0])
    return controls[int(np.argmax(np.where(ok, far, -np.inf)))].copy()
