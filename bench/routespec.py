"""The route-network and episode fields every built-in crowd shares (:class:`RouteSpec`).

:class:`bench.replay.CrowdSpec` (the replay crowds) and :class:`bench.pedestrians.SocialForceSpec`
(the social-force crowds) extend it, so the same values give the same anchors and routes to both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plugin.params import as_pairs, param, validate

__all__ = ["RouteSpec"]


@dataclass(frozen=True)
class RouteSpec:
    """Crowd size, duration, pauses and the route network people walk on.

    Attributes:
        num_people: number of pedestrians (an integer >= 0).
        duration: seconds of motion generated; nobody is present after it, s.
        pause_range: pause at each anchor, uniform in this range, s.
        num_anchors: anchor points of free space people walk between.
        anchor_seed: seed of the anchor draw (the anchors belong to the map, not to a run).
        clearance: obstacle clearance of routes (about a person's radius plus margin), m.
        keep_out: anchors stay this far from the robot's start and goal, m.
        spacing: coarse grid spacing of the route search, m.
    """

    num_people: int
    duration: float = param(730.0, hi=1e6, above=0.0, doc="seconds of motion generated, s")
    pause_range: tuple[float, float] = param((0.0, 2.0), 0.0, 1e4, "pause at each anchor, s")
    num_anchors: int = param(32, 2, 100_000, "anchor points of free space people walk between")
    anchor_seed: int = param(0, 0, None, "seed of the anchor draw")
    clearance: float = param(0.4, 0.0, 10.0, "obstacle clearance of routes, m")
    keep_out: float = param(1.5, 0.0, 1e4, "anchors stay this far from the robot's start and goal, m")
    spacing: float = param(0.25, hi=100.0, above=0.0, doc="coarse grid spacing of the route search, m")

    def __post_init__(self) -> None:
        n = self.num_people
        if not (isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 0):
            raise ValueError(f"{type(self).__name__}.num_people must be an integer >= 0, got {n!r}")
        as_pairs(self)
        validate(self)
