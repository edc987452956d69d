"""Parsing of map files for :class:`plugin.world.occupancy.OccupancyMap`'s loaders.

ROS ``map_server`` YAML and images, Moving AI ``.map`` grids: every refusal is one line
``<file>: <key or field> ...`` (a :class:`ValueError`). Nothing here builds an ``OccupancyMap``;
the loaders in :mod:`plugin.world.occupancy` do, with these pieces.

map_server's trinary rule (``mode: trinary``, the default; ``scale`` gives the same binary grid):
a pixel of value ``v`` in an image whose dtype maximum is ``max`` (255 for 8-bit; colour channels
averaged, alpha ignored) has occupancy ``p = (max - v) / max``, or ``p = v / max`` with
``negate``. ``p > occupied_thresh`` (default 0.65) is occupied, ``p < free_thresh`` (default
0.196) free, anything between unknown. Planning treats unknown as occupied, so a cell is free
exactly when ``p < free_thresh``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

#: ``origin`` value that centres the map on the world origin (see :func:`resolve_origin`).
ORIGIN_CENTER = "center"


class MapImageError(ValueError, FileNotFoundError):
    """The image a ROS map YAML names cannot be read: missing, unreadable or not an image.

    The YAML's ``image`` is read as given (relative to the YAML's folder, as ``map_server``
    does), so it may name any file; the message is only ``<yaml>: cannot read map image <path>``
    and does not say whether that file exists or what it holds. A :class:`ValueError` and a
    :class:`FileNotFoundError`, so callers catching either keep working.
    """


def check_thresholds(free_thresh: float, occupied_thresh: float) -> None:
    """Refuse thresholds outside ``0 <= free_thresh <= occupied_thresh <= 1``."""
    if not (0.0 <= free_thresh <= occupied_thresh <= 1.0):
        raise ValueError(
            f"need 0 <= free_thresh <= occupied_thresh <= 1, got free_thresh={free_thresh}, "
            f"occupied_thresh={occupied_thresh}"
        )


def read_image(file: Path) -> np.ndarray | None:
    """The pixels of an image file as OpenCV reads them unchanged; None when it cannot.

    Only regular files are opened (never a device or a pipe, which could block).
    """
    try:
        if not file.is_file():
            return None
        img = cv2.imread(str(file), cv2.IMREAD_UNCHANGED)
    except (OSError, cv2.error):
        return None
    return None if img is None or img.size == 0 else np.asarray(img)


def resolve_origin(origin: Sequence[float] | str, shape: tuple[int, int], resolution: float) -> Sequence[float]:
    """The ``(x, y)`` metres of a map's lower-left corner.

    Args:
        origin: ``(x, y)`` / ``(x, y, yaw)`` metres, or ``"center"``: the map's centre at world
            ``(0, 0)``, i.e. ``(-W * resolution / 2, -H * resolution / 2)``.
        shape: ``(H, W)`` cells.
        resolution: metres per cell.
    """
    if isinstance(origin, str):
        if origin != ORIGIN_CENTER:
            raise ValueError(f"origin must be (x, y) metres or {ORIGIN_CENTER!r}, got {origin!r}")
        h, w = shape
        return (-0.5 * w * float(resolution), -0.5 * h * float(resolution))
    return origin


# ---------------------------------------------------------------------- ROS map_server YAML


@dataclass(frozen=True)
class RosMapYaml:
    """The keys of a ``map_server`` YAML, checked.

    Attributes:
        image: the image file: the YAML's ``image`` joined to the YAML's folder (an absolute
            ``image`` stays as it is), as given (no check of where it points).
        resolution: metres per pixel.
        origin: ``[x, y, yaw]`` (or ``[x, y]``) metres and radians.
        negate: the image's values are inverted.
        occupied_thresh, free_thresh: trinary thresholds (module docstring).
    """

    image: Path
    resolution: float
    origin: tuple[float, ...]
    negate: bool
    occupied_thresh: float
    free_thresh: float


def _number(file: Path, meta: Mapping[str, Any], key: str, default: float | None = None) -> float:
    value = meta.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"{file}: {key} must be a number, got {value!r}")
    try:
        return float(value)  # a string such as '5e-2' (YAML 1.1 reads it as text) is a number
    except ValueError:
        raise ValueError(f"{file}: {key} must be a number, got {value!r}") from None


def _negate(file: Path, meta: Mapping[str, Any]) -> bool:
    value = meta.get("negate", 0)
    if value in (0, 1) and not isinstance(value, float):  # 0, 1, true, false
        return bool(value)
    raise ValueError(f"{file}: negate must be 0 or 1, got {value!r}")


def _origin(file: Path, meta: Mapping[str, Any]) -> tuple[float, ...]:
    value = meta["origin"]
    if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
        raise ValueError(f"{file}: origin must be [x, y, yaw], got {value!r}")
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise ValueError(f"{file}: origin must be [x, y, yaw] numbers, got {value!r}")
    return tuple(float(v) for v in value)


def parse_ros_yaml(file: Path) -> RosMapYaml:
    """Read and check a ``map_server`` YAML (not its image).

    Raises:
        FileNotFoundError: the YAML does not exist.
        ValueError: not YAML, not a mapping, a missing required key (``image``, ``resolution``,
            ``origin``) or a bad value: one line naming the file and the key.
    """
    if not file.is_file():
        raise FileNotFoundError(f"map YAML not found: {file}")
    try:
        meta = yaml.safe_load(file.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{file}: not valid YAML ({first})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{file}: expected a mapping of map_server keys, got {type(meta).__name__}")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ValueError(f"{file}: missing required key '{key}'")
    mode = str(meta.get("mode", "trinary"))
    if mode not in ("trinary", "scale"):
        raise ValueError(f"{file}: mode '{mode}' is not supported (use trinary or scale)")
    image = meta["image"]
    if not isinstance(image, str) or not image.strip():
        raise ValueError(f"{file}: image must be the map image's file name, got {image!r}")
    parsed = RosMapYaml(
        image=file.parent / image,
        resolution=_number(file, meta, "resolution"),
        origin=_origin(file, meta),
        negate=_negate(file, meta),
        occupied_thresh=_number(file, meta, "occupied_thresh", 0.65),
        free_thresh=_number(file, meta, "free_thresh", 0.196),
    )
    try:
        check_thresholds(parsed.free_thresh, parsed.occupied_thresh)
    except ValueError as exc:
        raise ValueError(f"{file}: {exc}") from None
    return parsed


# ---------------------------------------------------------------------- Moving AI .map


def parse_movingai_grid(file: Path) -> np.ndarray:
    """The ``(H, W)`` uint8 character codes of a Moving AI ``.map`` file's grid.

    Format: ``type <name>``, ``height H``, ``width W``, ``map``, then exactly H lines of W
    characters (blank lines after the grid are ignored).

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: a malformed header, or a grid whose row or column count disagrees with the
            header (one line naming the file, the line where it applies, and both counts).
    """
    if not file.is_file():
        raise FileNotFoundError(f"Moving AI map not found: {file}")
    try:
        lines = file.read_text(encoding="ascii").splitlines()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{file}: non-ASCII byte at offset {exc.start}") from None
    header, row0 = _movingai_header(file, lines)
    height, width = header
    rows = lines[row0:]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != height:
        raise ValueError(f"{file}: header says height {height} rows but the grid has {len(rows)} rows")
    for k, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(
                f"{file}:{row0 + k + 1}: header says width {width} columns but row {k} has {len(row)} columns"
            )
    return np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8).reshape(height, width)


def _movingai_header(file: Path, lines: list[str]) -> tuple[tuple[int, int], int]:
    """``((height, width), index of the first grid line)`` of a ``.map`` file."""
    header: dict[str, str] = {}
    for i, line in enumerate(lines):
        words = line.split()
        if not words:
            continue
        if words[0] == "map":
            break
        if len(words) != 2 or words[0] not in ("type", "height", "width"):
            raise ValueError(f"{file}:{i + 1}: expected 'type', 'height', 'width' or 'map', got {line!r}")
        header[words[0]] = words[1]
    else:
        raise ValueError(f"{file}: no 'map' line")
    try:
        height, width = int(header["height"]), int(header["width"])
    except KeyError as exc:
        raise ValueError(f"{file}: header lacks {exc.args[0]!r}") from None
    except ValueError as exc:
        raise ValueError(f"{file}: height and width must be integers ({exc})") from None
    if height <= 0 or width <= 0:
        raise ValueError(f"{file}: height and width must be positive, got {height}x{width}")
    return (height, width), i + 1
