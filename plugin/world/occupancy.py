"""Static occupancy grid in world metres: loaders, frames, distance field, collision checks.

Frames (ROS ``map_server``): grid cells are ``(x, y) = (column, row)``, row 0 is the top image
row; world coordinates are metres, ``origin`` is the world position of the lower-left corner of
the lower-left cell, world y goes up. Cell ``(c, r)`` has its centre at
``(origin_x + (c + 0.5) * res, origin_y + (H - r - 0.5) * res)``. :meth:`OccupancyMap.world_to_grid`
and :meth:`OccupancyMap.grid_to_world` are the only conversions between the two frames.

Everything outside the map counts as an obstacle: the robot must stay on the map.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from plugin.world.distance import clearance_map
from plugin.world.mapfiles import (
    MapImageError,
    check_thresholds,
    parse_movingai_grid,
    parse_ros_yaml,
    read_image,
    resolve_origin,
)

#: Default map resolution in metres per pixel (a 300 px map is 16.2 m wide).
DEFAULT_RESOLUTION = 0.054

#: Moving AI terrain characters the robot may enter; every other character is blocked.
MOVINGAI_PASSABLE = frozenset(".GS")

# ROS map_saver pixel values for free / occupied cells.
_PGM_FREE = 254
_PGM_OCCUPIED = 0


def _check_xy(xy: np.ndarray | Sequence[float], name: str = "xy") -> np.ndarray:
    arr = np.asarray(xy, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got {arr.shape}")
    return arr


def _threshold_image(img: np.ndarray, negate: bool, free_thresh: float) -> np.ndarray:
    """``(H, W)`` bool: ``p < free_thresh`` with ``p = (max - value) / max`` (``value / max`` when
    ``negate``), ``value`` the mean of the colour channels (alpha ignored).

    8- and 16-bit unsigned images go through a table of every possible channel sum (the same
    float64 arithmetic per value, so the same cells, without a float64 copy of the image: a
    20000 x 20000 map needs 0.4 GB instead of 7 GB); other images are converted directly.
    """
    integer = np.issubdtype(img.dtype, np.integer)
    top = float(np.iinfo(img.dtype).max) if integer else 1.0  # type: ignore[type-var]
    if img.dtype.kind == "u" and img.dtype.itemsize <= 2:
        channels = 1 if img.ndim == 2 else min(img.shape[2], 3)
        if img.ndim == 2:
            total = img
        else:
            total = img[..., 0].astype(np.uint32 if img.dtype.itemsize == 2 else np.uint16)
            for c in range(1, channels):
                total += img[..., c]
        levels = np.arange(channels * int(top) + 1, dtype=np.float64)
        if img.ndim == 3:
            levels = levels / channels  # np.mean: the float64 sum over the channels / their count
        p_levels = levels / top if negate else (top - levels) / top
        return np.asarray((p_levels < free_thresh)[total])
    value = img.astype(np.float64)
    if value.ndim == 3:
        value = value[..., :3].mean(axis=2)  # alpha ignored
    p = value / top if negate else (top - value) / top
    return np.asarray(p < free_thresh)


#: Largest accepted cell size, m: coarser grids are a unit mistake, and 1e300 overflows later maths.
MAX_RESOLUTION = 1000.0
#: Largest accepted |coordinate| of a map origin, m (a planet's size: anything beyond is a mistake).
MAX_COORDINATE = 1e7


class OccupancyMap:
    """A binary occupancy grid with resolution and origin, plus a metric distance field.

    Args:
        free: ``(H, W)`` bool (or 0/1 integer) array, True = passable. Copied, then read-only.
        resolution: metres per cell, > 0.
        origin: ``(x, y)`` metres of the lower-left corner of the map (ROS ``origin`` without yaw;
            a 3-element ``(x, y, yaw)`` is accepted when yaw is 0).

    Raises:
        ValueError: on a non-2D or empty grid, non-binary values, a non-positive resolution or a
            bad origin.
    """

    def __init__(
        self,
        free: np.ndarray,
        resolution: float = DEFAULT_RESOLUTION,
        origin: Sequence[float] = (0.0, 0.0),
    ) -> None:
        grid = np.asarray(free)
        if grid.ndim != 2 or grid.shape[0] == 0 or grid.shape[1] == 0:
            raise ValueError(f"free must be a non-empty (H, W) array, got shape {grid.shape}")
        if grid.dtype != bool:
            if not np.issubdtype(grid.dtype, np.number) or not np.isin(grid, (0, 1)).all():
                raise ValueError("free must be bool or hold only 0 and 1 (1 = passable)")
        try:
            res = float(resolution)
            org = np.asarray(origin, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise ValueError(f"resolution and origin must be numbers, got {resolution!r}, {origin!r}") from None
        if not np.isfinite(res) or res <= 0.0:
            raise ValueError(f"resolution must be a positive number of metres per cell, got {resolution}")
        if res > MAX_RESOLUTION:
            raise ValueError(
                f"resolution must be at most {MAX_RESOLUTION:g} m per cell, got {resolution} (a unit mix-up?)"
            )
        if org.size == 3:
            if org[2] != 0.0:
                raise ValueError(f"origin yaw must be 0 (rotated maps are not supported), got {org[2]}")
            org = org[:2]
        if org.size != 2 or not np.isfinite(org).all():
            raise ValueError(f"origin must be finite (x, y) metres, got {origin}")
        if np.abs(org).max() > MAX_COORDINATE:
            raise ValueError(f"origin must lie within {MAX_COORDINATE:g} m of (0, 0), got {origin}")
        self._free = grid.astype(bool, copy=True)
        self._free.flags.writeable = False
        self._resolution = res
        self._origin = (float(org[0]), float(org[1]))
        self._distance: np.ndarray | None = None

    # ------------------------------------------------------------------ loaders

    @classmethod
    def from_image(
        cls,
        path: str | os.PathLike[str],
        resolution: float = DEFAULT_RESOLUTION,
        origin: Sequence[float] | str = (0.0, 0.0),
        negate: bool = False,
        occupied_thresh: float = 0.65,
        free_thresh: float = 0.196,
    ) -> OccupancyMap:
        """Load a PNG/PGM/... image with ROS ``map_server`` trinary semantics.

        A pixel's occupancy is ``p = (max - value) / max`` (``p = value / max`` when ``negate``),
        with colour channels averaged, alpha ignored and ``max`` the dtype's maximum (255 for
        8-bit). ``p > occupied_thresh`` is occupied, ``p < free_thresh`` free, anything between
        unknown; unknown counts as occupied for planning, so a cell is free exactly when
        ``p < free_thresh``. With the defaults an 8-bit pixel is free when ``value >= 206``
        (map_saver writes 254 free, 0 occupied, 205 unknown).

        Args:
            path: the image file.
            resolution: metres per pixel.
            origin: world ``(x, y)`` metres of the image's lower-left corner, or ``"center"``
                to put the image's centre at world ``(0, 0)`` (origin
                ``(-W * resolution / 2, -H * resolution / 2)``).
            negate: dark pixels are free.
            occupied_thresh, free_thresh: the trinary thresholds, ``0 <= free <= occupied <= 1``.

        Raises:
            FileNotFoundError: the file does not exist.
            ValueError: the file is not a readable image, the thresholds are out of order, or a
                bad origin.
        """
        check_thresholds(free_thresh, occupied_thresh)
        file = Path(path)
        if not file.is_file():
            raise FileNotFoundError(f"map image not found: {file}")
        img = read_image(file)
        if img is None:
            raise ValueError(f"cannot read map image {file} (not an image format OpenCV reads)")
        free = _threshold_image(img, negate, free_thresh)
        return cls(free, resolution=resolution, origin=resolve_origin(origin, free.shape, resolution))

    @classmethod
    def from_ros_yaml(cls, path: str | os.PathLike[str]) -> OccupancyMap:
        """Load a ROS ``map_server`` map: the YAML file and the image it names.

        Reads ``image``, ``resolution``, ``origin`` ``[x, y, yaw]`` (yaw must be 0), ``negate``
        (0 / 1, or false / true), ``occupied_thresh``, ``free_thresh`` and ``mode`` (``trinary``
        or ``scale``; both give the same binary grid since unknown and partly occupied cells
        count as occupied; see :meth:`from_image`).

        ``image`` is resolved as ``map_server`` does: relative to the YAML's folder (an absolute
        path stays as it is) and read as given, wherever it points; the YAML's author chooses
        the file. When it cannot be read the error says only ``cannot read map image <path>``.

        Raises:
            FileNotFoundError: the YAML file does not exist.
            MapImageError: (a ValueError and a FileNotFoundError) the image cannot be read.
            ValueError: a required key is missing or a value is bad: one line naming the file
                and the key.
        """
        file = Path(path)
        meta = parse_ros_yaml(file)
        img = read_image(meta.image)
        if img is None:
            raise MapImageError(f"{file}: cannot read map image {meta.image}")
        free = _threshold_image(img, meta.negate, meta.free_thresh)
        try:
            return cls(free, resolution=meta.resolution, origin=meta.origin)
        except ValueError as exc:
            raise ValueError(f"{file}: {exc}") from None

    @classmethod
    def from_movingai(
        cls,
        path: str | os.PathLike[str],
        resolution: float = DEFAULT_RESOLUTION,
        origin: Sequence[float] | str = (0.0, 0.0),
    ) -> OccupancyMap:
        """Load a Moving AI benchmark ``.map`` file.

        Format: ``type <name>``, ``height H``, ``width W``, ``map``, then exactly H lines of W
        characters (blank lines after them are ignored). ``.``, ``G`` and ``S`` are passable;
        ``@``, ``O``, ``T``, ``W`` and any other character are blocked. Grid row 0 is the file's
        first row, at the top of the map (``plugin.world.movingai`` reads ``.scen`` files in the
        same frame).

        Args:
            path: the ``.map`` file.
            resolution: metres per cell.
            origin: as in :meth:`from_image` (``"center"`` accepted).

        Raises:
            FileNotFoundError: the file does not exist.
            ValueError: malformed header, or rows / columns that disagree with the header's
                height / width (one line naming the file, the line and both counts).
        """
        codes = parse_movingai_grid(Path(path))
        passable = np.frombuffer("".join(sorted(MOVINGAI_PASSABLE)).encode("ascii"), dtype=np.uint8)
        free = np.isin(codes, passable)
        return cls(free, resolution=resolution, origin=resolve_origin(origin, free.shape, resolution))

    # ------------------------------------------------------------------ writers

    def save_png(self, path: str | os.PathLike[str]) -> None:
        """Write the grid as an 8-bit image (255 free, 0 occupied); :meth:`from_image` reads it back."""
        img = np.where(self._free, 255, 0).astype(np.uint8)
        if not cv2.imwrite(str(path), img):
            raise ValueError(f"cannot write image {path}")

    def save_ros_yaml(self, path: str | os.PathLike[str], image_name: str | None = None) -> Path:
        """Write a ROS ``map_server`` map: ``path`` (YAML) and a PGM beside it (map_saver values).

        Args:
            path: the YAML file to write.
            image_name: file name of the image, beside the YAML; default ``<stem>.pgm``.

        Returns:
            The path of the image written.
        """
        yaml_path = Path(path)
        image = yaml_path.parent / (image_name or f"{yaml_path.stem}.pgm")
        img = np.where(self._free, _PGM_FREE, _PGM_OCCUPIED).astype(np.uint8)
        if not cv2.imwrite(str(image), img):
            raise ValueError(f"cannot write image {image}")
        ox, oy = self._origin
        yaml_path.write_text(
            f"image: {image.name}\n"
            f"resolution: {self._resolution!r}\n"
            f"origin: [{ox!r}, {oy!r}, 0.0]\n"
            "negate: 0\n"
            "occupied_thresh: 0.65\n"
            "free_thresh: 0.196\n"
            "mode: trinary\n"
        )
        return image

    # ------------------------------------------------------------------ properties

    @property
    def free(self) -> np.ndarray:
        """``(H, W)`` bool, True = passable (read-only)."""
        return self._free

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` in cells."""
        return self._free.shape  # type: ignore[return-value]

    @property
    def resolution(self) -> float:
        """Metres per cell."""
        return self._resolution

    @property
    def origin(self) -> tuple[float, float]:
        """World ``(x, y)`` metres of the map's lower-left corner."""
        return self._origin

    @property
    def width_m(self) -> float:
        """Map width in metres."""
        return self._free.shape[1] * self._resolution

    @property
    def height_m(self) -> float:
        """Map height in metres."""
        return self._free.shape[0] * self._resolution

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` metres of the map's extent."""
        ox, oy = self._origin
        return ox, ox + self.width_m, oy, oy + self.height_m

    @property
    def distance_field_m(self) -> np.ndarray:
        """``(H, W)`` float32 metres from each cell centre to the nearest obstacle's edge (read-only).

        Computed once with :func:`plugin.world.distance.clearance_map` on the grid padded by one
        obstacle cell (so the map border is an obstacle), as the centre-to-centre distance minus
        half a cell (exact towards axis-aligned obstacle cells, within 0.21 cell otherwise), times
        the resolution; 0 on obstacle cells.
        """
        if self._distance is None:
            padded = np.pad(self._free, 1, constant_values=False)
            centre_px = clearance_map(padded)
            del padded
            # (max(centre - 0.5, 0) * resolution) in float32, into one fresh array (no temporaries)
            field = np.empty(self._free.shape, dtype=np.float32)
            np.subtract(centre_px[1:-1, 1:-1], 0.5, out=field)
            del centre_px
            np.maximum(field, 0.0, out=field)
            np.multiply(field, self._resolution, out=field)
            np.copyto(field, np.float32(0.0), where=~self._free)
            field.flags.writeable = False
            self._distance = field
        return self._distance

    # ------------------------------------------------------------------ frames

    def world_to_grid(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """World metres to continuous cell coordinates.

        Args:
            xy: ``(..., 2)`` metres.

        Returns:
            ``(..., 2)`` float64 ``(column, row)``; integers at cell centres.
        """
        p = _check_xy(xy)
        out = np.empty_like(p)
        out[..., 0] = (p[..., 0] - self._origin[0]) / self._resolution - 0.5
        out[..., 1] = self._free.shape[0] - 0.5 - (p[..., 1] - self._origin[1]) / self._resolution
        return out

    def grid_to_world(self, cells: np.ndarray | Sequence[float]) -> np.ndarray:
        """Cell coordinates to world metres (the inverse of :meth:`world_to_grid`).

        Args:
            cells: ``(..., 2)`` ``(column, row)``, int or float.

        Returns:
            ``(..., 2)`` float64 metres; cell centres for integer cells.
        """
        c = _check_xy(cells, "cells")
        if c.shape == (2,):  # one cell (the samplers' case): the same arithmetic on Python floats
            col, row = c.tolist()
            return np.array(
                [
                    self._origin[0] + (col + 0.5) * self._resolution,
                    self._origin[1] + (self._free.shape[0] - 0.5 - row) * self._resolution,
                ]
            )
        out = np.empty_like(c)
        out[..., 0] = self._origin[0] + (c[..., 0] + 0.5) * self._resolution
        out[..., 1] = self._origin[1] + (self._free.shape[0] - 0.5 - c[..., 1]) * self._resolution
        return out

    def world_to_cell(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """The integer cell containing each world point.

        Args:
            xy: ``(..., 2)`` metres.

        Returns:
            ``(..., 2)`` int64 ``(column, row)``; may lie outside the map (see :meth:`in_bounds`).
        """
        return np.floor(self.world_to_grid(xy) + 0.5).astype(np.int64)

    def in_bounds(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """``(...)`` bool: the world point ``(..., 2)`` lies on the map."""
        cell = self.world_to_cell(xy)
        h, w = self._free.shape
        return (cell[..., 0] >= 0) & (cell[..., 0] < w) & (cell[..., 1] >= 0) & (cell[..., 1] < h)

    # ------------------------------------------------------------------ queries

    def distance_m(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """Distance to the nearest obstacle, bilinear on :attr:`distance_field_m`.

        Args:
            xy: ``(..., 2)`` metres.

        Returns:
            ``(...)`` float64 metres; 0 off the map.
        """
        g = self.world_to_grid(xy)
        return np.where(self._grid_inside(g), self._grid_distance(g), 0.0)

    def _grid_inside(self, g: np.ndarray) -> np.ndarray:
        """``(...)`` bool: the grid point ``g`` (``(..., 2)`` :meth:`world_to_grid`) is on the map,
        i.e. :meth:`in_bounds` (``floor(g + 0.5)`` within the grid) without a second conversion."""
        h, w = self._free.shape
        c = g + 0.5
        return (c[..., 0] >= 0.0) & (c[..., 0] < w) & (c[..., 1] >= 0.0) & (c[..., 1] < h)

    def _grid_distance(self, g: np.ndarray) -> np.ndarray:
        """``(...)`` float64 m: the bilinear distance field at the grid point ``g`` (``(..., 2)``),
        clamped to the grid (:meth:`distance_m` before it puts 0 off the map)."""
        field = self.distance_field_m
        h, w = field.shape
        gx = np.minimum(np.maximum(g[..., 0], 0.0), w - 1.0)  # np.clip, cheaper on small arrays
        gy = np.minimum(np.maximum(g[..., 1], 0.0), h - 1.0)
        x0 = np.minimum(np.floor(gx).astype(np.int64), max(w - 2, 0))
        y0 = np.minimum(np.floor(gy).astype(np.int64), max(h - 2, 0))
        x1 = np.minimum(x0 + 1, w - 1)
        fx = gx - x0
        fy = gy - y0
        flat = field.reshape(-1)
        i00 = y0 * w + x0
        i01 = i00 + (x1 - x0)
        down = w if h > 1 else 0  # y1 = min(y0 + 1, h - 1)
        top = flat[i00] * (1.0 - fx) + flat[i01] * fx
        bottom = flat[i00 + down] * (1.0 - fx) + flat[i01 + down] * fx
        return top * (1.0 - fy) + bottom * fy

    def is_free_m(self, xy: np.ndarray | Sequence[float], radius: float = 0.0) -> np.ndarray:
        """Whether a disc of ``radius`` metres centred at each point is collision-free.

        A point is free when it lies on the map, its cell is free and, for ``radius > 0``,
        :meth:`distance_m` is at least ``radius``.

        Args:
            xy: ``(..., 2)`` metres.
            radius: disc radius in metres, >= 0.

        Returns:
            ``(...)`` bool.
        """
        if not radius >= 0.0:
            raise ValueError(f"radius must be >= 0 metres, got {radius}")
        g = self.world_to_grid(xy)  # once, for the cell and the distance
        h, w = self._free.shape
        cell = np.floor(g + 0.5).astype(np.int64)  # world_to_cell
        cx = np.minimum(np.maximum(cell[..., 0], 0), w - 1)  # np.clip, cheaper on small arrays
        cy = np.minimum(np.maximum(cell[..., 1], 0), h - 1)
        ok = self._grid_inside(g) & self._free[cy, cx]
        if radius > 0.0:
            ok &= self._grid_distance(g) >= radius  # off the map ok is False already
        return ok

    def path_free_m(self, points: np.ndarray, radius: float = 0.0) -> np.ndarray:
        """Whether every point of each path is free (for arcs from :func:`plugin.world.robot.arc_points`).

        Args:
            points: ``(K, n, 2)`` metres (extra trailing columns, e.g. theta, are ignored).
            radius: disc radius in metres.

        Returns:
            ``(K,)`` bool.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 3 or pts.shape[-1] < 2:
            raise ValueError(f"points must have shape (K, n, 2) or (K, n, 3), got {pts.shape}")
        return np.asarray(self.is_free_m(pts[..., :2], radius).all(axis=1))

    def segment_free_m(
        self,
        a: np.ndarray,
        b: np.ndarray,
        radius: float = 0.0,
        step: float | None = None,
    ) -> np.ndarray:
        """Whether each straight segment ``a[k] -> b[k]`` is collision-free for a disc of ``radius``.

        Samples every segment at spacing <= ``step`` (default half a cell), ends included.

        Args:
            a, b: ``(K, 2)`` (or ``(2,)``) metres.
            radius: disc radius in metres.
            step: sample spacing in metres, > 0.

        Returns:
            ``(K,)`` bool (a 0-d bool for ``(2,)`` inputs).
        """
        pa = _check_xy(a, "a")
        pb = _check_xy(b, "b")
        if pa.shape != pb.shape:
            raise ValueError(f"a and b must have the same shape, got {pa.shape} and {pb.shape}")
        spacing = 0.5 * self._resolution if step is None else float(step)
        if not spacing > 0.0:
            raise ValueError(f"step must be > 0 metres, got {step}")
        single = pa.ndim == 1
        pa2 = pa.reshape(-1, 2)
        pb2 = pb.reshape(-1, 2)
        if pa2.shape[0] == 0:
            return np.ones(0, dtype=bool)
        out = self.segment_groups_free_m(pa2, pb2, np.zeros(1, dtype=np.int64), radius, spacing)
        return out[0] if single else out

    def segment_groups_free_m(
        self, a: np.ndarray, b: np.ndarray, starts: np.ndarray, radius: float, step: float
    ) -> np.ndarray:
        """:meth:`segment_free_m` of several calls at once: the segments ``a[k] -> b[k]`` come in
        groups, group ``g`` the rows from ``starts[g]`` to the next start, and each group is sampled
        as one call of :meth:`segment_free_m` samples its segments: at ``linspace(0, 1, n)``, ``n``
        from the group's longest segment (a group's shorter rows repeat their end point).

        Args:
            a, b: ``(K, 2)`` float64 metres, ``K >= 1``.
            starts: ``(G,)`` int, ascending, ``starts[0] == 0``.
            radius: disc radius in metres.
            step: sample spacing in metres, > 0.

        Returns:
            ``(K,)`` bool.
        """
        sizes = np.diff(np.append(starts, a.shape[0]))
        longest = np.maximum.reduceat(np.hypot(*(b - a).T), starts)
        n = np.maximum(np.ceil(longest / step).astype(np.int64) + 1, 2)  # (G,) samples per group
        k = np.arange(int(n.max()), dtype=np.float64)
        t = k[None, :] * (1.0 / (n - 1))[:, None]  # np.linspace(0, 1, n): k * (1 / (n - 1)) ...
        t[k[None, :] >= (n - 1)[:, None]] = 1.0  # ... ending on 1 exactly, then the end repeated
        t = np.repeat(t, sizes, axis=0)  # (K, max n)
        return self.path_free_m(a[:, None, :] + t[..., None] * (b - a)[:, None, :], radius)

    def sample_free_m(self, rng: np.random.Generator, n: int, radius: float = 0.0) -> np.ndarray:
        """Draw ``n`` points uniformly over the free area whose ``radius`` disc is free.

        Args:
            rng: the generator to draw from.
            n: number of points, >= 0.
            radius: clearance in metres.

        Returns:
            ``(n, 2)`` float64 metres.

        Raises:
            ValueError: no cell of the map has that clearance.
        """
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        ok = self._free & (self.distance_field_m >= radius)
        rows, cols = np.nonzero(ok)
        if rows.size == 0:
            raise ValueError(f"no free cell has clearance >= radius={radius} m")
        pick = rng.integers(0, rows.size, size=n)
        cells = np.stack([cols[pick], rows[pick]], axis=1).astype(np.float64)
        # jitter inside the cell, kept where the disc stays free (else the cell centre, free by choice)
        jittered = cells + rng.uniform(-0.5, 0.5, size=(n, 2))
        xy = self.grid_to_world(jittered)
        bad = ~self.is_free_m(xy, radius)
        xy[bad] = self.grid_to_world(cells[bad])
        return xy

    def __repr__(self) -> str:
        h, w = self.shape
        return (
            f"OccupancyMap({w}x{h} cells, resolution={self._resolution} m, origin={self._origin}, "
            f"free={self._free.mean():.1%})"
        )
