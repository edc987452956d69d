"""Recorded walkers who see the robot: they wait while it stands in their way (``react_to_robot``).

The recorded crowds (:mod:`bench.placement`) replay people who never see the robot, as
SocNavBench does; a robot that stops in their way is walked into. :class:`YieldingCrowd` is the
same crowd with one courtesy added, so that the benchmark can tell "stopped in a crowd" from
"drove into someone": every walker follows their own recorded path, and **waits** (stands where
they are, their track postponed) while the robot's disc, where it was last observed, lies on their
path of the next :data:`LOOK_S` seconds (within :data:`GAP_M` of their own disc). After
:data:`PATIENCE_S` of waiting in a row they walk on, as they recorded, until the robot is off
their path again. They do not step aside, and
a robot that drives into a walker who waits is still a contact: the courtesy only removes the
walker who walks into a robot standing in plain sight.

The walkers decide every :data:`STEP_S` seconds, from the robot's latest position
(:meth:`YieldingCrowd.observe_robot`, which the simulator calls every planning cycle). Stateful:
one per episode, with the times asked for non-decreasing beyond what has been decided (earlier
times are answered from the decisions kept).
"""

from __future__ import annotations

import math

import numpy as np

from bench.recorded import TrajectoryCrowd

__all__ = ["GAP_M", "LOOK_S", "PATIENCE_S", "STEP_S", "YieldingCrowd"]

#: s: how far ahead along their own path a walker looks for the robot
LOOK_S = 1.5
#: m: the clearance between a walker's disc and the robot's disc that they keep when they wait
GAP_M = 0.2
#: s: the longest a walker waits in a row before walking on
PATIENCE_S = 5.0
#: s: how often the walkers decide to wait or walk
STEP_S = 0.1
#: points per second checked along the path ahead
_LOOK_RATE = 4.0


class YieldingCrowd:
    """``base``'s walkers, who wait while the robot stands in their way (the module docstring).

    Args:
        base: the recorded crowd (its ``ids``, tracks and ``info`` are kept).
        person_radius: a walker's disc, m (the simulator's ``pedestrian_radius``).

    Attributes:
        waits: walker-decisions to wait so far (one per walker and :data:`STEP_S`).
        info: ``base.info`` (the recorded crowd's facts) when it has one.
    """

    def __init__(self, base: TrajectoryCrowd, person_radius: float) -> None:
        self.base = base
        self.info = getattr(base, "info", None)
        self.person_radius = float(person_radius)
        m = len(base)
        self._ids = base.ids
        self._robot: tuple[np.ndarray, float] | None = None
        self._own = [np.zeros(m)]  # every walker's time in their own recording at the steps 0, STEP_S, ...
        self._waiting: list[np.ndarray] = []  # (m,) bool per decided step: waits through it
        self._run = np.zeros(m)  # seconds waited in a row
        self._gave_up = np.zeros(m, dtype=bool)  # out of patience: walks on while the robot is in the way
        self.waits = 0
        self._ahead = np.arange(1, int(round(LOOK_S * _LOOK_RATE)) + 1) / _LOOK_RATE  # (L,) s

    def __len__(self) -> int:
        return len(self.base)

    @property
    def waited_s(self) -> float:
        """Walker-seconds of waiting so far (:attr:`waits` decisions of :data:`STEP_S` each)."""
        return self.waits * STEP_S

    @property
    def ids(self) -> np.ndarray:
        """``(M,)`` int64 ids (the base crowd's)."""
        return self._ids.copy()

    def observe_robot(self, t: float, xy: np.ndarray, radius: float) -> None:
        """The robot is at ``xy`` ``(2,)`` m with a disc of ``radius`` m at time ``t`` s."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1)[:2]
        if not np.isfinite(p).all():
            raise ValueError(f"robot position must be finite, got {xy!r}")
        self._advance(float(t))
        self._robot = (p.copy(), float(radius))

    def _advance(self, t: float) -> None:
        """Decide every step that starts before ``t``."""
        while len(self._waiting) * STEP_S < t - 1e-9:
            own = self._own[-1]
            blocked = self._blocked(own)
            self._gave_up &= blocked
            self._gave_up |= blocked & (self._run >= PATIENCE_S - 1e-9)
            wait = blocked & ~self._gave_up
            self._run = np.where(wait, self._run + STEP_S, 0.0)
            self.waits += int(wait.sum())
            self._waiting.append(wait)
            self._own.append(np.where(wait, own, own + STEP_S))  # a waiting walker's own clock stands

    def _blocked(self, own: np.ndarray) -> np.ndarray:
        """``(M,)`` who, at their own recording times ``own`` ``(M,)`` s, has the robot on their
        path ahead (and is not touching it yet)."""
        m = own.size
        if self._robot is None or m == 0:
            return np.zeros(m, dtype=bool)
        robot, radius = self._robot
        times = own[:, None] + np.concatenate([[0.0], self._ahead])[None, :]  # (M, 1 + L)
        xy, present = self.base.positions_each(times)
        d = np.hypot(xy[..., 0] - robot[0], xy[..., 1] - robot[1])
        reach = radius + self.person_radius + GAP_M
        now_clear = d[:, 0] > radius + self.person_radius  # already touching: waiting would not help
        blocked = ((d[:, 1:] < reach) & present[:, 1:]).any(axis=1)
        return present[:, 0] & now_clear & blocked

    def _own_at(self, t: float) -> np.ndarray:
        """``(M,)`` every walker's time in their own recording at ``t`` s (decided steps only)."""
        k = min(int(math.floor(t / STEP_S + 1e-9)), len(self._waiting))
        into = max(t - k * STEP_S, 0.0)
        if k == len(self._waiting):
            return self._own[k] + into
        return np.where(self._waiting[k], self._own[k], self._own[k] + into)

    def positions(self, t: float) -> np.ndarray:
        """``(M', 3)`` ``[id, x_m, y_m]`` of the walkers present at ``t`` s (each at their own time)."""
        t = float(t)
        self._advance(t)
        own = self._own_at(t)
        xy, present = self.base.positions_each(own[:, None])
        here = present[:, 0]
        out = np.empty((int(here.sum()), 3))
        out[:, 0] = self._ids[here]
        out[:, 1:] = xy[here, 0]
        return out
