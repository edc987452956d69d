"""Contracts shared by the plugin's parts: planner status, step result, heuristic region, sampler.

Frames: world coordinates are metres (ROS ``map_server`` convention, see
:class:`plugin.world.occupancy.OccupancyMap`); poses are ``(x, y, theta)`` with theta in radians.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, fields
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np


class Status(enum.Enum):
    """Outcome of one planning cycle (``Planner.step``) or of ``Planner.reset``."""

    RUNNING = "running"  #: a safe trajectory was found; follow ``StepResult.command``
    REACHED = "reached"  #: the robot is inside the goal region; command is (0, 0)
    #: no safe branch: the command is the fallback (``evade``: the reachable command that delays
    #: contact longest; ``brake``: maximal deceleration; ``escape``: a robot parked closer to an
    #: obstacle than its clearance backs away from it), see ``StepResult.info.fallback``
    STOPPED_NO_SAFE_TRAJECTORY = "stopped_no_safe_trajectory"
    INVALID_START = "invalid_start"  #: the start pose is inside an obstacle or off the map
    INVALID_GOAL = "invalid_goal"  #: the goal is inside an obstacle or off the map
    GOAL_UNREACHABLE = "goal_unreachable"  #: no collision-free path exists in the static map
    #: the last ``reset`` raised (e.g. a closed heuristic); ``status_detail`` says why; reset again
    RESET_FAILED = "reset_failed"


#: The robot counts as holding still below this commanded speed, m/s (``CycleInfo.holding_for_people``).
HOLD_SPEED = 0.05
#: ... while a tracked person is within this distance of the robot's centre, m.
HOLD_RADIUS = 2.0


@dataclass(frozen=True)
class CycleInfo:
    """Diagnostics of one ``Planner.step``: the same fields in every status, None where they do not apply.

    Attributes:
        cycle: planning cycles run before this step (the index of this one when it planned).
        planned: True when this step grew the tree (RUNNING or STOPPED_NO_SAFE_TRAJECTORY);
            False at the goal or after an invalid reset (the fields marked "planned" are None).
        compute_s: wall-clock seconds the step took, s.
        tree_size: nodes of the root tree.
        subtree_nodes: live nodes of the sub-trees (0 for the single-tree planners).
        inference_count: network (or stand-in) inferences since ``reset``.
        rerooted: planned: how the root moved: ``start``, ``kept`` (a step less than dt/2 after
            the last), ``child`` (the executed child became the root) or ``measured`` (restart at
            the measured pose).
        pruned: planned: nodes dropped because the new prediction made them risky.
        iterations: planned: growth iterations run.
        requested: planned: True when a heuristic (netInfer) request started this cycle.
        best_node: RUNNING: the tree node whose branch is followed.
        turned: RUNNING: True when the chosen branch pointed behind the robot and it turns toward
            it at the lowest reachable speed instead (``turn_in_place``).
        dodged: RUNNING: True when the chosen branch, then rest at its end, met a predicted
            person and the robot takes the root child that meets them later instead (``dodge_steps``).
        fallback: STOPPED_NO_SAFE_TRAJECTORY: the command used instead of a branch: ``escape``
            (back away from an obstacle), ``evade`` (delay contact longest) or ``brake``.
        bias: guided samplers: the region's sampling bias now (in [0, 1]); None otherwise.
        guide: guided samplers: ``network`` while the network's region connects start and goal,
            ``fallback:<reason>`` while the planner samples without it; None without guidance.
        guidance_fallback: True while a guided planner runs without its region (``guide``
            starts with ``fallback:``); a warning is logged (logger ``plugin.planners``) when it starts.
        holding_for_people: True when the command is (near) standstill (``|v| <= HOLD_SPEED``)
            while a tracked person is within ``HOLD_RADIUS`` of the robot: the robot waits for people.
        held_s: how long ``holding_for_people`` has been True without a break, s (0 when False);
            a person standing in a door shows here as a growing number.
    """

    cycle: int = 0
    planned: bool = False
    compute_s: float = 0.0
    tree_size: int = 0
    subtree_nodes: int = 0
    inference_count: int = 0
    rerooted: str | None = None
    pruned: int | None = None
    iterations: int | None = None
    requested: bool | None = None
    best_node: int | None = None
    turned: bool = False
    dodged: bool = False
    fallback: str | None = None
    bias: float | None = None
    guide: str | None = None
    guidance_fallback: bool = False
    holding_for_people: bool = False
    held_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """Every field by name (plain Python values), for records and logs."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class StepResult:
    """What one planning cycle returns.

    Attributes:
        status: see :class:`Status`.
        command: ``(v, w)`` in m/s and rad/s, within the robot's speed and acceleration limits
            (after ``REACHED`` or an invalid status: maximal deceleration towards ``(0, 0)``).
        trajectory: ``(K, 3)`` float64 planned poses ``(x, y, theta)`` in metres/radians, from the
            current root (first row) along the selected branch; empty ``(0, 3)`` when stopped.
        times: ``(K,)`` float64 timestamps of ``trajectory`` in seconds (``now + n * dt``).
        info: the cycle's diagnostics (:class:`CycleInfo`: tree sizes, compute time, fallbacks,
            whether the robot waits for people).
    """

    status: Status
    command: tuple[float, float]
    trajectory: np.ndarray
    times: np.ndarray
    info: CycleInfo = field(default_factory=CycleInfo)


