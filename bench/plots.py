"""The benchmark's pictures: bar charts (Figs. 8-10), trajectory overlays (Fig. 6), search
snapshots (Fig. 4) and an optional episode video.

Bar charts use matplotlib, imported lazily inside :func:`bar_charts` (it is in the ``full``
extra, not a plugin dependency); everything else is drawn with OpenCV by :mod:`bench.draw`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from bench import draw
from bench.episodes import EpisodeFactory, Job
from bench.metrics import PAPER_ORDER, PLANNER_LABELS, CellKey, CellStats

__all__ = ["bar_charts", "draw_all", "search_snapshots", "trajectory_overlays"]


def _rgb(name: str) -> tuple[float, float, float]:
    b, g, r = draw.PLANNER_COLORS.get(name, (0, 0, 0))
    return (r / 255.0, g / 255.0, b / 255.0)


def bar_charts(
    stats: dict[CellKey, CellStats], out_dir: Path, map_labels: dict[tuple[str, int], str] | None = None
) -> list[Path]:
    """One figure per ``(map, size)``: success rate, execution time and trajectory length per
    crowd (groups) and planner (bars), with standard deviations as error bars where a cell has
    at least two successful runs (none for one run). ``map_labels`` name the maps in titles.

    Returns:
        The PNG files written (none when matplotlib is not installed).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    out_dir.mkdir(parents=True, exist_ok=True)
    groups: dict[tuple[str, int], dict[tuple[str, str], CellStats]] = defaultdict(dict)
    for s in stats.values():
        groups[(s.map, s.size)][(s.crowd, s.planner)] = s
    files = []
    for (map_name, size), cells in groups.items():
        crowds = list(dict.fromkeys(c for c, _ in cells))
        planners = [p for p in reversed(PAPER_ORDER) if any(p == q for _, q in cells)]
        planners += [p for p in dict.fromkeys(q for _, q in cells) if p not in planners]
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        width = 0.8 / max(len(planners), 1)
        x = np.arange(len(crowds))
        panels = (
            ("Success rate (%)", lambda s: 100 * s.success_rate, lambda s: 0.0),
            ("Execution time (s)", lambda s: s.time_mean, lambda s: s.time_std if s.successes >= 2 else 0.0),
            ("Trajectory length (m)", lambda s: s.length_mean, lambda s: s.length_std if s.successes >= 2 else 0.0),
        )
        for ax, (title, value, err) in zip(axes, panels):
            for i, p in enumerate(planners):
                vals = [value(cells[(c, p)]) if (c, p) in cells else math.nan for c in crowds]
                errs = [err(cells[(c, p)]) if (c, p) in cells else 0.0 for c in crowds]
                yerr = np.nan_to_num(errs) if any(e > 0 for e in np.nan_to_num(errs)) else None
                ax.bar(
                    x + (i - (len(planners) - 1) / 2) * width,
                    np.nan_to_num(vals),
                    width,
                    yerr=yerr,
                    capsize=2,
                    color=_rgb(p),
                    label=PLANNER_LABELS.get(p, p),
                )
            ax.set_xticks(x, crowds)
            ax.set_title(title)
            ax.grid(axis="y", alpha=0.3)
        for ax in axes:
            ax.set_ylim(bottom=0)
        axes[0].set_ylim(0, 105)
        runs = max(s.runs for s in cells.values())
        name = (map_labels or {}).get((map_name, size), f"{map_name}, {size} px")
        per = f"{runs} run{'s' if runs != 1 else ''} per cell"
        fig.suptitle(f"{name} ({per}; time and length over successful runs)")
        axes[2].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.tight_layout()
        path = out_dir / f"bars_{map_name}_{size}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    return files


