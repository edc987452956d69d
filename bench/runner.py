"""The benchmark sweep: enumerate runs, run them in worker processes, resume, write the outputs.

``run_benchmark(cfg)`` is the pure entry point (``python -m bench`` is its Hydra front
end, ``bench/cli.py``). Output folder ``cfg.out_dir``:

* ``results.jsonl``: one JSON line per finished run, appended (and flushed) as runs finish, so an
  interrupted sweep resumes by skipping the keys already there (a torn last line is dropped);
* ``settings.json``: the result-determining settings; a resume with different ones is refused,
  and so is one whose ``settings.json`` is missing or unreadable (the old runs' settings unknown);
* ``.lock``: held (``fcntl.flock``, with the holder's pid) while a sweep writes the folder, so a
  second sweep on the same ``out_dir`` is refused instead of duplicating runs;
* ``summary.csv`` and ``report.md``: per-cell statistics (:mod:`bench.metrics`,
  :mod:`bench.report`); ``pictures/``: :mod:`bench.plots`.

The runs execute in :mod:`bench.execution` (this process, local worker processes, or Ray workers);
this module writes their records as they come.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Mapping
from contextlib import ExitStack, closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from bench.config import BenchConfig, BenchSetupError, MissingInputError, bench_config_from_mapping
from bench.episodes import EpisodeFactory, Job
from bench.execution import execute
from executors import INSTALL_HINT, ExecutorError, RaySession, ray_available, ray_session
from plugin.filelock import FileLock, LockHeldError, OutputLocationError, writable_dir
from plugin.models import SHIPPED_PREFIX, shipped_names
from bench.metrics import CellKey, CellStats, aggregate
from bench.oneshot import render_oneshot_report, unsolved_picture_name
from bench.report import recorded_crowd_notes, render_report, write_report, write_summary_csv

__all__ = ["BenchResult", "enumerate_jobs", "load_results", "run_benchmark"]

RESULTS_FILE = "results.jsonl"
SETTINGS_FILE = "settings.json"
LOCK_FILE = ".lock"


@dataclass
class BenchResult:
    """What :func:`run_benchmark` produced.

    Attributes:
        out_dir: the output folder.
        records: every run's record (finished earlier and now).
        stats: per-cell statistics.
        ran: runs executed by this call (the rest were resumed from disk).
        wall_s: wall-clock seconds of this call's sweep (pictures excluded).
        files: the files written (results, summary, report, pictures).
    """

    out_dir: Path
    records: list[dict[str, Any]]
    stats: dict[CellKey, CellStats]
    ran: int
    wall_s: float
    files: list[Path] = field(default_factory=list)


def enumerate_jobs(cfg: BenchConfig) -> list[Job]:
    """Every run of the sweep, run index outermost (so a partial sweep covers every cell evenly),
    then size, map, crowd and planner; a file map at the first size only (``BenchConfig.map_sizes``).
    ``mode: oneshot`` plans without people: one crowd, ``static``."""
    crowds = ("static",) if cfg.mode == "oneshot" else cfg.crowds
    return [
        Job(m, s, c, r, p)
        for r in range(cfg.runs)
        for s in cfg.sizes
        for m in cfg.maps
        if s in cfg.map_sizes(m)
        for c in crowds
        for p in cfg.planners
    ]


def load_results(path: Path) -> list[dict[str, Any]]:
    """Records of a ``results.jsonl``. A last line without its newline is judged by parsing it:
    a complete record gets its newline back and counts, a torn one (interrupted write) is cut off.

    Raises:
        BenchSetupError: a malformed line other than the last, or bytes that are not UTF-8 (file
            and line number named).
    """
    path = Path(path)
    if not path.exists():
        return []
    raw = path.read_bytes()
    if raw and not raw.endswith(b"\n"):
        cut = raw.rfind(b"\n") + 1
        if _record_or_none(raw[cut:]) is not None:  # complete, only its newline was lost
            with path.open("ab") as fh:
                fh.write(b"\n")
            raw += b"\n"
        else:
            with path.open("r+b") as fh:
                fh.truncate(cut)
            raw = raw[:cut]
    records = []
    for lineno, line_bytes in enumerate(raw.split(b"\n"), start=1):
        try:
            line = line_bytes.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise BenchSetupError(
                f"{path}:{lineno}: not UTF-8 text (byte {exc.start + 1} of the line); delete the line or the file"
            ) from None
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise BenchSetupError(
                f"{path}:{lineno}: not a JSON record ({exc.msg}); delete the line or the file"
            ) from None
        if not isinstance(rec, dict) or "key" not in rec:
            raise BenchSetupError(f"{path}:{lineno}: a record must be a JSON object with a 'key'")
        records.append(rec)
    return records


def _record_or_none(line: bytes) -> dict[str, Any] | None:
    """The record one line holds, or None when it is not a whole JSON object with a ``key``."""
    try:
        rec = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return rec if isinstance(rec, dict) and "key" in rec else None


def input_hashes(factory: EpisodeFactory) -> dict[str, str]:
    """``{"input <config field>": sha256 of the file(s) it names}``: what a resume compares, so a
    map, crowd file or network changed at the same path is refused, not mixed into one cell."""
    out = {}
    for field_name, paths in factory.input_files().items():
        digest = hashlib.sha256()
        for path in sorted(paths):
            digest.update(path.name.encode() + b"\0")
            with open(path, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(chunk)
        out[f"{INPUT_PREFIX}{field_name}"] = digest.hexdigest()
    return out


#: Prefix of the input-file hashes in ``settings.json``.
INPUT_PREFIX = "input "


def _check_settings(out_dir: Path, cfg: BenchConfig, resume: bool, inputs: dict[str, str] | None = None) -> None:
    path = out_dir / SETTINGS_FILE
    current = {**cfg.result_settings(), **(inputs or {})}
    results = out_dir / RESULTS_FILE
    if resume and results.exists() and results.stat().st_size > 0:
        advice = "use another out_dir, or resume=false to discard them"
        if not path.exists():
            raise BenchSetupError(
                f"{results} holds runs but {path.name} is missing, so the settings they were made with are unknown; {advice}"
            )
        try:
            previous = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise BenchSetupError(
                f"{path} is not valid JSON ({exc}), so the settings of the runs in {results.name} are unknown; {advice}"
            ) from None
        if not isinstance(previous, dict):
            raise BenchSetupError(
                f"{path} does not hold a settings object, so the settings of the runs in {results.name} are unknown; {advice}"
            )
        # input hashes are compared where the folder has them (folders written before they existed resume)
        keys = {k for k in set(previous) | set(current) if not k.startswith(INPUT_PREFIX) or k in previous}
        diff = sorted(k for k in keys if previous.get(k) != current.get(k))
        changed = [k[len(INPUT_PREFIX) :] for k in diff if k.startswith(INPUT_PREFIX)]
        if changed:
            raise BenchSetupError(
                f"{results} holds runs made with other contents of the file(s) named by {', '.join(changed)} "
                "(same path, changed file); use another out_dir, or resume=false to discard them"
            )
        if diff:
            raise BenchSetupError(
                f"{results} holds runs made with other settings (differing: {', '.join(diff)}); "
                "use another out_dir, or resume=false to discard them"
            )
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(current, indent=2, sort_keys=True))
    tmp.replace(path)


def _validate_inputs(factory: EpisodeFactory) -> None:
    """Fail before any run: unloadable model, unreadable map files (and their start and goal),
    unreadable crowd files."""
    cfg = factory.cfg
    if any(p in ("nmr_rrt", "namr_rrt") for p in cfg.planners) and factory.heuristic_kind == "onnx":
        if not cfg.heuristic.model_file().is_file():
            raise FileNotFoundError(
                f"heuristic.model_path {cfg.heuristic.model_path!r} does not exist (relative to {os.getcwd()}); "
                f"shipped models: {', '.join(SHIPPED_PREFIX + n for n in shipped_names())}; "
                "or set heuristic.kind=standin (or auto)"
            )
        factory.load_model()
    for name in cfg.maps:
        factory.check_map(name)
    for name in cfg.crowds:
        if cfg.crowd_spec(name)["kind"] == "file":
            factory.file_crowd(name)
        elif cfg.crowd_spec(name)["kind"] == "recorded":
            factory.recordings(name)


def run_benchmark(cfg: Mapping[str, Any] | BenchConfig, command: str | None = None) -> BenchResult:
    """Run (or resume) a benchmark sweep and write results, summary, report and pictures.

    This is the pure function behind ``python -m bench`` (the Hydra front end
    ``bench/cli.py`` converts its config to a dict and calls this; the plugin itself
    never imports Hydra).

    Args:
        cfg: a :class:`BenchConfig` or a mapping of its fields (``conf/bench.yaml`` resolved).
        command: the command line to print in the report (None: not shown).

    Returns:
        :class:`BenchResult`.

    Raises:
        BenchSetupError (a ValueError): bad settings (unknown names list the valid ones), an
            unusable model or crowd file (with its line number), a resume whose settings differ, a
            malformed results file; MissingInputError (also a FileNotFoundError): a missing model
            or crowd file. All before any run.
    """
    try:
        config = bench_config_from_mapping(cfg)
        if config.executor == "ray" and not ray_available():
            raise BenchSetupError(f"executor=ray needs the ray package: {INSTALL_HINT}")
        factory = EpisodeFactory(config)
        _validate_inputs(factory)
    except BenchSetupError:
        raise
    except FileNotFoundError as exc:
        raise MissingInputError(str(exc)) from exc
    except (ValueError, TypeError) as exc:
        raise BenchSetupError(str(exc)) from exc
    try:
        out_dir = writable_dir(config.out_dir, "out_dir")
    except OutputLocationError as exc:
        raise BenchSetupError(str(exc)) from None
    lock = FileLock(out_dir / LOCK_FILE)
    try:
        lock.acquire()
    except LockHeldError as exc:
        raise BenchSetupError(
            f"out_dir {out_dir} is in use by another benchmark run ({exc.holder}, lock {exc.path}); "
            "wait for it to finish, or use another out_dir"
        ) from None
    try:
        return _run_locked(config, factory, out_dir, command)
    finally:
        lock.release()


def _run_locked(config: BenchConfig, factory: EpisodeFactory, out_dir: Path, command: str | None) -> BenchResult:
    """:func:`run_benchmark` once it holds ``out_dir``'s lock."""
    results_path = out_dir / RESULTS_FILE
    if not config.resume and results_path.exists():
        results_path.unlink()
    _check_settings(out_dir, config, config.resume, input_hashes(factory))
    previous = load_results(results_path)
    jobs = enumerate_jobs(config)
    wanted = {j.key for j in jobs}
    done = {r["key"] for r in previous if r["key"] in wanted}
    todo = [j for j in jobs if j.key not in done]

    bounds = {}
    for m in config.maps:
        for s in config.map_sizes(m):
            bounds[(m, s)] = factory.bound(m, s)
    workers = config.workers or os.cpu_count() or 1
    tic = time.perf_counter()
    fresh: list[dict[str, Any]] = []
    snapshots: dict[str, list[Any]] = {}
    pc = config.pictures
    snap_key = (
        Job(config.maps[0], config.sizes[0], config.crowds[0], pc.run, pc.snapshot_planner).key
        if pc.snapshots
        else None
    )
    workers_note = f"{workers} ({os.cpu_count()} CPU cores)"
    with ExitStack() as stack:
        cluster: RaySession | None = None
        if config.executor == "ray" and todo:  # nothing to run: no cluster to start
            try:
                cluster = stack.enter_context(ray_session(config.ray_address, num_cpus=config.workers or None))
            except ExecutorError as exc:
                raise BenchSetupError(f"executor=ray: {exc}") from None
            workers = cluster.worker_count(config.workers)
            workers_note = f"{workers} Ray workers ({cluster.describe()})"
        bar = stack.enter_context(
            tqdm(
                total=len(jobs),
                initial=len(jobs) - len(todo),
                desc="runs",
                unit="run",
                disable=not config.progress,
                file=sys.stderr,
                dynamic_ncols=True,
            )
        )
        fh = stack.enter_context(results_path.open("a"))
        # closed (workers stopped) before the cluster is, also when this loop fails
        messages = stack.enter_context(closing(execute(factory, todo, workers, bounds, snap_key, cluster)))
        for kind, rec in messages:
            if kind == "snapshots":
                snapshots[rec[0]] = rec[1]
                continue
            try:
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
            except OSError as exc:  # a full disk: the finished runs stay, resume continues
                raise BenchSetupError(
                    f"could not write {results_path} ({exc.strerror or exc}); the {len(fresh)} runs finished this "
                    "call before it are kept, run the same command again (resume) once there is room"
                ) from None
            fresh.append(rec)
            bar.update(1)
            bar.set_postfix_str(f"{rec['planner']} {rec['outcome']}", refresh=False)
    wall = time.perf_counter() - tic
    by_key = {r["key"]: r for r in previous}
    by_key.update({r["key"]: r for r in fresh})
    records = [by_key[j.key] for j in jobs if j.key in by_key]
    if config.mode == "oneshot":
        labels = {(r["map"], r["size"]): factory.map_label(r["map"], r["size"]) for r in records}
        drawn = {
            str(r["key"]): f"pictures/{name}"
            for r in records
            if (
                out_dir / "pictures" / (name := unsolved_picture_name(r["planner"], r["map"], r["size"], r["run"]))
            ).exists()
        }
        text = render_oneshot_report(records, config.title, command, config.oneshot_iterations, labels, drawn)
        files = [results_path, write_report(text, out_dir / "report.md")]
        return BenchResult(out_dir, records, {}, len(fresh), wall, files)
    stats = aggregate(records)
    files = [results_path, write_summary_csv(stats, out_dir / "summary.csv")]

    from bench import plots  # pictures are optional extras of the report

    pictures, picture_notes = plots.draw_all(factory, records, stats, out_dir / "pictures", snapshots)
    settings = {
        "runs per cell": config.runs,
        "seed": config.seed,
        "budget": config.budget + (" (deterministic)" if config.budget == "iterations" else " (wall clock)"),
        "max time": f"{config.max_time:g} s",
        "heuristic (NMR/NAMR)": factory.heuristic_label(),
        "workers": workers_note,
        "code": _code_version(),
        "this call": f"{len(fresh)} runs in {wall:.0f} s wall clock ({len(done)} resumed)",
    }
    sim = factory.sim_config(config.planners[0])
    thresholds = {"rest_speed": sim.rest_speed, "short_view_s": sim.short_view_s, "near_gap": sim.near_gap}
    settings["safety"] = (
        f"at rest < {sim.rest_speed:g} m/s, sudden < {sim.short_view_s:g} s in view, near < {sim.near_gap:g} m"
        + ("; continue after contact" if sim.continue_after_contact else "; an episode ends at the first contact")
    )
    text = render_report(
        stats,
        title=config.title,
        command=command,
        settings=settings,
        pictures=pictures,
        out_dir=out_dir,
        notes=_wall_notes(records, config, workers) + recorded_crowd_notes(records) + picture_notes,
        records=records,
        thresholds=thresholds,
        map_labels={(s.map, s.size): factory.map_label(s.map, s.size) for s in stats.values()},
    )
    files.append(write_report(text, out_dir / "report.md"))
    files.extend(pictures)
    return BenchResult(out_dir, records, stats, len(fresh), wall, files)