@dataclass(frozen=True)
class RegionResult:
    """A heuristic region inferred by ``netInfer`` (or a stand-in), in world metres.

    Attributes:
        region: ``(P, 2)`` float64 ``(x, y)`` metres of the points classified as guidance region.
        waypoints: ``(W, 2)`` float64 metres from near ``from_xy`` to the goal (last row = goal);
            just the goal when BFS did not connect.
        connected: True when BFS over the region connected ``from_xy`` to the goal.
        iterations: number of network inferences used (iterative re-inference).
        from_xy, goal_xy: ``(2,)`` metres, the query.
        probabilities: ``(P,)`` float32 region-class probability of each region point, if known.
        reason: "" when connected, else why not (e.g. "netInfer passes exhausted (5 of 5)",
            "start and goal are in different components at the network's input size").
    """

    region: np.ndarray
    waypoints: np.ndarray
    connected: bool
    iterations: int
    from_xy: np.ndarray
    goal_xy: np.ndarray
    probabilities: np.ndarray | None = None
    reason: str = ""


@runtime_checkable
class RegionHeuristic(Protocol):
    """The neural part as planners see it: a source of guidance regions.

    ``request`` returns at once; the result appears through ``poll`` when ready. In deterministic
    mode ``poll`` waits for a pending request, so results apply at the next planning cycle.
    """

    def infer(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> RegionResult:
        """Synchronous inference from ``from_xy`` to ``goal_xy`` (both ``(2,)`` metres)."""
        ...

    def request(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> None:
        """Start an inference in the background; a newer request supersedes a pending one."""
        ...

    def poll(self) -> RegionResult | None:
        """The newest completed result not yet returned, or None."""
        ...

    def close(self) -> None:
        """Stop background work; later calls raise ``RuntimeError``."""
        ...


@runtime_checkable
class CrowdPredictor(Protocol):
    """The planner's crowd slot: what it knows of the people and where it expects them.

    :class:`plugin.world.crowd.CrowdTracker` fills it by default (walk-round prediction; map-aware,
    learned and constant velocity are options); pass
    another object with these members to ``make_planner(..., crowd=...)`` (an oracle that knows
    the true future, a learned predictor) without touching the planner's internals.
    """

    @property
    def radius(self) -> float:
        """A person's disc radius, m."""
        ...

    def reset(self) -> None:
        """Forget everyone (a new problem)."""
        ...

    def update(self, now: float, pedestrians: np.ndarray) -> None:
        """Observations at ``now`` s: ``(M, 3)`` ``[id, x_m, y_m]``."""
        ...

    def predict(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(means (M, T, 2) m, sigmas (M, T) m)`` of every tracked person at the ``(T,)`` times, s."""
        ...


@runtime_checkable
class PositionSampler(Protocol):
    """The planner's sampling slot (as OMPL's ``StateSampler``), with the hooks guided samplers need.

    The planner calls every hook on whatever fills the slot; a plain sampler implements them as
    no-ops (subclass :class:`plugin.guidance.samplers.Sampler`). A sampler that also reports its
    guidance implements :class:`GuideIntrospection` (optional).
    """

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One ``(2,)`` float64 ``(x, y)`` sample in metres."""
        ...

    def start(self, from_xy: np.ndarray) -> None:
        """At reset (a RUNNING problem), from the start position ``(2,)`` m."""
        ...

    def begin_cycle(self, robot_xy: np.ndarray, tree_xy: np.ndarray) -> bool:
        """Once per cycle before growth: robot ``(2,)`` m, root-tree nodes ``(n, 2)`` m; True when a
        heuristic request was started."""
        ...

    def record_growth(self, new_xy: np.ndarray | None) -> None:
        """After each growth iteration: the new root-tree node ``(2,)`` m, or None."""
        ...

    @property
    def for_root_tree(self) -> bool:
        """True when the last sample is for the root tree alone (a guide's sample ahead of it): the
        planner grows the root tree toward it without asking which tree is nearest."""
        ...


@runtime_checkable
class GuideIntrospection(Protocol):
    """Optional: what a guided sampler reports of its guidance (``StepResult.info``, pictures).

    The planner reads these from a base sampler that implements them (the neural guides of
    :mod:`plugin.guidance.neural`); without them it reports no region, no bias, no inferences.
    """

    @property
    def inference_count(self) -> int:
        """Heuristic inferences made since ``start`` (``infer`` + ``request`` calls)."""
        ...

    @property
    def bias(self) -> float | None:
        """Probability of sampling the guidance region (None: no region guidance)."""
        ...

    @property
    def region_points(self) -> np.ndarray | None:
        """``(P, 2)`` metres of the current guidance region (None: none)."""
        ...

    @property
    def waypoints(self) -> np.ndarray | None:
        """``(W, 2)`` metres of the current waypoints (None: none)."""
        ...

    @property
    def bias_history(self) -> Sequence[float]:
        """The bias after each growth iteration (adaptive guidance; empty otherwise)."""
        ...

    @property
    def guide_state(self) -> str | None:
        """What guides the samples: ``"network"``, ``"fallback:<reason>"`` (the heuristic did not
        connect; samples are uniform), or None (no heuristic guidance)."""
        ...


@runtime_checkable
class HeuristicStats(Protocol):
    """Optional: a region heuristic's counters (the benchmark records ``network_passes``)."""

    def stats(self) -> dict[str, float]:
        """Counters and timings; ``network_passes``: network evaluations (or region computations)."""
        ...
