"""Who walks into the robot: the sharp turns people make beside obstacles, and how well the
second, wall-following predicted path (:mod:`studies.wall_follow`) foresees them.

    python -m studies.corner_turns OUT_DIR [--limit 72] [--every 9] [--reach 0.9]

``OUT_DIR`` is a finished benchmark (``results.jsonl`` and ``settings.json``); the crowds are
rebuilt exactly as it built them (:func:`studies.collision_anatomy.load_run`). Two parts:

* **Contacts** (the first ``--limit`` pedestrian-contact runs): how far from an obstacle the robot
  was at the contact (median) against its paths in all runs; the person the contact names, their
  sharpest heading change between 0.2 s steps in the last 3 s before it and how far from an
  obstacle it happened (and whether the person kept their distance to it, came to it, or left
  it); and the error, at the contact, of the predictions made 1 s and 2 s before
  it from their last 1 s of positions every 0.2 s: the default predictor's row (``walk_round``)
  and the second path where they qualify for one.
* **Everyone beside a wall** (every ``--every``-th run of the file, any outcome): every walker at
  t = 4, 6, ..., 60 s who qualifies for a second path, the same two errors at 1 and 2 s.

Prints one JSON object per part. No robot is simulated: the walkers do not see it.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from bench.episodes import EpisodeFactory
from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.occupancy import OccupancyMap
from studies.collision_anatomy import _job, contact_person, load_run
from studies.wall_follow import WallFollow

#: seconds of a person's past the predictions see, observed every STEP_S
PAST_S = 1.0
STEP_S = 0.2
LOOKS_S = (1.0, 2.0)
#: m: a turn ``leaves`` / ``joins`` a wall when the distance to it changes by more than this in 1 s
KIND_M = 0.3


def _where(crowd: Any, t: float, pid: int) -> np.ndarray | None:
    """``(2,)`` m of person ``pid`` at ``t`` s, or None when they are not there."""
    rows = np.asarray(crowd.positions(t), dtype=np.float64).reshape(-1, 3)
    hit = rows[rows[:, 0] == pid]
    return hit[0, 1:] if hit.shape[0] else None


def predictions(
    tracker: CrowdTracker, follow: WallFollow, crowd: Any, pid: int, t: float, look: float
) -> tuple[Any, Any]:
    """``(default row (2,), second path (2,) or None)``: where person ``pid`` is predicted at
    ``t + look`` from their positions over the last :data:`PAST_S` before ``t``, by ``tracker``
    (reset first; the planners' default on the run's map) and by ``follow`` (None when they do not
    qualify); None, None when they are not seen throughout."""
    tracker.reset()
    for s in np.arange(t - PAST_S, t + 1e-9, STEP_S):
        p = _where(crowd, float(s), pid)
        if p is None:
            return None, None
        tracker.update(float(s), np.array([[pid, p[0], p[1]]]))
    means, _ = tracker.predict(np.array([t + look]))
    if not follow.select(tracker.positions, tracker.velocities, tracker.config.stop_speed)[0]:
        return means[0, 0], None
    return means[0, 0], follow.walk(tracker.positions, tracker.velocities, np.array([look]))[0, 0]


def sharpest_turn(occ: OccupancyMap, crowd: Any, pid: int, t_end: float) -> tuple[float, float, str] | None:
    """``(degrees, metres, kind)``: the largest heading change between :data:`STEP_S` steps of
    person ``pid`` in the 3 s before ``t_end``, their distance to an obstacle where it happened, and
    what the turn did to that distance over 1 s on either side of it (as far as the 3 s reach):
    ``leaves`` (it grew by more than :data:`KIND_M`), ``joins`` (it was more than :data:`KIND_M`
    larger before), else ``keeps``."""
    ts = np.arange(max(t_end - 3.0, 0.0), t_end + 1e-9, STEP_S)
    ps = [_where(crowd, float(s), pid) for s in ts]
    if any(p is None for p in ps) or len(ps) < 4:
        return None
    xy = np.array(ps)
    d = np.diff(xy, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    change = np.abs((np.diff(heading) + math.pi) % (2.0 * math.pi) - math.pi)
    k = int(np.argmax(change)) + 1  # the point the turn happened at
    wall = occ.distance_m(xy)
    span = int(round(1.0 / STEP_S))
    after, before = wall[min(k + span, len(xy) - 1)], wall[max(k - span, 0)]
    kind = "leaves" if after - wall[k] > KIND_M else "joins" if before - wall[k] > KIND_M else "keeps"
    return math.degrees(float(change[k - 1])), float(wall[k]), kind


def _predictors(occ: OccupancyMap, reach: float) -> tuple[CrowdTracker, WallFollow]:
    """The default tracker and the second path on one run's map (built once per run)."""
    return CrowdTracker(CrowdConfig(), occ), WallFollow(occ, reach)


def _errors(models: tuple[CrowdTracker, WallFollow], crowd: Any, pid: int, t: float, look: float) -> tuple[Any, Any]:
    first, second = predictions(*models, crowd, pid, t - look, look)
    truth = _where(crowd, t, pid)
    if first is None or truth is None:
        return None, None
    e1 = float(np.hypot(*(first - truth)))
    return e1, (float(np.hypot(*(second - truth))) if second is not None else None)


