"""Where a sweep's runs execute: in this process, in a pool of local worker processes, or in Ray workers.

Work is split by run: the planners of one ``(map, size, crowd, run)`` (a bundle) go to the same
worker so the crowd (several seconds to build) is built once for all of them; each finished run is
sent back at once. :func:`execute` yields ``("record", rec)`` per run (and ``("snapshots", ...)``
for the run the search pictures show); :mod:`bench.runner` writes them. ``executor: local`` runs
bundles in spawned worker processes of this machine, ``executor: ray`` in Ray workers
(:mod:`executors`, :class:`RayBenchWorker`): the same split, the same records, and a worker that
dies loses only the run it was on (the rest of its bundle is submitted again).
"""

from __future__ import annotations

import functools
import multiprocessing as mp
import os
import queue
import threading
import time
import traceback
from collections.abc import Generator, Iterable, Iterator
from typing import Any

from bench import draw
from bench.config import bench_config_from_mapping
from bench.episodes import EpisodeFactory, Job
from executors import RaySession

__all__ = ["RayBenchWorker", "execute"]


def _bundles(jobs: Iterable[Job]) -> list[list[Job]]:
    out: dict[tuple[str, int, str, int], list[Job]] = {}
    for j in jobs:
        out.setdefault((j.map, j.size, j.crowd, j.run), []).append(j)
    return list(out.values())


def _error_record(factory: EpisodeFactory, job: Job, exc: Exception) -> dict[str, Any]:
    return {
        **job.fields(),
        "budget": factory.cfg.budget,
        "outcome": "setup_error",
        "success": False,
        "message": f"{type(exc).__name__}: {exc}",
        "execution_time_s": 0.0,
        "trajectory_length_m": 0.0,
        "cycles": 0,
        "compute_mean_s": 0.0,
        "compute_p50_s": 0.0,
        "compute_p95_s": 0.0,
        "compute_max_s": 0.0,
        "trajectory": [],
    }


def _run_bundle(factory: EpisodeFactory, bundle: list[Job], snap_key: str | None) -> Iterator[tuple[str, Any]]:
    """``("record", rec)`` per run, preceded by ``("snapshots", (key, [SearchSnapshot]))`` for
    the run the search pictures show."""
    for job in bundle:
        recorder = (
            draw.SnapshotRecorder(
                factory.scenario(job.map, job.size, job.run).goal_xy, factory.cfg.pictures.snapshot_count
            )
            if job.key == snap_key
            else None
        )
        try:
            if factory.cfg.mode == "oneshot":
                rec = factory.oneshot_record(job)
            else:
                result, extra = factory.run(job, on_cycle=recorder)
                rec = factory.record(job, result, extra)
        except Exception as exc:  # world building failed (bad crowd spec, ...): record, go on
            rec = _error_record(factory, job, exc)
            recorder = None
        if recorder is not None:
            yield "snapshots", (job.key, recorder.select())
        yield "record", rec


def _exit_with_parent(parent_pid: int, period_s: float = 1.0) -> None:
    """Start a daemon thread that ends this process once ``parent_pid`` is no longer its parent.

    A sweep's main process killed by a signal cannot stop its workers; without this they would
    run their remaining episodes for nobody (and hold the cores).
    """

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(period_s)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _worker_main(
    cfg_dict: dict[str, Any], bounds: dict[tuple[str, int], float | None], tasks: Any, results: Any, parent_pid: int
) -> None:
    _exit_with_parent(parent_pid)
    try:
        factory = EpisodeFactory(bench_config_from_mapping(cfg_dict))
        factory.set_bounds(bounds)
        while True:
            task = tasks.get()
            if task is None:
                break
            bundle, snap_key = task
            for message in _run_bundle(factory, bundle, snap_key):
                results.put(message)
    except BaseException:  # report, then die: the main process stops the sweep
        results.put(("error", traceback.format_exc()))
        raise


class RayBenchWorker:
    """What a Ray worker of ``executor: ray`` holds: an :class:`EpisodeFactory` built once (as a
    local worker process's), called with one ``(job, snap_key)`` at a time; the runs of one bundle
    come in order to the same worker, so its crowd cache builds their crowd once.

    Args:
        cfg_dict: :meth:`BenchConfig.to_dict` of the sweep.
        bounds: the shortest-path bounds computed by the main process.
        cwd: the main process's working directory, entered when this node has it, so relative
            paths (model, map and crowd files) mean what they mean there.
    """

    def __init__(self, cfg_dict: dict[str, Any], bounds: dict[tuple[str, int], float | None], cwd: str) -> None:
        if os.path.isdir(cwd):
            os.chdir(cwd)
        self.factory = EpisodeFactory(bench_config_from_mapping(cfg_dict))
        self.factory.set_bounds(bounds)

    def __call__(self, item: tuple[Job, str | None]) -> list[tuple[str, Any]]:
        """The messages of one run, as :func:`_run_bundle` gives them."""
        job, snap_key = item
        return list(_run_bundle(self.factory, [job], snap_key))


def _execute_ray(
    cluster: RaySession,
    factory: EpisodeFactory,
    bundles: list[list[Job]],
    workers: int,
    bounds: dict[tuple[str, int], float | None],
    snap_key: str | None,
) -> Iterator[tuple[str, Any]]:
    make = functools.partial(RayBenchWorker, factory.cfg.to_dict(), bounds, os.getcwd())
    groups = [[(job, snap_key) for job in b] for b in bundles]
    for _item, messages in cluster.run_groups(make, groups, workers):
        yield from messages


def execute(
    factory: EpisodeFactory,
    todo: list[Job],
    workers: int,
    bounds: dict[tuple[str, int], float | None],
    snap_key: str | None,
    cluster: RaySession | None = None,
) -> Generator[tuple[str, Any], None, None]:
    """The messages of the runs ``todo``: in this process (``workers <= 1`` or one bundle), in
    ``workers`` spawned local processes, or in Ray workers of ``cluster``."""
    bundles = _bundles(todo)
    if cluster is not None:
        yield from _execute_ray(cluster, factory, bundles, workers, bounds, snap_key)
        return
    if workers <= 1 or len(bundles) <= 1:
        for b in bundles:
            yield from _run_bundle(factory, b, snap_key)
        return
    ctx = mp.get_context("spawn")  # no fork: onnxruntime / tqdm threads in the parent
    tasks, results = ctx.Queue(), ctx.Queue()
    n = min(workers, len(bundles))
    procs = [
        ctx.Process(target=_worker_main, args=(factory.cfg.to_dict(), bounds, tasks, results, os.getpid()), daemon=True)
        for _ in range(n)
    ]
    for b in bundles:
        tasks.put((b, snap_key))
    for _ in procs:
        tasks.put(None)
    for p in procs:
        p.start()
    remaining = len(todo)
    try:
        while remaining:
            try:
                kind, payload = results.get(timeout=1.0)
            except queue.Empty:
                if not any(p.is_alive() for p in procs):
                    codes = [p.exitcode for p in procs]
                    raise RuntimeError(
                        f"worker processes exited (codes {codes}) with {remaining} runs unfinished"
                    ) from None
                continue
            if kind == "error":
                raise RuntimeError(f"a benchmark worker failed:\n{payload}")
            if kind == "record":
                remaining -= 1
            yield kind, payload
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
