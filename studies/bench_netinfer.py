"""Time ``netInfer`` (featurise + PointNet++ indices + onnxruntime + BFS) on random maps.

Runs in a process without torch (checked at the end). Maps are the training distribution
(``datagen.maps.random_map`` with the default ``DatagenConfig``), start/goal as in the data set.

    .venv/bin/python -m studies.bench_netinfer --runs 100

Prints a markdown table of medians (ms) per stage: ``featurise`` (sampling + features),
``indices`` (``compute_indices``), ``ort`` (``session.run``), ``net/pass`` (indices + ort per network
pass: one pass of the network; ``indices_cpu``, ``ort_cpu`` and ``net_cpu/pass`` the same in CPU time
of this thread, from a wrapper around the model's ``compute_indices``), ``bfs``, ``total`` (wall time of the whole
:func:`plugin.guidance.region.net_infer` call), ``total_cpu`` (CPU time of this thread for the same
call: on a shared machine it is much less inflated by other processes than wall time; onnxruntime
with one intra-op thread runs on the calling thread), for one network pass (``max_iter=1``), for the
full iterative call (``--max-iter``) and for one pass whose region is the *label* region (points
within ``label_radius`` of the A* path, as in the data set): the network still runs (its cost is
paid) but BFS gets the region a perfect model would give, so the row is the cost of one netInfer of
a trained model even when ``--model`` is untrained. Then ``NeuralHeuristic.infer`` (world frame;
maps of other sizes are resampled to the network's input once, at construction) on ``--sizes`` px
maps (random training maps scaled up), with one pass and with all passes (``--max-iter``), for
random start/goal pairs and (``_fixed_goal``) for new starts toward one goal per map, as a planner
re-infers toward its goal.

Side by side with another version of the code (e.g. the commit before a speed-up)::

    mkdir -p /tmp/base && git archive HEAD~1 plugin bench datagen checkpoints | tar -x -C /tmp/base
    .venv/bin/python -m studies.bench_netinfer --runs 100 --compare-tree /tmp/base --rounds 3

runs this script alternately on the other tree's ``plugin`` (``PYTHONPATH``; its own
``checkpoints/*.onnx`` unless ``--compare-model``) and on this one, ``--rounds`` times each, and
prints the median over the rounds of every figure with the range and the after/before ratio (on a
shared machine only the ratios of alternated runs are comparable), and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

import plugin.guidance.onnx_model as onnx_model

from datagen.astar import passable_mask, shortest_path
from datagen.config import DatagenConfig
from datagen.labels import label_points
from datagen.maps import draw_start_goal, random_map
from plugin.guidance.features import clearance_map
from plugin.guidance.heuristic import DEFAULT_LINK_RADIUS_PX, DEFAULT_MAX_ITER, NeuralHeuristic, OnnxRegionModel
from plugin.guidance.region import net_infer
from plugin.world.occupancy import OccupancyMap

STAGES = (
    "featurise",
    "indices",
    "ort",
    "net/pass",
    "indices_cpu",
    "ort_cpu",
    "net_cpu/pass",
    "bfs",
    "total",
    "total_cpu",
)
REPO = Path(__file__).resolve().parents[1]


def default_model(root: Path = REPO) -> Path:
    """The shipped checkpoint ``<root>/checkpoints/*.onnx`` (the first in name order)."""
    found = sorted(root.glob("checkpoints/*.onnx"))
    if not found:
        raise SystemExit(f"no {root}/checkpoints/*.onnx: pass --model (e.g. an export of an untrained model)")
    return found[0]


Query = tuple[np.ndarray, tuple[int, int], tuple[int, int], np.ndarray]


def draw_queries(runs: int, seed: int) -> list[Query]:
    """``runs`` random training-distribution maps with start, goal and A* path ``(K, 2)`` each."""
    cfg = DatagenConfig()
    spec = cfg.map_spec()
    rng = np.random.default_rng(seed)
    out: list[Query] = []
    while len(out) < runs:
        free = random_map(spec, rng)
        passable = passable_mask(free, cfg.clearance)
        pair = draw_start_goal(passable, spec.min_start_goal_dist * spec.scale, rng)
        if pair is None:
            continue
        found = shortest_path(free, pair[0], pair[1], cfg.clearance)
        if found is not None:
            out.append((free, pair[0], pair[1], found[0]))
    return out


def time_net_infer(
    model: OnnxRegionModel, queries: list[Query], max_iter: int, seed: int, desc: str, label_region: bool = False
) -> dict[str, np.ndarray]:
    """Per-query seconds of every stage, plus iterations, connected flags and region share.

    With ``label_region`` the model runs but the region is the A* label region (see module doc);
    the labelling time is left out of ``total``.
    """
    label_radius = DatagenConfig().label_radius
    rows: dict[str, list[float]] = {name: [] for name in (*STAGES, "iterations", "connected", "region")}
    indices_cpu = [0.0]
    compute_indices = onnx_model.compute_indices  # looked up by the model at every call: wrap it

    def timed_indices(*args: Any, **kwargs: Any) -> dict[str, np.ndarray]:
        c0 = time.thread_time()
        out = compute_indices(*args, **kwargs)
        indices_cpu[0] += time.thread_time() - c0
        return out

    onnx_model.compute_indices = timed_indices
    try:
        _run_queries(model, queries, max_iter, seed, desc, label_region, label_radius, rows, indices_cpu)
    finally:
        onnx_model.compute_indices = compute_indices
    return {name: np.asarray(values) for name, values in rows.items()}


def _run_queries(
    model: OnnxRegionModel,
    queries: list[Query],
    max_iter: int,
    seed: int,
    desc: str,
    label_region: bool,
    label_radius: float,
    rows: dict[str, list[float]],
    indices_cpu: list[float],
) -> None:
    for k, (free, start, goal, path) in enumerate(tqdm(queries, desc=desc, leave=False)):
        clearance = clearance_map(free)  # per map, not per query: NeuralHeuristic caches it
        labelling = [0.0]
        net_cpu = [0.0]

        def predict(features: np.ndarray, points: np.ndarray) -> np.ndarray:
            c0 = time.thread_time()
            probs = model.predict(features, points)
            net_cpu[0] += time.thread_time() - c0
            if not label_region:
                return probs
            t0 = time.perf_counter()
            labels = label_points(points, path, label_radius, free.shape).astype(np.float32)
            labelling[0] += time.perf_counter() - t0
            return labels

        before = model.stats()
        indices_cpu[0] = 0.0
        c0 = time.thread_time()
        t0 = time.perf_counter()
        region = net_infer(
            predict,
            free,
            start,
            goal,
            num_points=model.num_points,
            threshold=model.threshold,
            max_iter=max_iter,
            link_radius_px=DEFAULT_LINK_RADIUS_PX,
            rng=np.random.default_rng([seed, k]),
            clearance=clearance,
            feature_set=model.feature_set,
        )
        total = time.perf_counter() - t0 - labelling[0]
        total_cpu = time.thread_time() - c0 - labelling[0]
        after = model.stats()
        indices, ort = after["indices_s"] - before["indices_s"], after["ort_s"] - before["ort_s"]
        rows["featurise"].append(region.timings["featurise"])
        rows["indices"].append(indices)
        rows["ort"].append(ort)
        rows["net/pass"].append((indices + ort) / region.iterations)
        rows["indices_cpu"].append(indices_cpu[0])
        rows["ort_cpu"].append(net_cpu[0] - indices_cpu[0])  # the rest of predict: onnxruntime's run
        rows["net_cpu/pass"].append(net_cpu[0] / region.iterations)
        rows["bfs"].append(region.timings["bfs"])
        rows["total"].append(total)
        rows["total_cpu"].append(total_cpu)
        rows["iterations"].append(region.iterations)
        rows["connected"].append(float(region.connected))
        rows["region"].append(float(region.mask.mean()))


def time_heuristic(
    model: OnnxRegionModel, size: int, max_iter: int, maps: int, queries: int, seed: int, fixed_goal: bool = False
) -> dict[str, float]:
    """Medians (ms, wall and thread CPU) of ``NeuralHeuristic.infer`` on ``maps`` random training
    maps scaled to ``size`` px, ``queries`` random free start/goal pairs each (resampling to the
    network's input happens once per map, at construction, and is not timed). ``fixed_goal``: one
    goal per map and a new start per query, as a planner's re-inferences toward its goal (a
    geodesic-feature model then reuses the goal's distance field)."""
    wall, cpu, passes, connected = [], [], [], []
    for m, (free, *_rest) in enumerate(draw_queries(maps, seed + 1000)):
        if size != free.shape[0]:
            free = cv2.resize(free.astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST).astype(bool)
        occ = OccupancyMap(free, resolution=0.054 * 300 / size)
        rng = np.random.default_rng([seed, m])
        cells = np.argwhere(free)[:, ::-1]
        with NeuralHeuristic(model, occ, max_iter=max_iter, seed=seed + m) as heuristic:
            goal = cells[np.random.default_rng([seed, m, 1]).integers(len(cells))]  # own stream: the other queries stay
            for _ in range(queries):
                a, b = cells[rng.integers(len(cells), size=2)]
                b = goal if fixed_goal else b
                c0 = time.thread_time()
                t0 = time.perf_counter()
                result = heuristic.infer(occ.grid_to_world(a.astype(float)), occ.grid_to_world(b.astype(float)))
                wall.append(time.perf_counter() - t0)
                cpu.append(time.thread_time() - c0)
                passes.append(result.iterations)
                connected.append(result.connected)
    return {
        "wall_ms": 1e3 * float(np.median(wall)),
        "cpu_ms": 1e3 * float(np.median(cpu)),
        "p90_wall_ms": 1e3 * float(np.percentile(wall, 90)),
        "mean_passes": float(np.mean(passes)),
        "connected_rate": float(np.mean(connected)),
    }


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """All figures of one run, as a JSON-able dict."""
    path = args.model or default_model()
    model = OnnxRegionModel(path, threads=args.threads)
    load_before = os.getloadavg()
    queries = draw_queries(args.runs + args.warmup, args.seed)
    time_net_infer(model, queries[: args.warmup], 1, args.seed, "warm-up", label_region=True)
    one = time_net_infer(model, queries[args.warmup :], 1, args.seed, "max_iter=1")
    full = time_net_infer(model, queries[args.warmup :], args.max_iter, args.seed, f"max_iter={args.max_iter}")
    label = time_net_infer(model, queries[args.warmup :], 1, args.seed, "label region", label_region=True)
    heur = {
        f"{size}px_max_iter={it}{'_fixed_goal' if fixed else ''}": time_heuristic(
            model, size, it, args.heuristic_maps, args.heuristic_queries, args.seed, fixed
        )
        for size in args.sizes
        for it in (1, args.max_iter)
        for fixed in (False, True)
    }
    named = {"max_iter=1": one, f"max_iter={args.max_iter}": full, "max_iter=1, A* label region": label}
    return {
        "model": str(path),
        "plugin": str(Path(sys.modules[OnnxRegionModel.__module__].__file__ or "").parents[2]),
        "num_points": model.num_points,
        "threads": args.threads,
        "runs": args.runs,
        "netinfer_median_ms": {
            name: {s: 1e3 * float(np.median(rows[s])) for s in STAGES} for name, rows in named.items()
        },
        "netinfer_p90_total_ms": {name: 1e3 * float(np.percentile(rows["total"], 90)) for name, rows in named.items()},
        "netinfer_mean_iterations": {name: float(rows["iterations"].mean()) for name, rows in named.items()},
        "netinfer_connected_rate": {name: float(rows["connected"].mean()) for name, rows in named.items()},
        "netinfer_region_share": {name: float(rows["region"].mean()) for name, rows in named.items()},
        "heuristic_infer": heur,
        "loadavg": [load_before[0], os.getloadavg()[0]],
        "torch_loaded": "torch" in sys.modules,
    }


def print_run(result: dict[str, Any]) -> None:
    print(
        f"model {result['model']} (N={result['num_points']}, {result['threads']} ORT thread(s)), "
        f"plugin from {result['plugin']}, {result['runs']} random 300 px maps, "
        f"load average {result['loadavg'][0]:.1f} -> {result['loadavg'][1]:.1f}"
    )
    print("| call | " + " | ".join(STAGES) + " | iterations | connected | region share |")
    print("|---|" + "---|" * (len(STAGES) + 3))
    for name, medians in result["netinfer_median_ms"].items():
        cells = " | ".join(f"{medians[s]:.2f}" for s in STAGES)
        print(
            f"| netInfer, {name} | {cells} | {result['netinfer_mean_iterations'][name]:.2f} "
            f"| {result['netinfer_connected_rate'][name]:.0%} | {result['netinfer_region_share'][name]:.1%} |"
        )
    print("p90 total: " + ", ".join(f"{k} {v:.2f} ms" for k, v in result["netinfer_p90_total_ms"].items()))
    print("| NeuralHeuristic.infer | median wall ms | median CPU ms | p90 wall ms | mean passes | connected |")
    print("|---|---|---|---|---|---|")
    for name, h in result["heuristic_infer"].items():
        print(
            f"| {name} | {h['wall_ms']:.2f} | {h['cpu_ms']:.2f} | {h['p90_wall_ms']:.2f} | {h['mean_passes']:.2f} | {h['connected_rate']:.0%} |"
        )
    print(f"torch imported: {result['torch_loaded']}")


def _figures(result: dict[str, Any], max_iter: int) -> dict[str, float]:
    """The figures the comparison reports, flat."""
    one = result["netinfer_median_ms"]["max_iter=1"]
    full = result["netinfer_median_ms"][f"max_iter={max_iter}"]
    out = {
        "one pass: indices": one["indices"],
        "one pass: ort": one["ort"],
        "one pass: indices + ort": one["net/pass"],
        "one pass: indices, CPU": one["indices_cpu"],
        "one pass: ort, CPU": one["ort_cpu"],
        "one pass: indices + ort, CPU": one["net_cpu/pass"],
        "netInfer max_iter=1: total wall": one["total"],
        "netInfer max_iter=1: total CPU": one["total_cpu"],
        f"netInfer max_iter={max_iter}: total wall": full["total"],
        f"netInfer max_iter={max_iter}: total CPU": full["total_cpu"],
    }
    for name, h in result["heuristic_infer"].items():
        out[f"NeuralHeuristic.infer {name}: wall"] = h["wall_ms"]
        out[f"NeuralHeuristic.infer {name}: CPU"] = h["cpu_ms"]
    return out


def compare(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Run this script alternately on ``--compare-tree``'s plugin and on this tree's; print ratios."""
    other = args.compare_tree.resolve()
    if not (other / "plugin").is_dir():
        raise SystemExit(f"--compare-tree {other} has no plugin/ folder")
    passthrough = _drop_values(argv, ("--compare-tree", "--compare-model", "--rounds", "--json", "--model"))
    trees = {
        "before": (other, args.compare_model or default_model(other)),
        "after": (REPO, args.model or default_model()),
    }
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name, (root, model) in trees.items():
                out = Path(tmp) / f"{name}_{r}.json"
                env = dict(os.environ, PYTHONPATH=str(root), TQDM_DISABLE="1")
                cmd = [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    *passthrough,
                    "--model",
                    str(model),
                    "--json",
                    str(out),
                ]
                print(f"round {r + 1}/{args.rounds}: {name} ({root})", flush=True)
                subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
                runs[name].append(json.loads(out.read_text()))
    figures = {name: [_figures(run, args.max_iter) for run in items] for name, items in runs.items()}
    loads = [load for items in runs.values() for run in items for load in run["loadavg"]]
    print(
        f"{args.rounds} alternated rounds per version, load average {min(loads):.1f}-{max(loads):.1f}; "
        f"median over rounds of each run's median, ms (range)"
    )
    print("| figure | before | after | after / before |")
    print("|---|---|---|---|")
    summary: dict[str, Any] = {
        "rounds": args.rounds,
        "loadavg_range": [min(loads), max(loads)],
        "figures": {},
        "runs": runs,
    }
    for key in figures["after"][0]:
        before = [f[key] for f in figures["before"]]
        after = [f[key] for f in figures["after"]]
        ratios = [a / b for a, b in zip(after, before)]
        summary["figures"][key] = {"before": before, "after": after}
        print(
            f"| {key} | {np.median(before):.2f} ({min(before):.2f}-{max(before):.2f}) "
            f"| {np.median(after):.2f} ({min(after):.2f}-{max(after):.2f}) | {np.median(ratios):.2f} |"
        )
    for name, items in runs.items():
        if any(run["torch_loaded"] for run in items):
            print(f"warning: torch was imported in a {name} run")
    return summary


def _drop_values(argv: list[str], options: tuple[str, ...]) -> list[str]:
    """``argv`` without the given options and their values (``--opt v`` or ``--opt=v``)."""
    out: list[str] = []
    skip = False
    for item in argv:
        if skip:
            skip = False
            continue
        name = item.split("=", 1)[0]
        if name in options:
            skip = "=" not in item
            continue
        out.append(item)
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--model", type=Path, default=None, help="ONNX region model (default: checkpoints/*.onnx)")
    parser.add_argument("--runs", type=int, default=100, help="random map queries")
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads")
    parser.add_argument("--max-iter", type=int, default=DEFAULT_MAX_ITER, help="iterations of the full netInfer")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 1000], help="map sizes of NeuralHeuristic.infer")
    parser.add_argument("--heuristic-maps", type=int, default=10, help="maps per size for NeuralHeuristic.infer")
    parser.add_argument("--heuristic-queries", type=int, default=10, help="queries per map for NeuralHeuristic.infer")
    parser.add_argument("--compare-tree", type=Path, default=None, help="another checkout to time alternately")
    parser.add_argument(
        "--compare-model", type=Path, default=None, help="model of --compare-tree (default: its checkpoints/*.onnx)"
    )
    parser.add_argument("--rounds", type=int, default=3, help="alternated runs per version with --compare-tree")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures here")
    args = parser.parse_args(argv)
    if args.compare_tree is not None:
        result = compare(args, argv)
    else:
        result = measure(args)
        print_run(result)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
