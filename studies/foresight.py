"""How often could *any* planner of this robot reach the goal? A bound from perfect foresight.

    python -m studies.foresight [--maps map1 map2 map3] [--crowds dynamic1 dynamic2 dynamic3]
        [--runs 5] [--first-run 0] [--beam 1500] [--out runs.jsonl] [bench override key=value ...]

The world is the sweep's: ``conf/bench.yaml`` composed with the overrides (``seed=0``,
``crowd_configs.dynamic2.spec...``), so run ``i`` meets the crowd that run ``i`` of
``python -m bench`` with the same overrides meets.

The built-in crowds do not react to the robot (``react_to_robot: false``), so their future does not
depend on what the robot does. This script gives a planner that future: for each run it searches
the robot's own controls against the crowd's true positions (never available to the real
planners; a diagnostic only) and replays the found controls in the benchmark's simulator
(:func:`bench.sim.run_episode`, the same contact and collision tests as every sweep). A run it
cannot solve tells that no planner of this robot (its speed, acceleration and turn limits,
forward only) could have solved it *within the search's reach*; the success rate it reaches is
therefore a lower bound on what perfect prediction plus a stronger search could reach, and it
separates "the crowd leaves no way" from "our planners do not find the way".

The search (:func:`foresight_plan`) is a beam search over time: every ``dt`` (the planners' 0.2 s
cycle) each kept state ``(x, y, theta, v, w)`` is driven by the robot's reachable control set
(``RobotModel.control_set``: 5 x 5 controls within the acceleration limits, the planners' set)
with the exact unicycle arc, checked at ``--substeps`` instants per cycle against the map (the
robot's circumscribed disc on the distance field) and against every person present (the
simulator's rectangle-to-disc gap, plus ``--margin``), and the survivors are merged per cell of
``(0.1 m, 0.1 m, 15 deg, 0.125 m/s, 0.5 rad/s)`` and ranked by their shortest-path distance to the
goal (``plugin.world.geodesic.GoalDistance``); the best ``--beam`` go on. The first state within
the goal tolerance ends the search. A beam is not complete: a run it fails might still be
solvable, which is why the figure is a bound from below.

``--mode tree-truth`` asks the same of the plugin's own planners (``--planner``, default
``namr_rrt``): the planner runs exactly as in the sweep, but its tracker's prediction is replaced
by the crowd's true future with a constant ``--sigma`` (:class:`OracleTracker`), which separates
what the prediction costs from what the tree search costs.

Prints one JSON line per run (found, simulator outcome, time, length, search time) and a table of
successes per map and crowd.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np
from tqdm import tqdm

from bench.config import bench_config_from_mapping
from studies.bench_values import bench_values
from bench.episodes import EpisodeFactory, Job
from bench.sim import CrowdSource, run_episode
from plugin.interfaces import Status, StepResult
from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.geodesic import GoalDistance
from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel, propagate


def _rect_gaps(poses: np.ndarray, people: np.ndarray, half: tuple[float, float]) -> np.ndarray:
    """``(P, M)`` gap from each person's centre to each pose's rectangle footprint, m (0 inside)."""
    dx = people[None, :, 0] - poses[:, None, 0]
    dy = people[None, :, 1] - poses[:, None, 1]
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return np.hypot(np.maximum(np.abs(lx) - half[0], 0.0), np.maximum(np.abs(ly) - half[1], 0.0))


#: ``people_at(t) -> (centres (M, 2) m, clearances (M,) m)``: who is where at ``t`` and how far
#: the robot's footprint must stay from each centre.
PeopleAt = Callable[[float], tuple[np.ndarray, np.ndarray]]


def true_people(crowd: CrowdSource, clearance: float) -> PeopleAt:
    """The crowd's true positions at ``t``, each to be kept ``clearance`` metres from the footprint."""

    def people_at(t: float) -> tuple[np.ndarray, np.ndarray]:
        centres = np.asarray(crowd.positions(t), dtype=np.float64).reshape(-1, 3)[:, 1:]
        return centres, np.full(centres.shape[0], clearance)

    return people_at


