"""The replay crowds (``replay1/2/3``): people walking the route network at constant speeds.

People walk at their own constant speed (0.5-1.4 m/s) along the polyline routes of
:mod:`bench.routes`, through each other, starting, stopping and turning instantly, and pause
briefly at each anchor; they never react to the robot. The seed picks, per person, the first
anchor, the sequence of anchors, the speed and the pauses; person ``i`` depends only on
``(seed, i)`` and the map, so a denser crowd adds people to a lighter one with the same seed.
These were the ``dynamic1/2/3`` crowds before the social force model (bit-identical for the same
seed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.recorded import TrajectoryCrowd
from bench.routes import route_network
from bench.routespec import RouteSpec
from plugin.params import param
from plugin.world.occupancy import OccupancyMap


@dataclass(frozen=True)
class CrowdSpec(RouteSpec):
    """Parameters of the built-in replay crowd: :class:`bench.routespec.RouteSpec` (size, duration,
    pauses, route network) plus

    Attributes:
        speed_range: each person's walking speed is uniform in this range, m/s.
    """

    speed_range: tuple[float, float] = param((0.5, 1.4), hi=10.0, above=0.0, doc="walking speeds, m/s")


def synthetic_crowd(
    occ: OccupancyMap,
    spec: CrowdSpec,
    seed: int,
    keep_clear: np.ndarray | None = None,
) -> TrajectoryCrowd:
    """People walking between random anchors of free space along collision-free routes.

    The anchors and routes (:func:`route_network`) belong to the map; ``seed`` decides where each
    person starts, which anchors they walk to, their speed and their pauses.

    Args:
        occ: the map.
        spec: see :class:`CrowdSpec`.
        seed: the crowd is a pure function of ``(occ, spec, seed, keep_clear)``; person ``i``
            depends only on ``(seed, i)`` beyond the shared anchors.
        keep_clear: ``(P, 2)`` metres (the robot's start and goal): no anchor within
            ``spec.keep_out`` of them, so nobody stands there at t = 0.

    Returns:
        A :class:`TrajectoryCrowd` with ids ``0..num_people-1``, present on ``[0, duration]``.

    Raises:
        ValueError: the map has too little free space for the anchors.
    """
    if spec.num_people == 0:
        return TrajectoryCrowd([], [])
    network = route_network(occ, spec, keep_clear)
    count = network.anchors.shape[0]
    tracks = []
    for person in range(spec.num_people):
        rng = np.random.default_rng([int(seed), 1, person])
        speed = float(rng.uniform(*spec.speed_range))
        here = int(rng.integers(count))
        times = [0.0]
        points = [network.anchors[here]]
        t = 0.0
        while t < spec.duration:
            nxt = int(rng.integers(count - 1))
            nxt += nxt >= here  # any other anchor
            path = network.route(here, nxt)
            leg_times = t + np.cumsum(np.hypot(*np.diff(path, axis=0).T)) / speed
            times.extend(leg_times.tolist())
            points.extend(path[1:])
            t = float(leg_times[-1]) if leg_times.size else t
            pause = float(rng.uniform(*spec.pause_range))
            if pause > 0:
                t += pause
                times.append(t)
                points.append(path[-1])
            here = nxt
        tracks.append(_cut(np.array(times), np.array(points), spec.duration))
    return TrajectoryCrowd(np.arange(spec.num_people), tracks)


def _cut(times: np.ndarray, xy: np.ndarray, end: float) -> tuple[np.ndarray, np.ndarray]:
    """The track up to time ``end`` (with an interpolated last knot at ``end``)."""
    k = int(np.searchsorted(times, end, side="right"))
    if k >= times.size:
        return times, xy
    t0, t1 = times[k - 1], times[k]
    f = 0.0 if t1 == t0 else (end - t0) / (t1 - t0)
    last = xy[k - 1] + f * (xy[k] - xy[k - 1])
    return np.append(times[:k], end), np.vstack([xy[:k], last])
