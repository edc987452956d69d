"""Episode simulator: a planner drives the robot through a moving crowd until it succeeds or fails.

Each planning cycle of ``dt`` simulated seconds:

1. the planner gets the current time, the robot pose and the pedestrians observed now
   (``crowd.positions(t)``) and returns a command (:class:`plugin.interfaces.StepResult`);
2. the robot executes that command for ``dt`` with the exact unicycle motion of
   :func:`plugin.world.robot.propagate`;
3. the crowd replays its paths (pedestrians do not react to the robot).

Collisions are checked *along* the motion, at sub-steps no longer than ``substep_m`` of travel
and ``max_substep_s`` of time, not only at cycle ends: the robot's footprint against the static
map and against every pedestrian disc at the sub-step's time. The footprint is, by default
(``footprint="rectangle"``), the robot's ``length x width`` rectangle at its heading: exact against
pedestrian discs, and against the grid through sample points no farther apart than half a cell
(every cell they fall in must be free; an obstacle can intrude by less than a quarter cell
unseen). ``footprint="disc"`` uses the circumscribed disc
(:attr:`plugin.world.robot.RobotModel.radius`), as the planners do. The goal region is tested at the same
sub-steps, after the collision test.

Outcomes (:class:`Outcome`): ``reached``, ``collision_obstacle``, ``collision_pedestrian``,
``timeout`` (720 s simulated by default, as the paper), ``planner_error`` (an exception or a
command outside the robot's limits; the message is kept), ``invalid_start`` (start pose in
collision, or rejected by the planner), ``invalid_goal``, ``goal_unreachable``.

Safety measurements (beside the outcome; :class:`EpisodeResult`): at every collision-check
instant the *surface gap* to each person present (the distance from the person's disc to the
footprint, the same geometry as the contact test: negative means contact) gives the run's minimum
gap and the time spent closer than ``near_gap``; each pedestrian contact records whether the robot
was moving (linear speed >= ``rest_speed``) and how long the person had been present in the
crowd's positions (a person who appears next to the robot is bad luck, not fault). With
``continue_after_contact`` the episode runs on after a pedestrian contact (SocNavBench style) and
counts the contacts; the outcome stays the one the first contact decided.

With a planner in deterministic budget mode (a fixed number of growth iterations per cycle) and
seeded randomness, an episode is a pure function of its inputs: wall-clock compute is measured
but never feeds back into the simulation.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from plugin.interfaces import Status, StepResult
from plugin.params import param, validate
from plugin.world.occupancy import OccupancyMap
from plugin.world.robot import RobotModel, propagate

__all__ = [
    "REST_SPEED",
    "CrowdSource",
    "CycleRecord",
    "EpisodeResult",
    "Outcome",
    "SimConfig",
    "SteppablePlanner",
    "run_episode",
]


class Outcome(str, enum.Enum):
    """How an episode ended."""

    REACHED = "reached"
    COLLISION_OBSTACLE = "collision_obstacle"
    COLLISION_PEDESTRIAN = "collision_pedestrian"
    TIMEOUT = "timeout"
    PLANNER_ERROR = "planner_error"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    GOAL_UNREACHABLE = "goal_unreachable"


#: m/s: a robot slower than this at a pedestrian contact was at rest (``SimConfig.rest_speed``).
REST_SPEED = 0.1

_RESET_OUTCOMES = {
    Status.INVALID_START: Outcome.INVALID_START,
    Status.INVALID_GOAL: Outcome.INVALID_GOAL,
    Status.GOAL_UNREACHABLE: Outcome.GOAL_UNREACHABLE,
}


class CrowdSource(Protocol):
    """A replayed crowd: where every pedestrian present at time ``t`` (seconds) is."""

    def positions(self, t: float) -> np.ndarray:
        """``(M, 3)`` float ``[id, x_m, y_m]`` of the pedestrians present at ``t`` (M may be 0)."""
        ...


class SteppablePlanner(Protocol):
    """The planner contract of ``plugin.make_planner`` as the simulator uses it."""

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status: ...

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult: ...


@dataclass(frozen=True)
class SimConfig:
    """Episode settings (seconds, metres).

    Attributes:
        dt: planning cycle = control period, s (use the planner's ``dt``).
        max_time: simulated time limit, s; reaching it is a ``timeout`` (paper: 720 s).
        goal_tolerance: the goal region is the disc of this radius around the goal, m (use the
            planner's ``goal_tolerance``).
        pedestrian_radius: disc radius of a person, m.
        footprint: ``rectangle`` (the robot's length x width at its heading) or ``disc`` (the
            circumscribed disc) for the collision tests.
        substep_m: most travel between two collision checks, m; ``None`` = half of
            ``min(robot radius, map resolution)``.
        max_substep_s: most time between two collision checks, s (pedestrians move meanwhile).
        command_tolerance: slack on the robot's speed limits before a command is a planner error.
        record_every: keep every k-th cycle-end pose in the trajectory (1 = all); the final pose is
            always kept.
        rest_speed: a pedestrian contact with the robot's linear speed below this (m/s) is a
            contact with the robot at rest (the person walked into it), else with it moving.
        short_view_s: a contact with a person present in the crowd's positions for less than this
            (s) before the contact is "sudden" (the person appeared next to the robot).
        near_gap: the run's time closer than this surface gap to a person is measured, m.
        continue_after_contact: run on after a pedestrian contact (counting contacts, SocNavBench
            style) instead of ending the episode; the outcome stays ``collision_pedestrian`` with the
            first contact's time, length and message. Static-obstacle collisions still end it.
    """

    dt: float = param(0.2, hi=100.0, above=0.0, doc="planning cycle = control period, s")
    max_time: float = param(720.0, hi=1e7, above=0.0, doc="simulated time limit, s")
    goal_tolerance: float = param(0.25, hi=100.0, above=0.0, doc="radius of the goal region, m")
    pedestrian_radius: float = param(0.3, 0.0, 10.0, "disc radius of a person, m")
    footprint: str = param("rectangle", doc="robot shape of the collision tests", choices=("rectangle", "disc"))
    substep_m: float | None = param(
        None, hi=100.0, above=0.0, doc="most travel between collision checks, m (None: automatic)"
    )
    max_substep_s: float = param(0.05, hi=100.0, above=0.0, doc="most time between collision checks, s")
    command_tolerance: float = param(1e-6, 0.0, 1.0, "slack on the speed limits before a command is a planner error")
    record_every: int = param(1, 1, None, "keep every k-th cycle-end pose")
    rest_speed: float = param(REST_SPEED, 0.0, None, "contacts below this speed are with the robot at rest, m/s")
    short_view_s: float = param(1.0, 0.0, None, "contacts with a person in view shorter than this are sudden, s")
    near_gap: float = param(0.5, 0.0, None, "time closer than this surface gap to a person is measured, m")
    continue_after_contact: bool = param(False, doc="run on after a pedestrian contact, counting contacts")

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class CycleRecord:
    """What the ``on_cycle`` hook sees after each planning cycle (before the robot moves).

    Attributes:
        cycle: 0-based cycle index.
        now: simulated time of the cycle, s.
        pose: ``(3,)`` robot pose at ``now``.
        pedestrians: ``(M, 3)`` ``[id, x, y]`` observed at ``now``.
        result: what the planner returned.
        planner: the planner itself (for introspection: trees, region, waypoints).
        compute_s: wall-clock seconds the planner's ``step`` took.
    """

    cycle: int
    now: float
    pose: np.ndarray
    pedestrians: np.ndarray
    result: StepResult
    planner: Any
    compute_s: float


@dataclass
class EpisodeResult:
    """One episode's outcome and measurements.

    Attributes:
        outcome: see :class:`Outcome`.
        message: detail for failures (which pedestrian, the planner's exception, ...), else "".
        execution_time: simulated seconds from start to the end of the episode (the instant the
            goal region was entered for ``reached``).
        trajectory_length: metres travelled (exact arc length, ``sum |v| dt``).
        cycles: planning cycles run.
        compute: ``(cycles,)`` float64 wall-clock seconds of each ``step`` call.
        compute_cpu: ``(cycles,)`` float64 CPU seconds of this process (all threads, so the
            heuristic's background inference counts) during each ``step`` call: less sensitive
            than wall clock to other jobs sharing the machine.
        trajectory: ``(K, 4)`` float64 ``[t, x, y, theta]`` at cycle ends (and the final instant).
        tree_sizes: ``(cycles,)`` float64 root-tree node count per cycle (nan for a step that did not plan: ``CycleInfo.planned``).
        inference_count: network (or stand-in) inferences in the episode, from the planner's info.
        stopped_cycles: cycles in which the planner found no safe trajectory and stopped the robot.
        info: the last cycle's ``StepResult.info`` (scalars only).
        contact_speed: the robot's linear speed at a collision, m/s (None without one): tells a
            person walking into a stopped robot from the robot running into someone. With
            ``continue_after_contact`` the speed at the first pedestrian contact.
        contacts: pedestrian contacts in the episode (a contact starts when the robot and a person
            touch after having been apart; 0 or 1 unless ``continue_after_contact``).
        contacts_moving: of those, the ones with the robot moving (speed >= ``rest_speed``).
        contacts_sudden: of those, the ones with a person present for < ``short_view_s``.
        contact_moving: the first pedestrian contact had the robot moving (None without one).
        contact_in_view: seconds the first contact's person had been present in the crowd's
            positions before the contact (sampled at the check instants; None without a contact).
        contact_sudden: ``contact_in_view < short_view_s`` (None without a contact).
        min_gap: smallest surface gap to any person over the episode, m (distance from the
            person's disc to the footprint, 0 in contact; None when nobody was ever present).
        near_time: simulated seconds with some person closer than ``near_gap`` (surface gap).
        final_outcome: how the episode ended; differs from ``outcome`` only with
            ``continue_after_contact`` (e.g. ``reached`` after a contact).
        final_time: simulated seconds when the episode ended.
    """

    outcome: Outcome
    message: str
    execution_time: float
    trajectory_length: float
    cycles: int
    compute: np.ndarray
    compute_cpu: np.ndarray
    trajectory: np.ndarray
    tree_sizes: np.ndarray
    inference_count: int
    stopped_cycles: int
    info: dict[str, Any] = field(default_factory=dict)
    contact_speed: float | None = None
    contacts: int = 0
    contacts_moving: int = 0
    contacts_sudden: int = 0
    contact_moving: bool | None = None
    contact_in_view: float | None = None
    contact_sudden: bool | None = None
    min_gap: float | None = None
    near_time: float = 0.0
    final_outcome: Outcome | None = None
    final_time: float | None = None

    @property
    def success(self) -> bool:
        return self.outcome is Outcome.REACHED

    def summary(self) -> dict[str, Any]:
        """JSON-ready scalars (compute in seconds: mean, p95, max; tree sizes: mean, max)."""
        comp = self.compute
        trees = self.tree_sizes[np.isfinite(self.tree_sizes)] if self.tree_sizes.size else self.tree_sizes
        return {
            "outcome": self.outcome.value,
            "message": self.message,
            "success": self.success,
            "execution_time_s": round(self.execution_time, 6),
            "trajectory_length_m": round(self.trajectory_length, 6),
            "cycles": self.cycles,
            "stopped_cycles": self.stopped_cycles,
            "compute_mean_s": float(comp.mean()) if comp.size else 0.0,
            "compute_p50_s": float(np.percentile(comp, 50)) if comp.size else 0.0,
            "compute_p95_s": float(np.percentile(comp, 95)) if comp.size else 0.0,
            "compute_max_s": float(comp.max()) if comp.size else 0.0,
            "compute_total_s": float(comp.sum()),
            "cpu_mean_s": float(self.compute_cpu.mean()) if self.compute_cpu.size else 0.0,
            "cpu_total_s": float(self.compute_cpu.sum()),
            "tree_size_mean": float(trees.mean()) if trees.size else None,
            "tree_size_max": float(trees.max()) if trees.size else None,
            "inference_count": self.inference_count,
            "contact_speed_mps": None if self.contact_speed is None else round(self.contact_speed, 6),
            "contact_robot_moving": self.contact_moving,
            "contact_in_view_s": None if self.contact_in_view is None else round(self.contact_in_view, 6),
            "contact_sudden": self.contact_sudden,
            "contacts": self.contacts,
            "contacts_moving": self.contacts_moving,
            "contacts_sudden": self.contacts_sudden,
            "min_gap_m": None if self.min_gap is None else round(self.min_gap, 6),
            "near_time_s": round(self.near_time, 6),
            "final_outcome": (self.final_outcome or self.outcome).value,
            "final_time_s": round(self.execution_time if self.final_time is None else self.final_time, 6),
        }


def _trajectory_row(t: float, pose: np.ndarray) -> tuple[float, float, float, float]:
    """One row ``(t s, x m, y m, theta rad)`` of an episode's recorded trajectory."""
    return (float(t), float(pose[0]), float(pose[1]), float(pose[2]))


class _Checker:
    """Robot-footprint collision tests against the map and the replayed crowd."""

    def __init__(self, occupancy_map: OccupancyMap, robot: RobotModel, crowd: CrowdSource, cfg: SimConfig):
        self.map = occupancy_map
        self.radius = robot.radius
        self.crowd = crowd
        self.ped_radius = float(cfg.pedestrian_radius)
        self.disc = cfg.footprint == "disc"
        self.half = (0.5 * robot.length, 0.5 * robot.width)
        step = 0.5 * occupancy_map.resolution
        xs = np.linspace(-self.half[0], self.half[0], max(2, math.ceil(robot.length / step) + 1))
        ys = np.linspace(-self.half[1], self.half[1], max(2, math.ceil(robot.width / step) + 1))
        gx, gy = np.meshgrid(xs, ys)
        self.samples = np.column_stack([gx.ravel(), gy.ravel()])  # (S, 2) robot frame, m

    def obstacle(self, pose: np.ndarray) -> bool:
        xy = pose[:2]
        if self.disc:
            return not bool(self.map.is_free_m(xy, self.radius))
        if bool(self.map.is_free_m(xy, self.radius)):
            return False  # the circumscribed disc is free, so is the rectangle
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pts = np.column_stack(
            [
                xy[0] + c * self.samples[:, 0] - s * self.samples[:, 1],
                xy[1] + s * self.samples[:, 0] + c * self.samples[:, 1],
            ]
        )
        return not bool(self.map.is_free_m(pts).all())

    def gaps(self, pose: np.ndarray, peds: np.ndarray) -> np.ndarray:
        """``(M,)`` distance from each pedestrian's centre to the footprint, m (0 inside)."""
        dx, dy = peds[:, 1] - pose[0], peds[:, 2] - pose[1]
        if self.disc:
            return np.maximum(np.hypot(dx, dy) - self.radius, 0.0)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        lx, ly = c * dx + s * dy, -s * dx + c * dy  # robot frame
        ox = np.maximum(np.abs(lx) - self.half[0], 0.0)
        oy = np.maximum(np.abs(ly) - self.half[1], 0.0)
        return np.hypot(ox, oy)

    def people(self, pose: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The pedestrians present at ``t`` (``(M, 3)``) and their :meth:`gaps` to the footprint at ``pose``."""
        peds = np.asarray(self.crowd.positions(t), dtype=np.float64).reshape(-1, 3)
        if peds.shape[0] == 0:
            return peds, np.zeros(0)
        return peds, self.gaps(pose, peds)

    def describe(self, peds: np.ndarray, gap: np.ndarray, k: int, t: float) -> str:
        return (
            f"pedestrian {int(peds[k, 0])} ({gap[k]:.3f} m from the footprint, radius "
            f"{self.ped_radius:.2f} m) at t={t:.3f} s"
        )


class _Contacts:
    """Who is present since when, who touches the robot, the run's smallest gap and near time.

    Fed at every collision-check instant with the pedestrians present and their gaps to the
    footprint; a handful of numpy operations per instant (the id bookkeeping is skipped while the
    set of people present does not change).
    """

    def __init__(self, cfg: SimConfig) -> None:
        self.ped_radius = float(cfg.pedestrian_radius)
        self.rest_speed = float(cfg.rest_speed)
        self.short_view = float(cfg.short_view_s)
        self.near_gap = float(cfg.near_gap)
        self.ids = np.zeros(0, dtype=np.int64)  # present at the previous instant, in the crowd's order
        self.since = np.zeros(0)  # instant from which each has been present without a break, s
        self.touching = np.zeros(0, dtype=bool)  # in contact at the previous instant
        self.min_gap = math.inf
        self.near_time = 0.0
        self.count = 0
        self.moving = 0
        self.sudden = 0
        self.first: tuple[bool, float, bool] | None = None  # (moving, in view s, sudden) of the first contact

    def observe(self, t: float, peds: np.ndarray, gap: np.ndarray, speed: float, span: float) -> int:
        """Record one check instant ``t`` closing an interval of ``span`` seconds, the robot at
        linear ``speed``; returns the row of the closest person newly in contact, or -1."""
        ids = peds[:, 0].astype(np.int64)
        if ids.shape == self.ids.shape and np.array_equal(ids, self.ids):
            since, before = self.since, self.touching
        elif self.ids.size == 0 or ids.size == 0:
            since, before = np.full(ids.size, t), np.zeros(ids.size, dtype=bool)
        else:
            where = {int(i): n for n, i in enumerate(self.ids)}
            idx = np.array([where.get(int(i), -1) for i in ids], dtype=np.int64)
            known = idx >= 0
            since = np.where(known, self.since[np.maximum(idx, 0)], t)
            before = known & self.touching[np.maximum(idx, 0)]
        touching = gap < self.ped_radius  # the contact test of the simulator
        self.ids, self.since, self.touching = ids, since, touching
        if gap.size == 0:
            return -1
        closest = float(gap.min()) - self.ped_radius
        self.min_gap = min(self.min_gap, closest)
        if closest < self.near_gap:
            self.near_time += span
        new = touching & ~before
        if not new.any():
            return -1
        rows = np.flatnonzero(new)
        moving = speed >= self.rest_speed
        sudden = (t - since[rows]) < self.short_view
        self.count += rows.size
        self.moving += rows.size if moving else 0
        self.sudden += int(sudden.sum())
        k = int(rows[np.argmin(gap[rows])])
        if self.first is None:
            view = t - float(since[k])
            self.first = (moving, view, view < self.short_view)
        return k


def run_episode(
    planner: SteppablePlanner,
    occupancy_map: OccupancyMap,
    robot: RobotModel,
    crowd: CrowdSource,
    start_pose: np.ndarray,
    goal_xy: np.ndarray,
    config: SimConfig | None = None,
    on_cycle: Callable[[CycleRecord], None] | None = None,
) -> EpisodeResult:
    """Run one episode: ``reset`` the planner, then step, move and check until an outcome.

    Args:
        planner: a fresh planner (``plugin.make_planner(...)``) honouring the step contract.
        occupancy_map: the static map the robot moves in.
        robot: the robot's limits and footprint.
        crowd: the replayed pedestrians (``positions(t) -> (M, 3) [id, x, y]``).
        start_pose: ``(3,)`` ``(x, y, theta)`` metres, radians.
        goal_xy: ``(2,)`` metres.
        config: :class:`SimConfig` (defaults when None).
        on_cycle: called after every planning cycle with a :class:`CycleRecord` (pictures, video).

    Returns:
        The :class:`EpisodeResult`.

    Raises:
        ValueError: ``start_pose`` / ``goal_xy`` of the wrong shape or not finite (before any work).
    """
    cfg = config or SimConfig()
    start = np.asarray(start_pose, dtype=np.float64)
    goal = np.asarray(goal_xy, dtype=np.float64)
    if start.shape != (3,) or not np.isfinite(start).all():
        raise ValueError(f"start_pose must be a finite (3,) (x, y, theta), got {start!r}")
    if goal.shape != (2,) or not np.isfinite(goal).all():
        raise ValueError(f"goal_xy must be a finite (2,) (x, y), got {goal!r}")
    episode = _Episode(planner, occupancy_map, robot, crowd, goal, cfg, on_cycle, start)
    refused = episode.begin(start)
    if refused is not None:
        return refused
    pose, length = start.copy(), 0.0
    n_cycles = int(math.ceil(cfg.max_time / cfg.dt - 1e-9))
    for cycle in range(n_cycles):
        t = cycle * cfg.dt
        if math.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= cfg.goal_tolerance:
            return episode.finish(Outcome.REACHED, "", t, length, pose)
        command = episode.plan(cycle, t, pose, length)
        if isinstance(command, EpisodeResult):
            return command
        ended = episode.move(t, pose, length, *command)
        if isinstance(ended, EpisodeResult):
            return ended
        pose = ended
        length += abs(command[0]) * cfg.dt
        if (cycle + 1) % cfg.record_every == 0:
            episode.traj.append(_trajectory_row(t + cfg.dt, pose))
    return episode.finish(
        Outcome.TIMEOUT, f"goal not reached within {cfg.max_time:g} s", n_cycles * cfg.dt, length, pose
    )


class _Episode:
    """The state of one :func:`run_episode`: what is recorded cycle by cycle, the checks, and the
    three phases (``begin``: start checks and ``reset``; ``plan``: one ``step``; ``move``: the
    command executed in sub-steps with collision checks), each of which may end the episode."""

    def __init__(
        self,
        planner: SteppablePlanner,
        occupancy_map: OccupancyMap,
        robot: RobotModel,
        crowd: CrowdSource,
        goal: np.ndarray,
        cfg: SimConfig,
        on_cycle: Callable[[CycleRecord], None] | None,
        start: np.ndarray,
    ) -> None:
        self.planner, self.robot, self.crowd, self.goal, self.cfg, self.on_cycle = (
            planner,
            robot,
            crowd,
            goal,
            cfg,
            on_cycle,
        )
        self.check = _Checker(occupancy_map, robot, crowd, cfg)
        self.people = _Contacts(cfg)
        #: with continue_after_contact: (message, t, length, speed) of the first pedestrian contact
        self.decided: tuple[str, float, float, float] | None = None
        self.substep_m = (
            cfg.substep_m if cfg.substep_m is not None else 0.5 * min(robot.radius, occupancy_map.resolution)
        )
        self.compute: list[float] = []
        self.cpu: list[float] = []
        self.trees: list[float] = []
        self.traj: list[tuple[float, float, float, float]] = [_trajectory_row(0.0, start)]
        self.inferences = 0
        self.stopped = 0
        self.last_info: dict[str, Any] = {}

    def begin(self, start: np.ndarray) -> EpisodeResult | None:
        """Check the start against obstacles and people, then ``reset`` the planner; the result
        when the episode ends here (an invalid start, a planner error or a refused reset)."""
        check, people = self.check, self.people
        if check.obstacle(start):
            return self.finish(Outcome.INVALID_START, "start pose collides with a static obstacle", 0.0, 0.0, start)
        peds0, gap0 = check.people(start, 0.0)
        if gap0.size and bool((gap0 < check.ped_radius).any()):
            k0 = int(np.argmin(gap0))
            people.min_gap = 0.0  # in contact; not counted as one: the episode never starts
            return self.finish(
                Outcome.INVALID_START,
                f"start pose collides with {check.describe(peds0, gap0, k0, 0.0)}",
                0.0,
                0.0,
                start,
            )
        people.observe(0.0, peds0, gap0, 0.0, 0.0)
        try:
            status = self.planner.reset(start.copy(), self.goal.copy())
        except Exception as exc:  # a planner bug must not kill a sweep
            return self.finish(Outcome.PLANNER_ERROR, f"reset: {type(exc).__name__}: {exc}", 0.0, 0.0, start)
        if status in _RESET_OUTCOMES:
            detail = getattr(self.planner, "status_detail", "")
            message = f"planner reset returned {status.value}" + (f": {detail}" if detail else "")
            return self.finish(_RESET_OUTCOMES[status], message, 0.0, 0.0, start)
        return None

    def plan(self, cycle: int, t: float, pose: np.ndarray, length: float) -> tuple[float, float] | EpisodeResult:
        """One planning cycle at ``t``: the command ``(v, w)``, or the result when the planner
        failed or commanded outside the robot's limits."""
        cfg, robot = self.cfg, self.robot
        observe = getattr(self.crowd, "observe_robot", None)  # a reactive crowd sees the robot (bench.pedestrians)
        if observe is not None:
            observe(t, pose[:2].copy(), robot.radius)
        peds = np.asarray(self.crowd.positions(t), dtype=np.float64).reshape(-1, 3)
        tic, cpu_tic = time.perf_counter(), time.process_time()
        try:
            result = self.planner.step(t, pose.copy(), peds)
        except Exception as exc:
            self.compute.append(time.perf_counter() - tic)
            self.cpu.append(time.process_time() - cpu_tic)
            return self.finish(
                Outcome.PLANNER_ERROR, f"step at t={t:.3f} s: {type(exc).__name__}: {exc}", t, length, pose
            )
        elapsed = time.perf_counter() - tic
        self.compute.append(elapsed)
        self.cpu.append(time.process_time() - cpu_tic)
        self.last_info = result.info.as_dict()
        self.trees.append(float(result.info.tree_size) if result.info.planned else math.nan)
        self.inferences = max(self.inferences, int(result.info.inference_count))
        if self.on_cycle is not None:
            self.on_cycle(CycleRecord(cycle, t, pose.copy(), peds, result, self.planner, elapsed))
        if result.status is Status.STOPPED_NO_SAFE_TRAJECTORY:
            self.stopped += 1
        v, w = (float(c) for c in result.command)
        tol = cfg.command_tolerance
        if not (
            math.isfinite(v)
            and math.isfinite(w)
            and robot.v_min - tol <= v <= robot.v_max + tol
            and abs(w) <= robot.w_max + tol
        ):
            message = (
                f"command (v={v}, w={w}) at t={t:.3f} s is outside the robot's limits "
                f"v in [{robot.v_min}, {robot.v_max}], |w| <= {robot.w_max}"
            )
            return self.finish(Outcome.PLANNER_ERROR, message, t, length, pose)
        return v, w

    def move(self, t: float, pose: np.ndarray, length: float, v: float, w: float) -> np.ndarray | EpisodeResult:
        """Execute ``(v, w)`` for one ``dt`` from ``pose`` in sub-steps checked against obstacles and
        people: the pose at the end, or the result when the robot hits something or reaches the goal."""
        cfg, robot, check = self.cfg, self.robot, self.check
        sweep = (abs(v) + abs(w) * robot.radius) * cfg.dt  # most travel of any footprint point
        n_sub = max(1, math.ceil(sweep / self.substep_m), math.ceil(cfg.dt / cfg.max_substep_s))
        taus = cfg.dt * np.arange(1, n_sub + 1) / n_sub
        span = cfg.dt / n_sub
        path = propagate(pose[None, :], np.array([[v, w]]), taus)  # (n_sub, 3), exact from the cycle start
        for k in range(n_sub):
            tk = t + float(taus[k])
            xy = path[k, :2]
            here = length + abs(v) * float(taus[k])
            if check.obstacle(path[k]):
                message = f"robot at ({xy[0]:.3f}, {xy[1]:.3f}) m hits a static obstacle at t={tk:.3f} s"
                return self.finish(Outcome.COLLISION_OBSTACLE, message, tk, here, path[k], abs(v))
            peds_k, gap_k = check.people(path[k], tk)
            hit = self.people.observe(tk, peds_k, gap_k, abs(v), span)
            if hit >= 0 and self.decided is None:
                msg = f"robot hits {check.describe(peds_k, gap_k, hit, tk)} (v={v:.2f} m/s)"
                if not cfg.continue_after_contact:
                    return self.finish(Outcome.COLLISION_PEDESTRIAN, msg, tk, here, path[k], abs(v))
                self.decided = (msg, tk, here, abs(v))
            if math.hypot(xy[0] - self.goal[0], xy[1] - self.goal[1]) <= cfg.goal_tolerance:
                return self.finish(Outcome.REACHED, "", tk, here, path[k])
        return path[-1].copy()

    def finish(
        self,
        outcome: Outcome,
        message: str,
        t: float,
        length: float,
        pose: np.ndarray,
        contact_speed: float | None = None,
    ) -> EpisodeResult:
        """The episode's result, ended at ``t`` with ``outcome`` (the first contact's outcome when
        the episode went on after it)."""
        if self.traj[-1][0] != t:
            self.traj.append(_trajectory_row(t, pose))
        final, t_end = outcome, t
        if self.decided is not None:  # continued after a contact: the first contact decided the outcome
            outcome = Outcome.COLLISION_PEDESTRIAN
            message, t, length, contact_speed = self.decided
        people = self.people
        first = people.first
        return EpisodeResult(
            outcome=outcome,
            message=message,
            execution_time=t,
            trajectory_length=length,
            cycles=len(self.compute),
            compute=np.asarray(self.compute, dtype=np.float64),
            compute_cpu=np.asarray(self.cpu, dtype=np.float64),
            trajectory=np.asarray(self.traj, dtype=np.float64),
            tree_sizes=np.asarray(self.trees, dtype=np.float64),
            inference_count=self.inferences,
            stopped_cycles=self.stopped,
            info={k: v for k, v in self.last_info.items() if isinstance(v, (int, float, str, bool))},
            contact_speed=contact_speed,
            contacts=people.count,
            contacts_moving=people.moving,
            contacts_sudden=people.sudden,
            contact_moving=None if first is None else first[0],
            contact_in_view=None if first is None else first[1],
            contact_sudden=None if first is None else first[2],
            min_gap=None if math.isinf(people.min_gap) else max(people.min_gap, 0.0),
            near_time=people.near_time,
            final_outcome=final,
            final_time=t_end,
        )
