"""Time one ``netInfer`` (featurise + PointNet++ indices + onnxruntime + BFS) on random maps.

Runs in a process without torch (checked at the end). Maps are the training distribution
(``datagen.maps.random_map`` with the default ``DatagenConfig``), start/goal as in the data set.

    .venv/bin/python -m benchmarks.bench_netinfer --model checkpoints/namr_pointnet2.onnx --runs 100

Prints a markdown table of medians (ms) per stage: ``featurise`` (sampling + features),
``indices`` (``compute_indices``), ``ort`` (``session.run``), ``bfs``, ``total`` (wall time of the
whole :func:`plugin.region.net_infer` call), for one network pass (``max_iter=1``) and for the
full iterative call (``--max-iter``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from datagen.config import DatagenConfig
from datagen.maps import draw_start_goal, random_map
from plugin.features import clearance_map
from plugin.heuristic import DEFAULT_LINK_RADIUS_PX, DEFAULT_MAX_ITER, NeuralHeuristic, OnnxRegionModel
from plugin.occupancy import OccupancyMap
from plugin.region import net_infer

STAGES = ("featurise", "indices", "ort", "bfs", "total")


def default_model() -> Path:
    """The shipped checkpoint ``checkpoints/*.onnx`` (the first in name order)."""
    found = sorted(Path(__file__).resolve().parents[1].glob("checkpoints/*.onnx"))
    if not found:
        raise SystemExit("no checkpoints/*.onnx: pass --model (e.g. an export of an untrained model)")
    return found[0]


def draw_queries(runs: int, seed: int) -> list[tuple[np.ndarray, tuple[int, int], tuple[int, int]]]:
    """``runs`` random training-distribution maps with a start and a goal each."""
    cfg = DatagenConfig()
    spec = cfg.map_spec()
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < runs:
        free = random_map(spec, rng)
        pair = draw_start_goal(free, spec.min_start_goal_dist * spec.scale, rng)
        if pair is not None:
            out.append((free, pair[0], pair[1]))
    return out


def time_net_infer(model: OnnxRegionModel, queries, max_iter: int, seed: int, desc: str) -> dict[str, np.ndarray]:
    """Per-query seconds of every stage, plus iterations and connected flags."""
    rows: dict[str, list[float]] = {name: [] for name in (*STAGES, "iterations", "connected", "region")}
    for k, (free, start, goal) in enumerate(tqdm(queries, desc=desc, leave=False)):
        clearance = clearance_map(free)  # per map, not per query: NeuralHeuristic caches it
        before = model.stats()
        t0 = time.perf_counter()
        region = net_infer(
            model.predict, free, start, goal,
            num_points=model.num_points, threshold=model.threshold, max_iter=max_iter,
            link_radius_px=DEFAULT_LINK_RADIUS_PX, rng=np.random.default_rng([seed, k]), clearance=clearance,
        )
        total = time.perf_counter() - t0
        after = model.stats()
        rows["featurise"].append(region.timings["featurise"])
        rows["indices"].append(after["indices_s"] - before["indices_s"])
        rows["ort"].append(after["ort_s"] - before["ort_s"])
        rows["bfs"].append(region.timings["bfs"])
        rows["total"].append(total)
        rows["iterations"].append(region.iterations)
        rows["connected"].append(float(region.connected))
        rows["region"].append(float(region.mask.mean()))
    return {name: np.asarray(values) for name, values in rows.items()}


def time_heuristic(model: OnnxRegionModel, size: int, runs: int, seed: int) -> float:
    """Median ms of ``NeuralHeuristic.infer`` (world frame, resampling done once) on a ``size`` map."""
    queries = draw_queries(1, seed)
    free = queries[0][0]
    if size != free.shape[0]:
        import cv2

        free = cv2.resize(free.astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST).astype(bool)
    occ = OccupancyMap(free, resolution=0.054 * 300 / size)
    rng = np.random.default_rng(seed)
    cells = np.argwhere(free)[:, ::-1]
    times = []
    with NeuralHeuristic(model, occ, max_iter=1, seed=seed) as heuristic:
        for _ in range(runs):
            a, b = cells[rng.integers(len(cells), size=2)]
            t0 = time.perf_counter()
            heuristic.infer(occ.grid_to_world(a.astype(float)), occ.grid_to_world(b.astype(float)))
            times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main(argv: list[str] | None = None) -> dict[str, object]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=None, help="ONNX region model (default: checkpoints/*.onnx)")
    parser.add_argument("--runs", type=int, default=100, help="random map queries")
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads")
    parser.add_argument("--max-iter", type=int, default=DEFAULT_MAX_ITER, help="iterations of the full netInfer")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = parser.parse_args(argv)

    path = args.model or default_model()
    model = OnnxRegionModel(path, threads=args.threads)
    queries = draw_queries(args.runs + args.warmup, args.seed)
    time_net_infer(model, queries[: args.warmup], 1, args.seed, "warm-up")
    one = time_net_infer(model, queries[args.warmup :], 1, args.seed, "max_iter=1")
    full = time_net_infer(model, queries[args.warmup :], args.max_iter, args.seed, f"max_iter={args.max_iter}")
    heur = {size: time_heuristic(model, size, 20, args.seed) for size in (300, 700)}

    result: dict[str, object] = {
        "model": str(path),
        "num_points": model.num_points,
        "threads": args.threads,
        "runs": args.runs,
        "one_pass_median_ms": {s: 1e3 * float(np.median(one[s])) for s in STAGES},
        "one_pass_p90_total_ms": 1e3 * float(np.percentile(one["total"], 90)),
        "full_median_ms": {s: 1e3 * float(np.median(full[s])) for s in STAGES},
        "full_mean_iterations": float(full["iterations"].mean()),
        "full_connected_rate": float(full["connected"].mean()),
        "one_pass_connected_rate": float(one["connected"].mean()),
        "one_pass_region_share": float(one["region"].mean()),
        "heuristic_infer_median_ms": heur,
        "torch_loaded": "torch" in sys.modules,
    }
    print(f"model {path} (N={model.num_points}, {args.threads} ORT thread(s)), {args.runs} random 300 px maps")
    print("| call | " + " | ".join(STAGES) + " | iterations | connected | region share |")
    print("|---|" + "---|" * (len(STAGES) + 3))
    for name, rows in (("netInfer, max_iter=1", one), (f"netInfer, max_iter={args.max_iter}", full)):
        cells = " | ".join(f"{1e3 * np.median(rows[s]):.2f}" for s in STAGES)
        print(
            f"| {name} | {cells} | {rows['iterations'].mean():.2f} | {rows['connected'].mean():.0%} "
            f"| {rows['region'].mean():.1%} |"
        )
    print(f"p90 total, max_iter=1: {result['one_pass_p90_total_ms']:.2f} ms")
    print("NeuralHeuristic.infer (max_iter=1) median: " + ", ".join(f"{k} px map {v:.2f} ms" for k, v in heur.items()))
    print(f"torch imported: {result['torch_loaded']}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
