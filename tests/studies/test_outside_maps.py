"""studies.outside_maps: real Moving AI files in a folder, the shipped geodesic network through
the plugin's netInfer, pairs on the map's largest free component."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plugin.world.occupancy import OccupancyMap
from studies.outside_maps import MODELS, main, query_pairs

#: Four rooms in a row (81 x 9 cells), joined by one-cell doors, as on Moving AI's room maps: at
#: the network's 300 px a door is 3.7 px wide, too narrow for the training maps' clearance of 3 px
ROOMS = [
    "@" * 81,
    *(["@" + ("." * 19 + "@") * 4] * 3),
    "@" + "." * 79 + "@",
    *(["@" + ("." * 19 + "@") * 4] * 3),
    "@" * 81,
]


def _write(folder: Path, name: str, rows: list[str]) -> Path:
    path = folder / name
    path.write_text(f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows) + "\n")
    return path


def test_pairs_lie_on_the_largest_free_component(tmp_path: Path) -> None:
    rows = [*ROOMS, "@.." + "@" * 78, "@" * 81]  # and a 2-cell pocket below the rooms
    occ = OccupancyMap.from_movingai(_write(tmp_path, "m.map", rows), resolution=0.1)
    pairs = query_pairs(occ, 4, np.random.default_rng(0))
    assert len(pairs) == 4
    for start, goal in pairs:
        for xy in (start, goal):
            col, row = np.rint(occ.world_to_grid(xy)).astype(int)
            assert occ.free[row, col] and row < 9  # free, and not in the pocket below the rooms


def test_the_geodesic_network_connects_rooms_joined_by_one_cell_doors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _write(tmp_path, "rooms.map", ROOMS)
    out = tmp_path / "table.md"
    assert main([str(tmp_path), "--pairs", "3", "--models", str(MODELS[1]), "--out", str(out)]) == 0
    text = out.read_text()
    assert "| rooms | 9 x 81 | 3/3 /" in text
    assert "every pair connects on 1 of 1 maps" in text and text in capsys.readouterr().out + "\n"


def test_a_folder_without_maps_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="no .map file"):
        main([str(tmp_path)])
    with pytest.raises(SystemExit, match="--cell-px"):
        main([str(tmp_path), "--cell-px", "0"])
