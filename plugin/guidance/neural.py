"""The neural guides that fill the sampler slot of NMR-RRT and NAMR-RRT (paper Algorithm 2).

* :class:`AdaptiveBias`: ``bias`` with ``decayBias`` (multiplicative, floored) after ``patience``
  growth iterations without progress toward the waypoints, and reset to 1.
* :class:`NeuralGuide`: NMR-RRT's guide: the region inferred once at reset, sampled with a fixed
  probability ``bias``, else the whole free map.
* :class:`AdaptiveNeuralGuide`: NAMR-RRT's guide, Algorithm 2 as DESIGN.md reads it: the bias
  decays while the tree stalls; with ``window`` > 0 and nobody in the planner's prediction
  (:attr:`AdaptiveNeuralGuide.people`) region samples come from the part of the region at the
  next ``window`` waypoints beyond the farthest one the tree reaches and the bias is back at 1
  when the tree reaches a waypoint; re-inference (``heuristic.request``) from
  the robot position when the robot comes within ``delta`` of a waypoint, or (a fallback the
  paper does not need, since its robot stays on the region) when it strays farther than
  ``stray_radius`` from the waypoint path, e.g. on a detour around people, or (with
  ``stall_reinfer``, while the window applies) when the tree stalls that many iterations; the new
  region and waypoints swap in when ``heuristic.poll()`` returns them.

The region comes from an injected :class:`plugin.interfaces.RegionHeuristic`; nothing here knows
ONNX exists.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from plugin.guidance.samplers import RegionSampler, Sampler
from plugin.interfaces import PositionSampler, RegionHeuristic, RegionResult

#: Most bias values kept in :attr:`AdaptiveNeuralGuide.bias_history`.
HISTORY_LIMIT = 100_000
#: Metres a new root node must come closer to the next waypoint than every node before to count as
#: progress: a tree step at 1 m/s (smaller steps let a tree creeping along a wall toward a waypoint
#: behind it reset the stall count again and again).
GAP_STEP = 0.2

__all__ = ["GAP_STEP", "HISTORY_LIMIT", "AdaptiveBias", "AdaptiveNeuralGuide", "NeuralGuide", "polyline_distance"]


def polyline_distance(vertices: np.ndarray, xy: np.ndarray) -> float:
    """Metres from the point ``xy`` ``(2,)`` to the polyline through ``vertices`` ``(K, 2)``, K >= 1."""
    v = np.asarray(vertices, float).reshape(-1, 2)
    p = np.asarray(xy, float)
    if v.shape[0] == 1:
        return float(np.hypot(*(p - v[0])))
    a, b = v[:-1], v[1:]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(length2 > 0, np.einsum("ij,ij->i", p - a, ab) / length2, 0.0)
    closest = a + np.clip(u, 0.0, 1.0)[:, None] * ab
    return float(np.min(np.hypot(*(p - closest).T)))


class AdaptiveBias:
    """The region-sampling probability of Algorithm 2.

    ``bias`` starts at 1. :meth:`record_growth` is called once per growth iteration with whether the
    root tree made progress toward the waypoints; after more than ``patience`` iterations in a row
    without progress, every further one multiplies ``bias`` by ``decay`` down to ``floor``.
    :meth:`reset` puts it back to 1 (the tree or the robot at a waypoint).

    Args:
        decay: factor in (0, 1].
        floor: lower bound in [0, 1].
        patience: iterations without progress tolerated before decaying (>= 0).
    """

    def __init__(self, decay: float, floor: float, patience: int) -> None:
        if not 0.0 < decay <= 1.0:
            raise ValueError(f"decay must be in (0, 1], got {decay}")
        if not 0.0 <= floor <= 1.0:
            raise ValueError(f"floor must be in [0, 1], got {floor}")
        if patience < 0:
            raise ValueError(f"patience must be >= 0, got {patience}")
        self.decay = float(decay)
        self.floor = float(floor)
        self.patience = int(patience)
        self.bias = 1.0
        self.stall = 0
        self.resets = 0

    def record_growth(self, progressed: bool) -> float:
        """Update after one growth iteration; returns the new bias."""
        if progressed:
            self.stall = 0
        else:
            self.stall += 1
            if self.stall > self.patience:
                self.bias = max(self.floor, self.bias * self.decay)
        return self.bias

    def reset(self) -> None:
        """Bias back to 1, stall counter cleared."""
        self.bias = 1.0
        self.stall = 0
        self.resets += 1


class NeuralGuide(Sampler):
    """NMR-RRT's neural guide: ``netInfer`` once at :meth:`start`, then with the fixed probability
    ``bias`` a region point plus jitter, else a draw from ``uniform`` (the whole free map).

    Args:
        heuristic: the region source.
        uniform: the whole-free-map sampler used with probability ``1 - bias``.
        goal_xy: ``(2,)`` metres.
        jitter: region-point jitter, metres.
        bias: region-sampling probability in [0, 1].

    Attributes:
        inference_count: ``infer`` + ``request`` calls made.
        result: the last :class:`plugin.interfaces.RegionResult` applied.
    """

    def __init__(
        self, heuristic: RegionHeuristic, uniform: PositionSampler, goal_xy: np.ndarray, jitter: float, bias: float
    ) -> None:
        if not isinstance(heuristic, RegionHeuristic):
            raise TypeError(f"heuristic must implement RegionHeuristic, got {type(heuristic).__name__}")
        if not 0.0 <= bias <= 1.0:
            raise ValueError(f"bias must be in [0, 1], got {bias}")
        self.heuristic = heuristic
        self.uniform = uniform
        self.goal = np.asarray(goal_xy, float).copy()
        self.jitter = float(jitter)
        self.fixed_bias = float(bias)
        self.inference_count = 0
        self.result: RegionResult | None = None
        self.region: RegionSampler | None = None
        self._waypoints = self.goal[None, :].copy()

    @property
    def bias(self) -> float:
        """Current probability of sampling the region (0 without a region)."""
        return 0.0 if self.region is None else self.fixed_bias

    @property
    def region_points(self) -> np.ndarray | None:
        return None if self.region is None else self.region.points

    @property
    def waypoints(self) -> np.ndarray:
        """``(W, 2)`` metres: the current waypoints (the goal alone until a region has some)."""
        return self._waypoints

    @property
    def bias_history(self) -> Sequence[float]:
        """Empty: the bias is fixed (:class:`AdaptiveNeuralGuide` records its own)."""
        return ()

    def start(self, from_xy: np.ndarray) -> None:
        """Synchronous ``netInfer`` from ``from_xy`` (reset time)."""
        res = self.heuristic.infer(np.asarray(from_xy, float), self.goal)
        self.inference_count += 1
        self._apply(res)

    @property
    def guide_state(self) -> str | None:
        """``"network"`` while the last result connected, else ``"fallback:<reason>"`` (None before
        the first result)."""
        if self.result is None:
            return None
        if self.result.connected:
            return "network"
        return f"fallback:{self.result.reason or 'not connected'}"

    def _apply(self, res: RegionResult) -> None:
        self.result = res
        region = np.asarray(res.region, float).reshape(-1, 2)
        # never worse than no network: a region that does not connect start and goal is not
        # sampled (bias 0, uniform samples) until a connected one arrives
        self.region = RegionSampler(region, self.jitter) if region.shape[0] and res.connected else None
        wps = np.asarray(res.waypoints, float).reshape(-1, 2)
        self._waypoints = wps if wps.shape[0] else self.goal[None, :].copy()

    def ahead_sampler(self) -> RegionSampler | None:
        """The part of the region to sample instead of all of it (None: all of it, as here)."""
        return None

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """With probability :attr:`bias` a region point plus jitter (from :meth:`ahead_sampler` when
        it gives one: that sample is for the root tree, :attr:`for_root_tree`), else a uniform free
        point."""
        self.for_root_tree = False
        if self.region is not None and rng.random() < self.bias:
            ahead = self.ahead_sampler()
            if ahead is None:
                return self.region.sample(rng)
            self.for_root_tree = True
            return ahead.sample(rng)
        return self.uniform.sample(rng)


class AdaptiveNeuralGuide(NeuralGuide):
    """NAMR-RRT's neural adaptive guide: Algorithm 2 ``neuralSample`` with ``netInfer`` injected.

    Args:
        heuristic, uniform, goal_xy, jitter: as :class:`NeuralGuide`.
        decay, floor, patience: see :class:`AdaptiveBias` (``NAMRRRTConfig.bias_*``).
        delta: metres; the robot within ``delta`` of a waypoint triggers re-inference.
        waypoint_radius: metres; a new root-tree node within it of a waypoint farther along than
            any reached before counts as progress.
        stray_radius: metres; the robot farther than this from the polyline through the last
            query point and the waypoints also triggers re-inference (``inf``: never).
        reach: metres the root tree can reach from its root (``v_max * horizon_steps * dt``);
            once the tree has reached every waypoint within ``reach`` of the root there is
            nothing left to progress toward, and the bias is not decayed (``inf``: only the goal
            counts).
        window: region samples are drawn from the region points whose nearest waypoint is one of
            the next ``window`` waypoints beyond :attr:`frontier` (all of the region when none
            is), and the progress rules of :meth:`record_growth` widen; 0 (the default): the
            whole region and progress only at waypoints, as the paper reads.
        stall_reinfer: while :attr:`focused`, this many growth iterations in a row without
            progress reset the bias and re-infer from the robot's last observed position (a new
            cloud, so new waypoints for the same tree: a door waypoint beside the jamb gets a
            second draw); once per pending request; 0 (the default): never.

    Attributes:
        bias_history: the bias after each :meth:`record_growth` (for pictures and tests; the
            newest :data:`HISTORY_LIMIT` values).
        stray_requests: re-inferences triggered by straying (the rest: ``delta`` and stalls).
        stall_requests: re-inferences triggered by ``stall_reinfer``.
    """

    def __init__(
        self,
        heuristic: RegionHeuristic,
        uniform: PositionSampler,
        goal_xy: np.ndarray,
        jitter: float,
        *,
        decay: float,
        floor: float,
        patience: int,
        delta: float,
        waypoint_radius: float,
        stray_radius: float = float("inf"),
        reach: float = float("inf"),
        window: int = 0,
        stall_reinfer: int = 0,
    ) -> None:
        if stall_reinfer < 0:
            raise ValueError(f"stall_reinfer must be >= 0 iterations, got {stall_reinfer}")
        self.stall_reinfer = int(stall_reinfer)
        self.stall_requests = 0
        self._robot_xy: np.ndarray | None = None
        if window < 0:
            raise ValueError(f"window must be >= 0 waypoints, got {window}")
        self.window = int(window)
        self._owner = np.zeros(0, dtype=np.int64)
        self._ahead: dict[int, RegionSampler | None] = {}
        self._best_gap = float("inf")
        #: people in the planner's prediction this cycle; the window applies only while it is 0
        self.people = 0
        super().__init__(heuristic, uniform, goal_xy, jitter, 1.0)
        self.delta = float(delta)
        self.waypoint_radius = float(waypoint_radius)
        self.stray_radius = float(stray_radius)
        self.reach = float(reach)
        self.bias_state = AdaptiveBias(decay, floor, patience)
        self._history: deque[float] = deque(maxlen=HISTORY_LIMIT)
        self._consumed = np.zeros(1, dtype=bool)
        self.frontier = -1
        self.reachable = 0
        self.pending = False
        self.stray_requests = 0

    @property
    def bias(self) -> float:
        return 0.0 if self.region is None else self.bias_state.bias

    @property
    def bias_history(self) -> deque[float]:
        return self._history

    def start(self, from_xy: np.ndarray) -> None:
        """Synchronous ``netInfer`` from ``from_xy`` (reset time); bias back to 1."""
        self.bias_state = AdaptiveBias(self.bias_state.decay, self.bias_state.floor, self.bias_state.patience)
        self._history.clear()
        super().start(from_xy)

    def _apply(self, res: RegionResult) -> None:
        super()._apply(res)
        # waypoints already within delta of the query point do not trigger a new inference
        d = np.hypot(*(self._waypoints - np.asarray(res.from_xy, float)).T)
        self._consumed = d < self.delta
        self.frontier = -1
        self.reachable = self._waypoints.shape[0] - 1  # until update_frontier knows the root
        self.pending = False
        self._best_gap = float("inf")
        self._ahead = {}
        if self.region is not None and self.window > 0:  # each region point's nearest waypoint
            pts, wps = self.region.points, self._waypoints
            self._owner = np.argmin(
                np.hypot(pts[:, None, 0] - wps[None, :, 0], pts[:, None, 1] - wps[None, :, 1]), axis=1
            )

    @property
    def focused(self) -> bool:
        """The window applies: ``window`` > 0 and nobody in the planner's prediction (among people
        the tree needs its breadth: focused, it lost successes; docs/results/oneshot_window)."""
        return self.window > 0 and self.people == 0

    def ahead_sampler(self) -> RegionSampler | None:
        """The region points whose nearest waypoint is one of the next :attr:`window` beyond
        :attr:`frontier` (the last waypoint's once the tree reaches it), as a sampler; once the
        goal is in the window, the goal itself for half the samples. None while not
        :attr:`focused` or without a region (then the whole region is sampled). Its samples go
        to the root tree: a sub-tree nearer to them would take them, and the samples meant to
        lead the root tree on would grow the sub-trees in front of it instead."""
        if not self.focused or self.region is None:
            return None
        if self.frontier not in self._ahead:
            # the last waypoint (the goal) stays in the window until the goal region is reached:
            # within waypoint_radius of it is not yet within the planner's goal tolerance
            low = min(self.frontier, self._waypoints.shape[0] - 2)
            near = (self._owner > low) & (self._owner <= self.frontier + self.window)
            pts = self.region.points[near]
            if self.frontier + self.window >= self._waypoints.shape[0] - 1:
                # the goal in the window: half the samples are the goal itself (the region's points
                # beside it rarely fall in the goal tolerance, and the tree circled it)
                pts = np.vstack([pts, np.repeat(self.goal[None, :], max(pts.shape[0], 1), axis=0)])
            self._ahead[self.frontier] = RegionSampler(pts, self.jitter) if pts.shape[0] else None
        return self._ahead[self.frontier]

    def begin_cycle(self, robot_xy: np.ndarray, tree_xy: np.ndarray) -> bool:
        """:meth:`observe_robot`, then :meth:`update_frontier` with the root tree's nodes."""
        requested = self.observe_robot(robot_xy)
        self.update_frontier(tree_xy)
        return requested

    def update_frontier(self, root_xy: np.ndarray) -> None:
        """Recompute the farthest waypoint index the root tree reaches, from all its node positions
        ``(n, 2)`` (row 0 = the root), and the last waypoint index within :attr:`reach` of the root."""
        pts = np.asarray(root_xy, float).reshape(-1, 2)
        wps = self._waypoints
        if pts.shape[0] == 0:
            self.frontier = -1
            self.reachable = wps.shape[0] - 1
            return
        within = np.flatnonzero(np.hypot(*(wps - pts[0]).T) <= self.reach)
        self.reachable = int(within.max()) if within.size else 0
        best = -1
        for k in range(wps.shape[0] - 1, -1, -1):
            if np.min(np.hypot(*(pts - wps[k]).T)) <= self.waypoint_radius:
                best = k
                break
        self.frontier = best
        if self.focused:
            self._best_gap = float(np.min(np.hypot(*(pts - wps[min(best + 1, wps.shape[0] - 1)]).T)))

    def record_growth(self, new_xy: np.ndarray | None) -> None:
        """After one growth iteration: ``new_xy`` is the new root-tree node ``(2,)`` or None.

        Progress = the node is within ``waypoint_radius`` of a waypoint farther along than
        :attr:`frontier`; with ``window`` > 0 the bias is then back at 1, and a node closer to the
        next waypoint than every node before (by :data:`GAP_STEP`) is progress too. Once the tree
        reaches the last waypoint within :attr:`reach` (at the latest the goal) there is nothing
        left to progress toward and the bias is left alone.
        """
        wps = self._waypoints
        progressed = self.frontier >= min(self.reachable, wps.shape[0] - 1)
        if new_xy is not None and not progressed:
            xy = np.asarray(new_xy, float)
            d = np.hypot(*(wps[self.frontier + 1 :] - xy).T)
            hit = np.flatnonzero(d <= self.waypoint_radius)
            if hit.size:
                self.frontier += 1 + int(hit.max())
                if self.focused:
                    self._best_gap = float(np.hypot(*(wps[min(self.frontier + 1, wps.shape[0] - 1)] - xy)))
                    self.bias_state.reset()
                progressed = True
            elif self.focused and d[0] < self._best_gap - GAP_STEP:
                self._best_gap = float(d[0])
                progressed = True
        self._history.append(self.bias_state.record_growth(progressed))
        if (
            self.stall_reinfer
            and self.focused
            and not self.pending
            and self._robot_xy is not None
            and self.bias_state.stall >= self.stall_reinfer
        ):
            self.stall_requests += 1
            self._request(self._robot_xy)

    def stray_distance(self, robot_xy: np.ndarray) -> float:
        """Metres from ``robot_xy`` to the polyline through the last query point and the waypoints."""
        origin = self.goal if self.result is None else np.asarray(self.result.from_xy, float)
        return polyline_distance(np.vstack([origin[None, :], self._waypoints]), robot_xy)

    def observe_robot(self, robot_xy: np.ndarray) -> bool:
        """Once per cycle: swap in a finished inference, then trigger re-inference (bias back to 1)
        when the robot is within ``delta`` of a not yet consumed waypoint, or farther than
        ``stray_radius`` from the waypoint path while no request is pending. Returns True when a
        request was made."""
        res = self.heuristic.poll()
        if res is not None:
            self._apply(res)
        robot_xy = np.asarray(robot_xy, float)
        self._robot_xy = robot_xy
        d = np.hypot(*(self._waypoints - robot_xy).T)
        hit = np.flatnonzero((d < self.delta) & ~self._consumed)
        hit = hit[hit < self._waypoints.shape[0] - 1]  # the goal itself never triggers
        if hit.size:
            self._consumed[: int(hit.max()) + 1] = True
        elif self.pending or self.stray_distance(robot_xy) <= self.stray_radius:
            return False
        else:
            self.stray_requests += 1
        self._request(robot_xy)
        return True

    def _request(self, from_xy: np.ndarray) -> None:
        """Bias back to 1 and netInfer from ``from_xy`` (the result swaps in at a later poll)."""
        self.bias_state.reset()
        self.heuristic.request(from_xy, self.goal)
        self.inference_count += 1
        self.pending = True
