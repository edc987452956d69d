"""Moving AI .scen files: parsing, refusals and the (x, y) = (column, row from the top) convention."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plugin.world.movingai import load_scen, problem_start_goal
from plugin.world.occupancy import OccupancyMap

MAP = "type octile\nheight 4\nwidth 6\nmap\n......\n.@@...\n......\n......\n"
SCEN = "version 1\n0\tsmall.map\t6\t4\t0\t0\t5\t3\t5.82842712\n1\tsmall.map\t6\t4\t5\t0\t0\t3\t5.82842712\n"


@pytest.fixture()
def files(tmp_path: Path) -> tuple[Path, Path]:
    (tmp_path / "small.map").write_text(MAP)
    (tmp_path / "small.map.scen").write_text(SCEN)
    return tmp_path / "small.map", tmp_path / "small.map.scen"


def test_problems_are_read_with_their_fields(files) -> None:
    _, scen = files
    problems = load_scen(scen)
    assert len(problems) == 2
    p = problems[1]
    assert (p.bucket, p.map_name, p.width, p.height, p.start, p.goal, p.line) == (
        1,
        "small.map",
        6,
        4,
        (5, 0),
        (0, 3),
        3,
    )
    assert p.optimal_length == pytest.approx(5.82842712)


def test_x_is_the_column_and_y_the_row_from_the_top(files) -> None:
    path, scen = files
    occ = OccupancyMap.from_movingai(path, resolution=0.5, origin=(10.0, 20.0))
    start, goal = problem_start_goal(load_scen(scen)[0], occ)
    # (0, 0) is the upper-left cell: x 10.25, y = 20 + 4 * 0.5 - 0.25 (top row); (5, 3) lower-right
    np.testing.assert_allclose(start, [10.25, 21.75])
    np.testing.assert_allclose(goal, [12.75, 20.25])
    np.testing.assert_array_equal(occ.world_to_cell(start), [0, 0])
    assert not occ.is_free_m(occ.grid_to_world([1, 1])) and occ.is_free_m(occ.grid_to_world([1, 0]))  # '@' at row 1


def test_a_scen_for_another_size_is_scaled_to_the_map(tmp_path: Path) -> None:
    (tmp_path / "half.scen").write_text("version 1.0\n0\tbig.map\t12\t8\t0\t0\t11\t7\t1\n")
    occ = OccupancyMap(np.ones((4, 6), bool), resolution=1.0)
    start, goal = problem_start_goal(load_scen(tmp_path / "half.scen")[0], occ)
    np.testing.assert_allclose(occ.world_to_grid(np.stack([start, goal])), [[-0.25, -0.25], [5.25, 3.25]])


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0\tm.map\t6\t4\t0\t0\t5\t3\t1\n", ":1: expected a 'version 1' line first"),
        ("version 2\n0\tm.map\t6\t4\t0\t0\t5\t3\t1\n", ":1: only version 1 (or 1.0) is supported, got 'version 2'"),
        (
            "version 1\n0\tm.map\t6\t4\t0\t0\t5\t3\n",
            ":2: expected 9 fields (bucket map width height start_x start_y goal_x goal_y optimal_length), got 8",
        ),
        ("version 1\n0\tm.map\t6\t4\t0\t0.5\t5\t3\t1\n", ":2: start_y must be an integer, got '0.5'"),
        ("version 1\n0\tm.map\t6\t4\t0\t0\t6\t3\t1\n", ":2: goal_x 6 is outside the width 6"),
        ("version 1\n0\tm.map\t6\t4\t0\t0\t5\t3\tfar\n", ":2: optimal_length must be a number, got 'far'"),
        ("version 1\n\n", ": holds no problem"),
    ],
)
def test_malformed_scen_files_are_refused_naming_file_and_line(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "bad.scen"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_scen(path)
    assert str(info.value) == f"{path}{expected}"


def test_missing_scen_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope.scen"):
        load_scen(tmp_path / "nope.scen")
