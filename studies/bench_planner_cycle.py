"""Wall-clock compute per control cycle of the five planners (single process).

Closed loop on a paper scenario map (default Map-1, 300 px = 16.2 m) with a built-in crowd
(default Dynamic-3, 20 people): the robot executes each command for ``dt`` with the exact
unicycle model, people follow their synthetic tracks. NMR-RRT / NAMR-RRT use the deterministic
stand-in heuristic (:class:`plugin.guidance.standin.ShortestPathHeuristic`); its inference time is not part
of a cycle (NAMR's re-inference runs at ``poll``, inside ``step``, so it is).

Reports, per planner, the mean / p50 / p95 / max compute per cycle (first cycle, which adds
``initial_iterations``, reported apart) and the mean tree size; then, for ``--scaling`` planners,
how the cycle time grows with the per-cycle budget (tree size) and the number of people.

    .venv/bin/python studies/bench_planner_cycle.py                 # all planners, defaults
    .venv/bin/python studies/bench_planner_cycle.py --cycles 60 --scaling risk_rrt namr_rrt
    .venv/bin/python studies/bench_planner_cycle.py --time-budget 0.04 --json out.json
    .venv/bin/python studies/bench_planner_cycle.py --cycles 2 --episodes 0 1   # full episodes, contacts
    .venv/bin/python studies/bench_planner_cycle.py --cycles 60 --compare-tree /tmp/base --rounds 3

``--compare-tree`` runs the main table alternately on the other checkout's ``plugin`` and ``bench``
(``PYTHONPATH``) and on this one, ``--rounds`` times each, and prints per planner the median over
the rounds of the mean and p95 cycle time (wall clock and CPU) with the median after/before ratio
of the paired rounds (on a shared machine only ratios of alternated runs compare), whether every
round grew the very same trees (iterations and tree sizes of every cycle: the iteration budget is
deterministic), and the load average.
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

import numpy as np
import yaml
from tqdm import tqdm

from plugin import make_planner
from plugin.planners import PLANNER_NAMES
from plugin.world.robot import RobotModel, propagate
from bench.crowds import make_crowd
from bench.scenarios import make_scenario
from plugin.guidance.standin import ShortestPathHeuristic


def run_cycles(
    name: str,
    scenario_name: str,
    size: int,
    crowd: str,
    cycles: int,
    seed: int,
    config: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run ``cycles`` closed-loop steps; returns per-cycle compute (s), iterations and tree sizes."""
    sc = make_scenario(scenario_name, size)
    people = make_crowd(crowd, sc, seed=seed)
    robot = RobotModel()
    heuristic = ShortestPathHeuristic(sc.map, robot.radius) if name in ("nmr_rrt", "namr_rrt") else None
    planner = make_planner(name, sc.map, robot=robot, heuristic=heuristic, config=config, rng=seed)
    t_reset = time.perf_counter()
    planner.reset(sc.start_pose, sc.goal_xy)
    reset_s = time.perf_counter() - t_reset
    dt = planner.config.dt
    pose, t = sc.start_pose.copy(), 0.0
    compute, cpu, iters, sizes, statuses = [], [], [], [], []
    contact = robot.radius + planner.crowd.radius
    contacts = contacts_moving = 0
    for _ in range(cycles):
        peds = people.positions(t)
        t0, c0 = time.perf_counter(), time.process_time()
        res = planner.step(t, pose, peds)
        compute.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        iters.append(res.info.iterations or 0)
        sizes.append(res.info.tree_size)
        statuses.append(res.status.value)
        if res.status.value == "reached":
            break
        pose = propagate(pose, np.array(res.command), dt)
        t += dt
        after = people.positions(t)
        if len(after) and np.min(np.hypot(after[:, 1] - pose[0], after[:, 2] - pose[1])) < contact:
            contacts += 1
            contacts_moving += abs(res.command[0]) > 0.05
    return {
        "sim_time_s": t,
        "contacts": contacts,
        "contacts_moving": contacts_moving,
        "planner": name,
        "dt": dt,
        "reset_s": reset_s,
        "first_s": compute[0],
        "compute_s": compute[1:],
        "cpu_s": cpu[1:],
        "iterations": iters[1:],
        "tree_size": sizes[1:],
        "statuses": statuses,
        "people": len(people),
        "distance_to_goal_m": float(np.hypot(*(pose[:2] - sc.goal_xy))),
    }


def reference_us() -> float:
    """Wall-clock microseconds of a tiny numpy op now: a load indicator printed with the figures."""
    a = np.ones((25, 6))
    t0 = time.perf_counter()
    for _ in range(2000):
        a + 1.0
    return (time.perf_counter() - t0) / 2000 * 1e6


def load_average() -> str:
    """The 1, 5 and 15 minute load averages (other jobs on the machine inflate wall-clock figures)."""
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # not available on this platform
        return "n/a"


