"""Time a planner's reset on big maps: map load, distance field, planner construction, reset.

    .venv/bin/python -m studies.bench_reset [--sizes 300 1000 2000 5000 10000] [--planner risk_rrt]
        [--repeat N] [--vs OTHER_CHECKOUT] [--no-parts] [--traced] [--json FILE]

Every size runs in a fresh subprocess (so each peak memory is its own): a random rectangle map
of ``size x size`` cells (0.054 m each, rectangles 0.5-3 m, ~20 % of the area, seed 0) is written
as a PNG, then the subprocess times

* ``load png``: ``OccupancyMap.from_image`` (decode + threshold + grid copy);
* ``from array``: ``OccupancyMap(free)`` from the same bool array;
* ``distance field``: the first ``distance_field_m``;
* ``make_planner``: ``make_planner(planner, occ)`` (its own fields on top of the map's);
* ``reset``: the first ``reset`` (connectivity test, goal-distance Dijkstra, sampler), start and
  goal near opposite corners, more than 0.9 map widths apart in a straight line;
* ``reset again``: the same reset once more (the goal-distance field memoised per map and goal);
* ``reset new goal``: a reset from the goal back to the start (a new field, as a robot's next
  goal: what the process loaded at its first reset, numba's compiled search included, is loaded);

and the peak resident memory (``ru_maxrss``) after each stage. ``reset / distance field`` is the
first reset's wall time over the same process's first ``distance_field_m``, ``new goal /
distance field`` the same for the new goal's reset (one OpenCV distance
transform of the map plus its exact rounding): the reference operation the ratio is quoted against
(issue 26), which moves with the machine's load as the reset does. ``reset CPU s`` is the first reset's
CPU time (``time.process_time``: user + system of this process, every thread): on a shared machine
it moves far less with the load than the wall time, so compare it (and the wall times in the same
run) before and after a change. A second table times the parts of a reset one by one (connectivity
test, goal-distance field, uniform sampler; wall / CPU seconds); ``--traced`` adds the peak of each
part's numpy allocations (``tracemalloc``), ``--no-parts`` skips it. ``--repeat N`` runs every
size N times (fresh processes, the map drawn once) and prints the median of each figure;
``--vs DIR`` pairs every run with one that imports ``plugin`` from another checkout ``DIR`` (for
example ``git archive HEAD plugin bench | tar -x -C DIR`` before a change), run in turn (which
one goes first alternates: use an even ``--repeat``), and prints both tables and the ratios of
their medians. Wall times on the machine as it is.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

RESOLUTION = 0.054
STAGES = ("load png", "from array", "distance field", "make_planner", "reset", "reset again", "reset new goal")
#: printed after the stages (CPU seconds of the first reset)
EXTRA = ("reset CPU",)


def rectangle_map(size: int, seed: int = 0, coverage: float = 0.2) -> np.ndarray:
    """``(size, size)`` bool, True = free: random axis-aligned rectangles 0.5-3 m on a side."""
    rng = np.random.default_rng([seed, size])
    free = np.ones((size, size), bool)
    lo, hi = max(1, round(0.5 / RESOLUTION)), max(2, round(3.0 / RESOLUTION))
    mean_side = 0.5 * (lo + hi)
    count = max(1, int(coverage * size * size / mean_side**2))
    xs, ys = rng.integers(0, size, (2, count))
    ws, hs = rng.integers(lo, hi + 1, (2, count))
    for x, y, w, h in zip(xs.tolist(), ys.tolist(), ws.tolist(), hs.tolist()):
        free[y : y + h, x : x + w] = False
    return free


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def _corner_points(occ, clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """A start near the lower-left corner and a goal near the upper-right one, connected."""
    from plugin.world.geodesic import connected

    width = occ.width_m
    steps = np.linspace(0.02, 0.2, 40)
    starts = [np.array([t, t]) * width for t in steps]
    goals = [np.array([1.0 - t, 1.0 - t]) * width for t in steps]
    starts = [p for p in starts if occ.is_free_m(p, clearance)]
    goals = [p for p in goals if occ.is_free_m(p, clearance)]
    for s in starts:
        for g in goals:
            if connected(occ, clearance, s, g):
                return s, g
    raise RuntimeError("no connected start/goal pair near the corners")


def run_one(png: Path, planner_name: str, parts: bool = True, traced: bool = False) -> dict[str, object]:
    """All stages in this process (called in the subprocess)."""
    from plugin.planners import make_planner
    from plugin.world.occupancy import OccupancyMap

    out: dict[str, object] = {"peak_mb": {}, "s": {}}
    peak: dict[str, float] = out["peak_mb"]  # type: ignore[assignment]
    secs: dict[str, float] = out["s"]  # type: ignore[assignment]
    peak["start"] = _peak_mb()

    t = time.perf_counter()
    occ = OccupancyMap.from_image(png, resolution=RESOLUTION)
    secs["load png"] = time.perf_counter() - t
    peak["load png"] = _peak_mb()

    free = occ.free
    t = time.perf_counter()
    occ = OccupancyMap(free, resolution=RESOLUTION)
    secs["from array"] = time.perf_counter() - t
    del free
    peak["from array"] = _peak_mb()

    t = time.perf_counter()
    _ = occ.distance_field_m
    secs["distance field"] = time.perf_counter() - t
    peak["distance field"] = _peak_mb()

    t = time.perf_counter()
    planner = make_planner(planner_name, occ)
    secs["make_planner"] = time.perf_counter() - t
    peak["make_planner"] = _peak_mb()

    start, goal = _corner_points(occ, planner.robot.radius + 0.3)
    out["start_goal_m"] = [start.tolist(), goal.tolist()]
    pose = np.array([start[0], start[1], 0.0])
    t, c = time.perf_counter(), time.process_time()
    status = planner.reset(pose, goal)
    secs["reset"] = time.perf_counter() - t
    secs["reset CPU"] = time.process_time() - c
    peak["reset"] = _peak_mb()
    out["status"] = status.name

    t = time.perf_counter()
    planner.reset(pose, goal)
    secs["reset again"] = time.perf_counter() - t
    peak["reset again"] = _peak_mb()

    t = time.perf_counter()
    planner.reset(np.array([goal[0], goal[1], 0.0]), start)
    secs["reset new goal"] = time.perf_counter() - t
    peak["reset new goal"] = _peak_mb()
    gd = planner._goal_distance
    out["goal_distance_m"] = None if gd is None else float(gd(start[None])[0])
    if parts:
        out["parts"] = _reset_parts(occ, planner, start, goal, traced)
    return out


def _reset_parts(occ, planner, start: np.ndarray, goal: np.ndarray, traced: bool) -> dict[str, list[float]]:
    """Seconds of each part of a reset, each run on its own: the connectivity test, the
    goal-distance field (memo cleared) and the uniform sampler the planner builds at its first
    reset; with ``traced`` a second pass adds the peak MB of each part's numpy allocations
    (``tracemalloc``, which slows the many small allocations of the Dijkstra: not timed)."""
    import tracemalloc

    from plugin.guidance.samplers import UniformSampler
    from plugin.world import geodesic

    r = planner.robot.radius
    need = planner.checker.braking_clearance + occ.resolution / math.sqrt(2.0)
    jobs = {
        "connected": lambda: geodesic.connected(occ, r, start, goal),
        "GoalDistance": lambda: geodesic.GoalDistance(occ, need, goal, start, r),
        "UniformSampler": lambda: UniformSampler(occ, r),
    }
    out: dict[str, list[float]] = {}
    for name, job in jobs.items():
        geodesic._cost_cache.clear()
        t, c = time.perf_counter(), time.process_time()
        kept = job()
        out[name] = [time.perf_counter() - t, time.process_time() - c]
        del kept
    if traced:
        tracemalloc.start()
        for name, job in jobs.items():
            geodesic._cost_cache.clear()
            tracemalloc.reset_peak()
            base = tracemalloc.get_traced_memory()[0]
            kept = job()
            out[name].append((tracemalloc.get_traced_memory()[1] - base) / 2**20)
            del kept
        tracemalloc.stop()
    geodesic._cost_cache.clear()
    return out


def main(argv: list[str] | None = None) -> list[dict[str, object]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 1000, 2000, 5000, 10000])
    parser.add_argument("--planner", default="risk_rrt")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures here")
    parser.add_argument("--no-parts", action="store_true", help="skip the per-part table (saves a reset's time)")
    parser.add_argument("--traced", action="store_true", help="per-part peak memory too (tracemalloc; one more reset)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per size (fresh processes); the median is printed")
    parser.add_argument(
        "--vs",
        type=Path,
        default=None,
        help="a second checkout (e.g. a snapshot of the code before a change): each run is paired with one of its "
        "plugin/, in turn, and the ratios of the medians are printed",
    )
    parser.add_argument("--one", type=Path, default=None, help=argparse.SUPPRESS)  # subprocess: time
    parser.add_argument("--make", type=Path, default=None, help=argparse.SUPPRESS)  # subprocess: draw
    parser.add_argument("--size", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one is not None:
        print(json.dumps(run_one(args.one, args.planner, not args.no_parts, args.traced)))
        return []
    if args.make is not None:
        free = rectangle_map(args.size)
        cv2.imwrite(str(args.make), np.where(free, 255, 0).astype(np.uint8))
        print(json.dumps({"obstacles": 1.0 - float(free.mean())}))
        return []
    if args.repeat < 1:
        raise SystemExit("--repeat must be >= 1")

    root = Path(__file__).resolve().parents[1]
    codes = {"this": root} if args.vs is None else {"this": root, "vs": args.vs.resolve()}
    rows: dict[str, list[dict[str, object]]] = {name: [] for name in codes}
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes:
            png = Path(tmp) / f"map{size}.png"
            # both in fresh processes from this lean one (ru_maxrss survives fork + exec)
            made = _child(["--make", str(png), "--size", str(size)], root)
            flags = ["--one", str(png), "--planner", args.planner]
            flags += (["--no-parts"] if args.no_parts else []) + (["--traced"] if args.traced else [])
            runs: dict[str, list[dict[str, object]]] = {name: [] for name in codes}
            for i in range(args.repeat):
                # in turn, and first one then the other first: a drift of the machine's speed, or a
                # slow first run after the map was drawn, hits both
                for name, code in list(codes.items())[:: 1 if i % 2 == 0 else -1]:
                    t = time.perf_counter()
                    run = _child(flags, code)
                    run["total_s"] = time.perf_counter() - t
                    runs[name].append(run)
            png.unlink()
            for name in codes:
                row = _median(runs[name])
                row.update(size=size, obstacles=made["obstacles"], runs=len(runs[name]))
                rows[name].append(row)
            if args.vs is None:
                _print_row(rows["this"][-1], header=len(rows["this"]) == 1)
    if args.vs is not None:
        for name, label in (("this", f"this checkout ({root})"), ("vs", f"--vs {codes['vs']}")):
            print(f"\n{label}, median of {args.repeat}:")
            for i, row in enumerate(rows[name]):
                _print_row(row, header=i == 0)
        print("\nratio this / vs of the medians:\n")
        print("| size (cells) | reset s | reset CPU s | reset again s | reset new goal s | peak RSS after reset |")
        print("|---|---|---|---|---|---|")
        for a, b in zip(rows["this"], rows["vs"]):
            sa, sb = a["s"], b["s"]
            pa, pb = a["peak_mb"], b["peak_mb"]
            cells = [sa[k] / max(sb[k], 1e-9) for k in ("reset", "reset CPU", "reset again", "reset new goal")]  # type: ignore[index]
            cells.append(pa["reset"] / max(pb["reset"], 1e-9))  # type: ignore[index]
            print(f"| {a['size']} x {a['size']} | " + " | ".join(f"{c:.2f}" for c in cells) + " |")
    _print_parts(rows["this"], args.traced)
    if args.json:
        args.json.write_text(json.dumps(rows if args.vs is not None else rows["this"], indent=2))
    return rows["this"]


def _median(runs: list[dict[str, object]]) -> dict[str, object]:
    """The first run's fields, every number in ``s``, ``peak_mb`` and ``parts`` the median over ``runs``."""
    out = dict(runs[0])
    for key in ("s", "peak_mb"):
        out[key] = {k: float(np.median([r[key][k] for r in runs])) for k in runs[0][key]}  # type: ignore[index, attr-defined]
    if "parts" in runs[0]:
        parts: dict[str, list[float]] = runs[0]["parts"]  # type: ignore[assignment]
        out["parts"] = {
            n: [float(np.median([r["parts"][n][i] for r in runs])) for i in range(len(v))] for n, v in parts.items()
        }  # type: ignore[index]
    out["total_s"] = float(np.median([float(r["total_s"]) for r in runs]))  # type: ignore[arg-type]
    return out


