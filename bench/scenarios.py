"""The paper's benchmark worlds: Map-1/2/3 at any size, and the built-in synthetic crowds.

Maps (paper Sec. V): ``map1`` grid-arranged rectangular blocks (a warehouse), ``map2`` scattered
circular obstacles (a mall), ``map3`` blocks and circles (urban). The geometry is defined in
fractions of the map side (``(x, y)`` = (column, row) fractions, row 0 at the top, as the grid),
so every size (300 px base; 500, 600, 700 px in the paper) has the same structure. Resolution
0.054 m/px: a 300 px map is 16.2 m. The start is near the lower-left corner (heading towards the
goal), the goal near the upper-right corner; every passage between obstacles (or an obstacle and
the map border) is at least 1.3 m wide at 300 px (Map-1's aisles: 1.9-2.3 m) and proportionally
wider at larger sizes (the robot's disc is 0.64 m wide).

Crowds: ``static`` (nobody); ``dynamic1`` / ``dynamic2`` / ``dynamic3`` (6 / 12 / 20 people), the
social force model of :mod:`bench.pedestrians` (people avoid each other and the walls, with
inertia; see ``docs/crowds.md``); ``replay1`` / ``replay2`` / ``replay3`` (6 / 12 / 20 people),
the replay crowds that were ``dynamic1/2/3`` before the social force model (bit-identical for
the same seed); ``recorded1`` / ``recorded2`` / ``recorded3`` (about 6 / 12 / 20 people in view),
windows of real recordings (:data:`RECORDED_CROWD_SIZES`, :func:`bench.recorded.place_recorded_crowd`;
the data are read from ``$NAMR_ETHUCY_DIR``, not shipped). The synthetic ones walk between the
same anchor points of free space (32 per map, drawn once
per map), along collision-free routes (a coarse-grid BFS, then shortened by line of sight), and
pause briefly at each anchor. No anchor lies near the robot's start or goal, so nobody stands
there at t = 0. The anchor/route network is memoised per map (:func:`route_network`), so the
crowds of later seeds cost little.

Replay crowds (:func:`synthetic_crowd`): people walk at their own constant speed (0.5-1.4 m/s)
along the polyline routes, through each other, starting, stopping and turning instantly; they
never react to the robot. The seed picks, per person, the first anchor, the sequence of anchors,
the speed and the pauses; person ``i`` depends only on ``(seed, i)`` and the map, so a denser
crowd adds people to a lighter one with the same seed.

Social-force crowds are non-reactive by default (:func:`make_crowd`: simulated once, replayed);
:func:`make_reactive_crowd` gives one that treats the robot as one more person.

Maps of your own: :func:`load_map_file` reads a ROS ``map.yaml``, an image or a Moving AI ``.map``
and :func:`file_scenario` puts a start and goal on it; the crowds above work on any such map
(anchors and routes are drawn in its free space).
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

import cv2
import numpy as np

from bench.routespec import RouteSpec
from plugin.params import param
from plugin.world.occupancy import DEFAULT_RESOLUTION, OccupancyMap
from bench.pedestrians import ReactiveCrowd, SocialForceSpec, social_force_crowd
from bench.recorded import RECORDED_CROWDS, TrajectoryCrowd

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

#: Built-in crowd names and their number of people.
CROWD_SIZES = {"static": 0, "dynamic1": 6, "dynamic2": 12, "dynamic3": 20, "replay1": 6, "replay2": 12, "replay3": 20}
#: The benchmark's crowds (the paper's): nobody, then 6 / 12 / 20 social-force pedestrians.
DEFAULT_CROWDS = ("static", "dynamic1", "dynamic2", "dynamic3")
#: The pedestrian model of each built-in crowd: ``social_force`` (:mod:`bench.pedestrians`) or
#: ``replay`` (:func:`synthetic_crowd`); ``static`` has nobody.
CROWD_MODELS = {
    "static": "social_force", "dynamic1": "social_force", "dynamic2": "social_force", "dynamic3": "social_force",
    "replay1": "replay", "replay2": "replay", "replay3": "replay",
}
#: Recorded crowds (``kind: recorded``, :func:`bench.recorded.place_recorded_crowd`) and their target
#: mean number of people in view: windows of the ETH/UCY files in ``$NAMR_ETHUCY_DIR`` (not shipped,
#: so not in :data:`DEFAULT_CROWDS`; docs/crowds.md, "Recorded crowds").
RECORDED_CROWD_SIZES = dict(RECORDED_CROWDS)


def _normalise(name: str, valid: tuple[str, ...] | list[str], what: str) -> str:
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
                    {"kind": "rect", "x_min": ob.x0 * side, "x_max": ob.x1 * side,
                     "y_min": (1.0 - ob.y1) * side, "y_max": (1.0 - ob.y0) * side}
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
    key = _normalise(name, SCENARIO_MAPS, "scenario map")
    obstacles = _MAPS[key]
    occ = OccupancyMap(rasterise(obstacles, size), resolution=resolution)
    side = occ.width_m
    start = np.array([_START_FRAC[0] * side, (1.0 - _START_FRAC[1]) * side])
    goal = np.array([_GOAL_FRAC[0] * side, (1.0 - _GOAL_FRAC[1]) * side])
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return Scenario(key, int(size), occ, np.array([start[0], start[1], heading]), goal, obstacles)


def make_scenario_map(
    name: str, size: int = BASE_SIZE, resolution: float = DEFAULT_RESOLUTION
) -> OccupancyMap:
    """Only the occupancy map of :func:`make_scenario`; use ``make_scenario(...)`` (or its
    ``.parts()``) when the start and goal are needed too."""
    return make_scenario(name, size, resolution).map


# ---------------------------------------------------------------------- maps of your own


def map_file_format(path: str | os.PathLike[str]) -> str:
    """How :func:`load_map_file` reads ``path``: ``ros`` (``.yaml`` / ``.yml``: a ``map_server``
    YAML and its image), ``movingai`` (``.map``) or ``image`` (any other suffix: PNG, PGM, ...)."""
    return _MAP_FILE_FORMATS.get(Path(path).suffix.lower(), "image")


_MAP_FILE_FORMATS = {".yaml": "ros", ".yml": "ros", ".map": "movingai"}


def load_map_file(
    path: str | os.PathLike[str],
    resolution: float | None = None,
    origin: Sequence[float] | str = (0.0, 0.0),
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> OccupancyMap:
    """A map of your own, by :func:`map_file_format`.

    Args:
        path: a ROS ``map.yaml`` (it carries its own resolution, origin and thresholds: the other
            arguments must keep their defaults), a Moving AI ``.map`` or an image.
        resolution: metres per cell; required for a ``.map`` or an image.
        origin: world ``(x, y)`` metres of the lower-left corner, or ``"center"`` (the map's
            centre at world ``(0, 0)``); ``.map`` and images.
        negate, occupied_thresh, free_thresh: images only (map_server's trinary rule, see
            :meth:`OccupancyMap.from_image`).

    Raises:
        FileNotFoundError: a missing file.
        ValueError: an unreadable or malformed file (named), a missing resolution, or an
            argument that does not apply to the file's format.
    """
    kind = map_file_format(path)
    image_args = (negate, occupied_thresh, free_thresh) != (False, 0.65, 0.196)
    if kind == "ros":
        if resolution is not None or tuple(origin) != (0.0, 0.0) or image_args:
            raise ValueError(f"{path}: a ROS map YAML carries its own resolution, origin and thresholds; give none")
        return OccupancyMap.from_ros_yaml(path)
    if resolution is None:
        raise ValueError(f"{path}: a {'Moving AI' if kind == 'movingai' else 'image'} map needs a resolution (metres per cell)")
    if kind == "movingai":
        if image_args:
            raise ValueError(f"{path}: negate and the thresholds apply to images, not to Moving AI maps")
        return OccupancyMap.from_movingai(path, resolution, origin)
    return OccupancyMap.from_image(path, resolution, origin, negate, occupied_thresh, free_thresh)


def file_scenario(
    occupancy_map: OccupancyMap,
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    name: str = "file",
) -> Scenario:
    """A :class:`Scenario` on a map of your own (:func:`load_map_file`).

    Args:
        occupancy_map: the map.
        start: ``(x, y, theta)`` metres / radians, or ``(x, y)`` (facing the goal).
        goal: ``(x, y)`` metres.
        name: the scenario's name.

    Raises:
        ValueError: a start or goal of the wrong length, not finite, or off the map (both named,
            with the map's extent).
    """
    goal_xy = _point(goal, (2,), "goal", occupancy_map)
    start_arr = _point(start, (2, 3), "start", occupancy_map)
    heading = (
        float(start_arr[2]) if start_arr.size == 3
        else math.atan2(goal_xy[1] - start_arr[1], goal_xy[0] - start_arr[0])
    )
    return Scenario(str(name), int(occupancy_map.shape[1]), occupancy_map, np.array([start_arr[0], start_arr[1], heading]), goal_xy, ())


def _point(value: Sequence[float] | np.ndarray, sizes: tuple[int, ...], what: str, occ: OccupancyMap) -> np.ndarray:
    """``value`` as a float array of one of ``sizes`` whose ``(x, y)`` lies on ``occ``."""
    try:
        arr = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        arr = np.zeros(0)
    form = " or ".join({2: "[x, y]", 3: "[x, y, theta]"}[n] for n in sizes)
    if arr.size not in sizes or not np.isfinite(arr).all():
        raise ValueError(f"{what} must be {form} finite numbers (metres, radians), got {value!r}")
    if not bool(occ.in_bounds(arr[:2])):
        x0, x1, y0, y1 = occ.bounds_m
        raise ValueError(
            f"{what} ({arr[0]:g}, {arr[1]:g}) m lies off the map (x {x0:g} to {x1:g} m, y {y0:g} to {y1:g} m)"
        )
    return arr


# ---------------------------------------------------------------------- routes on a coarse grid


_SHORTCUT_WINDOW = 48  # route points searched ahead for a line-of-sight shortcut
_MOVES = ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def _shift(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``out[r, c] = a[r - dr, c - dc]``, False where that falls outside."""
    out = np.zeros_like(a)
    h, w = a.shape
    out[max(dr, 0) : h + min(dr, 0), max(dc, 0) : w + min(dc, 0)] = a[
        max(-dr, 0) : h + min(-dr, 0), max(-dc, 0) : w + min(-dc, 0)
    ]
    return out


class _CoarseRouter:
    """Collision-free routes for a disc of ``clearance`` metres: 8-connected BFS on a coarse grid.

    Nodes are points ``spacing`` metres apart whose ``clearance`` disc is free; a diagonal move
    needs both side nodes. Two neighbouring nodes are both ``clearance`` from every obstacle point,
    so by the parallelogram law every point between them keeps at least
    ``sqrt(clearance^2 - spacing^2 / 2)`` (0.36 m for the defaults 0.4 m and 0.25 m). Routes are
    then shortened by line of sight (segments checked on the fine map).
    """

    def __init__(self, occ: OccupancyMap, clearance: float, spacing: float) -> None:
        self.occ = occ
        self.clearance = clearance
        self.spacing = spacing
        x_min, x_max, y_min, y_max = occ.bounds_m
        xs = np.arange(x_min + spacing / 2, x_max, spacing)
        ys = np.arange(y_max - spacing / 2, y_min, -spacing)  # row 0 at the top, like the grid
        gx, gy = np.meshgrid(xs, ys)
        self.nodes = np.stack([gx, gy], axis=-1)  # (R, C, 2) metres
        self.ok = occ.is_free_m(self.nodes, clearance)
        # per move (dr, dc): node (r, c) may be entered from (r - dr, c - dc); no corner cutting
        self._moves = []
        for dr, dc in _MOVES:
            allowed = self.ok & _shift(self.ok, dr, dc)
            if dr and dc:
                allowed &= _shift(self.ok, dr, 0) & _shift(self.ok, 0, dc)
            self._moves.append((dr, dc, allowed))
        self._fields: dict[tuple[int, int], np.ndarray] = {}

    def hops_to(self, target: tuple[int, int]) -> np.ndarray:
        """BFS hop count from every node to ``target`` (-1 where unreachable), wavefront in numpy."""
        if target in self._fields:
            return self._fields[target]
        dist = np.full(self.ok.shape, -1, dtype=np.int32)
        dist[target] = 0
        front = np.zeros(self.ok.shape, dtype=bool)
        front[target] = True
        hop = 0
        while front.any():
            hop += 1
            grow = np.zeros_like(front)
            for dr, dc, allowed in self._moves:
                grow |= _shift(front, dr, dc) & allowed
            front = grow & (dist < 0)
            dist[front] = hop
        self._fields[target] = dist
        return dist

    def route(self, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
        """``(K, 2)`` metres from node ``start`` to node ``goal`` (``(row, col)``), ends included."""
        dist = self.hops_to(goal)
        if dist[start] < 0:
            raise ValueError(f"node {goal} is not reachable from node {start}")
        cells = [start]
        r, c = start
        rows, cols = dist.shape
        while dist[r, c] > 0:
            for dr, dc in _MOVES:  # straight moves first
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols) or dist[nr, nc] != dist[r, c] - 1:
                    continue
                if dr and dc and not (self.ok[r + dr, c] and self.ok[r, c + dc]):
                    continue
                r, c = nr, nc
                break
            cells.append((r, c))
        return self._shorten(np.array([self.nodes[rc] for rc in cells]))

    def _shorten(self, pts: np.ndarray) -> np.ndarray:
        """Greedy line-of-sight shortcut: from each kept point jump to the farthest visible one.

        Segments are sampled every ``spacing / 2`` against the route clearance; between samples the
        clearance drops by at most ``spacing / 4`` (the distance field is 1-Lipschitz). Candidates
        are looked for among the next :data:`_SHORTCUT_WINDOW` route points.
        """
        keep = [0]
        i = 0
        last = pts.shape[0] - 1
        while i < last:
            later = np.arange(i + 1, min(i + _SHORTCUT_WINDOW, last) + 1)
            visible = self.occ.segment_free_m(
                np.repeat(pts[i][None], later.size, 0), pts[later], self.clearance, step=self.spacing / 2
            )
            visible[0] = True  # neighbouring nodes: clear by construction (class docstring)
            i = int(later[np.flatnonzero(visible)[-1]])
            keep.append(i)
        return pts[keep]


# ---------------------------------------------------------------------- synthetic crowds


@dataclass(frozen=True)
class CrowdSpec(RouteSpec):
    """Parameters of the built-in replay crowd: :class:`bench.routespec.RouteSpec` (size, duration,
    pauses, route network) plus

    Attributes:
        speed_range: each person's walking speed is uniform in this range, m/s.
    """

    speed_range: tuple[float, float] = param((0.5, 1.4), hi=10.0, above=0.0, doc="walking speeds, m/s")


class RouteNetwork:
    """Anchor points of one map and the collision-free routes between them (memoised).

    Args:
        occ: the map.
        clearance: obstacle clearance of the routes, m.
        spacing: coarse grid spacing of the route search, m.
        num_anchors: number of anchors, >= 2.
        anchor_seed: seed of the anchor draw.
        keep_clear: ``(P, 2)`` metres no anchor may come within ``keep_out`` of.
        keep_out: metres.

    Raises:
        ValueError: fewer than two mutually reachable anchors fit on the map.
    """

    def __init__(
        self,
        occ: OccupancyMap,
        clearance: float,
        spacing: float,
        num_anchors: int,
        anchor_seed: int = 0,
        keep_clear: np.ndarray | None = None,
        keep_out: float = 0.0,
    ) -> None:
        self.router = _CoarseRouter(occ, clearance, spacing)
        clear = np.zeros((0, 2)) if keep_clear is None else np.asarray(keep_clear, np.float64).reshape(-1, 2)
        ok = self.router.ok
        # the route graph's components are the 4-connected components of the passable nodes
        # (a diagonal move needs both side nodes, i.e. it is two 4-moves); use the largest
        count, labels = cv2.connectedComponents(ok.astype(np.uint8), connectivity=4)
        sizes = np.bincount(labels[ok], minlength=count) if ok.any() else np.zeros(1, np.int64)
        candidate = ok & (labels == int(np.argmax(sizes)))
        if clear.size:
            gap = np.hypot(*(self.router.nodes[..., None, :] - clear).transpose(3, 0, 1, 2))  # (R, C, P)
            candidate &= (gap > keep_out).all(axis=-1)
        rows, cols = np.nonzero(candidate)
        if rows.size < 2:
            raise ValueError("too little free space for the crowd's anchor points")
        rng = np.random.default_rng([int(anchor_seed), 0])
        pick = rng.choice(rows.size, size=min(num_anchors, rows.size), replace=False)
        self.anchor_nodes = [(int(rows[k]), int(cols[k])) for k in pick]
        self.anchors = np.array([self.router.nodes[n] for n in self.anchor_nodes])
        self._routes: dict[tuple[int, int], np.ndarray] = {}

    def route(self, i: int, j: int) -> np.ndarray:
        """``(K, 2)`` metres from anchor ``i`` to anchor ``j`` (read-only, memoised).

        Always searched from the lower to the higher index (and reversed for the other way), so
        the memo cannot make a route depend on which direction was asked for first.
        """
        if (i, j) not in self._routes:
            lo, hi = min(i, j), max(i, j)
            path = self.router.route(self.anchor_nodes[lo], self.anchor_nodes[hi])
            path.flags.writeable = False
            self._routes[lo, hi] = path
            self._routes[hi, lo] = path[::-1]
        return self._routes[i, j]


_NETWORKS: OrderedDict[tuple[object, ...], RouteNetwork] = OrderedDict()
_NETWORKS_LOCK = threading.Lock()
_NETWORKS_KEPT = 8


def clear_route_cache() -> None:
    """Forget the memoised route networks (for timing cold starts; results never depend on it)."""
    with _NETWORKS_LOCK:
        _NETWORKS.clear()


def route_network(occ: OccupancyMap, spec: CrowdSpec, keep_clear: np.ndarray | None = None) -> RouteNetwork:
    """The :class:`RouteNetwork` of a map for ``spec``, shared between calls (the last few are kept).

    The network depends only on the map, the route fields of ``spec`` and ``keep_clear``, so every
    seed of a scenario reuses it; the cache changes no result.
    """
    clear = np.zeros((0, 2)) if keep_clear is None else np.asarray(keep_clear, np.float64).reshape(-1, 2)
    digest = hashlib.blake2b(np.packbits(occ.free).tobytes(), digest_size=16).hexdigest()
    key = (digest, occ.shape, occ.resolution, occ.origin, spec.clearance, spec.spacing, spec.num_anchors,
           spec.anchor_seed, spec.keep_out, clear.tobytes())
    with _NETWORKS_LOCK:
        if key in _NETWORKS:
            _NETWORKS.move_to_end(key)
            return _NETWORKS[key]
    network = RouteNetwork(
        occ, spec.clearance, spec.spacing, spec.num_anchors, spec.anchor_seed, clear, spec.keep_out
    )
    with _NETWORKS_LOCK:
        _NETWORKS[key] = network
        while len(_NETWORKS) > _NETWORKS_KEPT:
            _NETWORKS.popitem(last=False)
    return network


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


def crowd_spec_class(kind: str) -> type[CrowdSpec] | type[SocialForceSpec]:
    """The spec dataclass whose fields a built-in crowd accepts as overrides
    (:class:`bench.pedestrians.SocialForceSpec` or :class:`CrowdSpec`).

    Raises:
        ValueError: unknown kind (the valid ones are listed).
    """
    key = _normalise(kind, list(CROWD_SIZES), "crowd")
    return SocialForceSpec if CROWD_MODELS[key] == "social_force" else CrowdSpec


def _builtin_spec(kind: str, spec_overrides: dict[str, object]) -> tuple[str, CrowdSpec | SocialForceSpec]:
    key = _normalise(kind, list(CROWD_SIZES), "crowd")
    if "num_people" in spec_overrides:
        raise ValueError("num_people is set by the crowd kind; use synthetic_crowd for other counts")
    cls = crowd_spec_class(key)
    known = {f.name for f in fields(cls)} - {"num_people"}
    unknown = sorted(set(spec_overrides) - known)
    if unknown:
        valid = ", ".join(sorted(known))
        raise ValueError(f"unknown {cls.__name__} field(s) {', '.join(unknown)}; valid: {valid}")
    return key, cls(num_people=CROWD_SIZES[key], **spec_overrides)  # type: ignore[arg-type]


def _network_of(scenario: Scenario, spec: CrowdSpec | SocialForceSpec) -> RouteNetwork:
    route_spec = CrowdSpec(
        num_people=spec.num_people, num_anchors=spec.num_anchors, anchor_seed=spec.anchor_seed,
        clearance=spec.clearance, keep_out=spec.keep_out, spacing=spec.spacing,
    )
    return route_network(scenario.map, route_spec, np.stack([scenario.start_pose[:2], scenario.goal_xy]))


def make_crowd(
    kind: str,
    scenario: Scenario,
    seed: int = 0,
    **spec_overrides: object,
) -> TrajectoryCrowd:
    """A built-in crowd (``static``, ``dynamic1/2/3``, ``replay1/2/3``) for a scenario, non-reactive.

    ``dynamic*`` crowds are simulated with the social force model (:mod:`bench.pedestrians`) for
    the spec's ``duration`` and returned for replay; ``replay*`` crowds are
    :func:`synthetic_crowd` (the crowds ``dynamic*`` were before the social force model).

    Args:
        kind: crowd name (``Dynamic-1`` etc. accepted).
        scenario: the world; anchors keep clear of its start and goal.
        seed: random seed; the same ``(scenario, kind, seed)`` gives the same crowd.
        spec_overrides: fields of :class:`bench.pedestrians.SocialForceSpec` (``dynamic*``) or
            :class:`CrowdSpec` (``replay*``) other than ``num_people``.

    Raises:
        ValueError: unknown kind (the valid ones are listed), bad overrides.
    """
    key, spec = _builtin_spec(kind, dict(spec_overrides))
    keep = np.stack([scenario.start_pose[:2], scenario.goal_xy])
    if isinstance(spec, CrowdSpec):
        return synthetic_crowd(scenario.map, spec, seed, keep_clear=keep)
    if spec.num_people == 0:
        return TrajectoryCrowd([], [])
    return social_force_crowd(scenario.map, _network_of(scenario, spec), spec, seed)


def make_reactive_crowd(
    kind: str,
    scenario: Scenario,
    seed: int = 0,
    **spec_overrides: object,
) -> ReactiveCrowd:
    """A social-force crowd that treats the robot as one more person (``react_to_robot: true``).

    Stateful: build one per episode (the simulator reports the robot through
    :meth:`bench.pedestrians.ReactiveCrowd.observe_robot`). Without robot observations it walks
    exactly as ``make_crowd(kind, scenario, seed)``.

    Raises:
        ValueError: a ``replay*`` kind (replayed routes cannot react), or as :func:`make_crowd`.
    """
    key, spec = _builtin_spec(kind, dict(spec_overrides))
    if not isinstance(spec, SocialForceSpec):
        raise ValueError(f"react_to_robot needs a social-force crowd (dynamic1/2/3 or static), not {key!r}: replayed routes cannot react")
    network = _network_of(scenario, spec) if spec.num_people else None
    return ReactiveCrowd(scenario.map, network, spec, seed)
