"""Procedural map families with the structure of real maps, beside the paper's random maps.

Every family is a function ``(size, rng) -> free`` that draws one ``(size, size)`` bool map
(True = free) from the sample's generator, so a sample stays a pure function of ``(seed, index)``.
Structure sizes are given for a 300 px map and scaled by ``size / 300``; each map draws its own
scale (room size, corridor and aisle width, maze cell) and density from the ranges below, so one
family covers several feature sizes and obstacle densities. Walls are axis-aligned unless stated.

Families (``docs/datagen.md`` shows one map of each):

- ``random``: the paper's NIRRT*-style rectangles and discs (:func:`datagen.maps.random_map`).
- ``rooms``: a grid of 2-5 x 2-5 rooms, walls 2-4 px, doors 10-22 px on a random spanning tree of
  the rooms plus extra doors, furniture inset from the walls.
- ``offices``: one or two corridors 16-32 px wide lined with offices 30-70 px wide, one door per
  office onto the corridor, some doors between offices, desks.
- ``thin_walls``: open space with 4-10 thin walls (1-3 px, some diagonal) and 1-4 U-shaped traps.
- ``aisles``: warehouse shelves 6-16 px deep in rows, aisles 10-24 px, cross-aisles, pallets.
- ``maze``: a braided maze of 20-50 px cells, walls 2-6 px (depth-first carving, then 0-30 % of the
  remaining inner walls removed).
- ``clutter``: 40-160 small boxes and discs (4-14 px) strewn over open space.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

import cv2
import numpy as np

from datagen.maps import MapSpec, random_map

#: Structure sizes below are for maps of this side (px); other sizes scale them.
REFERENCE: Final = 300
#: Family names in the order of their codes in the dataset's ``family`` array.
FAMILY_NAMES: Final = ("random", "rooms", "offices", "thin_walls", "aisles", "maze", "clutter")

Generator = Callable[[int, np.random.Generator], np.ndarray]


def _px(value: float, size: int) -> int:
    """A reference-size length in px of a ``size`` map, at least 1."""
    return max(1, round(value * size / REFERENCE))


def _span(lo: float, hi: float, size: int, rng: np.random.Generator) -> int:
    """A length drawn uniformly in ``[lo, hi]`` reference px, scaled to the map."""
    return _px(float(rng.uniform(lo, hi)), size)


def _splits(length: int, parts: int, rng: np.random.Generator, jitter: float = 0.2) -> np.ndarray:
    """``parts + 1`` cut positions from 0 to ``length``, evenly spaced with relative jitter."""
    cuts = np.linspace(0.0, float(length), parts + 1)
    step = length / parts
    cuts[1:-1] += rng.uniform(-jitter, jitter, size=parts - 1) * step
    return np.rint(cuts).astype(np.int64)


def _fill(free: np.ndarray, x0: int, y0: int, w: int, h: int, value: bool) -> None:
    """Set the clipped rectangle ``[x0, x0 + w) x [y0, y0 + h)`` to ``value`` (True = free)."""
    height, width = free.shape
    xa, xb = max(0, x0), min(width, x0 + w)
    ya, yb = max(0, y0), min(height, y0 + h)
    if xa < xb and ya < yb:
        free[ya:yb, xa:xb] = value


def _box(free: np.ndarray, x0: int, y0: int, w: int, h: int) -> None:
    """Mark the clipped rectangle as obstacle."""
    _fill(free, x0, y0, w, h, False)


def _open(free: np.ndarray, x0: int, y0: int, w: int, h: int) -> None:
    """Mark the clipped rectangle as free (doors, gaps)."""
    _fill(free, x0, y0, w, h, True)


def _disc(free: np.ndarray, cx: float, cy: float, r: float) -> None:
    """Mark the disc of radius ``r`` px centred at pixel coordinates ``(cx, cy)`` as obstacle."""
    height, width = free.shape
    x0, x1 = max(0, int(cx - r)), min(width, int(cx + r) + 1)
    y0, y1 = max(0, int(cy - r)), min(height, int(cy + r) + 1)
    if x0 >= x1 or y0 >= y1:
        return
    xs = (np.arange(x0, x1) + 0.5 - cx) ** 2
    ys = (np.arange(y0, y1) + 0.5 - cy) ** 2
    free[y0:y1, x0:x1] &= xs[None, :] + ys[:, None] > r * r


def _spanning_doors(nx: int, ny: int, extra: float, rng: np.random.Generator) -> list[tuple[int, int, int, int]]:
    """Edges ``(i, j, i2, j2)`` between grid cells: a random spanning tree plus extra edges.

    A randomised depth-first walk over the ``nx x ny`` cell grid gives the tree (every cell
    reachable); each remaining neighbour pair is added with probability ``extra``.
    """
    seen = np.zeros((nx, ny), dtype=bool)
    edges: set[tuple[int, int, int, int]] = set()
    stack = [(int(rng.integers(nx)), int(rng.integers(ny)))]
    seen[stack[0]] = True
    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        options = [(a, b) for a, b in options if 0 <= a < nx and 0 <= b < ny and not seen[a, b]]
        if not options:
            stack.pop()
            continue
        a, b = options[int(rng.integers(len(options)))]
        seen[a, b] = True
        edges.add((min(i, a), min(j, b), max(i, a), max(j, b)))
        stack.append((a, b))
    for i in range(nx):
        for j in range(ny):
            for a, b in ((i + 1, j), (i, j + 1)):
                if a < nx and b < ny and (i, j, a, b) not in edges and rng.random() < extra:
                    edges.add((i, j, a, b))
    return sorted(edges)


def _grid_walls(
    free: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    thick: int,
    doors: list[tuple[int, int, int, int]],
    door_range: tuple[float, float],
    rng: np.random.Generator,
) -> None:
    """Inner walls of the cell grid cut at ``xs`` x ``ys``, with one door per edge in ``doors``."""
    size = free.shape[0]
    half = thick // 2
    for x in xs[1:-1]:
        _box(free, int(x) - half, 0, thick, size)
    for y in ys[1:-1]:
        _box(free, 0, int(y) - half, size, thick)
    for i, j, a, b in doors:
        width = _span(*door_range, size, rng)
        if a != i:  # horizontal neighbours: door in the vertical wall at xs[a]
            lo, hi = int(ys[j]) + thick + 1, int(ys[j + 1]) - thick - 1 - width
            pos = int(rng.integers(lo, max(lo, hi) + 1))
            _open(free, int(xs[a]) - half - 1, pos, thick + 2, width)
        else:  # vertical neighbours: door in the horizontal wall at ys[b]
            lo, hi = int(xs[i]) + thick + 1, int(xs[i + 1]) - thick - 1 - width
            pos = int(rng.integers(lo, max(lo, hi) + 1))
            _open(free, pos, int(ys[b]) - half - 1, width, thick + 2)


def _furniture(
    free: np.ndarray, x0: int, y0: int, x1: int, y1: int, inset: int, count: int, rng: np.random.Generator
) -> None:
    """Up to ``count`` boxes inside ``[x0, x1) x [y0, y1)``, kept ``inset`` px from its edges."""
    size = free.shape[0]
    ax, bx, ay, by = x0 + inset, x1 - inset, y0 + inset, y1 - inset
    for _ in range(count):
        w, h = _span(6, 30, size, rng), _span(6, 30, size, rng)
        if bx - ax <= w or by - ay <= h:
            continue
        _box(free, int(rng.integers(ax, bx - w)), int(rng.integers(ay, by - h)), w, h)


def rooms(size: int, rng: np.random.Generator) -> np.ndarray:
    """A building of ``nx x ny`` rooms joined by doors; ``(size, size)`` bool, True = free."""
    free = np.ones((size, size), dtype=bool)
    nx, ny = (int(v) for v in rng.integers(2, 6, size=2))
    xs, ys = _splits(size, nx, rng), _splits(size, ny, rng)
    thick = _span(2, 4.99, size, rng)
    doors = _spanning_doors(nx, ny, extra=float(rng.uniform(0.0, 0.5)), rng=rng)
    _grid_walls(free, xs, ys, thick, doors, (10, 22), rng)
    inset = _px(14, size)
    for i in range(nx):
        for j in range(ny):
            if rng.random() < 0.6:
                _furniture(
                    free, int(xs[i]), int(ys[j]), int(xs[i + 1]), int(ys[j + 1]), inset, int(rng.integers(1, 4)), rng
                )
    return free


def offices(size: int, rng: np.random.Generator) -> np.ndarray:
    """Corridors lined with offices, one door per office; ``(size, size)`` bool, True = free."""
    free = np.ones((size, size), dtype=bool)
    thick = _span(2, 4.99, size, rng)
    corridor = _span(16, 32, size, rng)
    # one corridor across the map, or two: the second one splits the offices of one side
    y0 = int(rng.integers(size // 3, 2 * size // 3 - corridor + 1))
    bands = [(0, y0 - thick), (y0 + corridor + thick, size)]
    _box(free, 0, y0 - thick, size, thick)
    _box(free, 0, y0 + corridor, size, thick)
    for top, bottom in bands:
        facing = y0 - thick if bottom <= y0 else y0 + corridor  # the corridor wall of this band
        x = 0
        while x < size:
            width = _span(30, 70, size, rng)
            end = min(size, x + width)
            if end < size:
                _box(free, end - thick, top, thick, bottom - top)
            door = _span(10, 18, size, rng)
            lo, hi = x + thick + 1, end - 2 * thick - 1 - door
            if hi >= lo:
                _open(free, int(rng.integers(lo, hi + 1)), facing - 1, door, thick + 2)
            if end < size and rng.random() < 0.25:  # a door to the next office
                gap = _span(10, 16, size, rng)
                lo2, hi2 = top + thick + 1, bottom - thick - 1 - gap
                if hi2 >= lo2:
                    _open(free, end - thick - 1, int(rng.integers(lo2, hi2 + 1)), thick + 2, gap)
            if rng.random() < 0.6:
                _furniture(free, x, top, end, bottom, _px(12, size), int(rng.integers(1, 3)), rng)
            x = end
    if rng.random() < 0.5:  # a second, perpendicular corridor through both bands
        x0 = int(rng.integers(size // 4, 3 * size // 4 - corridor))
        _open(free, x0, 0, corridor, size)
        _box(free, x0 - thick, 0, thick, y0 - thick)
        _box(free, x0 + corridor, 0, thick, y0 - thick)
        _box(free, x0 - thick, y0 + corridor + thick, thick, size)
        _box(free, x0 + corridor, y0 + corridor + thick, thick, size)
        for side in (x0 - thick, x0 + corridor):  # doors from the offices onto it
            for top, bottom in bands:
                door = _span(10, 18, size, rng)
                if bottom - top > door + 4 * thick:
                    pos = int(rng.integers(top + 2 * thick, bottom - 2 * thick - door))
                    _open(free, side - 1, pos, thick + 2, door)
    if rng.random() < 0.5:
        free = np.ascontiguousarray(free.T)
    return free


def _wall_line(free: np.ndarray, p: tuple[int, int], q: tuple[int, int], thick: int) -> None:
    """A straight wall of ``thick`` px from pixel ``p`` to ``q`` (any direction)."""
    img = free.view(np.uint8)
    cv2.line(img, p, q, color=0, thickness=thick, lineType=cv2.LINE_8)


def thin_walls(size: int, rng: np.random.Generator) -> np.ndarray:
    """Open space with thin walls and U-shaped traps; ``(size, size)`` bool, True = free."""
    free = np.ones((size, size), dtype=bool)
    for _ in range(int(rng.integers(4, 11))):
        thick = int(rng.integers(1, 4))
        length = _span(40, 150, size, rng)
        x, y = (int(v) for v in rng.integers(0, size, size=2))
        if rng.random() < 0.25:
            angle = float(rng.uniform(0.0, np.pi))
            q = (int(x + length * np.cos(angle)), int(y + length * np.sin(angle)))
            _wall_line(free, (x, y), q, thick)
        elif rng.random() < 0.5:
            _box(free, x - length // 2, y, length, thick)
        else:
            _box(free, x, y - length // 2, thick, length)
    for _ in range(int(rng.integers(1, 5))):
        thick = int(rng.integers(1, 4))
        w, d = _span(40, 100, size, rng), _span(40, 100, size, rng)
        trap = np.ones((d, w), dtype=bool)
        trap[:, :thick] = trap[:, w - thick :] = False  # the two arms
        trap[d - thick :, :] = False  # the bottom of the U
        trap = np.rot90(trap, int(rng.integers(4)))
        h2, w2 = trap.shape
        if h2 >= size or w2 >= size:
            continue
        y0, x0 = int(rng.integers(0, size - h2)), int(rng.integers(0, size - w2))
        free[y0 : y0 + h2, x0 : x0 + w2] &= trap
    for _ in range(int(rng.integers(0, 4))):
        cx, cy = (float(v) for v in rng.uniform(0, size, size=2))
        _disc(free, cx, cy, _span(5, 12, size, rng))
    return free


def aisles(size: int, rng: np.random.Generator) -> np.ndarray:
    """Warehouse shelving: rows of shelves split by cross-aisles; ``(size, size)`` bool."""
    free = np.ones((size, size), dtype=bool)
    margin = _span(8, 30, size, rng)
    shelf = _span(6, 16, size, rng)
    aisle = _span(10, 24, size, rng)
    cross = _span(12, 24, size, rng)
    y = margin
    while y + shelf <= size - margin:
        x = margin
        while x < size - margin:
            length = min(_span(40, 120, size, rng), size - margin - x)
            if length > cross:
                _box(free, x, y, length, shelf)
            x += length + cross
        y += shelf + aisle
    for _ in range(int(rng.integers(0, 8))):  # pallets left in the aisles
        side = _span(4, 8, size, rng)
        _box(free, int(rng.integers(0, size - side)), int(rng.integers(0, size - side)), side, side)
    if rng.random() < 0.5:
        free = np.ascontiguousarray(free.T)
    return free


def maze(size: int, rng: np.random.Generator) -> np.ndarray:
    """A braided grid maze; ``(size, size)`` bool, True = free."""
    free = np.ones((size, size), dtype=bool)
    cell = _span(20, 50, size, rng)
    n = max(2, size // cell)
    cuts = _splits(size, n, rng, jitter=0.0)
    thick = _span(2, 6.99, size, rng)
    carved = set(_spanning_doors(n, n, extra=float(rng.uniform(0.0, 0.3)), rng=rng))
    half = thick // 2
    for i in range(n):
        for j in range(n):
            x0, x1, y0, y1 = int(cuts[i]), int(cuts[i + 1]), int(cuts[j]), int(cuts[j + 1])
            if i + 1 < n and (i, j, i + 1, j) not in carved:  # wall to the right neighbour
                _box(free, x1 - half, y0 - half, thick, y1 - y0 + thick)
            if j + 1 < n and (i, j, i, j + 1) not in carved:  # wall to the lower neighbour
                _box(free, x0 - half, y1 - half, x1 - x0 + thick, thick)
    return free


def clutter(size: int, rng: np.random.Generator) -> np.ndarray:
    """Open space strewn with small boxes and discs; ``(size, size)`` bool, True = free."""
    free = np.ones((size, size), dtype=bool)
    count = int(rng.integers(40, 161))
    for _ in range(count):
        side = _span(4, 14, size, rng)
        x, y = (float(v) for v in rng.uniform(0, size, size=2))
        if rng.random() < 0.5:
            _box(free, int(x), int(y), side, _span(4, 14, size, rng))
        else:
            _disc(free, x, y, side / 2)
    return free


_GENERATORS: Final[dict[str, Generator]] = {
    "rooms": rooms,
    "offices": offices,
    "thin_walls": thin_walls,
    "aisles": aisles,
    "maze": maze,
    "clutter": clutter,
}


def draw_map(family: str, spec: MapSpec, rng: np.random.Generator) -> np.ndarray:
    """One map of ``family`` at ``spec.map_size`` px (``random`` uses the rest of ``spec``).

    Returns:
        ``(map_size, map_size)`` bool, True = free.

    Raises:
        KeyError: an unknown family (the config check names the field before any work).
    """
    if family == "random":
        return random_map(spec, rng)
    return _GENERATORS[family](spec.map_size, rng)


def family_code(name: str) -> int:
    """The code of ``name`` in the dataset's ``family`` array (its index in :data:`FAMILY_NAMES`)."""
    return FAMILY_NAMES.index(name)
