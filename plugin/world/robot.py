"""Unicycle robot model: limits, exact arc propagation, reachable control sets.

The one place for kinodynamics (as OMPL's ``StatePropagator``): planners call these functions
and never integrate motion themselves.

State ``(x, y, theta)``: metres and radians (world frame, theta from the +x axis, counter-
clockwise, wrapped to ``[-pi, pi)``). Control ``(v, w)``: linear m/s and angular rad/s, held
constant over one step ``dt`` seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plugin.params import param, validate


def wrap_angle(theta: np.ndarray | float) -> np.ndarray:
    """Angles in radians wrapped to ``[-pi, pi)``, same shape."""
    return (np.asarray(theta, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class RobotModel:
    """Limits and footprint of a differential-drive (unicycle) robot.

    Defaults describe the paper's robot (0.45 m x 0.45 m footprint; the paper gives no speed
    limits, so 1 m/s, 2 rad/s, 1.5 m/s^2 and 4 rad/s^2 are this project's choice for an indoor
    base); the accelerations bound how far the control may change in one step. ``docs/benchmark.md`` ("Safety among people") measures why the
    turn rate matters among people: with 1 rad/s, 1 m/s^2 and 2 rad/s^2 the robot could not turn
    out of a walker's way in time.

    Attributes:
        v_min: lowest linear speed, m/s (0: the robot does not reverse).
        v_max: highest linear speed, m/s, > v_min.
        w_max: highest angular speed magnitude, rad/s; the range is ``[-w_max, w_max]``.
        a_max: linear acceleration bound, m/s^2.
        alpha_max: angular acceleration bound, rad/s^2.
        length: footprint length along the heading, m.
        width: footprint width, m.
        nv: number of linear speeds in a control set, >= 1.
        nw: number of angular speeds in a control set, >= 1.
    """

    v_min: float = param(0.0, -100.0, 100.0, "lowest linear speed, m/s (0: no reversing)")
    v_max: float = param(1.0, hi=100.0, above=0.0, doc="highest linear speed, m/s, > v_min")
    w_max: float = param(2.0, hi=100.0, above=0.0, doc="highest angular speed magnitude, rad/s")
    a_max: float = param(1.5, hi=1000.0, above=0.0, doc="linear acceleration bound, m/s^2")
    alpha_max: float = param(4.0, hi=1000.0, above=0.0, doc="angular acceleration bound, rad/s^2")
    length: float = param(0.45, hi=100.0, above=0.0, doc="footprint length along the heading, m")
    width: float = param(0.45, hi=100.0, above=0.0, doc="footprint width, m")
    nv: int = param(5, 1, 101, "linear speeds in a control set")
    nw: int = param(5, 1, 101, "angular speeds in a control set")

    def __post_init__(self) -> None:
        validate(self)
        if not self.v_min < self.v_max:
            raise ValueError(f"RobotModel.v_min must be < v_max, got v_min={self.v_min}, v_max={self.v_max}")

    @property
    def radius(self) -> float:
        """Radius of the footprint's circumscribed disc, m (0.318 m by default).

        Collision checks treat the robot as this disc, so they hold for any heading.
        """
        return 0.5 * math.hypot(self.length, self.width)

    def clip_control(self, controls: np.ndarray) -> np.ndarray:
        """Controls ``(..., 2)`` clipped to ``[v_min, v_max] x [-w_max, w_max]`` (a new array)."""
        u = np.array(controls, dtype=np.float64)
        if u.ndim == 0 or u.shape[-1] != 2:
            raise ValueError(f"controls must have shape (..., 2), got {u.shape}")
        u[..., 0] = np.clip(u[..., 0], self.v_min, self.v_max)
        u[..., 1] = np.clip(u[..., 1], -self.w_max, self.w_max)
        return u

    def control_set(self, v: np.ndarray | float, w: np.ndarray | float, dt: float) -> np.ndarray:
        """The grid of controls reachable from ``(v, w)`` within one step (as Risk-RRT).

        The current control is first clipped to the limits; the reachable window is then
        ``[v - a_max dt, v + a_max dt]`` intersected with ``[v_min, v_max]`` (likewise for ``w``
        with ``alpha_max`` and ``w_max``), sampled by ``nv`` (``nw``) evenly spaced values with
        both ends included (the window's centre when ``nv == 1``).

        Args:
            v: current linear speed(s), m/s, scalar or any shape S.
            w: current angular speed(s), rad/s, broadcastable with ``v``.
            dt: step duration, s, > 0.

        Returns:
            ``(*S, nv * nw, 2)`` float64 ``(v, w)``, v-major (row ``i * nw + j`` = i-th speed,
            j-th turn rate).
        """
        step = _check_dt(dt)
        vv, ww = np.broadcast_arrays(np.asarray(v, dtype=np.float64), np.asarray(w, dtype=np.float64))
        if not (np.isfinite(vv).all() and np.isfinite(ww).all()):
            raise ValueError("v and w must be finite")
        vc = np.clip(vv, self.v_min, self.v_max)
        wc = np.clip(ww, -self.w_max, self.w_max)
        vs = _window(vc, self.a_max * step, self.v_min, self.v_max, self.nv)
        ws = _window(wc, self.alpha_max * step, -self.w_max, self.w_max, self.nw)
        out = np.empty(vv.shape + (self.nv, self.nw, 2))
        out[..., 0] = vs[..., :, None]
        out[..., 1] = ws[..., None, :]
        return out.reshape(vv.shape + (self.nv * self.nw, 2))


def _check_dt(dt: float) -> float:
    step = float(dt)
    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    return step


_FRACTIONS: dict[int, np.ndarray] = {}  # np.linspace(0, 1, n) by n (read-only)


def _window(current: np.ndarray, reach: float, lo: float, hi: float, n: int) -> np.ndarray:
    """``(..., n)`` evenly spaced values over ``[current - reach, current + reach] & [lo, hi]``."""
    a = np.maximum(current - reach, lo)
    b = np.minimum(current + reach, hi)
    if n == 1:
        return (0.5 * (a + b))[..., None]
    t = _FRACTIONS.get(n)
    if t is None:
        t = np.linspace(0.0, 1.0, n)
        t.flags.writeable = False
        _FRACTIONS[n] = t
    return a[..., None] + (b - a)[..., None] * t


def propagate(poses: np.ndarray, controls: np.ndarray, dt: np.ndarray | float) -> np.ndarray:
    """Exact unicycle motion: each pose driven by its constant control for ``dt`` seconds.

    Uses the chord form ``d = v dt sinc(w dt / 2)`` along heading ``theta + w dt / 2``, which is the
    exact arc for any ``w`` and becomes the straight line as ``w -> 0`` without a branch.

    Args:
        poses: ``(..., 3)`` ``(x, y, theta)`` metres, radians.
        controls: ``(..., 2)`` ``(v, w)`` m/s, rad/s; broadcast against ``poses``.
        dt: seconds, scalar or broadcastable to the leading shape (may be 0).

    Returns:
        ``(..., 3)`` float64 poses, theta wrapped to ``[-pi, pi)``.
    """
    p = np.asarray(poses, dtype=np.float64)
    u = np.asarray(controls, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise ValueError(f"poses must have shape (..., 3), got {p.shape}")
    if u.ndim == 0 or u.shape[-1] != 2:
        raise ValueError(f"controls must have shape (..., 2), got {u.shape}")
    t = np.asarray(dt, dtype=np.float64)
    if (t < 0).any() or not np.isfinite(t).all():
        raise ValueError("dt must be finite and >= 0")
    v, w = u[..., 0], u[..., 1]
    turn = w * t
    chord = v * t * np.sinc(turn / (2.0 * np.pi))  # np.sinc(x) = sin(pi x) / (pi x)
    mid = p[..., 2] + 0.5 * turn
    x = p[..., 0] + chord * np.cos(mid)
    y = p[..., 1] + chord * np.sin(mid)
    theta = wrap_angle(p[..., 2] + turn)
    return np.stack(np.broadcast_arrays(x, y, theta), axis=-1)


def arc_points(poses: np.ndarray, controls: np.ndarray, dt: float, n: int) -> np.ndarray:
    """Poses along each motion, for collision checks between tree nodes.

    Args:
        poses: ``(K, 3)`` start poses.
        controls: ``(K, 2)`` controls (or ``(2,)`` for all).
        dt: step duration, s, > 0.
        n: number of poses per motion, >= 1, at times ``dt * i / n`` for ``i = 1..n``
            (the start pose excluded, the end pose last).

    Returns:
        ``(K, n, 3)`` float64 poses.
    """
    step = _check_dt(dt)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"poses must have shape (K, 3), got {p.shape}")
    u = np.broadcast_to(np.asarray(controls, dtype=np.float64), (p.shape[0], 2))
    times = step * np.arange(1, n + 1) / n
    return propagate(p[:, None, :], u[:, None, :], times[None, :])
