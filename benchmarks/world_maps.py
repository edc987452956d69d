"""Draw the three benchmark maps side by side: ``python -m benchmarks.world_maps [out.png] [size]``.

Writes ``docs/img/maps.png`` by default: the 300 px maps drawn at 2x, with the ``dynamic2``
crowd (seed 0) at t = 0 and its first 30 s of walking; see docs/world.md.
"""

from __future__ import annotations

import sys
from pathlib import Path

from plugin.scenarios import BASE_SIZE, draw_maps


def main(argv: list[str]) -> None:
    out = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "docs" / "img" / "maps.png"
    size = int(argv[1]) if len(argv) > 1 else BASE_SIZE
    out.parent.mkdir(parents=True, exist_ok=True)
    draw_maps(str(out), size=size, scale=2, crowd="dynamic2", seed=0)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