class OracleTracker(CrowdTracker):
    """The planners' tracker, but its :meth:`predict` returns the crowd's true future positions
    (the last sighting for anyone no longer present) with a constant ``sigma``: a diagnostic of
    what the tree planners do with a perfect prediction (never available to a real planner).

    With ``truth_horizon`` (s) the truth ends that far ahead: later look-aheads walk on from the
    true position at ``now + truth_horizon`` with the true velocity there (the last ``dt``), which
    tells how far ahead a predictor must be right."""

    def __init__(
        self,
        config: CrowdConfig,
        occupancy_map: OccupancyMap,
        truth: CrowdSource,
        sigma: float,
        truth_horizon: float | None = None,
    ) -> None:
        super().__init__(config, occupancy_map)
        self.truth, self.sigma = truth, float(sigma)
        self.truth_horizon = truth_horizon

    def predict(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ts = np.asarray(times, dtype=np.float64)
        ids = self.ids
        means = np.repeat(self.positions[:, None, :], ts.size, axis=1)
        cut = ts.size
        if self.truth_horizon is not None and ts.size > 1:
            cut = min(ts.size, int(np.searchsorted(ts, ts[0] + self.truth_horizon + 1e-9)))
            cut = max(cut, 2)  # a velocity needs two true instants
        present = np.zeros((ids.size, cut), dtype=bool)
        for j in range(cut):
            now = np.asarray(self.truth.positions(float(ts[j])), dtype=np.float64).reshape(-1, 3)
            rows = {int(pid): k for k, pid in enumerate(now[:, 0])}
            for i, pid in enumerate(ids):
                k = rows.get(int(pid))
                if k is not None:
                    means[i, j] = now[k, 1:]
                    present[i, j] = True
        if cut < ts.size:  # on from the last true instant at its true velocity (0 for anyone absent)
            velocity = (means[:, cut - 1] - means[:, cut - 2]) / (ts[cut - 1] - ts[cut - 2])
            velocity[~(present[:, cut - 1] & present[:, cut - 2])] = 0.0
            means[:, cut:] = means[:, cut - 1, None] + velocity[:, None] * (ts[cut:] - ts[cut - 1])[None, :, None]
        return means, np.full((ids.size, ts.size), self.sigma)


@dataclass(frozen=True)
class BeamSettings:
    """The beam's size: ``beam`` states kept per cycle, ``substeps`` contact checks per cycle,
    at most ``per_place`` states per 0.3 m square, ``margin`` metres added to every clearance."""

    beam: int = 1500
    substeps: int = 4
    per_place: int = 40
    margin: float = 0.03


#: The whole-trip search with the true future, and the cheaper one run every cycle.
FORESIGHT = BeamSettings()
RECEDING = BeamSettings(beam=200, substeps=2, per_place=10)


@dataclass(frozen=True)
class BeamPlan:
    """What :func:`beam_search` found.

    Attributes:
        found: True when a state within the goal tolerance was reached.
        controls: ``(K, 2)`` ``(v, w)`` per cycle from the search's start (m/s, rad/s), to the goal
            when found, else to the best state of the deepest layer that had one.
        reach_time: seconds at the goal (nan when not found).
        layers: cycles searched.
        search_s: wall time of the search.
    """

    found: bool
    controls: np.ndarray
    reach_time: float
    layers: int
    search_s: float = 0.0


def beam_search(
    occupancy_map: OccupancyMap,
    robot: RobotModel,
    field: GoalDistance,
    goal_xy: np.ndarray,
    goal_tolerance: float,
    state: np.ndarray,
    t0: float,
    layers: int,
    dt: float,
    people_at: PeopleAt,
    settings: BeamSettings = FORESIGHT,
) -> BeamPlan:
    """The time-layered beam search of the module docstring, from ``state`` ``(x, y, theta, v, w)``
    at ``t0`` for at most ``layers`` cycles of ``dt`` (``settings.margin`` is the caller's, in
    ``people_at``'s clearances)."""
    goal = np.asarray(goal_xy, dtype=np.float64)
    half = (0.5 * robot.length, 0.5 * robot.width)
    states = np.asarray(state, dtype=np.float64).reshape(1, 5)
    parents: list[np.ndarray] = []
    controls: list[np.ndarray] = []
    tic = time.perf_counter()
    fractions = np.arange(1, settings.substeps + 1) / settings.substeps
    for layer in range(layers):
        t_layer = t0 + layer * dt
        u = robot.control_set(states[:, 3], states[:, 4], dt)  # (S, C, 2)
        n_controls = u.shape[1]
        pose0 = np.repeat(states[:, None, :3], n_controls, axis=1).reshape(-1, 3)
        uu = u.reshape(-1, 2)
        alive = np.ones(pose0.shape[0], dtype=bool)
        at_goal = np.full(pose0.shape[0], np.inf)
        for f in fractions:
            pose = propagate(pose0, uu, f * dt)
            alive &= occupancy_map.is_free_m(pose[:, :2], robot.radius)
            centres, clear = people_at(t_layer + f * dt)
            if centres.shape[0]:
                alive &= (_rect_gaps(pose, centres, half) > clear[None, :]).all(axis=1)
            near = alive & (np.hypot(pose[:, 0] - goal[0], pose[:, 1] - goal[1]) <= goal_tolerance)
            at_goal = np.where(near & ~np.isfinite(at_goal), t_layer + f * dt, at_goal)
        if np.isfinite(at_goal).any():
            k = int(np.argmin(at_goal))
            parents.append(np.array([k // n_controls]))
            controls.append(uu[k : k + 1])
            return BeamPlan(
                True, _backtrack(parents, controls), float(at_goal[k]), layer + 1, time.perf_counter() - tic
            )
        if not alive.any():
            return BeamPlan(False, _backtrack(parents, controls), math.nan, layer, time.perf_counter() - tic)
        end = propagate(pose0, uu, dt)
        keep = np.flatnonzero(alive)
        nxt = np.column_stack([end[keep], uu[keep]])
        cost = field(nxt[:, :2])
        cost = np.where(np.isfinite(cost), cost, 1e9)
        key = np.column_stack(
            [
                np.floor(nxt[:, 0] / 0.1),
                np.floor(nxt[:, 1] / 0.1),
                np.floor((nxt[:, 2] + math.pi) / math.radians(15)),
                np.round(nxt[:, 3] / 0.125),
                np.round(nxt[:, 4] / 0.5),
            ]
        ).astype(np.int64)
        order = np.lexsort((cost, *key.T[::-1]))  # by cell, then cost: the first of each cell is its best
        first = np.ones(order.size, dtype=bool)
        first[1:] = (np.diff(key[order], axis=0) != 0).any(axis=1)
        best = order[first]
        # at most per_place states per 0.3 m square (any heading and speed), so the beam keeps
        # places behind the front too: waiting there is what gets past a person coming the other way
        place = np.floor(nxt[best, :2] / 0.3).astype(np.int64)
        by_place = np.lexsort((cost[best], place[:, 1], place[:, 0]))
        sorted_place = place[by_place]
        starts = np.ones(by_place.size, dtype=bool)
        starts[1:] = (np.diff(sorted_place, axis=0) != 0).any(axis=1)
        group = np.cumsum(starts) - 1
        rank = np.arange(by_place.size) - np.flatnonzero(starts)[group]
        best = best[by_place[rank < settings.per_place]]
        best = best[np.argsort(cost[best], kind="stable")[: settings.beam]]  # best first
        parents.append(keep[best] // n_controls)
        controls.append(uu[keep[best]])
        states = nxt[best]
    return BeamPlan(False, _backtrack(parents, controls), math.nan, layers, time.perf_counter() - tic)


def foresight_plan(
    occupancy_map: OccupancyMap,
    robot: RobotModel,
    crowd: CrowdSource,
    start_pose: np.ndarray,
    goal_xy: np.ndarray,
    *,
    dt: float,
    goal_tolerance: float,
    max_time: float,
    pedestrian_radius: float,
    settings: BeamSettings = FORESIGHT,
) -> BeamPlan:
    """Beam search of the robot's controls against the crowd's true positions (module docstring),
    from ``start_pose`` at rest for the whole trip; ``controls`` is empty when no way was found.

    Args:
        occupancy_map: the static map.
        robot: limits and footprint.
        crowd: a crowd that does not react to the robot (``positions(t) -> (M, 3) [id, x, y]``).
        start_pose: ``(3,)`` metres, radians.
        goal_xy: ``(2,)`` metres.
        dt: cycle, s. goal_tolerance: m. max_time: s.
        pedestrian_radius: m (the simulator's).
        settings: the beam's size and margin.
    """
    tic = time.perf_counter()
    start = np.asarray(start_pose, dtype=np.float64)
    field = GoalDistance(occupancy_map, robot.radius, np.asarray(goal_xy, float), start[:2], robot.radius)
    plan = beam_search(
        occupancy_map,
        robot,
        field,
        goal_xy,
        goal_tolerance,
        np.array([*start, 0.0, 0.0]),
        0.0,
        int(math.ceil(max_time / dt)),
        dt,
        true_people(crowd, pedestrian_radius + settings.margin),
        settings,
    )
    return replace(plan, controls=plan.controls if plan.found else np.zeros((0, 2)), search_s=time.perf_counter() - tic)


def _brake(last: np.ndarray, robot: RobotModel, dt: float) -> np.ndarray:
    """``(v, w)`` one cycle of braking from ``last`` toward rest within the acceleration limits."""
    v, w = float(last[0]), float(last[1])
    return np.array(
        [max(0.0, v - robot.a_max * dt), float(np.clip(0.0, w - robot.alpha_max * dt, w + robot.alpha_max * dt))]
    )


class PredictingBeamPlanner:
    """The same beam search as a planner: every cycle it tracks the people it is shown (the
    planners' :class:`plugin.world.crowd.CrowdTracker`, map-aware prediction: what a robot has),
    searches ``horizon`` seconds ahead against the predicted means with a clearance that grows
    with the prediction's sigma (``pedestrian_radius + margin + sigma_scale * (sigma - sigma0)``),
    and executes the first control toward the best state (the goal, else the lowest cost-to-go at
    the horizon, else the deepest survivor). With ``truth`` it searches against that crowd's true
    future instead (receding horizon). A diagnostic of what the search gives without foresight,
    not one of the plugin's planners."""

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        robot: RobotModel,
        crowd_config: CrowdConfig,
        dt: float,
        goal_tolerance: float,
        horizon: float = 3.0,
        settings: BeamSettings = RECEDING,
        sigma_scale: float = 1.0,
        truth: CrowdSource | None = None,
    ) -> None:
        self.map, self.robot, self.dt, self.goal_tolerance = occupancy_map, robot, dt, goal_tolerance
        self.crowd_config, self.settings, self.sigma_scale = crowd_config, settings, sigma_scale
        self.layers = max(1, int(round(horizon / dt)))
        base = crowd_config.pedestrian_radius + settings.margin
        self.truth = None if truth is None else true_people(truth, base)
        self.tracker = CrowdTracker(crowd_config, occupancy_map)
        self._last = np.zeros(2)
        self.field: GoalDistance | None = None
        self.goal = np.zeros(2)
        self.compute: list[float] = []

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        self._last = np.zeros(2)
        self.tracker.reset()
        self.goal = np.asarray(goal_xy, dtype=np.float64)
        self.field = GoalDistance(
            self.map, self.robot.radius, self.goal, np.asarray(start_pose, float)[:2], self.robot.radius
        )
        return Status.RUNNING

    def _predicted(self, now: float) -> PeopleAt:
        """The tracker's prediction from ``now`` as a :data:`PeopleAt` (looked up per substep)."""
        step = self.dt / self.settings.substeps
        grid = now + np.arange(1, self.layers * self.settings.substeps + 1) * step
        if len(self.tracker):
            means, sigmas = self.tracker.predict(grid)
        else:
            means, sigmas = np.zeros((0, grid.size, 2)), np.zeros((0, grid.size))
        base = self.crowd_config.pedestrian_radius + self.settings.margin
        grow = self.sigma_scale * np.maximum(sigmas - self.crowd_config.sigma0, 0.0)

        def people_at(t: float) -> tuple[np.ndarray, np.ndarray]:
            k = min(grid.size - 1, max(0, int(round((t - now) / step)) - 1))
            return means[:, k], base + grow[:, k]

        return people_at

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        tic = time.perf_counter()
        assert self.field is not None
        self.tracker.update(now, pedestrians)
        state = np.array([*np.asarray(robot_pose, float), *self._last])
        plan = beam_search(
            self.map,
            self.robot,
            self.field,
            self.goal,
            self.goal_tolerance,
            state,
            now,
            self.layers,
            self.dt,
            self.truth or self._predicted(now),
            self.settings,
        )
        # nothing survives even one cycle: brake
        u = plan.controls[0] if plan.controls.shape[0] else _brake(self._last, self.robot, self.dt)
        self._last = np.asarray(u, dtype=np.float64)
        self.compute.append(time.perf_counter() - tic)
        return StepResult(Status.RUNNING, (float(u[0]), float(u[1])), np.zeros((0, 3)), np.zeros(0))


def _backtrack(parents: list[np.ndarray], controls: list[np.ndarray]) -> np.ndarray:
    """Controls from the first layer to the last layer's state 0 along the parent pointers; ``(0, 2)`` for none."""
    out = []
    k = 0
    for layer in range(len(parents) - 1, -1, -1):
        out.append(controls[layer][k])
        k = int(parents[layer][k])
    return np.array(out[::-1]).reshape(-1, 2)


class ReplayPlanner:
    """Replays a :class:`BeamPlan` cycle by cycle, then brakes (the simulator's planner contract)."""

    def __init__(self, plan: BeamPlan, dt: float, robot: RobotModel) -> None:
        self.plan, self.dt, self.robot = plan, dt, robot
        self._last = np.zeros(2)

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        self._last = np.zeros(2)
        return Status.RUNNING

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        k = int(round(now / self.dt))
        u = self.plan.controls[k] if k < self.plan.controls.shape[0] else _brake(self._last, self.robot, self.dt)
        self._last = np.asarray(u, dtype=np.float64)
        return StepResult(Status.RUNNING, (float(u[0]), float(u[1])), np.zeros((0, 3)), np.zeros(0))


def foresight_run(factory: EpisodeFactory, job: Job, args: argparse.Namespace) -> dict[str, Any]:
    """One run of the sweep ``factory`` describes, with ``args.mode`` (``foresight``: search with the
    crowd's future, then replay; ``predicting``: :class:`PredictingBeamPlanner`); its JSON record."""
    sc = factory.scenario(job.map, job.size, job.run)
    crowd = factory.crowd(job)
    sim = factory.sim_config(job.planner)
    extra: dict[str, Any] = {}
    if args.mode == "tree-truth":

        def oracle(truth: CrowdSource) -> OracleTracker:
            config = factory.crowd_config
            if args.oracle_radius is not None:  # the planners' contact radius, robot disc + this
                config = replace(config, pedestrian_radius=args.oracle_radius)
            return OracleTracker(config, sc.map, truth, args.sigma, args.truth_horizon)

        result, _ = factory.run(job, predictor=oracle)
        extra = {"planner": args.planner, "found": result.success}
    elif args.mode == "foresight":
        plan = foresight_plan(
            sc.map,
            factory.robot,
            crowd,
            sc.start_pose,
            sc.goal_xy,
            dt=sim.dt,
            goal_tolerance=sim.goal_tolerance,
            max_time=sim.max_time,
            pedestrian_radius=sim.pedestrian_radius,
            settings=args.settings,
        )
        planner: Any = ReplayPlanner(plan, sim.dt, factory.robot)
        extra = {
            "found": plan.found,
            "plan_time_s": plan.reach_time,
            "layers": plan.layers,
            "search_s": round(plan.search_s, 2),
        }
    else:
        planner = PredictingBeamPlanner(
            sc.map,
            factory.robot,
            factory.crowd_config,
            sim.dt,
            sim.goal_tolerance,
            horizon=args.horizon,
            settings=args.settings,
            sigma_scale=args.sigma_scale,
            truth=crowd if args.mode == "receding-truth" else None,
        )
    if args.mode != "tree-truth":
        result = run_episode(planner, sc.map, factory.robot, crowd, sc.start_pose, sc.goal_xy, sim)
    if args.mode in ("predicting", "receding-truth"):
        extra = {"found": result.success, "compute_p95_ms": round(1e3 * float(np.percentile(planner.compute, 95)), 1)}
    summary = result.summary()
    return {
        "map": job.map,
        "size": job.size,
        "crowd": job.crowd,
        "run": job.run,
        "mode": args.mode,
        "outcome": result.outcome.value,
        "success": result.success,
        "execution_time_s": round(result.execution_time, 3),
        "trajectory_length_m": round(result.trajectory_length, 3),
        "contact_robot_moving": summary.get("contact_robot_moving"),
        **extra,
        "message": result.message,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", nargs="+", default=["map1", "map2", "map3"])
    parser.add_argument("--crowds", nargs="+", default=["dynamic1", "dynamic2", "dynamic3"])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--first-run", type=int, default=0)
    parser.add_argument(
        "--mode", choices=("foresight", "predicting", "receding-truth", "tree-truth"), default="foresight"
    )
    parser.add_argument("--planner", default="namr_rrt", help="tree-truth: the plugin planner given the true future")
    parser.add_argument("--sigma", type=float, default=0.1, help="tree-truth: the oracle prediction's sigma, m")
    parser.add_argument(
        "--truth-horizon",
        type=float,
        default=None,
        help="tree-truth: the truth ends this far ahead, s; later look-aheads walk on at the true velocity",
    )
    parser.add_argument(
        "--oracle-radius",
        type=float,
        default=None,
        help="tree-truth: the person radius the planner is told, m (default: the simulator's)",
    )
    parser.add_argument("--beam", type=int, default=None, help="states per cycle (foresight 1500, predicting 200)")
    parser.add_argument(
        "--substeps", type=int, default=None, help="contact checks per cycle (foresight 4, predicting 2)"
    )
    parser.add_argument("--margin", type=float, default=None, help="extra clearance to people, m (0.03)")
    parser.add_argument(
        "--per-place", type=int, default=None, help="states per 0.3 m square (foresight 40, predicting 10)"
    )
    parser.add_argument("--horizon", type=float, default=3.0, help="predicting: look-ahead, s")
    parser.add_argument(
        "--sigma-scale", type=float, default=1.0, help="predicting: clearance grows by this x (sigma - sigma0)"
    )
    parser.add_argument("--out", type=Path, default=None, help="append one JSON line per run here")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/bench.yaml (key=value)")
    args = parser.parse_args(argv)
    default = FORESIGHT if args.mode == "foresight" else RECEDING
    given = {"beam": args.beam, "substeps": args.substeps, "per_place": args.per_place, "margin": args.margin}
    args.settings = replace(default, **{k: v for k, v in given.items() if v is not None})
    values = bench_values(args.overrides)
    values.update(
        planners=[args.planner if args.mode == "tree-truth" else "risk_rrt"], maps=args.maps, crowds=args.crowds
    )
    cfg = bench_config_from_mapping(values)
    factory = EpisodeFactory(cfg)
    jobs = [
        Job(m, 300, c, r, values["planners"][0])
        for m in args.maps
        for c in args.crowds
        for r in range(args.first_run, args.first_run + args.runs)
    ]
    tally: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0, 0])
    for job in tqdm(jobs, desc="foresight"):
        rec = foresight_run(factory, job, args)
        line = json.dumps(rec)
        print(line, flush=True)
        if args.out is not None:
            with open(args.out, "a") as handle:
                handle.write(line + "\n")
        cell = tally[(job.map, job.crowd)]
        cell[0] += int(rec["success"])
        cell[1] += int(rec["found"])
        cell[2] += 1
    print("| map | crowd | reached in the simulator | found by the search | runs |")
    print("|---|---|---|---|---|")
    for (m, c), (ok, found, n) in sorted(tally.items()):
        print(f"| {m} | {c} | {ok} | {found} | {n} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
