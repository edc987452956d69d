"""Why a run ended in a pedestrian contact: re-run it and show its last seconds.

    python -m studies.collision_anatomy OUT_DIR [--keys KEY ...] [--limit 20] [--seconds 3] [--trace [--checks]]

Re-runs the pedestrian-contact runs of a finished benchmark (``OUT_DIR/results.jsonl`` and its
``settings.json``; the iteration budget makes the re-run identical) and, per run, prints the
contact geometry (the person's approach relative to the robot's heading: from ahead, the side or
behind; closing speed), the robot's speed, the planner's status in the last ``--seconds``
(cycles with no safe branch and which fallback ran; cycles spent turning on the spot: a command
at >= 75 % of ``w_max`` below 0.35 m/s), and the prediction error on the contacting
person made 1 s before the contact. A summary counts contacts by geometry and by "tree empty in
the last second". ``--trace`` also prints every cycle of the last ``--seconds``: time, pose,
status, command, fallback, whether the turn-in-place rule acted, root-tree nodes and levels, the
nearest person's distance and the contacting person's distance and bearing; with ``--checks``,
how many of the root's candidate controls fail each of Extend's checks (:func:`root_checks`) and
whether a way off the spot that the tree has not grown would pass them (:func:`escape_probe`).
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from bench.config import bench_config_from_mapping
from bench.episodes import EpisodeFactory, Job
from bench.sim import CycleRecord
from plugin.world.robot import propagate


#: a cycle "spins" when its command turns at >= this share of ``w_max`` ...
SPIN_TURN = 0.75
#: ... at <= this linear speed, m/s
SPIN_SPEED = 0.35
#: a tree node this far from the robot, m, is on a branch that leaves its spot
AWAY_M = 0.5


def _job(row: dict[str, Any]) -> Job:
    return Job(row["map"], int(row["size"]), row["crowd"], int(row["run"]), row["planner"])


#: Extend's checks in the order :func:`first_failure` applies them; ``ok``: all passed
CHECKS = ("static", "risk", "rest", "speed", "ok")


def first_failure(
    planner: Any, pose: np.ndarray, parent_speed: float, parent_static: float, controls: np.ndarray, depth: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Extend's checks of the children of a node at ``pose`` ``(3,)`` (speed ``parent_speed`` m/s,
    ``P_static`` ``parent_static``) with ``controls`` ``(K, 2)`` at tree depth ``depth``, one at a
    time as :meth:`MotionChecker.check_motions` applies them together: ``static`` (arc clearance,
    braking), ``risk`` (``P_collision`` over the thresholds), ``rest`` (the braking stop meets a
    predicted person; levels up to ``rest_steps``), ``speed`` (the speed limit near people).
    Returns the index in :data:`CHECKS` of each child's first failure ``(K,)`` (4: ``ok``), the
    children's end poses ``(K, 3)`` and their ``P_static`` ``(K,)``."""
    chk, cfg = planner.checker, planner.config
    means, sigmas = planner._means, planner._sigmas
    k = controls.shape[0]
    arc_t = cfg.dt * np.arange(1, cfg.arc_samples + 1) / cfg.arc_samples
    arcs = propagate(pose[None, None, :], controls[:, None, :], arc_t[None, :])  # (K, S, 3)
    ends = arcs[:, -1]
    depths = np.full(k, depth, dtype=np.int64)
    static, _ = chk.static_ok(arcs[..., :2], ends, controls[:, 0])
    risk, p_static = chk.node_risk(ends[:, :2], depths, means, sigmas)
    risk_ok = chk.risk_ok(risk, p_static, np.full(k, parent_static))
    rest_ok = np.ones(k, dtype=bool)
    if cfg.rest_check == "hard" and depth <= cfg.rest_steps:
        rest_ok = chk.rest_risk(ends, controls[:, 0], depths, means, sigmas) <= cfg.people_risk_threshold
    speed_ok = chk.speed_ok(ends[:, :2], controls[:, 0], np.full(k, parent_speed), depths, means)
    first = np.select([~static, ~risk_ok, ~rest_ok, ~speed_ok], [0, 1, 2, 3], default=4)
    return first, ends, p_static


def root_checks(planner: Any) -> dict[str, int]:
    """How many of the root's candidate controls fail each of Extend's checks in this cycle, first
    failure counted (:func:`first_failure`; ``ok``: all passed). Also the tree's deepest level
    among nodes farther than ``AWAY_M`` from the robot (``deepest_away``: branches that leave its
    spot) and among the others (``deepest_near``), -1 without such nodes."""
    tree = planner.tree
    root = tree.states[0]
    controls = planner.growth.control_set(tree.controls[0])
    first, _, _ = first_failure(planner, root, float(tree.controls[0, 0]), float(tree.static_risks[0]), controls, 1)
    out = {name: int((first == i).sum()) for i, name in enumerate(CHECKS)}
    # the tree's deepest level among nodes that have left the robot's spot and among those near it
    off = away(tree)
    near = ~off
    near[0] = False
    out["deepest_away"] = deepest(tree, off)
    out["deepest_near"] = deepest(tree, near)
    return out


