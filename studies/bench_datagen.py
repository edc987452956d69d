"""Data-stage throughput: per-stage timings and end-to-end samples/s at several map sizes.

    .venv/bin/python -m studies.bench_datagen                 # stages + 300/500/700 px runs
    .venv/bin/python -m studies.bench_datagen --full          # + the full default run (10000 maps)
    .venv/bin/python -m studies.bench_datagen --versus DIR    # the full default run, this checkout and DIR's
    .venv/bin/python -m studies.bench_datagen --profile 15    # the full run's writer process under cProfile

``--full`` writes the default dataset to ``--out`` (default ``data/dataset``, refused if a
different dataset is there, resumed if the same). Prints a Markdown table; figures depend on the
machine and its load, which is printed with them (the 1-minute load average before and after).

``--versus DIR`` runs ``python -m datagen`` (the full default run, or ``--versus-overrides``) as a
process in this checkout and in the checkout ``DIR`` (e.g. a ``git worktree`` of main), alternately
``--repeat`` times, each into a fresh temporary folder, and prints wall and CPU seconds (the run
and its workers) of each next to a reference op timed just before it: 300 OpenCV exact distance
transforms of a default 300 px map, one thread. The ratios to that reference, and the ratio of
the two checkouts' medians, are what survive the load of a shared machine; the shard files of
the two checkouts are compared byte for byte and dataset by dataset (:func:`same_datasets`: a
writer that lays the same chunks out in another order passes the second test, not the first).
"""

from __future__ import annotations

import argparse
import cProfile
import filecmp
import json
import os
import pstats
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import h5py
import numpy as np
from hydra import compose, initialize_config_dir

from datagen.config import DatagenConfig
from datagen.generate import generate, sample_spec
from datagen.sampling import make_sample, sample_rng
from datagen.families import draw_map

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


def reference_op() -> float:
    """Seconds of 300 OpenCV exact distance transforms of one default 300 px map (one thread)."""
    spec = sample_spec(config())
    grid = draw_map("random", spec.map, sample_rng(0, 0)).view("uint8")
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    t0 = time.perf_counter()
    for _ in range(300):
        cv2.distanceTransform(grid, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    seconds = time.perf_counter() - t0
    cv2.setNumThreads(threads)
    return seconds


def run_process(root: Path, out_dir: Path, overrides: list[str]) -> dict[str, float]:
    """``python -m datagen`` in checkout ``root`` as a process: wall and CPU seconds (with workers)."""
    env = dict(os.environ, PYTHONPATH=str(root))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "datagen", f"out_dir={out_dir}", "progress=false", *overrides],
        cwd=root,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu}


def profile_writer(top: int) -> dict[str, float]:
    """The full default run in this process under cProfile (the workers are not profiled): prints
    the ``top`` functions of the main process by own time, and returns its wall and CPU seconds
    beside the workers' (their CPU seconds, from ``RUSAGE_CHILDREN``)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        profiler = cProfile.Profile()
        t0, c0 = time.perf_counter(), time.process_time()
        profiler.enable()
        generate(config(f"out_dir={tmp}", "progress=false"))
        profiler.disable()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    workers = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(f"wall {wall:.1f} s, main process CPU {cpu:.1f} s (profiled), workers' CPU {workers:.1f} s\n")
    pstats.Stats(profiler).sort_stats("tottime").print_stats(top)
    return {"wall_s": wall, "main_cpu_s": cpu, "workers_cpu_s": workers}


def same_datasets(a: Path, b: Path) -> bool:
    """Whether HDF5 files ``a`` and ``b`` hold the same datasets: names, values, dtypes, shapes,
    chunks and filters, and the same file attributes (their byte layout may differ)."""
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        if set(fa) != set(fb) or set(fa.attrs) != set(fb.attrs):
            return False
        if any(not np.array_equal(fa.attrs[k], fb.attrs[k]) for k in fa.attrs):
            return False
        props = ("dtype", "shape", "chunks", "compression", "compression_opts", "shuffle")
        for name in fa:
            x, y = fa[name], fb[name]
            if any(getattr(x, p) != getattr(y, p) for p in props) or not np.array_equal(x[()], y[()]):
                return False
    return True


def versus(other: Path, repeat: int, overrides: list[str]) -> dict[str, Any]:
    """The full run of this checkout and of ``other``, alternately; see the module docstring."""
    roots = {"this": Path(__file__).resolve().parents[1], "versus": other.resolve()}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in roots}
    identical = same = True
    print(f"python -m datagen {' '.join(overrides)} (this = {roots['this']}, versus = {roots['versus']})\n")
    print("| run | checkout | wall s | CPU s | reference s | wall / reference | load |")
    print("|---|---|---|---|---|---|---|")
    for r in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            for name, root in roots.items():
                ref = reference_op()
                run = run_process(root, Path(tmp) / name, overrides)
                run.update(reference_s=ref, load=load())
                runs[name].append(run)
                print(
                    f"| {r + 1} | {name} | {run['wall_s']:.1f} | {run['cpu_s']:.1f} | {ref:.2f} | "
                    f"{run['wall_s'] / ref:.1f} | {run['load']:.1f} |"
                )
            shards = sorted(p.name for p in (Path(tmp) / "versus").glob("shard-*.h5"))
            pairs = [(Path(tmp) / "this" / n, Path(tmp) / "versus" / n) for n in shards]
            identical &= bool(shards) and all(filecmp.cmp(x, y, shallow=False) for x, y in pairs)
            same &= bool(shards) and all(same_datasets(x, y) for x, y in pairs)
    med = {name: {k: statistics.median(run[k] for run in runs[name]) for k in ("wall_s", "cpu_s")} for name in roots}
    rel = {name: statistics.median(run["wall_s"] / run["reference_s"] for run in runs[name]) for name in roots}
    print(
        f"\nmedian wall: this {med['this']['wall_s']:.1f} s, versus {med['versus']['wall_s']:.1f} s "
        f"(ratio {med['this']['wall_s'] / med['versus']['wall_s']:.2f}); median CPU: this "
        f"{med['this']['cpu_s']:.1f} s, versus {med['versus']['cpu_s']:.1f} s "
        f"(ratio {med['this']['cpu_s'] / med['versus']['cpu_s']:.2f}); wall / reference: this "
        f"{rel['this']:.1f}, versus {rel['versus']:.1f}; shard files byte-identical: {identical}; same datasets (values, "
        f"dtypes, chunks, filters, attributes): {same}"
    )
    return {"runs": runs, "median": med, "wall_per_reference": rel, "identical": identical, "same_datasets": same}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 500, 700])
    parser.add_argument("--stage-samples", type=int, default=200, help="samples per size for stage timings")
    parser.add_argument("--run-samples", type=int, default=400, help="samples per size for end-to-end runs")
    parser.add_argument("--full", action="store_true", help="also the full default run into --out")
    parser.add_argument("--out", default="data/dataset")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("--versus", type=Path, help="another checkout: full runs of both (only that)")
    parser.add_argument("--repeat", type=int, default=2, help="--versus: runs of each checkout")
    parser.add_argument("--versus-overrides", nargs="*", default=[], help="--versus: datagen overrides")
    parser.add_argument(
        "--profile", type=int, metavar="TOP", help="the full run's main process under cProfile (only that)"
    )
    args = parser.parse_args()
    if args.profile:
        profile_writer(args.profile)
        return
    if args.versus:
        figures = versus(args.versus, args.repeat, args.versus_overrides)
        if args.json:
            args.json.write_text(json.dumps(figures, indent=2))
        return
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
