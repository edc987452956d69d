"""``python -m datagen.preview [DATASET] [--out PNG] [--num N] [--split S] [--per-family]``: a picture of samples.

``--per-family`` draws the first ``N`` samples of each map family in the split, one family a row.

Each panel: obstacles (dark), the A* path (blue), points coloured by label (orange = 1, grey =
0), start (green) and goal (red).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from datagen.reader import Dataset, open_dataset  # noqa: E402


def render_preview(ds: Dataset, rows: list[int], out: Path, columns: int = 3) -> Path:
    """Draw the given rows of ``ds`` in a grid and write a PNG to ``out``; returns ``out``."""
    if not rows:
        raise ValueError("rows must name at least one sample")
    cols = min(columns, len(rows))
    lines = (len(rows) + cols - 1) // cols
    fig, axes = plt.subplots(lines, cols, figsize=(4 * cols, 4 * lines), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for ax, row in zip(axes.ravel(), rows):
        s = ds.sample(row)
        ax.imshow(s.map, cmap="gray", vmin=-0.6, vmax=1.0, interpolation="nearest")
        near = s.labels.astype(bool)
        ax.scatter(s.points[~near, 0], s.points[~near, 1], s=5, c="#9e9e9e", linewidths=0)
        ax.scatter(s.points[near, 0], s.points[near, 1], s=7, c="#ff8c00", linewidths=0)
        ax.plot(s.path[:, 0], s.path[:, 1], c="#1f5fd1", lw=1.2)
        ax.scatter(*s.start, s=40, c="#1fa31f", edgecolors="k", zorder=3)
        ax.scatter(*s.goal, s=40, c="#d11f1f", edgecolors="k", zorder=3)
        ax.set_title(
            f"#{s.index} {s.family} {s.split}  cost {s.cost:.1f} px  {int(near.sum())}/{near.size} near", fontsize=9
        )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> None:
    """Command-line front end (see module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m datagen.preview", description=__doc__)
    parser.add_argument("dataset", nargs="?", default="data/dataset", help="dataset dir or .h5 file")
    parser.add_argument("--out", default="data/preview.png", help="PNG to write")
    parser.add_argument("--num", type=int, default=6, help="samples to draw (>= 1)")
    parser.add_argument("--split", default="val", choices=("train", "val", "test"))
    parser.add_argument("--per-family", action="store_true", help="--num samples of each family, a row each")
    args = parser.parse_args(argv)
    if args.num < 1:
        parser.error(f"--num must be >= 1, got {args.num}")
    with open_dataset(args.dataset) as ds:
        rows = ds.indices(args.split)
        columns = 3
        if args.per_family:
            codes = ds.family_codes[rows]
            rows = np.concatenate([rows[codes == c][: args.num] for c in np.unique(codes)])
            columns = args.num
        else:
            rows = rows[: args.num]
        if not rows.size:
            parser.error(f"split {args.split!r} of {args.dataset} is empty")
        out = render_preview(ds, rows.tolist(), Path(args.out), columns=columns)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
