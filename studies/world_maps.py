"""Draw the three benchmark maps side by side: ``python -m studies.world_maps [--out PNG]``.

Writes ``docs/img/maps.png`` by default: the 300 px maps drawn at 2x with start (red), goal
(green), and the ``dynamic2`` crowd (seed 0) at t = 0 with its next 30 s of walking; see
docs/world.md. Drawing uses :mod:`bench.draw`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench.draw import draw_pedestrians, draw_polyline, draw_start_goal, label, render_map, tile, write_image
from bench.crowds import make_crowd
from bench.scenarios import BASE_SIZE, SCENARIO_MAPS, make_scenario

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "maps.png"
TRACK_COLOR = (120, 180, 255)


def draw_scenarios(size: int, crowd: str | None, seed: int, seconds: float, scale: int) -> np.ndarray:
    """One tile per map: obstacles, start/goal and optionally a crowd at t = 0 with its tracks."""
    tiles = []
    for name in SCENARIO_MAPS:
        sc = make_scenario(name, size)
        img = render_map(sc.map, scale)
        if crowd is not None:
            people = make_crowd(crowd, sc, seed=seed, duration=max(seconds, 1.0))
            xy, _ = people.positions_at(np.linspace(0.0, seconds, 200))
            for track in xy:
                draw_polyline(img, sc.map, track, TRACK_COLOR, scale, thickness=1)
            draw_pedestrians(img, sc.map, people.positions(0.0), 0.3, scale)
        draw_start_goal(img, sc.map, sc.start_pose[:2], sc.goal_xy, scale)
        tiles.append(label(img, f"{name} ({size} px, {sc.map.width_m:.1f} m)"))
    return tile(tiles, cols=len(tiles))


def main() -> None:
    parser = argparse.ArgumentParser(description="Draw Map-1/2/3 with a built-in crowd.")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--size", type=int, default=BASE_SIZE)
    parser.add_argument("--crowd", default="dynamic2", help="built-in crowd, or 'none'")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=30.0, help="length of the drawn tracks")
    parser.add_argument("--scale", type=int, default=2)
    args = parser.parse_args()
    crowd = None if args.crowd == "none" else args.crowd
    img = draw_scenarios(args.size, crowd, args.seed, args.seconds, args.scale)
    print(f"wrote {write_image(args.out, img)}")


if __name__ == "__main__":
    main()
