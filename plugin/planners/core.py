"""The shared receding-horizon planner: time-based root tree, risk-aware Extend, the step contract.

:class:`TreePlanner` is paper Algorithm 1 with its parts as hooks; each planner of the registry
is a short subclass in its own module (:mod:`plugin.planners.risk_rrt` ... :mod:`plugin.planners.namr_rrt`)
that overrides them:

* :meth:`TreePlanner.make_base_sampler`: the sampler slot (:mod:`plugin.guidance.samplers`):
  uniform by default, the neural guides for NMR / NAMR; wrapped with goal bias when
  ``goal_bias > 0``;
* :meth:`TreePlanner.make_forest` / :meth:`TreePlanner.grow_subtree`: none by default; a goal tree
  (Bi-Risk-RRT) or random sub-trees (Multi-Risk-RRT and the neural planners), with the
  :class:`plugin.planners.subtrees.SubTreeGuide` (Algorithm 4) that feeds the met sub-tree's
  nodes to the root tree as Extend targets.

One growth iteration (Algorithm 1 body): if ``Meet`` holds (the guide has targets), Extend the
root tree toward the current target; otherwise draw ``x_rand`` from the sampler, let
``findClosestTree`` (nearest node by Euclidean distance) pick the root tree (``riskGrow`` = Extend)
or a sub-tree (``multiSearch``, or the goal-tree RRT step), then test ``Meet`` for the new node.

Extend (Risk-RRT, :meth:`TreePlanner.extend_many`, vectorised over a batch of targets): the node
of least eq.-5 cost to ``x_rand`` (below the horizon depth), every control of the reachable set
(``RobotModel.control_set``) propagated one ``dt`` along exact arcs, checked by
:class:`plugin.planners.validity.MotionChecker`; the one ending closest to ``x_rand`` is added.
Branch selection is :func:`plugin.planners.selection.select_branch`; the fallback when no branch
is safe is :mod:`plugin.planners.fallback`.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np

from plugin.interfaces import (
    HOLD_RADIUS,
    HOLD_SPEED,
    CrowdPredictor,
    CycleInfo,
    GuideIntrospection,
    PositionSampler,
    Status,
    StepResult,
)
from plugin.planners.config import RiskRRTConfig
from plugin.planners.fallback import ESCAPE_STEPS, brake_command, escape_command, evade_command, evade_scores
from plugin.planners.growth import Growth
from plugin.planners.selection import select_branch
from plugin.planners.subtrees import SubTreeForest, SubTreeGuide
from plugin.planners.tree import TimeTree
from plugin.planners.validity import MotionChecker
from plugin.guidance.samplers import GoalBiasSampler, UniformSampler
from plugin.world.crowd import CrowdConfig, CrowdTracker, check_pedestrians
from plugin.world.geodesic import GoalDistance, connected, passage_radius
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import RiskConfig, RiskModel
from plugin.world.robot import RobotModel, wrap_angle

__all__ = ["TreePlanner"]

_log = logging.getLogger("plugin.planners")
#: m/s: the fastest a person is assumed to walk (the default tracker's velocity clip) when people
#: off the map are judged out of reach
PERSON_SPEED_BOUND = 3.0
#: m along the chosen branch (or its end, when shorter) at which its direction is judged for a turn
#: in place (``turn_in_place``): far enough that a loop of radius v / w shows as behind
TURN_LOOKAHEAD = 2.5
_EMPTY_TRAJ = np.zeros((0, 3))
_EMPTY_TIMES = np.zeros(0)


def _xy(p: np.ndarray) -> str:
    """``(x, y)`` of a pose or point, in metres to the centimetre."""
    return f"({float(p[0]):.2f}, {float(p[1]):.2f}) m"


def _finite_vector(value: Any, size: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


class TreePlanner:
    """A Risk-RRT-family planner with the receding-horizon step contract (Risk-RRT as it stands).

    Args:
        occupancy_map: the static map.
        robot: limits and footprint (its circumscribed disc is used for collision checks).
        config: the planner's parameter dataclass (an instance of :attr:`config_class`).
        rng: generator for every random draw.
        crowd_config, risk_config: parameters of the crowd tracker and the risk model.
        crowd: the crowd slot (:class:`plugin.interfaces.CrowdPredictor`); None = a
            :class:`plugin.world.crowd.CrowdTracker` with ``crowd_config``.
    """

    #: the parameter dataclass this planner takes (subclasses narrow it)
    config_class: type[RiskRRTConfig] = RiskRRTConfig

    def __init__(
        self,
        occupancy_map: OccupancyMap,
        robot: RobotModel,
        config: RiskRRTConfig,
        rng: np.random.Generator,
        crowd_config: CrowdConfig | None = None,
        risk_config: RiskConfig | None = None,
        crowd: CrowdPredictor | None = None,
    ) -> None:
        if not isinstance(config, self.config_class):
            raise TypeError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(config).__name__}")
        self.map = occupancy_map
        self.robot = robot
        self.config = config
        self.rng = rng
        if crowd is not None and crowd_config is not None:
            raise ValueError("give crowd (a predictor) or crowd_config (for the default tracker), not both")
        if crowd is not None and not isinstance(crowd, CrowdPredictor):
            raise TypeError(f"crowd must implement plugin.interfaces.CrowdPredictor, got {type(crowd).__name__}")
        self.crowd: CrowdPredictor = crowd if crowd is not None else CrowdTracker(crowd_config, occupancy_map)
        self.risk = RiskModel(occupancy_map, robot.radius, self.crowd.radius, risk_config)
        self.checker = MotionChecker(occupancy_map, robot, config, self.risk)
        self._uniform_sampler: UniformSampler | None = None  # built at the first RUNNING reset
        self.tree = TimeTree(config.dt, config.max_nodes)
        #: growth of the root tree and the sub-trees (Algorithm 1's loop, Extend, Meet)
        self.growth = Growth(config, robot, rng, self.tree, self.checker)
        self.forest: SubTreeForest | None = None
        self.guide: SubTreeGuide | None = None
        self.sampler: PositionSampler | None = None
        #: the base sampler when it reports its guidance (a neural guide), else None
        self.guidance: GuideIntrospection | None = None
        self.goal = np.zeros(2)
        self.status: Status | None = None
        self._cycle = 0
        self._last_now: float | None = None
        self._last_command = np.zeros(2)
        #: time (s) since which the robot holds still among people (CycleInfo.holding_for_people)
        self._held_since: float | None = None
        #: the guidance fallback reason last logged (one warning per fallback, not per cycle)
        self._guide_warned: str | None = None
        self._means = np.zeros((0, config.horizon_steps + 1, 2))
        self._sigmas = np.ones((0, config.horizon_steps + 1))
        self._goal_distance: GoalDistance | None = None
        #: one line on why the last reset was not RUNNING ("" when it was)
        self.status_detail = ""
        #: clearance (m) the narrowest passage from start to goal leaves, capped at the braking
        #: clearance and the start's own; None before a RUNNING reset
        self.passage_clearance: float | None = None

    # ================================================================= parts
    def make_base_sampler(self) -> PositionSampler:
        """The sampler slot before goal bias (hook): uniform over the free map."""
        return self._uniform

    def make_forest(self) -> tuple[SubTreeForest, SubTreeGuide] | None:
        """The position-space sub-trees and their guide (hook): none for Risk-RRT."""
        return None

    def grow_subtree(self, xy: np.ndarray) -> int:
        """Grow the forest toward ``xy`` ``(2,)`` m (hook); returns the new sub-tree node or -1."""
        raise NotImplementedError(f"{type(self).__name__} has no sub-trees")

    def observe_people(self, count: int) -> None:
        """Once per cycle, before growth: how many people this cycle's prediction holds (hook)."""

    # ================================================================= reset
    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        """Start a new problem from ``start_pose`` ``(3,)`` (m, m, rad) to ``goal_xy`` ``(2,)`` m.

        Returns ``RUNNING`` when planning can start, else ``INVALID_START`` (robot disc off the map
        or overlapping an obstacle), ``INVALID_GOAL`` (goal disc off the map or in an obstacle) or
        ``GOAL_UNREACHABLE`` (start and goal in different connected components of the free map
        inflated by the clearance the tree's nodes need, robot radius + ``clearance_margin``: a
        door narrower than that is closed to this robot). A passage narrower than the braking
        clearance lowers it for this problem (``MotionChecker.fit_passage``; ``passage_clearance``
        says how far). Every later :meth:`step` repeats a non-RUNNING status.

        Raises:
            ValueError: a non-finite or wrongly shaped ``start_pose`` / ``goal_xy`` (nothing changed).
        """
        start = _finite_vector(start_pose, 3, "start_pose")
        goal = _finite_vector(goal_xy, 2, "goal_xy")
        r = self.robot.radius
        self.goal = goal.copy()
        self._cycle = 0
        self._last_now = None
        self._last_command = np.zeros(2)
        self._held_since = None
        self._guide_warned = None
        self.passage_clearance = None
        self.crowd.reset()
        self.forest, self.guide = None, None
        self.sampler = None
        self.guidance = None
        self.growth.start(self.goal, None)
        start[2] = float(wrap_angle(start[2]))
        self.tree.reset(start, np.zeros(2), 0.0)
        self.status_detail = ""
        if not bool(self.map.is_free_m(start[:2], r)):
            self.status = Status.INVALID_START
            self.status_detail = (
                f"the robot's disc (radius {r:.3f} m) at the start {_xy(start)} leaves the map or overlaps an obstacle"
            )
        elif not bool(self.map.is_free_m(goal, r)):
            self.status = Status.INVALID_GOAL
            self.status_detail = (
                f"the robot's disc (radius {r:.3f} m) at the goal {_xy(goal)} leaves the map or overlaps an obstacle"
            )
        elif (passage := self._passage(start[:2], goal)) is None:
            self.status = Status.GOAL_UNREACHABLE
            need = 2.0 * self.checker.clearance
            self.status_detail = (
                f"start and goal are joined only through passages narrower than the {need:.2f} m this robot needs "
                f"(its {2.0 * r:.2f} m disc plus clearance_margin on each side)"
                if connected(self.map, r, start[:2], goal)
                else f"no way from start to goal is wide enough for the robot's {2.0 * r:.2f} m disc (the goal is enclosed or behind narrower openings)"
            )
        else:
            # RESET_FAILED until every part is built: a reset that raises (a closed heuristic, one
            # built for another map) leaves a planner whose step() says so instead of failing inside
            self.status = Status.RESET_FAILED
            self.status_detail = "reset() raised before planning could start"
            try:
                self.checker.fit_passage(passage)
                self.passage_clearance = passage
                if self.config.selection == "geodesic":
                    # nodes need the braking clearance (P_static <= threshold) on the conservative field
                    need = self.checker.braking_clearance + self.map.resolution / math.sqrt(2.0)
                    self._goal_distance = GoalDistance(self.map, need, goal, start[:2], r)
                else:
                    self._goal_distance = None
                self._setup_parts(start[:2])
            except Exception as err:
                self.status_detail = f"reset() failed: {type(err).__name__}: {err}"
                raise
            self.status = Status.RUNNING
            self.status_detail = ""
        return self.status

    def _passage(self, start_xy: np.ndarray, goal: np.ndarray) -> float | None:
        """The clearance (conservative field, m) the narrowest passage from ``start_xy`` to
        ``goal`` leaves, capped at the default braking clearance and at the start's own clearance
        (a robot parked near a wall must be able to leave it); None when even the hard clearance
        (robot radius + ``clearance_margin``) does not connect them: no tree could."""
        half = self.map.resolution / math.sqrt(2.0)
        chk = self.checker
        found = passage_radius(self.map, chk.clearance + half, chk.default_braking_clearance + half, start_xy, goal)
        if found is None:
            return None
        return min(found - half, float(chk.clearance_at(start_xy[None, :])[0]))

    @property
    def _uniform(self) -> UniformSampler:
        """The whole-free-map sampler (a map with no cell fitting the robot never gets RUNNING)."""
        if self._uniform_sampler is None:
            self._uniform_sampler = UniformSampler(self.map, self.robot.radius)
        return self._uniform_sampler

    def _setup_parts(self, start_xy: np.ndarray) -> None:
        parts = self.make_forest()
        if parts is not None:
            self.forest, self.guide = parts
        base = self.make_base_sampler()
        base.start(start_xy)
        goal_bias = self.config.goal_bias
        self.sampler = GoalBiasSampler(base, self.goal, goal_bias) if goal_bias > 0 else base
        self.guidance = base if isinstance(base, GuideIntrospection) else None
        self.growth.start(self.goal, self.sampler, self.forest, self.guide, self.grow_subtree)

    # ================================================================== step
    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        """One planning cycle (see ``docs/planners.md``, "The step contract").

        Args:
            now: current time, s; not earlier than the previous step's.
            robot_pose: ``(3,)`` measured ``(x, y, theta)``, m, m, rad.
            pedestrians: ``(M, 3)`` ``[id, x_m, y_m]`` observed at ``now`` (``M`` may be 0).

        Returns:
            :class:`plugin.interfaces.StepResult`; ``command`` is always reachable from the previous
            command within the robot's acceleration limits and inside its speed limits.

        Raises:
            RuntimeError: before :meth:`reset`.
            ValueError: bad ``now``, ``robot_pose`` or ``pedestrians`` (nothing changed).
        """
        t_start = time.perf_counter()
        if self.status is None:
            raise RuntimeError("step() before reset()")
        t_now = float(now)
        if not math.isfinite(t_now):
            raise ValueError(f"now must be finite, got {now}")
        if self._last_now is not None and t_now < self._last_now:
            raise ValueError(f"now={t_now} is earlier than the previous step ({self._last_now})")
        pose = _finite_vector(robot_pose, 3, "robot_pose")
        peds = check_pedestrians(pedestrians)
        pose[2] = float(wrap_angle(pose[2]))
        if self.status is not Status.RUNNING and self.status is not Status.STOPPED_NO_SAFE_TRAJECTORY:
            self._last_now = t_now
            return self._stop(self.status, t_start, t_now, pose, peds)
        if np.hypot(*(pose[:2] - self.goal)) <= self.config.goal_tolerance:
            self.status = Status.REACHED
        if self.status is Status.REACHED:
            self._last_now = t_now
            return self._stop(Status.REACHED, t_start, t_now, pose, peds)

        peds = self._in_reach(peds, pose)
        info: dict[str, Any] = {"cycle": self._cycle, "planned": True}
        info["rerooted"] = self._move_root(t_now, pose)
        self.crowd.update(t_now, peds)
        times = t_now + self.config.dt * np.arange(self.config.horizon_steps + 1)
        self._means, self._sigmas = self.crowd.predict(times)
        self.observe_people(int(self._means.shape[0]))
        self.checker.prepare_crowd(self._means, self._sigmas, self.tree.states[0], float(self.tree.controls[0, 0]))
        self.growth.set_prediction(self._means, self._sigmas)
        info["pruned"] = self._recheck()
        assert self.sampler is not None
        info["requested"] = bool(self.sampler.begin_cycle(pose[:2], self.tree.states[:, :2]))
        if self.guide is not None and not self.guide.active:
            self.growth.check_meet(self.tree.states[:, :2])
        info["iterations"] = self.growth.grow(self._cycle == 0, t_start)
        self._cycle += 1
        best = select_branch(self.tree, self.goal, self._goal_distance, self.config)
        if best < 0:
            self.status = Status.STOPPED_NO_SAFE_TRAJECTORY
            escape = self.escape_command()
            if escape is not None:
                info["fallback"] = "escape"
                return self._stop(Status.STOPPED_NO_SAFE_TRAJECTORY, t_start, t_now, pose, peds, info, escape)
            evade = self.evade_command() if self.config.fallback == "evade" else None
            info["fallback"] = "brake" if evade is None else "evade"
            return self._stop(Status.STOPPED_NO_SAFE_TRAJECTORY, t_start, t_now, pose, peds, info, evade)
        self.status = Status.RUNNING
        path = self.tree.path(best)
        turn = self._turn_first(path) if self.config.turn_in_place else -1
        if turn >= 0:  # the branch points behind the robot: turn toward it where it stands
            info["turned"] = True
            best, path = turn, self.tree.path(turn)
        dodge = self._dodge(path) if self.config.dodge_steps and self._means.shape[0] else -1
        if dodge >= 0:  # the branch ends where a person is about to walk: leave their way
            info["dodged"] = True
            best, path = dodge, self.tree.path(dodge)
        command = self.tree.controls[path[1]].copy()
        self._last_command = command
        info["best_node"] = int(best)
        return StepResult(
            status=Status.RUNNING,
            command=(float(command[0]), float(command[1])),
            trajectory=self.tree.states[path].copy(),
            times=self.tree.t0 + self.tree.depths[path] * self.config.dt,
            info=self._cycle_info(t_start, t_now, pose, peds, command, info),
        )

    def _in_reach(self, peds: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """``peds`` without the people who are off the map and farther from the robot than anyone
        could come within the horizon (the robot at ``v_max`` and a person at
        :data:`PERSON_SPEED_BOUND` toward each other): they cost nothing, however many there are."""
        if peds.shape[0] == 0:
            return peds
        x0, x1, y0, y1 = self.map.bounds_m
        off = (peds[:, 1] < x0) | (peds[:, 1] > x1) | (peds[:, 2] < y0) | (peds[:, 2] > y1)
        if not off.any():
            return peds
        cfg = self.config
        reach = cfg.horizon_steps * cfg.dt * (self.robot.v_max + PERSON_SPEED_BOUND) + 2.0 * (
            self.robot.radius + self.crowd.radius
        )
        far = np.hypot(peds[:, 1] - pose[0], peds[:, 2] - pose[1]) > reach
        return peds[~(off & far)]

    def _turn_first(self, path: np.ndarray) -> int:
        """When the chosen branch ``path`` (node indices from the root) leaves in a direction more
        than ``turn_angle`` off the robot's heading, the root child that turns toward it at the
        lowest speed the robot can reach (a turn in place from rest), among the safe candidates of
        the root; -1 otherwise (follow the branch). Without it the tree turns round by driving
        circles of radius v / w (issue 24: "no loops")."""
        tree, cfg = self.tree, self.config
        xy = tree.states[path, :2]
        root = tree.states[0]
        steps = np.hypot(*np.diff(xy, axis=0).T)
        ahead = np.cumsum(steps)
        if ahead.size == 0 or ahead[-1] < 1e-6:
            return -1
        j = int(np.searchsorted(ahead, min(TURN_LOOKAHEAD, ahead[-1])))  # a point TURN_LOOKAHEAD along the branch
        d = xy[j + 1] - root[:2]
        err = float(wrap_angle(math.atan2(d[1], d[0]) - root[2]))
        if abs(err) <= cfg.turn_angle:
            return -1
        controls, ends, ok, risk, static = self.growth.candidates(0)
        toward = ok & (controls[:, 1] * math.copysign(1.0, err) > 1e-9)
        if not toward.any():
            return -1
        # slowest first, then the fastest turn toward the branch
        order = np.lexsort((-np.abs(controls[:, 1]), np.round(controls[:, 0], 9)))
        k = int(next(i for i in order if toward[i]))
        return self._root_child(controls[k], ends[k], float(risk[k]), float(static[k]))

    def _dodge(self, path: np.ndarray) -> int:
        """When the chosen branch ``path`` (node indices from the root), followed by rest at its
        end, meets a predicted person's mean within ``dodge_steps``, the root child whose evasive
        roll-out (:func:`plugin.planners.fallback.evade_scores`) meets them later, or nobody; -1
        otherwise (follow the branch)."""
        tree, cfg = self.tree, self.config
        steps = cfg.dodge_steps
        ahead = np.arange(1, steps + 1)
        xy = tree.states[path[np.minimum(ahead, path.size - 1)], :2]  # (steps, 2) at now + j dt
        mu = self._means[:, np.minimum(ahead, self._means.shape[1] - 1)]  # (M, steps, 2)
        gap = np.hypot(xy[None, :, 0] - mu[..., 0], xy[None, :, 1] - mu[..., 1]).min(axis=0)
        touch = gap < self.checker.risk.contact_radius
        if not touch.any():
            return -1
        meets = int(np.argmax(touch))
        controls, ends, ok, risk, static = self.growth.candidates(0)
        if not ok.any():
            return -1
        score, contact = evade_scores(self.checker, ends, controls, self._means, self._sigmas, cfg.dt, steps)
        k_n = controls.shape[0]
        held_better = score[:k_n] >= score[k_n:]
        best_score = np.where(ok, np.where(held_better, score[:k_n], score[k_n:]), -np.inf)
        k = int(np.argmax(best_score))
        if np.where(held_better, contact[:k_n], contact[k_n:])[k] <= meets:
            return -1
        return self._root_child(controls[k], ends[k], float(risk[k]), float(static[k]))

    def _root_child(self, control: np.ndarray, end: np.ndarray, risk: float, static: float) -> int:
        """The root's child with ``control`` ``(2,)``, added (ending at ``end`` ``(3,)``, with its
        risks) when the root has none; -1 when it has none and the tree is full."""
        tree = self.tree
        kids = tree.children(0)
        same = kids[np.abs(tree.controls[kids] - control).max(axis=1) < 1e-9] if kids.size else kids
        if same.size:
            return int(same[0])
        if tree.full:
            return -1
        return tree.add(0, end, control, risk, static)

    def brake_command(self) -> np.ndarray:
        """``(2,)`` the strongest deceleration toward ``(0, 0)`` allowed from the last command."""
        return brake_command(self.robot, self._last_command, self.config.dt)

    def escape_command(self) -> np.ndarray | None:
        """``(2,)`` when the root is closer to an obstacle than the hard clearance (a robot parked
        next to a wall: no arc from it passes), the control that backs it away
        (:func:`plugin.planners.fallback.escape_command`, ``ESCAPE_STEPS`` roll-outs); None otherwise."""
        root = self.tree.states[0]
        if float(self.checker.clearance_at(root[None, :2])[0]) >= self.checker.clearance:
            return None
        return escape_command(
            self.checker, root, self.growth.control_set(self._last_command), self._means, self.config.dt, ESCAPE_STEPS
        )

    def evade_command(self) -> np.ndarray | None:
        """``(2,)`` the fallback when no safe branch exists: the control that delays contact longest
        (:func:`plugin.planners.fallback.evade_command`), or None (the robot then brakes)."""
        cfg = self.config
        controls = self.growth.control_set(self._last_command)
        return evade_command(
            self.checker, self.tree.states[0], controls, self._means, self._sigmas, cfg.dt, cfg.evade_steps
        )

    def _stop(
        self,
        status: Status,
        t_start: float,
        t_now: float,
        pose: np.ndarray,
        peds: np.ndarray,
        info: dict[str, Any] | None = None,
        command: np.ndarray | None = None,
    ) -> StepResult:
        cmd = self.brake_command() if command is None else command
        self._last_command = cmd
        planned = info if info is not None else {"cycle": self._cycle, "planned": False}
        return StepResult(
            status=status,
            command=(float(cmd[0]), float(cmd[1])),
            trajectory=_EMPTY_TRAJ.copy(),
            times=_EMPTY_TIMES.copy(),
            info=self._cycle_info(t_start, t_now, pose, peds, cmd, planned),
        )

    def _cycle_info(
        self,
        t_start: float,
        t_now: float,
        pose: np.ndarray,
        peds: np.ndarray,
        command: np.ndarray,
        values: dict[str, Any],
    ) -> CycleInfo:
        """The step's :class:`CycleInfo` from the cycle's own ``values``; updates the hold timer and
        logs a warning when the guidance starts to fall back."""
        near = peds.shape[0] > 0 and bool(np.min(np.hypot(peds[:, 1] - pose[0], peds[:, 2] - pose[1])) <= HOLD_RADIUS)
        holding = bool(values["planned"]) and abs(float(command[0])) <= HOLD_SPEED and near
        if not holding:
            self._held_since = None
        elif self._held_since is None:
            self._held_since = t_now
        guide = self.guidance.guide_state if self.guidance is not None else None
        falling_back = guide is not None and guide.startswith("fallback:")
        if guide is not None and falling_back and guide != self._guide_warned:
            _log.warning(
                "%s: guidance falls back to sampling without the network's region (%s)",
                type(self).__name__,
                guide.split(":", 1)[1],
            )
        self._guide_warned = guide if falling_back else None
        bias = self.guidance.bias if self.guidance is not None else None
        return CycleInfo(
            **values,
            compute_s=time.perf_counter() - t_start,
            tree_size=int(self.tree.size),
            subtree_nodes=int(self.forest.alive.sum()) if self.forest is not None else 0,
            inference_count=int(self.inference_count),
            bias=None if bias is None else float(bias),
            guide=guide,
            guidance_fallback=falling_back,
            holding_for_people=holding,
            held_s=0.0 if self._held_since is None else t_now - self._held_since,
        )

    # ------------------------------------------------------------ cycle parts
    def _move_root(self, now: float, pose: np.ndarray) -> str:
        """Move the root to the executed node, or re-root at the measured pose.

        The executed node is the root child whose control is the command sent last cycle and whose
        pose matches ``pose`` within ``pose_tolerance`` / ``angle_tolerance``: it becomes the root
        (keeping its planned state) and every other branch is dropped. A step less than ``dt / 2``
        after the previous one keeps the root (re-planning in place). Otherwise the tree restarts at
        the measured pose with the last command as its current control, so commands stay reachable
        from what the robot actually executes.
        """
        tree, cfg = self.tree, self.config
        prev = self._last_now
        self._last_now = now
        if self._cycle == 0:
            tree.reset(pose, self._last_command, now)
            return "start"
        if prev is not None and now - prev < 0.5 * cfg.dt:
            tree.t0 = now
            return "kept"
        kids = tree.children(0)
        if kids.size:
            st = tree.states[kids]
            dpos = np.hypot(st[:, 0] - pose[0], st[:, 1] - pose[1])
            dang = np.abs(wrap_angle(st[:, 2] - pose[2]))
            sent = np.all(tree.controls[kids] == self._last_command, axis=1)
            score = np.where(sent & (dpos <= cfg.pose_tolerance) & (dang <= cfg.angle_tolerance), dpos, np.inf)
            k = int(np.argmin(score))
            if np.isfinite(score[k]):
                tree.reroot(int(kids[k]), now)
                return "child"
        tree.reset(pose, self._last_command, now)
        if self.guide is not None:
            self.guide.stop()
        return "measured"

    def _recheck(self) -> int:
        """New risk of every kept node with the new prediction; prune the invalid
        (:meth:`recheck_failures`) with their subtrees."""
        risks, p_static, risky, stuck = self.recheck_failures()
        self.tree.set_risks(risks, p_static)
        removed = self.tree.prune(risky | stuck)
        self.growth.goal_node = self._find_goal_node()
        return removed

    def recheck_failures(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the per-cycle re-check finds in the tree as it is, with the current prediction:
        ``(P_collision, P_static, risky, stuck)``, each ``(n,)`` (the root is never pruned).

        ``risky``: the risks exceed the thresholds (:meth:`MotionChecker.risk_ok`: above
        ``risk_threshold`` / ``people_risk_threshold`` and above its parent's ``P_static``, the
        allowance that lets a robot left too close to a wall back away from it, which Extend grants
        too). ``stuck`` (``rest_check``, nodes of depth <= ``rest_steps``): the braking stop is no
        longer clear of the predicted people. The risk is Extend's own
        (:meth:`MotionChecker.node_risk`), so a node carries one ``P_static`` whichever path
        computed it.
        """
        tree = self.tree
        risks, p_static = self.checker.node_risk(tree.states[:, :2], tree.depths, self._means, self._sigmas)
        risky = ~self.checker.risk_ok(risks, p_static, p_static[np.maximum(tree.parents, 0)])
        stuck = np.zeros_like(risky)
        shallow = np.flatnonzero(tree.depths <= self.config.rest_steps)
        if self.config.rest_check == "hard" and shallow.size:
            rest = self.checker.rest_risk(
                tree.states[shallow], tree.controls[shallow, 0], tree.depths[shallow], self._means, self._sigmas
            )
            stuck[shallow] = rest > self.config.people_risk_threshold
        return risks, p_static, risky, stuck

    def _find_goal_node(self) -> int:
        d = np.hypot(*(self.tree.states[:, :2] - self.goal).T)
        d[0] = np.inf
        i = int(np.argmin(d))
        return i if d[i] <= self.config.goal_tolerance else -1

    # ---------------------------------------------------------- introspection
    @property
    def inference_count(self) -> int:
        """Heuristic inferences made since reset (``infer`` + ``request`` calls)."""
        return self.guidance.inference_count if self.guidance is not None else 0

    @property
    def region(self) -> np.ndarray | None:
        """``(P, 2)`` metres of the current heuristic region (None without neural guidance)."""
        return self.guidance.region_points if self.guidance is not None else None

    @property
    def waypoints(self) -> np.ndarray | None:
        """``(W, 2)`` metres of the current waypoints (None without neural guidance)."""
        return self.guidance.waypoints if self.guidance is not None else None

    @property
    def bias_history(self) -> list[float]:
        """Region-sampling bias after each growth iteration (NAMR-RRT; empty otherwise)."""
        return [] if self.guidance is None else list(self.guidance.bias_history)

    def root_tree(self) -> tuple[np.ndarray, np.ndarray]:
        """``(positions (n, 2) m, parents (n,) int)`` of the root tree (copies)."""
        return self.tree.states[:, :2].copy(), self.tree.parents.copy()

    def subtrees(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per alive sub-tree: ``(positions (k, 2) m, parent position (k, 2) m, NaN for a root)``."""
        f = self.forest
        if f is None:
            return []
        out = []
        for lab in f.tree_labels():
            idx = f.tree_nodes(int(lab))
            par = f.parents[idx]
            ppos = np.where((par >= 0)[:, None], f.positions[np.maximum(par, 0)], np.nan)
            out.append((f.positions[idx].copy(), ppos))
        return out