def _code_version() -> str:
    """``git describe`` of the working tree (``-dirty`` with uncommitted changes), or "unknown"."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def _wall_notes(records: list[dict[str, Any]], cfg: BenchConfig, workers: int) -> list[str]:
    """Measured cost per run and planner, and what the paper's 300 px sweep would take."""
    wall: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    for r in records:
        if "wall_s" in r:
            setup = float(r.get("setup_s", 0.0))
            wall.setdefault(r["planner"], []).append(float(r["wall_s"]) + setup)
            if "cpu_total_s" in r:
                cpu.setdefault(r["planner"], []).append(float(r["cpu_total_s"]) + setup)
    if not wall:
        return []

    def mean(v: list[float]) -> float:
        return sum(v) / len(v)

    sizes = ", ".join(str(s) for s in cfg.sizes)
    notes = [
        f"mean wall clock per run at {sizes} px (episode + crowd building; measured on this machine, "
        "possibly shared with other jobs): " + ", ".join(f"{p} {mean(v):.1f} s" for p, v in wall.items())
    ]
    groups = {(r["map"], r["size"], r["crowd"]) for r in records}
    paper_runs = 100
    if cfg.runs < paper_runs and len(groups) > 1:  # what these cells would take at the paper's runs per cell
        cells = paper_runs * len(groups)
        notes.append(
            f"projection from these wall-clock means: these {len(groups)} map/size/crowd groups at the paper's "
            f"{paper_runs} runs per cell, {len(wall)} planner(s), {workers} worker(s): about "
            f"{sum(mean(v) for v in wall.values()) * cells / max(workers, 1) / 3600:.1f} h"
            + (f" ({sum(mean(v) for v in cpu.values()) * cells / 3600:.1f} CPU-hours)" if cpu else "")
        )
    if cpu:
        notes.append(
            "mean CPU seconds per run (planning, plus crowd building): "
            + ", ".join(f"{p} {mean(v):.1f} s" for p, v in cpu.items())
        )
    return notes
