"""netInfer on maps of outside benchmarks: does the network connect start and goal?

    python -m studies.outside_maps DIR [--pairs 5] [--seed 0] [--cell-px 1] [--max-iter 5]
        [--out FILE.md] [--models checkpoints/namr_pointnet2.onnx checkpoints/namr_pointnet2_geodesic.onnx]

Every Moving AI ``.map`` file in ``DIR`` (the Moving AI Lab's rooms, mazes, random, warehouse,
city and game maps; none ships with the project) is loaded (``OccupancyMap.from_movingai``) with each cell drawn as ``--cell-px`` x ``--cell-px``
pixels (e.g. 8: a 32-cell map becomes 256 px, a 128-cell one 1024 px; 0.1 m a cell: the
resolution does not matter to ``netInfer``, which works in pixels of the network's input size). Per map, ``--pairs`` start and goal pairs
are drawn with ``--seed``: both on free cells of the map's largest 8-connected free component,
the pair the farthest apart (Euclidean) of 32 random draws, so every query has an answer. Each
network (:class:`plugin.guidance.heuristic.NeuralHeuristic`, the plugin's defaults except
``--max-iter``) infers once per pair; the table gives per map and network the pairs whose
region connects start and goal, the mean network passes and the reason of a failure.

A map counts as connected for a network when every pair connects.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

import plugin
from plugin.guidance.heuristic import NeuralHeuristic
from plugin.world.occupancy import OccupancyMap

ROOT = Path(__file__).resolve().parents[1]
MODELS = [ROOT / "checkpoints" / "namr_pointnet2.onnx", ROOT / "checkpoints" / "namr_pointnet2_geodesic.onnx"]
RESOLUTION = 0.1
DRAWS = 32


def query_pairs(occ: OccupancyMap, pairs: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """``pairs`` (start, goal) pairs, metres ``(2,)`` each, on the largest 8-connected free
    component: each the farthest apart of :data:`DRAWS` random pairs of its cells."""
    _, labels, stats, _ = cv2.connectedComponentsWithStats(occ.free.astype(np.uint8), connectivity=8)
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    rows, cols = np.nonzero(labels == biggest)
    out = []
    for _ in range(pairs):
        a, b = rng.integers(0, rows.size, size=(2, DRAWS))
        k = int(np.argmax(np.hypot(rows[a] - rows[b], cols[a] - cols[b])))
        cells = [np.array([float(cols[i]), float(rows[i])]) for i in (a[k], b[k])]
        out.append((occ.grid_to_world(cells[0]), occ.grid_to_world(cells[1])))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a folder of Moving AI .map files")
    parser.add_argument("--models", nargs="+", type=Path, default=MODELS)
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cell-px", type=int, default=1, help="pixels per map cell, each axis (>= 1)")
    parser.add_argument("--max-iter", type=int, default=5, help="netInfer passes (the plugin's default 5)")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here (Markdown)")
    args = parser.parse_args(argv)
    if args.cell_px < 1 or args.pairs < 1:
        raise SystemExit(f"--cell-px and --pairs must be >= 1, got {args.cell_px} and {args.pairs}")
    files = sorted(args.folder.glob("*.map"))
    if not files:
        raise SystemExit(f"no .map file in {args.folder}")
    models = [plugin.OnnxRegionModel(str(m)) for m in args.models]
    names = [m.stem for m in args.models]
    head = "| map | H x W | " + " | ".join(f"{n}: connected / passes / failure" for n in names) + " |"
    lines = [head, "|---|---|" + "---|" * len(names)]
    whole: Counter[str] = Counter()
    share: Counter[str] = Counter()
    tic = time.perf_counter()
    for path in tqdm(files, desc="maps"):
        cells = OccupancyMap.from_movingai(path, resolution=RESOLUTION).free
        block = np.ones((args.cell_px, args.cell_px), dtype=bool)
        occ = OccupancyMap(np.kron(cells, block).astype(bool), RESOLUTION / args.cell_px)
        queries = query_pairs(occ, args.pairs, np.random.default_rng(args.seed))
        row = []
        for name, model in zip(names, models):
            with NeuralHeuristic(model, occ, max_iter=args.max_iter, deterministic=True, seed=args.seed) as h:
                results = [h.infer(s, g) for s, g in queries]
            ok = sum(r.connected for r in results)
            share[name] += ok
            whole[name] += ok == len(results)
            reasons = Counter(r.reason for r in results if not r.connected)
            why = "; ".join(f"{n} x {r}" for r, n in reasons.most_common()) or "-"
            passes = np.mean([r.iterations for r in results])
            row.append(f"{ok}/{len(results)} / {passes:.1f} / {why}")
        lines.append(f"| {path.stem} | {occ.shape[0]} x {occ.shape[1]} | " + " | ".join(row) + " |")
    total = len(files) * args.pairs
    lines += [
        "",
        *(
            f"- {n}: every pair connects on {whole[n]} of {len(files)} maps; {share[n]} of {total} pairs connect"
            for n in names
        ),
        f"- {len(files)} maps, {args.pairs} pairs a map, seed {args.seed}, {args.cell_px} px a cell, max_iter {args.max_iter}; "
        f"{time.perf_counter() - tic:.0f} s",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