def summarise(r: dict[str, Any]) -> dict[str, float]:
    c = np.asarray(r["compute_s"]) * 1e3
    cpu = np.asarray(r["cpu_s"]) * 1e3
    it = np.asarray(r["iterations"], dtype=float)
    return {
        "mean_ms": float(c.mean()),
        "cpu_ms": float(cpu.mean()),
        "cpu_p95_ms": float(np.percentile(cpu, 95)),
        "p50_ms": float(np.percentile(c, 50)),
        "p95_ms": float(np.percentile(c, 95)),
        "max_ms": float(c.max()),
        "pct_dt": float(100 * c.mean() / (1e3 * r["dt"])),
        "first_ms": 1e3 * r["first_s"],
        "reset_ms": 1e3 * r["reset_s"],
        "tree": float(np.mean(r["tree_size"])),
        "iters": float(it.mean()),
        "us_per_iter": float(1e3 * c.sum() / max(it.sum(), 1)),
    }


REPO = Path(__file__).resolve().parents[1]


def compare(args: argparse.Namespace) -> dict[str, Any]:
    """The main table alternately on ``args.compare_tree`` (before) and this checkout (after)."""
    other = Path(args.compare_tree).resolve()
    if not (other / "plugin").is_dir() or not (other / "bench").is_dir():
        raise SystemExit(f"--compare-tree {other} needs plugin/ and bench/ folders")
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--planners",
        *args.planners,
        "--map",
        args.map,
        "--size",
        str(args.size),
        "--crowd",
        args.crowd,
        "--cycles",
        str(args.cycles),
        "--seed",
        str(args.seed),
    ]
    runs: dict[str, list[dict[str, Any]]] = {"before": [], "after": []}
    loads = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = (("before", other), ("after", REPO)) if r % 2 == 0 else (("after", REPO), ("before", other))
            for name, tree in order:
                out = Path(tmp) / f"{name}{r}.json"
                loads.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
                env = {**os.environ, "PYTHONPATH": str(tree)}
                done = subprocess.run([*cmd, "--json", str(out)], env=env, cwd=tmp, capture_output=True, text=True)
                if done.returncode:
                    raise SystemExit(f"the {name} run failed:\n{done.stderr[-4000:]}")
                runs[name].append({m["planner"]: m for m in json.loads(out.read_text())["main"]})
    print(
        f"## Before ({other}) and after ({REPO}): {args.map} {args.size} px, {args.crowd}, {args.cycles} cycles, {args.rounds} alternated rounds\n"
    )
    print(f"load average (1 min) at the starts of the runs: {min(loads):.2f}-{max(loads):.2f}\n")
    print(
        "| planner | before mean ms | before p95 | after mean ms | after p95 | mean ratio | p95 ratio | CPU mean before / after | CPU p95 before / after | CPU ratio | same trees |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    table = {}
    for name in args.planners:
        s = {k: [summarise(run[name]) for run in v] for k, v in runs.items()}
        fields = ("mean_ms", "p95_ms", "cpu_ms", "cpu_p95_ms")
        med = {k: {f: float(np.median([x[f] for x in v])) for f in fields} for k, v in s.items()}
        ratio = {f: float(np.median([a[f] / b[f] for a, b in zip(s["after"], s["before"])])) for f in fields}
        ref = runs["before"][0][name]
        same = all(
            run[name]["iterations"] == ref["iterations"] and run[name]["tree_size"] == ref["tree_size"]
            for v in runs.values()
            for run in v
        )
        b, a = med["before"], med["after"]
        print(
            f"| {name} | {b['mean_ms']:.1f} | {b['p95_ms']:.1f} | {a['mean_ms']:.1f} | {a['p95_ms']:.1f} | {ratio['mean_ms']:.2f} | "
            f"{ratio['p95_ms']:.2f} | {b['cpu_ms']:.1f} / {a['cpu_ms']:.1f} | {b['cpu_p95_ms']:.1f} / {a['cpu_p95_ms']:.1f} | {ratio['cpu_ms']:.2f} | "
            f"{'yes' if same else 'NO'} |"
        )
        table[name] = {"before": med["before"], "after": med["after"], "ratio": ratio, "same_trees": same}
    return {"args": vars(args), "loads": loads, "compare": table, "runs": runs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--planners", nargs="+", default=list(PLANNER_NAMES), choices=PLANNER_NAMES)
    ap.add_argument("--map", default="map1")
    ap.add_argument("--size", type=int, default=300)
    ap.add_argument("--crowd", default="dynamic3")
    ap.add_argument("--cycles", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scaling", nargs="*", default=[], choices=PLANNER_NAMES, help="planners for the scaling tables")
    ap.add_argument("--budgets", nargs="+", type=int, default=[50, 150, 400, 1000])
    ap.add_argument(
        "--time-budget",
        type=float,
        default=None,
        help="also run every planner with budget=time and this many seconds per cycle",
    )
    ap.add_argument(
        "--episodes", nargs="*", type=int, default=[], help="also run full episodes (<= 1000 cycles) for these seeds"
    )
    ap.add_argument("--json", default=None, help="write every raw result here")
    ap.add_argument(
        "--compare-tree", default=None, help="another checkout (plugin/, bench/) to time alternately with this one"
    )
    ap.add_argument("--rounds", type=int, default=3, help="alternated runs per version with --compare-tree")
    ap.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="planner config values for every run (YAML values: lattice_width=8)",
    )
    args = ap.parse_args()
    base: dict[str, Any] = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--set {item!r}: expected KEY=VALUE")
        base[key] = yaml.safe_load(value)
    if args.compare_tree is not None:
        result = compare(args)
        if args.json:
            Path(args.json).write_text(json.dumps(result))
        return
    raw: dict[str, Any] = {"args": vars(args), "main": [], "budget": [], "people": [], "time": [], "episodes": []}

    print(f"## Compute per cycle: {args.map} {args.size} px, {args.crowd}, {args.cycles} cycles, seed {args.seed}\n")
    print(
        f"reference: {reference_us():.2f} us for a numpy add of 150 floats (about 0.7 us on an idle core); load average {load_average()}\n"
    )
    print(
        "| planner | mean ms | CPU ms | p50 | p95 | max | mean % of dt | first cycle ms | reset ms | tree nodes | iterations | us/iteration |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in tqdm(args.planners, desc="planners", leave=False):
        r = run_cycles(name, args.map, args.size, args.crowd, args.cycles, args.seed, base or None)
        raw["main"].append(r)
        s = summarise(r)
        print(
            f"| {name} | {s['mean_ms']:.1f} | {s['cpu_ms']:.1f} | {s['p50_ms']:.1f} | {s['p95_ms']:.1f} | {s['max_ms']:.1f} | "
            f"{s['pct_dt']:.0f}% | {s['first_ms']:.0f} | {s['reset_ms']:.0f} | {s['tree']:.0f} | {s['iters']:.0f} | {s['us_per_iter']:.0f} |"
        )
    if args.time_budget is not None:
        print(f"\n## budget=time, time_per_cycle={args.time_budget} s\n")
        print("| planner | mean ms | CPU ms | p95 ms | max ms | iterations/cycle | tree nodes |")
        print("|---|---|---|---|---|---|---|")
        for name in tqdm(args.planners, desc="time budget", leave=False):
            cfg = {**base, "budget": "time", "time_per_cycle": args.time_budget}
            r = run_cycles(name, args.map, args.size, args.crowd, args.cycles, args.seed, cfg)
            raw["time"].append(r)
            s = summarise(r)
            print(
                f"| {name} | {s['mean_ms']:.1f} | {s['cpu_ms']:.1f} | {s['p95_ms']:.1f} | {s['max_ms']:.1f} | {s['iters']:.0f} | {s['tree']:.0f} |"
            )
    for name in args.scaling:
        print(f"\n## {name}: growth budget (tree size), {args.crowd}\n")
        print("| iterations/cycle | tree nodes | mean ms | CPU ms | p95 ms | us/iteration |")
        print("|---|---|---|---|---|---|")
        for b in tqdm(args.budgets, desc=f"{name} budgets", leave=False):
            r = run_cycles(
                name, args.map, args.size, args.crowd, args.cycles, args.seed, {**base, "iterations_per_cycle": b}
            )
            raw["budget"].append({"budget": b, **r})
            s = summarise(r)
            print(
                f"| {b} | {s['tree']:.0f} | {s['mean_ms']:.1f} | {s['cpu_ms']:.1f} | {s['p95_ms']:.1f} | {s['us_per_iter']:.0f} |"
            )
        print(f"\n## {name}: number of people (default budget)\n")
        print("| crowd | people | tree nodes | mean ms | CPU ms | p95 ms | us/iteration |")
        print("|---|---|---|---|---|---|---|")
        for crowd in tqdm(("static", "dynamic1", "dynamic2", "dynamic3"), desc=f"{name} crowds", leave=False):
            r = run_cycles(name, args.map, args.size, crowd, args.cycles, args.seed, base or None)
            raw["people"].append({"crowd": crowd, **r})
            s = summarise(r)
            print(
                f"| {crowd} | {r['people']} | {s['tree']:.0f} | {s['mean_ms']:.1f} | {s['cpu_ms']:.1f} | {s['p95_ms']:.1f} | {s['us_per_iter']:.0f} |"
            )
    if args.episodes:
        print(
            f"\n## Full episodes: {args.map} {args.size} px, {args.crowd} (contact = centres closer than robot + person radius)\n"
        )
        print("| planner | seed | status | simulated s | cycles in contact | of which moving | mean CPU ms |")
        print("|---|---|---|---|---|---|---|")
        for name in tqdm(args.planners, desc="episodes", leave=False):
            for seed in args.episodes:
                r = run_cycles(name, args.map, args.size, args.crowd, 1000, seed, base or None)
                raw["episodes"].append({"seed": seed, **r})
                s = summarise(r)
                print(
                    f"| {name} | {seed} | {r['statuses'][-1]} | {r['sim_time_s']:.1f} | {r['contacts']} | {r['contacts_moving']} | {s['cpu_ms']:.1f} |"
                )
    print(f"\nload average at the end: {load_average()}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(raw, fh)


if __name__ == "__main__":
    main()