def away(tree: Any) -> np.ndarray:
    """``(n,)`` bool: nodes farther than ``AWAY_M`` from the root (the root itself False)."""
    mask = np.hypot(*(tree.states[:, :2] - tree.states[0, :2]).T) > AWAY_M
    mask[0] = False
    return mask


def deepest(tree: Any, mask: np.ndarray) -> int:
    """The deepest level among the nodes in ``mask`` ``(n,)``, -1 for none."""
    return int(tree.depths[mask].max()) if mask.any() else -1


#: escape probes: turn rates held while speeding up, rad/s (:func:`escape_probe`)
PROBE_TURNS = {"left": 1.0, "straight": 0.0, "right": -1.0}
#: ... and their length, steps of dt
PROBE_STEPS = 10


def escape_probe(planner: Any) -> dict[str, str]:
    """Whether the tree's own checks would allow a way off the robot's spot that it has not grown:
    from the root, speed up at ``a_max`` to ``v_max`` holding each turn rate of
    :data:`PROBE_TURNS` (reached within ``alpha_max``), for :data:`PROBE_STEPS` levels, each level
    checked as Extend checks a child (:func:`first_failure`). Per probe: ``"ok"``, or
    ``"<check>@<depth>"`` for the first level that fails."""
    tree, cfg, robot = planner.tree, planner.config, planner.robot
    out: dict[str, str] = {}
    for name, turn in PROBE_TURNS.items():
        pose, (v, w) = tree.states[0].copy(), (float(tree.controls[0, 0]), float(tree.controls[0, 1]))
        static_parent = float(tree.static_risks[0])
        verdict = "ok"
        for depth in range(1, PROBE_STEPS + 1):
            v_new = min(v + robot.a_max * cfg.dt, robot.v_max)
            w_new = float(np.clip(turn, w - robot.alpha_max * cfg.dt, w + robot.alpha_max * cfg.dt))
            first, ends, p_static = first_failure(planner, pose, v, static_parent, np.array([[v_new, w_new]]), depth)
            if first[0] < 4:
                verdict = f"{CHECKS[int(first[0])]}@{depth}"
                break
            pose, v, w, static_parent = ends[0], v_new, w_new, float(p_static[0])
        out[name] = verdict
    return out