def _summary(pairs: list[tuple[float, float | None]]) -> dict[str, Any]:
    first = np.array([a for a, _ in pairs])
    has = np.array([b is not None for _, b in pairs], dtype=bool)
    second = np.array([b if b is not None else a for a, b in pairs])
    best = np.minimum(first, second)
    out: dict[str, Any] = {"n": len(pairs), "with_second_path": int(has.sum())}
    if not pairs:
        return out
    out["default_median_m"] = round(float(np.median(first)), 2)
    out["default_over_0.5m"] = int((first > 0.5).sum())
    out["nearer_of_both_median_m"] = round(float(np.median(best)), 2)
    out["nearer_of_both_over_0.5m"] = int((best > 0.5).sum())
    if has.any():
        out["with_second_path_default_median_m"] = round(float(np.median(first[has])), 2)
        out["with_second_path_second_median_m"] = round(float(np.median(second[has])), 2)
        out["second_path_nearer_share"] = round(float(np.mean(second[has] < first[has])), 2)
    return out


def robot_wall_distance(factory: EpisodeFactory, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Median distance (m) from the robot's recorded path to the nearest obstacle: at the contacts
    (the path's last point), over the contact runs' paths and over the other runs' paths."""
    at: list[float] = []
    over: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for r in rows:
        path = np.asarray(r.get("trajectory") or [], dtype=np.float64)
        if path.ndim != 2 or path.shape[0] == 0:
            continue
        d = factory.scenario(r["map"], r["size"], r["run"]).map.distance_m(path[:, 1:3])  # rows [t, x, y, ...]
        hit = r["outcome"] == "collision_pedestrian"
        over[hit].append(d)
        if hit:
            at.append(float(d[-1]))
    med = {k: round(float(np.median(np.concatenate(v))), 2) if v else None for k, v in over.items()}
    return {
        "robot_wall_m_at_contact": round(float(np.median(at)), 2) if at else None,
        "robot_wall_m_contact_runs": med[True],
        "robot_wall_m_other_runs": med[False],
    }


def contacts(factory: EpisodeFactory, rows: list[dict[str, Any]], limit: int, reach: float) -> dict[str, Any]:
    """The contact part (see the module docstring)."""
    all_rows, rows = (
        rows,
        [r for r in rows if r["outcome"] == "collision_pedestrian" and contact_person(r["message"]) is not None][
            :limit
        ],
    )
    turns: list[tuple[float, float, str]] = []
    errs: dict[float, list[tuple[float, float | None]]] = {look: [] for look in LOOKS_S}
    for r in rows:
        job = _job(r)
        crowd, occ = factory.crowd(job), factory.scenario(job.map, job.size, job.run).map
        pid, t_end, models = int(contact_person(r["message"])), float(r["execution_time_s"]), _predictors(occ, reach)
        turn = sharpest_turn(occ, crowd, pid, t_end)
        if turn is not None:
            turns.append(turn)
        for look in LOOKS_S:
            e1, e2 = _errors(models, crowd, pid, t_end, look)
            if e1 is not None:
                errs[look].append((e1, e2))
    sharp = [(w, kind) for deg, w, kind in turns if deg > 30.0]
    return {
        **robot_wall_distance(factory, all_rows),
        "part": "contacts",
        "runs": len(rows),
        "turn_measured": len(turns),
        "sharp_turn_over_30deg_last_3s": len(sharp),
        "of_which_within_1m_of_an_obstacle": sum(w < 1.0 for w, _ in sharp),
        "of_which_keep_join_leave_the_wall": [sum(k == x for _, k in sharp) for x in ("keeps", "joins", "leaves")],
        **{f"at_{look:g}s": _summary(errs[look]) for look in LOOKS_S},
    }


def beside_walls(factory: EpisodeFactory, rows: list[dict[str, Any]], every: int, reach: float) -> dict[str, Any]:
    """The everyone-beside-a-wall part (see the module docstring)."""
    errs: dict[float, list[tuple[float, float | None]]] = {look: [] for look in LOOKS_S}
    for r in rows[::every]:
        job = _job(r)
        crowd, occ = factory.crowd(job), factory.scenario(job.map, job.size, job.run).map
        models = _predictors(occ, reach)
        for t in np.arange(4.0, 60.0 + 1e-9, 2.0):
            for pid in np.asarray(crowd.positions(float(t)), dtype=np.float64).reshape(-1, 3)[:, 0]:
                for look in LOOKS_S:
                    e1, e2 = _errors(models, crowd, int(pid), float(t) + look, look)
                    if e1 is not None and e2 is not None:
                        errs[look].append((e1, e2))
    return {
        "part": "beside_walls",
        "runs": len(rows[::every]),
        **{f"at_{look:g}s": _summary(errs[look]) for look in LOOKS_S},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--limit", type=int, default=72, help="contact runs looked at")
    parser.add_argument(
        "--every", type=int, default=9, help="every this many-th run for the beside-a-wall part (0: skip)"
    )
    parser.add_argument("--reach", type=float, default=0.9, help="the second path's reach from an obstacle, m")
    args = parser.parse_args(argv)
    factory, rows = load_run(Path(args.out_dir))
    print(json.dumps(contacts(factory, rows, args.limit, args.reach)))
    if args.every > 0:
        print(json.dumps(beside_walls(factory, rows, args.every, args.reach)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