def _print_parts(rows: list[dict[str, object]], traced: bool) -> None:
    if not any("parts" in row for row in rows):
        return
    names = list(rows[0]["parts"])  # type: ignore[call-overload]
    print()
    unit = " s / CPU s / traced peak MB" if traced else " s / CPU s"
    print("| size (cells) | " + " | ".join(f"{n}{unit}" for n in names) + " |")
    print("|---|" + "---|" * len(names))
    for row in rows:
        got: dict[str, list[float]] = row["parts"]  # type: ignore[assignment]
        cells = [
            f"{got[n][0]:.3f} / {got[n][1]:.3f}" + (f" / {got[n][2]:.0f}" if len(got[n]) > 2 else "") for n in names
        ]
        print(f"| {row['size']} x {row['size']} | " + " | ".join(cells) + " |")


def _child(flags: list[str], code: Path) -> dict[str, object]:
    """This script in a fresh process, importing ``plugin`` from the checkout ``code``."""
    env = dict(os.environ, PYTHONPATH=str(code) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), *flags], capture_output=True, text=True, cwd=code, env=env
    )
    if proc.returncode != 0:
        raise SystemExit(f"bench_reset {' '.join(flags)} failed:\n{proc.stderr}")
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def _print_row(row: dict[str, object], header: bool) -> None:
    names = STAGES + EXTRA
    if header:
        print(
            "| size (cells) | obstacles | "
            + " | ".join(f"{s} s" for s in names)
            + " | reset / distance field | new goal / distance field | status | peak RSS after each stage (MB) |"
        )
        print("|---|---|" + "---|" * (len(names) + 4))
    secs: dict[str, float] = row["s"]  # type: ignore[assignment]
    peak: dict[str, float] = row["peak_mb"]  # type: ignore[assignment]
    size = row["size"]
    cells = " | ".join(f"{secs[s]:.3f}" for s in names)
    mem = " / ".join(f"{peak[s]:.0f}" for s in STAGES)
    ref = max(secs["distance field"], 1e-9)  # the reference op of the same process
    ratios = f"{secs['reset'] / ref:.1f} | {secs['reset new goal'] / ref:.1f}"
    print(f"| {size} x {size} | {row['obstacles']:.0%} | {cells} | {ratios} | {row['status']} | {mem} |", flush=True)


if __name__ == "__main__":
    main()
