"""Project the cost of a full benchmark sweep from a measured (partial or reduced) one.

    python studies/estimate_sweep.py outputs/reduced/results.jsonl --max-time 720 --runs 100 --cores 2

Reads the per-run records of ``results.jsonl`` (``bench``) and prints, per planner, the CPU
and wall-clock seconds per planning cycle and the cycles per run; then the projected cost of
``runs`` x maps x crowds x planners runs at ``max-time``. A run that timed out at the measured
sweep's shorter limit is counted between two bounds: it ends right after that limit (low) or runs
to ``max-time`` (high). Crowd building (``setup_s``) is added per run of a cell.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, help="results.jsonl of a measured sweep")
    ap.add_argument("--max-time", type=float, default=720.0, help="time limit of the projected sweep, s")
    ap.add_argument("--runs", type=int, default=100, help="runs per cell of the projected sweep")
    ap.add_argument("--maps", type=int, default=3)
    ap.add_argument("--crowds", type=int, default=4)
    ap.add_argument("--cores", type=int, default=2, help="worker processes of the projected sweep")
    args = ap.parse_args()

    recs = [json.loads(line) for line in args.results.read_text().splitlines() if line.strip()]
    if not recs:
        raise SystemExit(f"{args.results}: no records")
    per: dict[str, list[dict]] = defaultdict(list)
    for r in recs:
        per[r["planner"]].append(r)
    setup = sum(float(r.get("setup_s", 0.0)) for r in recs) / max(
        len({(r["map"], r["crowd"], r["run"]) for r in recs}), 1
    )
    print(f"{len(recs)} measured runs; crowd building {setup:.1f} s per (map, crowd, run)")
    print(
        f"{'planner':16s} {'runs':>4s} {'cpu ms/cycle':>12s} {'wall ms/cycle':>13s} {'cycles/run':>10s} {'timeouts':>8s}"
    )
    low = high = 0.0
    cells = args.maps * args.crowds * args.runs
    for planner, rs in per.items():
        cycles = sum(int(r["cycles"]) for r in rs)
        wall = sum(float(r.get("compute_total_s", 0.0)) for r in rs) / max(cycles, 1)
        has_cpu = all("cpu_total_s" in r for r in rs)
        cpu = sum(float(r["cpu_total_s"]) for r in rs) / max(cycles, 1) if has_cpu else wall  # older records: wall
        timeouts = [r for r in rs if r["outcome"] == "timeout"]
        dt = float(rs[0].get("dt", 0.2))
        full_cycles = math.ceil(args.max_time / dt)
        lo = sum(int(r["cycles"]) for r in rs) / len(rs)
        hi = (sum(int(r["cycles"]) for r in rs if r["outcome"] != "timeout") + full_cycles * len(timeouts)) / len(rs)
        low += cells * lo * cpu
        high += cells * hi * cpu
        cpu_text = f"{1e3 * cpu:12.1f}" if has_cpu else f"{'(wall)':>12s}"
        print(f"{planner:16s} {len(rs):4d} {cpu_text} {1e3 * wall:13.1f} {lo:10.0f} {len(timeouts):8d}")
    low += cells * setup
    high += cells * setup
    print(
        f"projected {cells * len(per)} runs ({args.runs} x {args.maps} maps x {args.crowds} crowds x {len(per)} planners), "
        f"{args.max_time:g} s limit: {low / 3600:.1f}-{high / 3600:.1f} CPU-hours, "
        f"{low / 3600 / args.cores:.1f}-{high / 3600 / args.cores:.1f} h on {args.cores} cores"
    )


if __name__ == "__main__":
    main()
