"""Maps of your own for the benchmark: a ROS ``map.yaml``, an image or a Moving AI ``.map``.

:func:`load_map_file` reads one (by :func:`map_file_format`) and :func:`file_scenario` puts a start
and goal on it; the crowds of :mod:`bench.crowds` work on any such map (anchors and routes are drawn
in its free space).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bench.scenarios import Scenario
from plugin.world.occupancy import OccupancyMap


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
        raise ValueError(
            f"{path}: a {'Moving AI' if kind == 'movingai' else 'image'} map needs a resolution (metres per cell)"
        )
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
        float(start_arr[2]) if start_arr.size == 3 else math.atan2(goal_xy[1] - start_arr[1], goal_xy[0] - start_arr[0])
    )
    return Scenario(
        str(name),
        int(occupancy_map.shape[1]),
        occupancy_map,
        np.array([start_arr[0], start_arr[1], heading]),
        goal_xy,
        (),
    )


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
