"""The paper's benchmark worlds: Map-1/2/3 at any size, and :class:`Scenario` (map, start, goal).

Maps (paper Sec. V): ``map1`` grid-arranged rectangular blocks (a warehouse), ``map2`` scattered
circular obstacles (a mall), ``map3`` blocks and circles (urban). The geometry is defined in
fractions of the map side (``(x, y)`` = (column, row) fractions, row 0 at the top, as the grid),
so every size (300 px base; 500, 600, 700 px in the paper) has the same structure. Resolution
0.054 m/px: a 300 px map is 16.2 m. The start is near the lower-left corner (heading towards the
goal), the goal near the upper-right corner; every passage between obstacles (or an obstacle and
the map border) is at least 1.3 m wide at 300 px (Map-1's aisles: 1.9-2.3 m) and proportionally
wider at larger sizes (the robot's disc is 0.64 m wide).

Maps of your own: :mod:`bench.filemaps`. Crowds on any scenario: :mod:`bench.crowds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from plugin.world.occupancy import DEFAULT_RESOLUTION, OccupancyMap

#: Map sizes of the paper's experiments, pixels per side.
MAP_SIZES = (300, 500, 600, 700)
#: Base size the geometry was designed at.
BASE_SIZE = 300


@dataclass(frozen=True)
class Rect:
    """Axis-aligned block, in fractions of the map side: columns ``[x0, x1)``, rows ``[y0, y1)``."""

    x0: float
    y0: float
    x1: float
    y1: float


@dataclass(frozen=True)
class Circle:
    """Disc centred at ``(cx, cy)`` with radius ``r``, in fractions of the map side."""

    cx: float
    cy: float
    r: float


Obstacle = Rect | Circle

_START_FRAC = (0.06, 0.94)  # lower-left (row fraction 0.94 is near the bottom)
_GOAL_FRAC = (0.94, 0.06)  # upper-right

_MAP1 = tuple(  # warehouse: 4 x 3 shelves, aisles and cross aisles 0.13 wide (2.1 m at 300 px)
    Rect(x0, y0, x0 + 0.08, y0 + 0.16) for y0 in (0.12, 0.41, 0.70) for x0 in (0.13, 0.34, 0.55, 0.76)
)
_MAP2 = (  # mall: scattered round obstacles (kiosks, fountains, pillars)
    Circle(0.22, 0.20, 0.06),
    Circle(0.50, 0.16, 0.05),
    Circle(0.76, 0.28, 0.06),
    Circle(0.36, 0.40, 0.065),
    Circle(0.62, 0.50, 0.07),
    Circle(0.86, 0.54, 0.045),
    Circle(0.13, 0.58, 0.05),
    Circle(0.40, 0.68, 0.06),
    Circle(0.72, 0.76, 0.055),
    Circle(0.24, 0.84, 0.045),
    Circle(0.54, 0.86, 0.045),
    Circle(0.88, 0.86, 0.04),
)
_MAP3 = (  # urban: four buildings around crossing streets, round obstacles in the open spaces
    Rect(0.12, 0.12, 0.36, 0.32),
    Rect(0.54, 0.10, 0.80, 0.30),
    Rect(0.12, 0.54, 0.30, 0.80),
    Rect(0.60, 0.56, 0.84, 0.80),
    Circle(0.45, 0.44, 0.05),
    Circle(0.89, 0.44, 0.03),
    Circle(0.42, 0.86, 0.04),
    Circle(0.48, 0.66, 0.035),
    Circle(0.22, 0.43, 0.02),
)
_MAPS: dict[str, tuple[Obstacle, ...]] = {"map1": _MAP1, "map2": _MAP2, "map3": _MAP3}

#: Names accepted by :func:`make_scenario` (``Map-1``, ``map_1``, ... are accepted too).
SCENARIO_MAPS = tuple(_MAPS)


def normalise_name(name: str, valid: tuple[str, ...] | list[str], what: str) -> str:
    """``name`` lower-cased without ``-``, ``_`` and spaces; ``ValueError`` naming the valid ones if
    it is none of ``valid`` (``what`` names the kind of name)."""
    key = str(name).lower().replace("-", "").replace("_", "").replace(" ", "")
    if key not in valid:
        raise ValueError(f"unknown {what} {name!r}; valid: {', '.join(valid)}")
    return key


def rasterise(obstacles: tuple[Obstacle, ...], size: int) -> np.ndarray:
    """``(size, size)`` bool free grid of the obstacles (a cell is blocked when its centre is inside one)."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 8:
        raise ValueError(f"size must be an integer >= 8 pixels, got {size!r}")
    centre = (np.arange(size) + 0.5) / size  # cell centres, in fractions
    cx, cy = np.meshgrid(centre, centre)  # cx[r, c] = column fraction, cy = row fraction
    free = np.ones((size, size), dtype=bool)
    for ob in obstacles:
        if isinstance(ob, Rect):
            free &= ~((cx >= ob.x0) & (cx < ob.x1) & (cy >= ob.y0) & (cy < ob.y1))
        else:
            free &= (cx - ob.cx) ** 2 + (cy - ob.cy) ** 2 > ob.r**2
    return free


