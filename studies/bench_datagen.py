"""Data-stage throughput: per-stage timings and end-to-end samples/s at several map sizes.

    .venv/bin/python -m studies.bench_datagen                 # stages + 300/500/700 px runs
    .venv/bin/python -m studies.bench_datagen --full          # + the full default run (10000 maps)

``--full`` writes the default dataset to ``--out`` (default ``data/dataset``, refused if a
different dataset is there, resumed if the same). Prints a Markdown table; figures depend on the
machine and its load, which is printed with them (the 1-minute load average before and after).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir

from datagen.config import DatagenConfig
from datagen.generate import generate, sample_spec
from datagen.sampling import make_sample

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def load() -> float:
    """1-minute load average."""
    return os.getloadavg()[0]


def config(*overrides: str) -> DatagenConfig:
    """The composed ``conf/datagen.yaml`` with overrides."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        return DatagenConfig.from_dict(compose(config_name="datagen", overrides=list(overrides)))


def stage_times(map_size: int, samples: int) -> dict[str, Any]:
    """Single-process wall time per stage (ms per sample) of ``make_sample`` at one map size.

    Also ``cpu_ms``: CPU time per sample of the same loop, less sensitive to a loaded machine.
    """
    spec = sample_spec(config(f"map_size={map_size}"))
    make_sample(spec, 0, 10**6)  # compile / load the numba cache outside the timing
    timings: dict[str, float] = {}
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(samples):
        make_sample(spec, 0, i, timings)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {f"{k}_ms": 1e3 * v / samples for k, v in timings.items()}
    out.update(total_ms=1e3 * total / samples, cpu_ms=1e3 * cpu / samples, astar_share=timings["astar"] / total)
    return out


def end_to_end(out_dir: Path, *overrides: str) -> dict[str, Any]:
    """Run ``generate`` (all cores) and report wall time, samples/s and bytes on disk."""
    before = load()
    t0 = time.perf_counter()
    result = generate(config(f"out_dir={out_dir}", "progress=false", *overrides))
    wall = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in out_dir.glob("*.h5"))
    return {
        "samples": result.samples,
        "wall_s": wall,
        "samples_per_s": result.samples / result.seconds if result.seconds else float("nan"),
        "bytes": size,
        "load_before": before,
        "load_after": load(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 500, 700])
    parser.add_argument("--stage-samples", type=int, default=200, help="samples per size for stage timings")
    parser.add_argument("--run-samples", type=int, default=400, help="samples per size for end-to-end runs")
    parser.add_argument("--full", action="store_true", help="also the full default run into --out")
    parser.add_argument("--out", default="data/dataset")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args()
    cores = DatagenConfig().num_workers()
    figures: dict[str, Any] = {"cores": cores, "stages": {}, "runs": {}}
    print(f"cores: {cores}, load average now: {load():.2f}\n")
    print("| map px | map+clearance ms | A* ms | points ms | labels ms | total ms | CPU ms | A* share |")
    print("|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        st = stage_times(size, max(20, args.stage_samples * 300 * 300 // (size * size)))
        figures["stages"][size] = st
        print(
            f"| {size} | {st['map_ms']:.2f} | {st['astar_ms']:.2f} | {st['points_ms']:.2f} | "
            f"{st['labels_ms']:.2f} | {st['total_ms']:.2f} | {st['cpu_ms']:.2f} | {100 * st['astar_share']:.0f}% |"
        )
    print(f"\nend to end, {cores} workers, {args.run_samples} maps per size:\n")
    print("| map px | samples/s | wall s | MB on disk | load before/after |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes:
            n = args.run_samples
            run = end_to_end(Path(tmp) / str(size), f"map_size={size}", f"num_maps={n}", "num_shards=2")
            figures["runs"][size] = run
            print(
                f"| {size} | {run['samples_per_s']:.0f} | {run['wall_s']:.1f} | {run['bytes'] / 1e6:.1f} | "
                f"{run['load_before']:.1f}/{run['load_after']:.1f} |"
            )
    if args.full:
        run = end_to_end(Path(args.out))
        figures["full"] = run
        print(
            f"\nfull default run -> {args.out}: {run['samples']} samples, {run['wall_s']:.1f} s wall, "
            f"{run['samples_per_s']:.0f} samples/s, {run['bytes'] / 1e6:.1f} MB, "
            f"load {run['load_before']:.1f}/{run['load_after']:.1f}"
        )
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