def anatomy(
    factory: EpisodeFactory, job: Job, seconds: float, trace: bool = False, checks: bool = False
) -> dict[str, Any]:
    """Re-run ``job`` and describe its contact (see the module docstring); ``trace``: print the
    last ``seconds`` cycle by cycle; ``checks``: with it, which checks the root's candidates fail
    (:func:`root_checks`)."""
    cycles: list[tuple[float, np.ndarray, np.ndarray, str, Any, np.ndarray, np.ndarray, np.ndarray]] = []
    trees: list[tuple[int, int, bool]] = []  # root-tree nodes and levels after each cycle, turned in place
    failed: list[dict[str, int]] = []  # root_checks after each cycle (with ``checks``)

    def hook(rec: CycleRecord) -> None:
        planner = rec.planner
        if checks and hasattr(planner, "growth"):
            failed.append({**root_checks(planner), **escape_probe(planner)})
        ids = planner.crowd.ids if hasattr(planner, "crowd") else np.zeros(0)
        means = getattr(planner, "_means", np.zeros((0, 1, 2)))
        cycles.append(
            (
                rec.now,
                rec.pose.copy(),
                rec.pedestrians.copy(),
                rec.result.status.value,
                rec.result.info.fallback,
                np.array(rec.result.command),
                ids.copy(),
                means.copy(),
            )
        )
        tree = getattr(planner, "tree", None)
        turned = bool(getattr(rec.result.info, "turned", False))
        trees.append((int(tree.size), int(tree.depths.max()), turned) if tree is not None else (0, 0, turned))

    result, _ = factory.run(job, on_cycle=hook)
    out: dict[str, Any] = {"key": job.key, "outcome": result.outcome.value, "message": result.message}
    if result.outcome.value != "collision_pedestrian" or not cycles:
        return out
    t_end = result.execution_time
    pid = contact_person(result.message)
    named = pid  # the person the contact message names (the trace follows them)
    crowd = factory.crowd(job)
    last = cycles[-1]
    pose = last[1]
    if hasattr(crowd, "observe_robot"):  # it saw this episode's robot: a fresh one walks elsewhere
        where = {int(r[0]): r[1:] for r in last[2]}  # what the last cycle saw, two cycles (0.4 s) before
        before = {int(r[0]): r[1:] for r in cycles[max(len(cycles) - 3, 0)][2]}
    else:
        where = {int(r[0]): r[1:] for r in crowd.positions(t_end)}
        before = {int(r[0]): r[1:] for r in crowd.positions(max(t_end - 0.4, 0.0))}
    if pid is None or pid not in where:
        dists = {k: float(np.hypot(*(v - pose[:2]))) for k, v in where.items()}
        pid = min(dists, key=lambda k: dists[k]) if dists else None
    if pid is not None and pid in where and pid in before:
        rel = where[pid] - pose[:2]
        bearing = math.degrees(math.atan2(rel[1], rel[0]) - pose[2])
        bearing = (bearing + 180.0) % 360.0 - 180.0
        vel = (where[pid] - before[pid]) / 0.4
        heading = math.atan2(vel[1], vel[0]) - pose[2]
        heading = (math.degrees(heading) + 180.0) % 360.0 - 180.0
        out.update(
            bearing_deg=round(bearing), person_heading_deg=round(heading), person_speed=round(float(np.hypot(*vel)), 2)
        )
        out["approach"] = "ahead" if abs(bearing) < 45 else ("behind" if abs(bearing) > 135 else "side")
        # prediction 1 s before the contact
        k1 = max(0, min(len(cycles) - 1, int(round((t_end - 1.0 - cycles[0][0]) / 0.2))))
        c1 = cycles[k1]
        ids, means = c1[6], c1[7]
        hit = np.flatnonzero(ids == pid)
        if hit.size and means.shape[1] > 5:
            pred = means[hit[0], min(5, means.shape[1] - 1)]
            out["pred_err_1s_m"] = round(float(np.hypot(*(pred - where[pid]))), 2)
        else:
            out["pred_err_1s_m"] = None
    window = [c for c in cycles if c[0] >= t_end - seconds]
    if trace:
        for i, (c, (nodes, levels, turned)) in enumerate(zip(cycles, trees)):
            if c[0] < t_end - seconds:
                continue
            t, p, peds, status, fallback, cmd = c[:6]
            d = np.hypot(peds[:, 1] - p[0], peds[:, 2] - p[1]) if peds.shape[0] else np.array([np.inf])
            mine = peds[peds[:, 0] == named] if named is not None else peds[:0]
            rel = ""
            if mine.shape[0]:
                dx, dy = mine[0, 1] - p[0], mine[0, 2] - p[1]
                bearing = (math.degrees(math.atan2(dy, dx) - p[2]) + 180.0) % 360.0 - 180.0
                rel = f" contact person {math.hypot(dx, dy):.2f} m at {bearing:+.0f} deg"
            print(
                f"  t={t:6.2f} pose=({p[0]:.2f}, {p[1]:.2f}, {math.degrees(p[2]):+.0f} deg) {status} "
                f"cmd=({cmd[0]:.2f}, {cmd[1]:+.2f}) fallback={fallback} turned={turned} tree={nodes} nodes/{levels} levels "
                f"nearest={float(d.min()):.2f} m{rel}" + (f" root candidates {failed[i]}" if failed else "")
            )
    out["robot_speed"] = round(float(last[5][0]), 2)
    out["stopped_cycles"] = sum(1 for c in window if c[3] != "running")
    out["fallbacks"] = dict(Counter(str(c[4]) for c in window if c[4] is not None))
    out["tree_empty_last_1s"] = any(c[3] != "running" for c in cycles if c[0] >= t_end - 1.0)
    # turning on the spot: a command near the turn-rate limit at a crawl
    w_max = factory.robot.w_max
    out["spin_cycles"] = sum(1 for c in window if abs(c[5][1]) >= SPIN_TURN * w_max and abs(c[5][0]) <= SPIN_SPEED)
    out["window_cycles"] = len(window)
    return out


def contact_person(message: str) -> int | None:
    """The id in a run message ``robot hits pedestrian <id> ...``; None when it names nobody."""
    words = message.split("pedestrian", 1)
    return int(words[1].split()[0]) if len(words) == 2 and words[1].split() else None


def load_run(out: Path) -> tuple[EpisodeFactory, list[dict[str, Any]]]:
    """The episode factory of a finished benchmark in ``out`` (its ``settings.json``) and its
    records (``results.jsonl``), in file order."""
    settings = json.loads((out / "settings.json").read_text())
    settings = settings.get("config", settings)
    # the runner also stores its input files' hashes ("input <field>"): not config fields
    cfg = bench_config_from_mapping({k: v for k, v in settings.items() if not k.startswith("input ")})
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines() if line.strip()]
    return EpisodeFactory(cfg), rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--keys", nargs="*")
    parser.add_argument("--limit", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--trace", action="store_true", help="print the last --seconds cycle by cycle")
    parser.add_argument(
        "--checks", action="store_true", help="with --trace: which checks the root's candidate controls fail"
    )
    args = parser.parse_args(argv)
    factory, rows = load_run(Path(args.out_dir))
    rows = [r for r in rows if (r["key"] in args.keys if args.keys else r["outcome"] == "collision_pedestrian")][
        : args.limit
    ]
    summary: Counter[str] = Counter()
    for row in rows:
        info = anatomy(factory, _job(row), args.seconds, args.trace, args.checks)
        print(json.dumps(info))
        if info.get("outcome") == "collision_pedestrian":
            summary[f"approach={info.get('approach')}"] += 1
            summary[f"tree_empty_last_1s={info.get('tree_empty_last_1s')}"] += 1
            summary[f"robot_moving={info.get('robot_speed', 0) >= 0.1}"] += 1
            summary[f"spun_for_1s_or_more={info.get('spin_cycles', 0) >= 5}"] += 1
    print(dict(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