def trajectory_overlays(factory: EpisodeFactory, records: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    """Every planner's trajectory of run ``pictures.run``, one picture per map and crowd at the
    first size (the crowd drawn at t = 0 with its paths over the longest trajectory's duration)."""
    cfg = factory.cfg
    run, size = cfg.pictures.run, cfg.sizes[0]
    files = []
    for map_name in cfg.maps:
        for crowd_name in cfg.crowds:
            recs = {
                r["planner"]: r
                for r in records
                if r["map"] == map_name
                and r["size"] == size
                and r["crowd"] == crowd_name
                and r["run"] == run
                and r.get("trajectory")
            }
            if not recs:
                continue
            sc = factory.scenario(map_name, size, run)
            crowd = factory.crowd(Job(map_name, size, crowd_name, run, next(iter(recs))))
            t_end = max(float(r["trajectory"][-1][0]) for r in recs.values())
            tracks = []
            if hasattr(crowd, "positions_at") and hasattr(crowd, "ids"):
                times = np.arange(0.0, t_end + 1e-9, 0.2)
                xy, present = crowd.positions_at(times)
                tracks = [xy[i][present[i]] for i in range(xy.shape[0])]
            order = [p for p in reversed(PAPER_ORDER) if p in recs] + [p for p in recs if p not in PAPER_ORDER]
            trajs = {p: np.asarray(recs[p]["trajectory"])[:, 1:3] for p in order}
            labels = {p: f"{PLANNER_LABELS.get(p, p)}: {recs[p]['outcome']}" for p in order}
            img = draw.trajectory_overlay(
                sc.map,
                sc.start_pose[:2],
                sc.goal_xy,
                trajs,
                pedestrians=crowd.positions(0.0),
                pedestrian_radius=factory.pedestrian_radius,
                crowd_tracks=tracks,
                title=f"{factory.map_label(map_name, size)}, crowd {crowd_name}, run {run}",
                labels=labels,
                failed=[p for p in order if recs[p]["outcome"] != "reached"],
                scale=cfg.pictures.scale,
            )
            files.append(draw.write_image(out_dir / f"trajectories_{map_name}_{size}_{crowd_name}.png", img))
    return files


def search_snapshots(
    factory: EpisodeFactory,
    records: list[dict[str, Any]],
    out_dir: Path,
    captured: list[draw.SearchSnapshot] | None = None,
) -> tuple[list[Path], list[str]]:
    """The search (root tree, sub-trees, region, waypoints) of run ``pictures.run`` of
    ``pictures.snapshot_planner`` in the first cell at ``snapshot_count`` instants (Fig. 4).

    ``captured`` are the snapshots recorded while the sweep ran that episode; without them (a
    resumed sweep), or for ``pictures.video``, the episode is re-run here, which in deterministic
    budget mode repeats the recorded run exactly (the report notes whether it did).

    Returns:
        The files written and notes for the report.
    """
    cfg = factory.cfg
    pc = cfg.pictures
    job = Job(cfg.maps[0], cfg.sizes[0], cfg.crowds[0], pc.run, pc.snapshot_planner)
    sc = factory.scenario(job.map, job.size, job.run)
    size_kw: dict[str, Any] = {
        "robot_size": (factory.robot.length, factory.robot.width),
        "pedestrian_radius": factory.pedestrian_radius,
        "scale": pc.scale,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    notes: list[str] = []
    snaps = captured
    if snaps is None or pc.video:
        recorder = draw.SnapshotRecorder(sc.goal_xy, pc.snapshot_count)
        hooks: list[Any] = [recorder]
        video = None
        if pc.video:
            dt = factory.sim_config(job.planner).dt
            name = f"episode_{job.planner}_{job.map}_{job.size}_{job.crowd}_run{job.run}.mp4"
            video = draw.VideoRecorder(out_dir / name, sc.map, sc.start_pose[:2], sc.goal_xy, fps=1.0 / dt, **size_kw)
            hooks.append(video)

        def on_cycle(record: Any) -> None:
            for h in hooks:
                h(record)

        result, _ = factory.run(job, on_cycle=on_cycle)
        if video is not None:
            files.append(video.close())
        snaps = snaps if snaps is not None else recorder.select()
        rec = next((r for r in records if r["key"] == job.key and r.get("trajectory")), None)
        if rec is not None:
            ours = np.round(result.trajectory[:, :3], 3)
            theirs = np.asarray(rec["trajectory"])
            same = ours.shape == theirs.shape and np.allclose(ours, theirs, atol=1.5e-3)
            notes.append(
                f"search pictures: re-ran {job.key}: "
                + ("identical to the recorded run" if same else "differs from the recorded run (wall-clock budget?)")
                + f", outcome {result.outcome.value}"
            )
    if pc.snapshots and snaps:
        imgs = [
            draw.search_snapshot(sc.map, s, sc.start_pose[:2], title=f"({chr(97 + i)}) t = {s.now:.1f} s", **size_kw)
            for i, s in enumerate(snaps)
        ]
        name = f"search_{job.planner}_{job.map}_{job.size}_{job.crowd}_run{job.run}.png"
        files.insert(0, draw.write_image(out_dir / name, draw.with_legend(draw.tile(imgs, cols=3), draw.SEARCH_LEGEND)))
    return files, notes


def draw_all(
    factory: EpisodeFactory,
    records: list[dict[str, Any]],
    stats: dict[CellKey, CellStats],
    out_dir: Path,
    snapshots: dict[str, list[draw.SearchSnapshot]] | None = None,
) -> tuple[list[Path], list[str]]:
    """Every picture enabled in ``pictures``; ``snapshots`` are search snapshots captured during
    the sweep, by run key. Returns the files and report notes."""
    pc = factory.cfg.pictures
    files: list[Path] = []
    notes: list[str] = []
    if pc.bars:
        labels = {(s.map, s.size): factory.map_label(s.map, s.size) for s in stats.values()}
        files += bar_charts(stats, out_dir, labels)
    if pc.trajectories:
        files += trajectory_overlays(factory, records, out_dir)
    if pc.snapshots or pc.video:
        cfg = factory.cfg
        key = Job(cfg.maps[0], cfg.sizes[0], cfg.crowds[0], pc.run, pc.snapshot_planner).key
        f, n = search_snapshots(factory, records, out_dir, (snapshots or {}).get(key))
        files += f
        notes += n
    return files, notes
