"""Pedestrians that behave like people: the social force model on the benchmark maps.

The model is the social force model of Helbing & Molnár (1995) with the pedestrian interaction
law fitted to controlled experiments by Moussaïd et al. (2009) and the short-range body repulsion
of Helbing, Farkas & Vicsek (2000). Each person ``i`` (unit mass) obeys
``dv_i/dt = f_i^0 + sum_j (f_ij + g_ij) + f_iW + g_iW``, integrated with semi-implicit Euler at
``dt = 0.1 s``:

* **driving** ``f_i^0 = (v_i^0 e_i - v_i) / tau`` towards the next waypoint ``e_i`` of the
  person's route at the desired speed ``v_i^0`` (Helbing & Molnár 1995: ``tau = 0.5 s``; default 0.35 s, calibrated).
* **other people, anticipation** (Moussaïd et al. 2009): with ``e_ij`` the unit
  vector from ``i`` to ``j`` and ``d_ij`` their distance, ``D_ij = lambda (v_i - v_j) + e_ij``,
  ``t_ij = D_ij / |D_ij|``, ``B = gamma |D_ij|`` and ``theta`` the angle between ``t_ij`` and
  ``e_ij``: ``f_ij = -A exp(-d_ij / B) [exp(-(n' B theta)^2) t_ij + K exp(-(n B theta)^2) n_ij]``
  with ``n_ij`` the normal of ``t_ij`` and ``K`` the sign that turns ``i`` away from ``j``'s side
  (``theta = 0``, a head-on meeting: both turn right). Exponential in distance and anisotropic: it
  reaches far ahead along the relative motion (``B`` grows with the relative speed) and fades
  sideways and behind. ``A = 4.5 m/s^2``, ``gamma = 0.35``, ``lambda = 2.0``, ``n = 2``, ``n' = 3``.
* **other people, bodies** (Helbing, Farkas & Vicsek 2000, the exponential term):
  ``g_ij = A' exp((r_ij - d_ij) / B') (-e_ij)``, ``A' = 2000 N / 80 kg = 25 m/s^2``,
  ``B' = 0.08 m``, ``r_ij`` the sum of the radii (0.3 m each). The contact terms of that paper
  (compression ``k`` and friction ``kappa``) are left out: they need a far smaller ``dt``.
* **walls**: the potential ``U(r) = U^0 exp(-r / R)`` of Helbing & Molnár (1995),
  ``U^0 = 10 m^2/s^2``, ``R = 0.2 m`` in the paper (defaults 0.3 and 0.13, calibrated), plus the
  body term ``g_iW`` of Helbing, Farkas & Vicsek (2000; ``A'`` =
  ``wall_body_strength``, ``B'``, ``r_i = 0.3 m``); ``r`` is the distance to the nearest obstacle
  (the map's distance field, :attr:`plugin.world.occupancy.OccupancyMap.distance_field_m`) and its
  direction the field's numerical gradient.
* **limits**: speed at most ``1.3 v_i^0`` (Helbing & Molnár 1995). Implementation bounds
  (ours, not the model's): the acceleration is capped at ``max_accel`` (5 m/s^2) so no force spike
  is an instant stop or turn, and every centre keeps ``min_wall_distance`` (0.35 m) from obstacles
  (a person's disc is 0.3 m): a step that would end closer has its velocity turned within the
  acceleration cap, or, where that is not enough (a few steps per crowd), is moved out.
* **wall brake** (ours, ``wall_brake``): while a person approaches the nearest obstacle
  (``v . n < 0``, ``n`` the field's gradient) within 1.5 m, ``wall_brake (v . n)^2 / (2 (d -
  min_wall_distance))`` along ``n``: the deceleration that ends the approach at the margin (it
  anticipates a wall as the interaction law anticipates a person; 0 turns it off).

Desired speeds are normal (Helbing & Molnár 1995, after Henderson's measurements: mean 1.34 m/s,
sd 0.26 m/s). **Calibrated defaults** (``studies/crowd_calibration.py`` against recorded ETH/UCY
walkers, ``docs/crowds.md`` "Crowds like people"): mean 1.5 m/s, sd 0.26 m/s clipped to
``[0.85, 2.15]``, ``tau`` 0.35 s, pauses ``[0, 5.5]`` s, ``U^0 = 0.3``, ``R = 0.13 m``, walls'
``A' = 0.5``, ``wall_brake = 1``, ``slow_radius = 1.2 m``; the papers' values are in the attribute
notes below.

Routes are the ones of the replay crowds (:class:`bench.routes.RouteNetwork`: anchors of free
space, collision-free coarse-grid routes shortened by line of sight): a person walks the waypoints
of a route to the next anchor (heading for the waypoint after the next as soon as it is in sight),
slows down and pauses there (``pause_range``), then picks another anchor. Every second, someone who
cannot see their waypoint (pushed off the route) is routed again from where they stand; someone
who makes no progress for ``stuck_time`` seconds (blocked) picks a new anchor.

Two ways to run it:

* :func:`social_force_crowd` (non-reactive, the default): nobody sees the robot; the whole
  ``duration`` is simulated once and returned as a :class:`bench.recorded.TrajectoryCrowd` (one
  knot per step), so the simulator replays it like any other crowd.
* :class:`ReactiveCrowd`: the robot is one more person (``observe_robot``); the crowd is stepped
  forward on demand as the simulator asks for later times.

References:
    D. Helbing, P. Molnár, "Social force model for pedestrian dynamics", Phys. Rev. E 51, 4282
    (1995). D. Helbing, I. Farkas, T. Vicsek, "Simulating dynamical features of escape panic",
    Nature 407, 487-490 (2000). M. Moussaïd, D. Helbing, S. Garnier, A. Johansson, M. Combe,
    G. Theraulaz, "Experimental study of the behavioural mechanisms underlying self-organization in
    human crowds", Proc. R. Soc. B 276, 2755-2762 (2009). Values and choices: ``docs/crowds.md``.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from bench.recorded import TrajectoryCrowd
from bench.routes import RouteNetwork
from bench.routespec import RouteSpec
from plugin.params import param
from plugin.world.occupancy import OccupancyMap

__all__ = ["ReactiveCrowd", "SocialForceSpec", "desired_speeds", "social_force_crowd"]


@dataclass(frozen=True)
class SocialForceSpec(RouteSpec):
    """Parameters of the social force crowd (sources in the module docstring and ``docs/crowds.md``).

    Size, duration, pauses and route fields come from :class:`bench.routespec.RouteSpec`, shared
    with the replay crowds' :class:`bench.replay.CrowdSpec`: the same values give the same route
    network.

    Attributes:
        num_people: number of pedestrians.
        duration: simulated seconds; nobody is present after it.
        speed_mean: mean desired speed, m/s (Helbing & Molnár 1995: 1.34; calibrated 1.5).
        speed_sd: standard deviation of the desired speed, m/s (Helbing & Molnár 1995: 0.26).
        speed_range: desired speeds are clipped to this range, m/s.
        pause_range: pause at each anchor, uniform in this range, s (calibrated [0, 5.5]; the
            replay crowds keep [0, 2]).
        tau: relaxation time of the driving force, s (Helbing & Molnár 1995: 0.5).
        strength: ``A`` of the pedestrian interaction, m/s^2 (Moussaïd et al. 2009: 4.5).
        gamma: ``B = gamma |D|`` (Moussaïd et al. 2009: 0.35).
        lam: ``lambda``, weight of the relative velocity in ``D`` (Moussaïd et al. 2009: 2.0).
        n: angular decay of the turning term (Moussaïd et al. 2009: 2).
        n_prime: angular decay of the speed term (Moussaïd et al. 2009: 3).
        body_strength: ``A'`` of the body repulsion (people and walls), m/s^2 (Helbing, Farkas &
            Vicsek 2000: 2000 N / 80 kg = 25).
        body_range: ``B'`` of the body repulsion, m (Helbing, Farkas & Vicsek 2000: 0.08).
        wall_strength: ``U^0`` of the wall potential, m^2/s^2 (Helbing & Molnár 1995: 10).
        wall_range: ``R`` of the wall potential, m (Helbing & Molnár 1995: 0.2).
        wall_body_strength: ``A'`` of the body repulsion from walls, m/s^2 (Helbing, Farkas &
            Vicsek 2000: the same 25 as between people; range ``body_range``).
        wall_brake: weight of the braking of approaches to obstacles (ours; 0: off).
        max_speed_factor: top speed over desired speed (Helbing & Molnár 1995: 1.3).
        max_accel: cap on the acceleration, m/s^2 (an implementation bound).
        min_wall_distance: the safety projection keeps centres this far from obstacles, m.
        person_radius: a person's disc, m; the robot's disc is compared against it.
        dt: integration step, s (also the knot spacing of the replayed trajectory).
        waypoint_radius: a waypoint counts as passed within this distance, m.
        arrive_radius: the anchor is reached within this distance; the pause starts, m.
        slow_radius: within this distance of the anchor the desired speed falls linearly, m.
        sight_interval: this often, a person who cannot see their waypoint (pushed off the route)
            is routed again from where they stand, s.
        stuck_time: a person who moves less than ``stuck_distance`` in this long picks a new anchor, s.
        stuck_distance: see ``stuck_time``, m.
        num_anchors, anchor_seed, clearance, keep_out, spacing: the route network
            (:class:`bench.replay.CrowdSpec`).
    """

    pause_range: tuple[float, float] = param((0.0, 5.5), 0.0, 1e4, "pause at each anchor, s")
    speed_mean: float = param(1.5, hi=10.0, above=0.0, doc="mean desired walking speed, m/s")
    speed_sd: float = param(0.26, 0.0, 10.0, "spread of the desired speeds, m/s")
    speed_range: tuple[float, float] = param(
        (0.85, 2.15), hi=10.0, above=0.0, doc="desired speeds clipped to this, m/s"
    )
    tau: float = param(0.35, hi=100.0, above=0.0, doc="relaxation time of the driving force, s")
    strength: float = param(4.5, 0.0, 1e4, "A of the interaction between people, m/s^2")
    gamma: float = param(0.35, hi=100.0, above=0.0, doc="gamma of the interaction range")
    lam: float = param(2.0, 0.0, 100.0, "lambda: weight of the relative velocity")
    n: float = param(2.0, 0.0, 100.0, "n: angular decay of the deceleration term")
    n_prime: float = param(3.0, 0.0, 100.0, "n': angular decay of the turning term")
    body_strength: float = param(25.0, 0.0, 1e4, "A' of the body repulsion, m/s^2")
    body_range: float = param(0.08, hi=10.0, above=0.0, doc="B' of the body repulsion, m")
    wall_strength: float = param(0.3, 0.0, 1e4, "U0 of the wall potential, m^2/s^2")
    wall_range: float = param(0.13, hi=10.0, above=0.0, doc="R of the wall potential, m")
    wall_body_strength: float = param(0.5, 0.0, 1e4, "A' of the body repulsion from walls, m/s^2")
    wall_brake: float = param(1.0, 0.0, 100.0, "weight of the braking of approaches to obstacles (0: off)")
    max_speed_factor: float = param(1.3, 1.0, 10.0, "top speed over desired speed")
    max_accel: float = param(5.0, hi=1e3, above=0.0, doc="cap on the acceleration, m/s^2")
    min_wall_distance: float = param(0.35, 0.0, 10.0, "the safety projection keeps centres this far from obstacles, m")
    person_radius: float = param(0.3, 0.0, 10.0, "disc radius of a person, m")
    dt: float = param(0.1, hi=0.2, above=0.0, doc="integration step (explicit: at most 0.2), s")
    waypoint_radius: float = param(0.3, hi=100.0, above=0.0, doc="a waypoint counts as passed this close, m")
    arrive_radius: float = param(0.5, hi=100.0, above=0.0, doc="an anchor counts as reached this close, m")
    slow_radius: float = param(1.2, hi=100.0, above=0.0, doc="people slow down on this last distance to an anchor, m")
    sight_interval: float = param(1.0, hi=1e4, above=0.0, doc="how often people check their waypoint is in sight, s")
    stuck_time: float = param(10.0, hi=1e6, above=0.0, doc="blocked this long, a person is routed again, s")
    stuck_distance: float = param(0.5, 0.0, 100.0, "... when they moved less than this meanwhile, m")


# ---------------------------------------------------------------------- the map's wall field


class _WallField:
    """Distance to the nearest obstacle and its gradient, bilinear on the map's distance field."""

    def __init__(self, occ: OccupancyMap) -> None:
        dist = np.asarray(occ.distance_field_m, dtype=np.float64)
        d_row, d_col = np.gradient(dist)
        res = occ.resolution
        stack = np.stack([dist, d_col / res, -d_row / res], axis=-1)  # (H, W, 3): d, dd/dx, dd/dy
        self.h, self.w = dist.shape
        self.table = stack.reshape(-1, 3)
        self.res = res
        self.origin = occ.origin

    def sample(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``d (N,)`` metres and ``grad (N, 2)`` at the points ``xy (N, 2)`` (clamped to the map)."""
        gx = np.minimum(np.maximum((xy[:, 0] - self.origin[0]) / self.res - 0.5, 0.0), self.w - 1.000001)
        gy = np.minimum(np.maximum(self.h - 0.5 - (xy[:, 1] - self.origin[1]) / self.res, 0.0), self.h - 1.000001)
        c0 = gx.astype(np.int64)
        r0 = gy.astype(np.int64)
        fx = (gx - c0)[:, None]
        fy = (gy - r0)[:, None]
        i = r0 * self.w + c0
        s = self.table
        top = s[i] + fx * (s[i + 1] - s[i])
        bottom = s[i + self.w] + fx * (s[i + self.w + 1] - s[i + self.w])
        out = top + fy * (bottom - top)
        return out[:, 0], out[:, 1:]


_FIELDS: OrderedDict[tuple[object, ...], _WallField] = OrderedDict()
_FIELDS_LOCK = threading.Lock()


def _wall_field(occ: OccupancyMap) -> _WallField:
    """The :class:`_WallField` of a map, memoised (it belongs to the map, not to a crowd)."""
    digest = hashlib.blake2b(np.packbits(occ.free).tobytes(), digest_size=16).hexdigest()
    key = (digest, occ.shape, occ.resolution, occ.origin)
    with _FIELDS_LOCK:
        if key in _FIELDS:
            _FIELDS.move_to_end(key)
            return _FIELDS[key]
    field = _WallField(occ)
    with _FIELDS_LOCK:
        _FIELDS[key] = field
        while len(_FIELDS) > 8:
            _FIELDS.popitem(last=False)
    return field


# ---------------------------------------------------------------------- the simulation


def desired_speeds(spec: SocialForceSpec, seed: int, rngs: list[np.random.Generator] | None = None) -> np.ndarray:
    """``(num_people,)`` desired speeds of a crowd, m/s: normal ``(speed_mean, speed_sd)`` clipped to
    ``speed_range``; person ``i`` draws first from ``default_rng([seed, 2, i])``."""
    gens = rngs if rngs is not None else [np.random.default_rng([int(seed), 2, i]) for i in range(spec.num_people)]
    speeds = np.array([r.normal(spec.speed_mean, spec.speed_sd) for r in gens], dtype=np.float64).reshape(-1)
    return np.clip(speeds, *spec.speed_range)


class _Walkers:
    """State and integration of one social-force crowd (``N`` people, optionally one robot)."""

    def __init__(self, occ: OccupancyMap, network: RouteNetwork | None, spec: SocialForceSpec, seed: int) -> None:
        self.spec = spec
        self.field = _wall_field(occ)
        n = spec.num_people
        if network is None:
            if n:
                raise ValueError("a crowd with people needs a route network")
            self.x = np.zeros((0, 2))
            self.t, self.steps = 0.0, 0
            return
        self.network = network
        count = network.anchors.shape[0]
        self.rngs = [np.random.default_rng([int(seed), 2, person]) for person in range(n)]
        self.v0 = desired_speeds(spec, seed, self.rngs)
        self.vmax = spec.max_speed_factor * self.v0
        # distinct first anchors (two people on one spot would have no direction between them)
        order = np.random.default_rng([int(seed), 3]).permutation(count)
        first = np.resize(order, n)
        self.x = network.anchors[first].astype(np.float64)
        if n > count:  # more people than anchors: spread the extra ones around their anchor
            extra = np.arange(n) >= count
            angle = 2.0 * math.pi * np.arange(n)[extra] / max(1, n - count)
            self.x[extra] += 0.2 * np.column_stack([np.cos(angle), np.sin(angle)])
        self.v = np.zeros((n, 2))
        self.here = first.astype(np.int64)  # anchor the current leg started from (or was routed from)
        self.dest = first.astype(np.int64)  # anchor the current leg walks to
        self.routes: list[np.ndarray] = [np.zeros((1, 2))] * n
        self.k = np.zeros(n, dtype=np.int64)  # index of the waypoint walked to
        self.target = self.x.copy()
        self.last = np.ones(n, dtype=bool)  # walking to the leg's final waypoint (the anchor)
        self.pause_end = np.full(n, -math.inf)
        self.pausing = np.zeros(n, dtype=bool)
        self.check_x = self.x.copy()
        self.check_t = np.zeros(n)
        self.steps = 0
        self.t = 0.0
        self._apart = np.eye(n) * 1e6
        self._apart_robot = np.hstack([self._apart, np.zeros((n, 1))])
        self._reach = np.full(n, 2.0 * spec.person_radius)
        self._wall_d, self._wall_g = self.field.sample(self.x)
        self.projections = 0
        self.hard_turns = 0
        self._sight_steps = max(1, int(round(spec.sight_interval / spec.dt)))
        for i in range(n):
            self._new_leg(i)

    # -------------------------------------------------------------- legs and waypoints
    def _next_anchor(self, i: int, avoid: int) -> int:
        count = self.network.anchors.shape[0]
        nxt = int(self.rngs[i].integers(count - 1))
        return nxt + int(nxt >= avoid)  # any other anchor

    def _set_route(self, i: int, route: np.ndarray) -> None:
        self.routes[i] = route
        self.k[i] = 1 if route.shape[0] > 1 else 0
        self.target[i] = route[self.k[i]]
        self.last[i] = self.k[i] == route.shape[0] - 1
        self.check_x[i] = self.x[i]
        self.check_t[i] = self.t

    def _new_leg(self, i: int) -> None:
        """Walk from the anchor just reached to a new one."""
        start = int(self.dest[i])
        nxt = self._next_anchor(i, start)
        self.here[i], self.dest[i] = start, nxt
        self.pausing[i] = False
        self._set_route(i, self.network.route(start, nxt))

    def _visible(self, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
        """``(K,)`` whether the segments ``a[k] -> b[k]`` keep ``radius`` from obstacles (sampled
        every 0.2 m or less on the wall field)."""
        length = np.sqrt(((b - a) ** 2).sum(axis=1))
        count = max(int(np.ceil(length.max() / 0.2)) + 1, 2) if length.size else 2
        f = np.linspace(0.0, 1.0, count)
        pts = a[:, None, :] + f[None, :, None] * (b - a)[:, None, :]
        d, _ = self.field.sample(pts.reshape(-1, 2))
        return np.asarray((d.reshape(a.shape[0], count) >= radius).all(axis=1))

    def _reroute(self, i: int, new_anchor: bool) -> None:
        """Route from where the person stands to their anchor (``new_anchor``: to a new one)."""
        router = self.network.router
        nxt = self._next_anchor(i, int(self.dest[i])) if new_anchor else int(self.dest[i])
        goal = self.network.anchor_nodes[nxt]
        hops = router.hops_to(goal)
        x_min, _, _, y_max = router.occ.bounds_m
        col = (self.x[i, 0] - x_min) / router.spacing - 0.5
        row = (y_max - self.x[i, 1]) / router.spacing - 0.5
        rows, cols = hops.shape
        r0, c0 = int(round(row)), int(round(col))
        near = [
            (r, c)
            for r in range(max(r0 - 4, 0), min(r0 + 5, rows))
            for c in range(max(c0 - 4, 0), min(c0 + 5, cols))
            if hops[r, c] >= 0
        ]
        self.dest[i] = nxt
        self.check_x[i] = self.x[i]
        self.check_t[i] = self.t
        if not near:  # nowhere to go from here: stand (the next check tries again)
            return
        pts = np.array([router.nodes[n] for n in near])
        order = np.argsort(np.hypot(*(pts - self.x[i]).T), kind="stable")
        seen = self._visible(np.repeat(self.x[i][None], order.size, 0), pts[order], self.spec.person_radius - 0.05)
        pick = int(order[int(np.argmax(seen))]) if seen.any() else int(order[0])
        path = router.route(near[pick], goal)
        self._set_route(i, np.vstack([self.x[i][None], path]))

    def _events(self) -> None:
        """Waypoints passed, anchors reached, pauses over, people stuck (after a step)."""
        spec = self.spec
        to = self.target - self.x
        gap = np.sqrt(to[:, 0] ** 2 + to[:, 1] ** 2)
        passed = ~self.last & (gap < spec.waypoint_radius)
        if passed.any():
            for i in np.flatnonzero(passed):
                self.k[i] += 1
                self.target[i] = self.routes[i][self.k[i]]
                self.last[i] = self.k[i] == self.routes[i].shape[0] - 1
                gap[i] = math.hypot(*(self.target[i] - self.x[i]))
        arrived = self.last & ~self.pausing & (gap < spec.arrive_radius)
        if arrived.any():
            for i in np.flatnonzero(arrived):
                self.pausing[i] = True
                self.pause_end[i] = self.t + float(self.rngs[i].uniform(*spec.pause_range))
        over = self.pausing & (self.t >= self.pause_end)
        if over.any():
            for i in np.flatnonzero(over):
                self._new_leg(int(i))
        if self.steps % self._sight_steps == 0:
            walking = np.flatnonzero(~self.pausing)
            if walking.size:
                # the waypoint after the target is in sight with room to pass: head there
                ahead = walking[~self.last[walking]]
                if ahead.size:
                    after = np.array([self.routes[i][self.k[i] + 1] for i in ahead])
                    for i in ahead[self._visible(self.x[ahead], after, spec.person_radius)]:
                        self.k[i] += 1
                        self.target[i] = self.routes[i][self.k[i]]
                        self.last[i] = self.k[i] == self.routes[i].shape[0] - 1
                # lost sight of the waypoint (pushed off the route): route again from here
                seen = self._visible(self.x[walking], self.target[walking], 0.05)
                for i in walking[~seen]:
                    self._reroute(int(i), new_anchor=False)
        due = self.t - self.check_t >= spec.stuck_time
        if due.any():
            moved = np.hypot(*(self.x - self.check_x).T)
            for i in np.flatnonzero(due):
                if not self.pausing[i] and moved[i] < spec.stuck_distance:
                    self._reroute(int(i), new_anchor=True)
                else:
                    self.check_x[i], self.check_t[i] = self.x[i], self.t

    # -------------------------------------------------------------- forces
    def _interaction(
        self,
        ox: np.ndarray,
        oy: np.ndarray,
        ovx: np.ndarray,
        ovy: np.ndarray,
        reach: np.ndarray,
        shrink: np.ndarray | float,
        apart: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Sum over ``j`` of the forces of the others (positions ``ox, oy``, velocities ``ovx, ovy``,
        ``(M,)`` each) on every person ``i``: Moussaïd et al.'s ``f_ij`` and the body repulsion of
        Helbing, Farkas & Vicsek; ``(N,)`` x and y components. ``apart (N, M)`` is added to the
        distances (huge on the diagonal: nobody pushes themself)."""
        spec = self.spec
        x, v = self.x, self.v
        dx = ox[None, :] - x[:, None, 0]  # (N, M), from i to j
        dy = oy[None, :] - x[:, None, 1]
        dist = np.sqrt(dx * dx + dy * dy)
        inv = 1.0 / np.maximum(dist, 1e-9)
        ex = dx * inv
        ey = dy * inv
        dist += apart
        qx = spec.lam * (v[:, None, 0] - ovx[None, :]) + ex
        qy = spec.lam * (v[:, None, 1] - ovy[None, :]) + ey
        q = np.sqrt(qx * qx + qy * qy)
        q = np.maximum(q, 1e-9, out=q)
        tx = qx / q
        ty = qy / q
        b = spec.gamma * q
        cross = tx * ey - ty * ex  # > 0: j lies to the left of t
        bt = b * np.arctan2(np.abs(cross), tx * ex + ty * ey)  # B theta
        base = -(np.maximum(dist - shrink, 0.0) / b)
        along = -spec.strength * np.exp(base - (spec.n_prime * bt) ** 2)
        turn = np.copysign(spec.strength, cross + 0.0) * np.exp(base - (spec.n * bt) ** 2)  # j left: turn right
        body = -spec.body_strength * np.exp((reach - dist) / spec.body_range)
        fx = along * tx + turn * ty + body * ex  # right normal of t: (t_y, -t_x)
        fy = along * ty - turn * tx + body * ey
        return fx.sum(axis=1), fy.sum(axis=1)

    def step(self, robot: tuple[np.ndarray, np.ndarray, float] | None = None) -> None:
        """Advance by ``dt``; ``robot = (xy (2,), velocity (2,), radius)`` is one more person to avoid."""
        spec = self.spec
        dt = spec.dt
        if self.x.shape[0] == 0:
            self.steps += 1
            self.t = self.steps * dt
            return
        x, v = self.x, self.v
        # driving force towards the waypoint (slowing down on the last metre to the anchor)
        to = self.target - x
        gap = np.sqrt(to[:, 0] ** 2 + to[:, 1] ** 2)
        want = self.v0 * np.where(self.last, np.minimum(1.0, gap / spec.slow_radius), 1.0)
        want = np.where(self.pausing, 0.0, want) / np.maximum(gap, 1e-9)
        ax = (want * to[:, 0] - v[:, 0]) / spec.tau
        ay = (want * to[:, 1] - v[:, 1]) / spec.tau
        # other people (and the robot)
        if robot is None:
            fx, fy = self._interaction(x[:, 0], x[:, 1], v[:, 0], v[:, 1], self._reach, 0.0, self._apart)
        else:
            grow = max(float(robot[2]) - spec.person_radius, 0.0)
            fx, fy = self._interaction(
                np.append(x[:, 0], robot[0][0]),
                np.append(x[:, 1], robot[0][1]),
                np.append(v[:, 0], robot[1][0]),
                np.append(v[:, 1], robot[1][1]),
                np.append(self._reach, self._reach[0] + grow),
                np.append(np.zeros(x.shape[0]), grow),
                self._apart_robot,
            )
        ax += fx
        ay += fy
        # walls
        wall = (spec.wall_strength / spec.wall_range) * np.exp(-self._wall_d / spec.wall_range)
        wall += spec.wall_body_strength * np.exp((spec.person_radius - self._wall_d) / spec.body_range)
        ax += wall * self._wall_g[:, 0]
        ay += wall * self._wall_g[:, 1]
        if spec.wall_brake > 0:
            # braking of the approach to the nearest obstacle: the deceleration that would end the
            # approach (velocity along the field's gradient) at min_wall_distance, times wall_brake
            g = self._wall_g
            gn = np.maximum(np.sqrt(g[:, 0] ** 2 + g[:, 1] ** 2), 1e-9)
            nx, ny = g[:, 0] / gn, g[:, 1] / gn
            vn = np.minimum(v[:, 0] * nx + v[:, 1] * ny, 0.0)
            room = np.maximum(self._wall_d - spec.min_wall_distance, 0.02)
            brake = np.where(room < 1.5, spec.wall_brake * vn * vn / (2.0 * room), 0.0)
            ax += brake * nx
            ay += brake * ny
        # bounded acceleration and speed
        mag = np.sqrt(ax * ax + ay * ay)
        cap = np.minimum(1.0, spec.max_accel / np.maximum(mag, 1e-12)) * dt
        vx = v[:, 0] + cap * ax
        vy = v[:, 1] + cap * ay
        speed = np.sqrt(vx * vx + vy * vy)
        lim = np.minimum(1.0, self.vmax / np.maximum(speed, 1e-12)) * dt
        new = np.empty_like(x)
        new[:, 0] = x[:, 0] + lim * vx
        new[:, 1] = x[:, 1] + lim * vy
        new = self._keep_clear(new)
        self.v = (new - x) / dt  # the velocity the replayed positions show
        self.x = new
        self.steps += 1
        self.t = self.steps * dt
        self._events()

    def _keep_clear(self, x: np.ndarray) -> np.ndarray:
        """Keep every centre ``min_wall_distance`` from obstacles, within the acceleration bound
        where possible. Samples the wall field for the next step.

        A step that would end too close first has its velocity changed, by at most
        ``max_accel * dt`` from the last one, to end clear (linearised on the field's gradient);
        where that is not enough the end point is moved out along the gradient, or, failing
        that, the person stays where they were (which was clear). :attr:`projections` counts
        the moved end points (the only steps whose acceleration can exceed ``max_accel``).
        """
        spec = self.spec
        need = spec.min_wall_distance
        d, g = self.field.sample(x)
        low = d < need
        if low.any():
            dt = spec.dt
            idx = np.flatnonzero(low)
            old = self.x[idx]
            y = x[idx].copy()
            dy, gy = d[idx], g[idx]
            # 1. velocity change within the bound: w = v_new - v_old with n . (x_old + v_new dt) clear
            norm = np.maximum(np.sqrt(gy[:, 0] ** 2 + gy[:, 1] ** 2), 1e-9)
            nrm = gy / norm[:, None]
            v_old = self.v[idx]
            w0 = (y - old) / dt - v_old + ((need - dy + 1e-3) / dt)[:, None] * nrm
            budget = spec.max_accel * dt
            m = np.einsum("ij,ij->i", w0, nrm)  # the normal change wanted
            tang = w0 - m[:, None] * nrm
            t_len = np.sqrt(tang[:, 0] ** 2 + tang[:, 1] ** 2)
            keep = np.sqrt(np.maximum(budget**2 - m**2, 0.0))
            scale = np.where(t_len > keep, keep / np.maximum(t_len, 1e-12), 1.0)
            w = np.where((m <= budget)[:, None], m[:, None] * nrm + scale[:, None] * tang, w0)
            self.hard_turns += int((m > budget).sum())
            y = old + dt * (v_old + w)
            dy, gy = self.field.sample(y)
            # 2. move the end point out along the gradient
            moved = dy < need
            if moved.any():
                self.projections += int(moved.sum())
                for _ in range(3):
                    short = dy < need
                    if not short.any():
                        break
                    norm = np.sqrt(gy[:, 0] ** 2 + gy[:, 1] ** 2)
                    push = np.where(norm > 1e-6, (need - dy + 1e-3) / np.maximum(norm, 1e-6) ** 2, 0.0)
                    y[short] += (push[:, None] * gy)[short]
                    dy, gy = self.field.sample(y)
                bad = dy < need - 1e-6
                y[bad] = old[bad]  # 3. stay
            x = x.copy()
            x[idx] = y
            d, g = self.field.sample(x)
        self._wall_d, self._wall_g = d, g
        return x


# ---------------------------------------------------------------------- the two crowds


def _check_spec(spec: SocialForceSpec) -> None:
    if not isinstance(spec, SocialForceSpec):
        raise TypeError(f"spec must be a SocialForceSpec, got {type(spec).__name__}")


def social_force_crowd(occ: OccupancyMap, network: RouteNetwork, spec: SocialForceSpec, seed: int) -> TrajectoryCrowd:
    """Simulate a non-reactive social-force crowd for ``spec.duration`` and return it for replay.

    Args:
        occ: the map (its distance field gives the wall force).
        network: the anchors and routes (:func:`bench.routes.route_network`).
        spec: see :class:`SocialForceSpec`.
        seed: the crowd is a pure function of ``(occ, network, spec, seed)``.

    Returns:
        A :class:`TrajectoryCrowd` with ids ``0..num_people-1``, present on ``[0, duration]``,
        one knot every ``spec.dt`` (the last one at ``duration``).
    """
    _check_spec(spec)
    n = spec.num_people
    if n == 0:
        return TrajectoryCrowd([], [])
    walkers = _Walkers(occ, network, spec, seed)
    steps = int(math.ceil(spec.duration / spec.dt - 1e-9))
    xy = np.empty((steps + 1, n, 2))
    xy[0] = walkers.x
    for k in range(1, steps + 1):
        walkers.step()
        xy[k] = walkers.x
    times = np.minimum(np.arange(steps + 1) * spec.dt, spec.duration)
    if times[-1] < spec.duration:  # duration not a multiple of dt: hold the last position
        times[-1] = spec.duration
    return TrajectoryCrowd(np.arange(n), [(times, xy[:, i]) for i in range(n)])


class ReactiveCrowd:
    """A social-force crowd that sees the robot: it is stepped forward as later times are asked for.

    The robot is one more person to the others (Moussaïd et al.'s interaction with the robot's
    disc: the distance is measured to its edge, as to a person of ``person_radius``); its velocity
    is the difference of the last two observed positions. ``positions(t)`` advances the
    simulation to ``t`` (in steps of ``spec.dt``, with the latest observed robot) and interpolates
    between the two steps around ``t``; earlier times are answered from the kept history. Without
    any ``observe_robot`` call it is the non-reactive crowd of the same seed.

    Args:
        occ, network, spec, seed: as :func:`social_force_crowd`.
    """

    def __init__(self, occ: OccupancyMap, network: RouteNetwork | None, spec: SocialForceSpec, seed: int) -> None:
        _check_spec(spec)
        self.spec = spec
        self._walkers = _Walkers(occ, network, spec, seed)
        self._history = [self._walkers.x.copy()]
        self._ids = np.arange(spec.num_people, dtype=np.int64)
        self._robot: tuple[np.ndarray, np.ndarray, float] | None = None
        self._robot_t = -math.inf
        self._robot_xy = np.zeros(2)

    def __len__(self) -> int:
        return int(self._ids.size)

    @property
    def ids(self) -> np.ndarray:
        """``(M,)`` int64 ids."""
        return self._ids.copy()

    @property
    def time_span(self) -> tuple[float, float]:
        """``(0, duration)`` (``(0, 0)`` when empty)."""
        return (0.0, float(self.spec.duration)) if self._ids.size else (0.0, 0.0)

    @property
    def simulated_until(self) -> float:
        """Seconds simulated so far."""
        return self._walkers.t

    def observe_robot(self, t: float, xy: np.ndarray, radius: float) -> None:
        """The robot is at ``xy`` (metres) at time ``t``; people avoid a disc of ``radius`` there
        from now on (until the next observation)."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1)[:2]
        if not np.isfinite(p).all():
            raise ValueError(f"robot position must be finite, got {xy!r}")
        vel = np.zeros(2)
        if self._robot is not None and t > self._robot_t:
            vel = (p - self._robot_xy) / (t - self._robot_t)
        elif self._robot is not None:
            vel = self._robot[1]
        self._robot = (p.copy(), vel, float(radius))
        self._robot_t, self._robot_xy = float(t), p.copy()

    def _advance(self, t: float) -> None:
        w = self._walkers
        end = min(float(t), self.spec.duration)
        while w.t < end - 1e-12:
            w.step(self._robot)
            self._history.append(w.x.copy())

    def positions(self, t: float) -> np.ndarray:
        """``(M, 3)`` float64 ``[id, x_m, y_m]`` at time ``t`` (empty outside ``[0, duration]``)."""
        t = float(t)
        if self._ids.size == 0 or t < 0.0 or t > self.spec.duration + 1e-9:
            return np.zeros((0, 3))
        self._advance(t)
        dt = self.spec.dt
        k = min(int(math.floor(t / dt + 1e-9)), len(self._history) - 1)
        frac = min(max(t / dt - k, 0.0), 1.0)
        a = self._history[k]
        b = self._history[min(k + 1, len(self._history) - 1)]
        out = np.empty((self._ids.size, 3))
        out[:, 0] = self._ids
        out[:, 1:] = a + frac * (b - a)
        return out

    def appearances(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Everyone appears at t = 0: ``(ids, times, xy)`` of those with ``t0 < 0 <= t1``."""
        if self._ids.size and t0 < 0.0 <= t1:
            return self._ids.copy(), np.zeros(self._ids.size), self._history[0].copy()
        return np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2))

    def appears_near(self, t: float, xy: np.ndarray, radius: float = 1.0, since: float | None = None) -> np.ndarray:
        """Ids that appeared in ``(since, t]`` within ``radius`` of ``xy`` (see
        :meth:`bench.recorded.TrajectoryCrowd.appears_near`)."""
        ids, _, where = self.appearances(t - 0.2 if since is None else since, t)
        near = np.hypot(*(where - np.asarray(xy, dtype=np.float64).reshape(2)).T) <= radius
        return ids[near]