@dataclass(frozen=True)
class Scenario:
    """One benchmark world: everything a script needs to run a planner, in one object.

    ``sc = make_scenario("map1")`` (or :func:`file_scenario` for a map file of your own) gives
    ``sc.map``, ``sc.start_pose`` and ``sc.goal_xy``; ``occ, start, goal = sc.parts()`` unpacks them::

        planner = plugin.make_planner("risk_rrt", sc.map, rng=0)
        planner.reset(sc.start_pose, sc.goal_xy)
        crowd = make_crowd("dynamic1", sc, seed=0)

    Attributes:
        name: ``map1`` / ``map2`` / ``map3``, or a file map's name.
        size: pixels per side (a file map: its width in cells).
        map: the occupancy map (built-in maps: origin (0, 0), resolution as requested).
        start_pose: ``(3,)`` ``(x, y, theta)`` metres/radians (built-in maps: facing the goal).
        goal_xy: ``(2,)`` metres.
        obstacles: the geometry in fractions of the map side (see :meth:`obstacles_m`); empty
            for a file map.
    """

    name: str
    size: int
    map: OccupancyMap
    start_pose: np.ndarray
    goal_xy: np.ndarray
    obstacles: tuple[Obstacle, ...] = field(repr=False)

    def parts(self) -> tuple[OccupancyMap, np.ndarray, np.ndarray]:
        """``(map, start_pose (3,), goal_xy (2,))``: what ``planner.reset`` and a simulator need."""
        return self.map, self.start_pose, self.goal_xy

    def obstacles_m(self) -> list[dict[str, float | str]]:
        """The obstacles in world metres, for drawing.

        Returns:
            One dict per obstacle: ``{"kind": "rect", "x_min", "x_max", "y_min", "y_max"}`` or
            ``{"kind": "circle", "x", "y", "r"}``.
        """
        side = self.map.width_m
        out: list[dict[str, float | str]] = []
        for ob in self.obstacles:
            if isinstance(ob, Rect):
                out.append(
                    {
                        "kind": "rect",
                        "x_min": ob.x0 * side,
                        "x_max": ob.x1 * side,
                        "y_min": (1.0 - ob.y1) * side,
                        "y_max": (1.0 - ob.y0) * side,
                    }
                )
            else:
                out.append({"kind": "circle", "x": ob.cx * side, "y": (1.0 - ob.cy) * side, "r": ob.r * side})
        return out


def make_scenario(name: str, size: int = BASE_SIZE, resolution: float = DEFAULT_RESOLUTION) -> Scenario:
    """Build Map-1/2/3 at ``size`` x ``size`` pixels: the map, the start pose and the goal.

    Args:
        name: ``map1`` / ``map2`` / ``map3`` (``Map-1``, ``map_1``, ... accepted).
        size: pixels per side (300 base; 500, 600, 700 in the paper).
        resolution: metres per pixel.

    Returns:
        A :class:`Scenario`: ``.map`` (:class:`OccupancyMap`), ``.start_pose`` ``(x, y, theta)``
        and ``.goal_xy`` ``(x, y)`` in metres (``.parts()`` gives the three as a tuple).

    Raises:
        ValueError: unknown name (the valid ones are listed) or a bad size/resolution.
    """
    key = normalise_name(name, SCENARIO_MAPS, "scenario map")
    obstacles = _MAPS[key]
    occ = OccupancyMap(rasterise(obstacles, size), resolution=resolution)
    side = occ.width_m
    start = np.array([_START_FRAC[0] * side, (1.0 - _START_FRAC[1]) * side])
    goal = np.array([_GOAL_FRAC[0] * side, (1.0 - _GOAL_FRAC[1]) * side])
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return Scenario(key, int(size), occ, np.array([start[0], start[1], heading]), goal, obstacles)


def make_scenario_map(name: str, size: int = BASE_SIZE, resolution: float = DEFAULT_RESOLUTION) -> OccupancyMap:
    """Only the occupancy map of :func:`make_scenario`; use ``make_scenario(...)`` (or its
    ``.parts()``) when the start and goal are needed too."""
    return make_scenario(name, size, resolution).map
