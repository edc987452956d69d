"""A* per query on 512 px maps of the Moving AI kinds (octile, clearance 0), next to a reference op.

    .venv/bin/python -m studies.bench_astar                          # this checkout's datagen.astar
    .venv/bin/python -m studies.bench_astar --versus /tmp/base       # and another checkout's, same run
    .venv/bin/python -m studies.bench_astar --maps DIR               # Moving AI .map + .map.scen files

Without ``--maps``, the maps are made here, in the Moving AI ``.map`` text format and read back
with its parser: ``random512-20`` (each cell blocked with probability 0.2), ``maze512-4`` (a
perfect maze, corridors 4 px, walls 1 px) and ``room512-32`` (32 px rooms, 1 px walls, a door of
1-8 px in every wall segment, a tenth of the segments removed), each with ``--queries``
start-goal pairs drawn uniformly in the largest 4-connected region (a fixed seed). With
``--maps``, every ``X.map`` with an ``X.map.scen`` beside it is used, its first ``--queries`` rows.

Each query is timed ``--rounds`` times (the public ``shortest_path(free, start, goal)``, which
includes its input checks); its time is the minimum over rounds, the figure the median over
queries. The reference is OpenCV's exact distance transform of the same 512 px maps, one thread,
timed in the same rounds: the A* / reference ratio is what survives the load of a shared machine.
Optimality: every cost against ``scipy.sparse.csgraph.dijkstra`` on the grid graph (no corner
cutting); with ``--versus``, every path is compared cell by cell with the other checkout's.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from datagen import astar
from plugin.world.mapfiles import parse_movingai_grid
from plugin.world.movingai import load_scen

SIZE = 512
SQRT2 = float(np.sqrt(2.0))


def random_map(rng: np.random.Generator, density: float = 0.2) -> np.ndarray:
    """``random512-XX``: each cell blocked with probability ``density``. True = free."""
    return rng.random((SIZE, SIZE)) >= density


def maze_map(rng: np.random.Generator, corridor: int = 4) -> np.ndarray:
    """``maze512-W``: a perfect maze (random depth-first), corridors ``corridor`` px, walls 1 px."""
    pitch = corridor + 1
    n = SIZE // pitch
    free = np.zeros((SIZE, SIZE), dtype=bool)
    seen = np.zeros((n, n), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    free[:corridor, :corridor] = True
    while stack:
        cx, cy = stack[-1]
        options = [
            (cx + dx, cy + dy)
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= cx + dx < n and 0 <= cy + dy < n and not seen[cy + dy, cx + dx]
        ]
        if not options:
            stack.pop()
            continue
        nx, ny = options[int(rng.integers(len(options)))]
        seen[ny, nx] = True
        x0, y0 = min(cx, nx) * pitch, min(cy, ny) * pitch
        free[y0 : y0 + (pitch if ny != cy else 0) + corridor, x0 : x0 + (pitch if nx != cx else 0) + corridor] = True
        stack.append((nx, ny))
    return free


def room_map(rng: np.random.Generator, room: int = 32) -> np.ndarray:
    """``roomXXX-R``: ``room`` px rooms, 1 px walls, a 1-8 px door in each wall segment (10 % open)."""
    free = np.ones((SIZE, SIZE), dtype=bool)
    pitch = room + 1
    for k in range(1, SIZE // pitch + 1):
        w = k * pitch - 1
        if w >= SIZE:
            break
        free[:, w] = False
        free[w, :] = False
        for j in range(0, SIZE, pitch):  # one door per segment, across both walls at index k
            for vertical in (True, False):
                if rng.random() < 0.1:
                    lo, hi = j, min(j + room, SIZE)
                    door = (lo, hi)
                else:
                    width = int(rng.integers(1, 9))
                    lo = j + int(rng.integers(0, max(1, room - width)))
                    door = (lo, min(lo + width, SIZE))
                if vertical:
                    free[door[0] : door[1], w] = True
                else:
                    free[w, door[0] : door[1]] = True
    return free


def to_movingai(free: np.ndarray, name: str) -> str:
    """The grid as a Moving AI ``.map`` text (``.`` free, ``@`` blocked)."""
    rows = ["".join("." if v else "@" for v in row) for row in free]
    return f"type octile\nheight {free.shape[0]}\nwidth {free.shape[1]}\nmap\n" + "\n".join(rows) + "\n"


def largest_region_cells(free: np.ndarray) -> np.ndarray:
    """``(M, 2)`` ``(x, y)`` cells of the largest 4-connected free region (all mutually reachable)."""
    count, labels = cv2.connectedComponents(free.view(np.uint8), connectivity=4)
    sizes = np.bincount(labels[free], minlength=count)
    ys, xs = np.nonzero(labels == int(np.argmax(sizes)))
    return np.stack([xs, ys], axis=1)


def made_problems(
    queries: int, seed: int
) -> list[tuple[str, np.ndarray, list[tuple[tuple[int, int], tuple[int, int]]]]]:
    """The three generated maps (through the Moving AI text format) and their queries."""
    rng = np.random.default_rng(seed)
    out = []
    for name, make in (("random512-20", random_map), ("maze512-4", maze_map), ("room512-32", room_map)):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{name}.map"
            path.write_text(to_movingai(make(rng), name))
            free = parse_movingai_grid(path) == ord(".")
        cells = largest_region_cells(free)
        pairs = cells[rng.integers(len(cells), size=(queries, 2))]
        out.append((name, free, [(tuple(map(int, a)), tuple(map(int, b))) for a, b in pairs]))
    return out


def file_problems(
    folder: Path, queries: int
) -> list[tuple[str, np.ndarray, list[tuple[tuple[int, int], tuple[int, int]]]]]:
    """Every ``X.map`` of ``folder`` with an ``X.map.scen``: its first ``queries`` problems."""
    out = []
    for map_file in sorted(folder.glob("*.map")):
        scen = map_file.with_name(map_file.name + ".scen")
        if not scen.is_file():
            continue
        free = parse_movingai_grid(map_file) == ord(".")
        problems = [(p.start, p.goal) for p in load_scen(scen)[:queries]]
        out.append((map_file.stem, free, problems))
    return out


def grid_graph(free: np.ndarray):
    """The 8-connected grid graph without corner cutting (CSR, weights 1 and sqrt 2)."""
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
        ys, xs = np.mgrid[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)]
        ok = free[ys, xs] & free[ys + dy, xs + dx]
        if dx and dy:
            ok &= free[ys, xs + dx] & free[ys + dy, xs]
        rows.append(idx[ys, xs][ok])
        cols.append(idx[ys + dy, xs + dx][ok])
        weights.append(np.full(int(ok.sum()), SQRT2 if dx and dy else 1.0))
    r, c, wt = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
    return coo_matrix((wt, (r, c)), shape=(h * w, h * w)).tocsr()


def load_version(root: Path) -> ModuleType:
    """``datagen/astar.py`` of another checkout as a module of its own."""
    spec = importlib.util.spec_from_file_location("astar_versus", root / "datagen" / "astar.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules["astar_versus"] = module
    spec.loader.exec_module(module)
    return module


def reference_op(free: np.ndarray) -> float:
    """Seconds of one OpenCV exact distance transform of ``free``."""
    grid = free.view(np.uint8)
    t0 = time.perf_counter()
    cv2.distanceTransform(grid, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--queries", type=int, default=100, help="queries per map")
    parser.add_argument("--rounds", type=int, default=5, help="timings per query (the minimum is kept)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--maps", type=Path, help="folder of Moving AI .map + .map.scen files")
    parser.add_argument("--versus", type=Path, help="another checkout: its datagen/astar.py timed in the same rounds")
    parser.add_argument("--no-check", action="store_true", help="skip the Dijkstra optimality check")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    problems = file_problems(args.maps, args.queries) if args.maps else made_problems(args.queries, args.seed)
    versions = {"this": astar}
    if args.versus:
        versions["versus"] = load_version(args.versus)
    for module in versions.values():  # compile / load the numba cache outside the timing
        module.shortest_path(problems[0][1], *problems[0][2][0])
    queries = [(name, free, s, g) for name, free, pairs in problems for s, g in pairs]
    best = {v: [np.inf] * len(queries) for v in versions}
    ref = [np.inf] * len(problems)
    results: dict[str, list] = {v: [None] * len(queries) for v in versions}
    clock = time.perf_counter
    for _ in range(args.rounds):
        for i, (name, free, s, g) in enumerate(queries):
            for v, module in versions.items():  # interleaved: both see the same load
                t0 = clock()
                out = module.shortest_path(free, s, g)
                best[v][i] = min(best[v][i], clock() - t0)
                results[v][i] = out
        for j, (_, free, _) in enumerate(problems):
            ref[j] = min(ref[j], min(reference_op(free) for _ in range(3)))
    ref_ms = 1e3 * statistics.median(ref)
    print(
        f"{len(queries)} queries on {len(problems)} maps of {problems[0][1].shape[1]} px "
        f"({', '.join(p[0] for p in problems)}), {args.rounds} rounds"
    )
    print(f"reference: OpenCV exact distance transform of one map, median {ref_ms:.3f} ms\n")
    print("| A* | median ms per query | mean ms | max ms | median / reference |")
    print("|---|---|---|---|---|")
    for v in versions:
        ms = 1e3 * np.array(best[v])
        print(f"| {v} | {np.median(ms):.3f} | {ms.mean():.3f} | {ms.max():.3f} | {np.median(ms) / ref_ms:.3f} |")
    if args.versus:
        ratio = np.median(best["this"]) / np.median(best["versus"])
        same = sum(
            (a is None and b is None)
            or (a is not None and b is not None and np.array_equal(a[0], b[0]) and a[1] == b[1])
            for a, b in zip(results["this"], results["versus"])
        )
        print(f"\nthis / versus (median): {ratio:.3f}; identical paths and costs: {same} of {len(queries)}")
    if not args.no_check:
        optimal = 0
        offset = 0
        for _, free, pairs in problems:
            graph = grid_graph(free)
            width = free.shape[1]
            for k in range(0, len(pairs), 16):  # 16 sources at a time: 16 x H x W float64
                chunk = pairs[k : k + 16]
                dist = dijkstra(graph, indices=[s[1] * width + s[0] for s, _ in chunk])
                for row, (_, goal) in enumerate(chunk):
                    got = results["this"][offset + k + row]
                    expected = dist[row, goal[1] * width + goal[0]]
                    cost = np.inf if got is None else got[1]
                    optimal += bool(cost == expected or abs(cost - expected) <= 1e-9)
            offset += len(pairs)
        print(f"optimal (Dijkstra): {optimal} of {len(queries)}")


if __name__ == "__main__":
    main()
