"""Moving AI ``.scen`` scenario files: start / goal pairs on a ``.map`` grid, in world metres.

Format (https://movingai.com/benchmarks/formats.html): a ``version 1`` (or ``version 1.0``) line,
then one problem per line with nine tab-separated fields ``bucket map width height start_x
start_y goal_x goal_y optimal_length``.

Grid convention: Moving AI ``(x, y)`` is ``(column, row)`` with ``(0, 0)`` the upper-left cell
and y growing **downwards** (row 0 is the file's first grid row) -- the same frame as
:class:`plugin.world.occupancy.OccupancyMap`'s cells, so a problem's cells go to world metres
through :meth:`OccupancyMap.grid_to_world` (the cell centres). When the ``.scen``'s width and
height differ from the map's, the cells are scaled to the map, as the format asks. The optimal
length counts cells with sqrt(2) diagonals and no corner cutting; times the resolution it is
metres (for the map the ``.scen`` was made for).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plugin.world.occupancy import OccupancyMap

__all__ = ["ScenProblem", "load_scen", "problem_start_goal"]


@dataclass(frozen=True)
class ScenProblem:
    """One line of a ``.scen`` file.

    Attributes:
        bucket: the file's difficulty bucket.
        map_name: the ``.map`` file the problem was made for (as written in the file).
        width, height: that map's size, cells.
        start, goal: ``(x, y)`` = ``(column, row from the top)`` cells.
        optimal_length: shortest octile path length, cells.
        line: the line number in the file (for messages).
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float
    line: int


def _fields(line: str) -> list[str]:
    return line.split("\t") if "\t" in line else line.split()


def _parse_problem(file: Path, number: int, line: str) -> ScenProblem:
    fields = [f.strip() for f in _fields(line)]
    if len(fields) != 9:
        raise ValueError(
            f"{file}:{number}: expected 9 fields (bucket map width height start_x start_y goal_x goal_y "
            f"optimal_length), got {len(fields)}"
        )
    names = ("bucket", "width", "height", "start_x", "start_y", "goal_x", "goal_y")
    values: dict[str, int] = {}
    for name, text in zip(names, [fields[0], *fields[2:8]]):
        try:
            values[name] = int(text)
        except ValueError:
            raise ValueError(f"{file}:{number}: {name} must be an integer, got {text!r}") from None
    try:
        optimal = float(fields[8])
    except ValueError:
        raise ValueError(f"{file}:{number}: optimal_length must be a number, got {fields[8]!r}") from None
    if values["width"] <= 0 or values["height"] <= 0:
        raise ValueError(
            f"{file}:{number}: width and height must be positive, got {values['width']}x{values['height']}"
        )
    for name, limit in (("start_x", "width"), ("start_y", "height"), ("goal_x", "width"), ("goal_y", "height")):
        if not 0 <= values[name] < values[limit]:
            raise ValueError(f"{file}:{number}: {name} {values[name]} is outside the {limit} {values[limit]}")
    if not (math.isfinite(optimal) and optimal >= 0.0):
        raise ValueError(f"{file}:{number}: optimal_length must be a finite number >= 0, got {fields[8]!r}")
    return ScenProblem(
        bucket=values["bucket"],
        map_name=fields[1],
        width=values["width"],
        height=values["height"],
        start=(values["start_x"], values["start_y"]),
        goal=(values["goal_x"], values["goal_y"]),
        optimal_length=optimal,
        line=number,
    )


def load_scen(path: str | os.PathLike[str]) -> list[ScenProblem]:
    """Read a Moving AI ``.scen`` file (blank lines skipped).

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: no ``version`` line first, a line without nine fields, a non-integer
            coordinate, a cell outside the width / height, or no problem at all (one line naming
            the file and the line).
    """
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"Moving AI scenario file not found: {file}")
    try:
        lines = file.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{file}: not a text file (byte {exc.start})") from None
    numbered = [(k, line) for k, line in enumerate(lines, start=1) if line.strip()]
    if not numbered or numbered[0][1].split()[0].lower() != "version":
        raise ValueError(f"{file}:1: expected a 'version 1' line first")
    words = numbered[0][1].split()
    if len(words) != 2 or words[1] not in ("1", "1.0"):
        raise ValueError(f"{file}:{numbered[0][0]}: only version 1 (or 1.0) is supported, got {numbered[0][1]!r}")
    problems = [_parse_problem(file, k, line) for k, line in numbered[1:]]
    if not problems:
        raise ValueError(f"{file}: holds no problem")
    return problems


def problem_start_goal(problem: ScenProblem, occupancy_map: OccupancyMap) -> tuple[np.ndarray, np.ndarray]:
    """A problem's start and goal cell centres in world metres on ``occupancy_map``.

    Cells are scaled from the ``.scen``'s ``width x height`` to the map's size when they differ
    (cell centre ``x + 0.5`` scaled, minus 0.5), then converted with
    :meth:`OccupancyMap.grid_to_world`.

    Returns:
        ``start_xy (2,)`` and ``goal_xy (2,)`` metres.
    """
    h, w = occupancy_map.shape
    cells = np.array([problem.start, problem.goal], dtype=np.float64)
    if (problem.width, problem.height) != (w, h):
        cells = (cells + 0.5) * np.array([w / problem.width, h / problem.height]) - 0.5
    world = occupancy_map.grid_to_world(cells)
    return world[0], world[1]
