"""Frozen, validated parameter dataclasses of the five planners (one per ``conf/planner/<name>.yaml``).

Every field declares its range once with :func:`plugin.params.param`; a value of the wrong type or
outside its range fails at construction with the field's name (:func:`plugin.params.validate`),
and :func:`config_from_mapping` rejects unknown keys, naming them. The YAML files mirror the fields
one to one (``tests/plugin/test_planners_config.py`` checks it).

The classes nest by composition of features: :class:`RiskRRTConfig` (root tree, risk, budget,
selection); :class:`SubTreeConfig` (+ Meet / subTreeSample) with :class:`BiRiskRRTConfig`
(+ goal tree) and :class:`MultiRiskRRTConfig` (+ random sub-trees); :class:`NeuralConfig`
(+ region jitter) with :class:`NMRRRTConfig` (+ fixed bias) and :class:`NAMRRRTConfig`
(+ adaptive bias and re-inference).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from plugin.params import config_from_mapping, param, validate

__all__ = [
    "BiRiskRRTConfig",
    "MultiRiskRRTConfig",
    "NAMRRRTConfig",
    "NMRRRTConfig",
    "NeuralConfig",
    "RiskRRTConfig",
    "SubTreeConfig",
    "config_from_mapping",
]

_f = param  # short name: the tables of fields below read as one line each


@dataclass(frozen=True)
class RiskRRTConfig:
    """Risk-RRT (Fulgenzi et al.): the time-based root tree, uniform sampling with goal bias.

    Units: seconds, metres, radians; probabilities in [0, 1].
    """

    name: str = _f("risk_rrt", doc="planner name (must match the registry name)")
    dt: float = _f(0.2, 1e-3, 10.0, "time between tree levels = control period, s")
    horizon_steps: int = _f(30, 1, 1000, "N: deepest tree level; the crowd is predicted to now + N*dt")
    max_nodes: int = _f(3000, 2, 1_000_000, "cap on root-tree nodes")
    budget: str = _f("iterations", doc="per-cycle growth budget kind", choices=("iterations", "time"))
    iterations_per_cycle: int = _f(150, 0, 1_000_000, "growth iterations per step (budget=iterations)")
    time_per_cycle: float = _f(0.04, 0.0, 60.0, "wall-clock seconds per step, growth included (budget=time)")
    batch_size: int = _f(
        16, 1, 4096, "growth iterations whose root-tree Extends are vectorised together (1 = sequential)"
    )
    initial_iterations: int = _f(600, 0, 10_000_000, "extra growth iterations at the first step after reset")
    goal_bias: float = _f(0.05, 0.0, 1.0, "probability of sampling the goal itself")
    goal_tolerance: float = _f(0.25, 1e-3, 100.0, "REACHED when the robot is this close to the goal, m")
    w_dist: float = _f(1.0, 0.0, 1e6, "eq. 5 distance weight w1, 1/m")
    w_angle: float = _f(0.3, 0.0, 1e6, "eq. 5 angle weight w2, 1/rad")
    risk_threshold: float = _f(
        0.3, 1e-6, 1.0, "a node with P_static above this (and above its parent's) is rejected / pruned"
    )
    people_risk_threshold: float = _f(
        0.6,
        1e-6,
        1.0,
        "... and one with P_collision above this (>= risk_threshold; and above its parent's P_static); also the passive-safety limit",
    )
    clearance_margin: float = _f(0.02, 0.0, 10.0, "extra clearance beyond the robot radius, m")
    braking_check: bool = _f(True, doc="a node also needs clearance for a full-deceleration stop")
    arc_samples: int = _f(4, 1, 100, "poses checked along each motion of dt")
    selection: str = _f("geodesic", doc="goal distance used to rank branch ends", choices=("geodesic", "euclidean"))
    w_risk: float = _f(0.5, 0.0, 1e6, "selection: metres of goal distance per unit of (1 - survival)")
    w_time: float = _f(0.05, 0.0, 1e6, "selection: metres per second of branch duration")
    min_branch_steps: int = _f(
        10, 1, 1000, "selection: only branch ends this deep (or in the goal region) qualify while the tree has any"
    )
    w_risk_near: float = _f(
        10.0,
        0.0,
        1e6,
        "selection: metres of goal distance per unit of (1 - survival of the first risk_near_steps levels)",
    )
    risk_near_steps: int = _f(8, 1, 1000, "levels (from the root) whose survival w_risk_near weighs")
    pose_tolerance: float = _f(0.1, 0.0, 100.0, "re-root on the child within this distance of the measured pose, m")
    angle_tolerance: float = _f(0.2, 0.0, math.pi, "... and within this heading difference, rad")
    fallback: str = _f(
        "evade", doc="no safe branch: evade (control of widest predicted gap) or brake", choices=("evade", "brake")
    )
    evade_steps: int = _f(
        10, 1, 1000, "evade: look-ahead of the roll-outs (first control, then held or braked), in steps of dt"
    )
    rest_check: str = _f(
        "hard",
        doc="passive safety: hard (nodes need a stop at a_max clear of predicted people) or off",
        choices=("hard", "off"),
    )
    rest_hold: float = _f(
        0.0,
        0.0,
        60.0,
        "... and the robot at rest there stays clear this long after stopping, s (0: passive safety, at rest when touched)",
    )
    rest_steps: int = _f(
        3, 1, 1000, "... checked for nodes up to this depth: the branch the robot commits to before it replans"
    )
    rest_unavoidable: float = _f(
        2.0,
        0.0,
        60.0,
        "... leaving out the people who would reach the robot at rest within this many s even if it braked now (0: nobody)",
    )
    turn_in_place: bool = _f(
        True,
        doc="a branch leaving more than turn_angle off the heading: turn toward it at the lowest reachable speed first",
    )
    turn_angle: float = _f(math.pi / 2, 0.0, math.pi, "... the angle, rad")
    dodge_steps: int = _f(
        10,
        0,
        1000,
        "the chosen branch, then rest at its end, meets a predicted person within this many steps of dt: take the root child whose evasive roll-out meets them later (0: off)",
    )
    slow_gap: float = _f(
        1.0, 0.0, 100.0, "near people the speed limit falls linearly below this predicted surface gap, m (0: off)"
    )
    slow_speed: float = _f(0.3, 0.0, 100.0, "... to this speed at zero gap, m/s (faster nodes must brake at a_max)")

    def __post_init__(self) -> None:
        _validate(self)
        if self.people_risk_threshold < self.risk_threshold:
            raise ValueError(
                f"{type(self).__name__}.people_risk_threshold must be >= risk_threshold, got {self.people_risk_threshold} < {self.risk_threshold}"
            )


@dataclass(frozen=True)
class SubTreeConfig(RiskRRTConfig):
    """Shared sub-tree fields (Meet and subTreeSample, Algorithm 4); not a planner by itself."""

    meet_radius: float = _f(0.3, 1e-3, 100.0, "root tree meets a sub-tree node this close, m")
    reach_radius: float = _f(0.25, 1e-3, 100.0, "a guidance target counts as reached this close, m")
    omega: int = _f(5, 1, 10_000, "Extend tries per node of the goal sub-tree path (Algorithm 4)")
    max_subtree_nodes: int = _f(1500, 1, 1_000_000, "cap on sub-tree nodes (all sub-trees)")


@dataclass(frozen=True)
class BiRiskRRTConfig(SubTreeConfig):
    """Bi-Risk-RRT: + a goal tree in position space that guides the root tree once they meet."""

    name: str = _f("bi_risk_rrt", doc="planner name (must match the registry name)")
    goal_tree_step: float = _f(0.5, 1e-3, 100.0, "RRT step of the goal tree, m")


@dataclass(frozen=True)
class MultiRiskRRTConfig(SubTreeConfig):
    """Multi-Risk-RRT: + random sub-trees that grow, merge and seed (Algorithms 3-4)."""

    name: str = _f("multi_risk_rrt", doc="planner name (must match the registry name)")
    goal_bias: float = _f(0.0, 0.0, 1.0, "probability of sampling the goal itself")
    connect_radius: float = _f(0.6, 1e-3, 100.0, "a sample is near a sub-tree node this close (free segment), m")


@dataclass(frozen=True)
class NeuralConfig(MultiRiskRRTConfig):
    """Shared neural-region fields; not a planner by itself."""

    region_jitter: float = _f(0.05, 0.0, 10.0, "std of the noise added to a region point, m")


@dataclass(frozen=True)
class NMRRRTConfig(NeuralConfig):
    """NMR-RRT: + a neural region inferred once at reset, sampled with a fixed bias."""

    name: str = _f("nmr_rrt", doc="planner name (must match the registry name)")
    region_bias: float = _f(0.5, 0.0, 1.0, "probability of sampling the region (fixed)")


@dataclass(frozen=True)
class NAMRRRTConfig(NeuralConfig):
    """NAMR-RRT: + neural adaptive guiding (bias decay / reset, asynchronous re-inference)."""

    name: str = _f("namr_rrt", doc="planner name (must match the registry name)")
    bias_decay: float = _f(0.98, 1e-6, 1.0, "decayBias factor per stalled growth iteration")
    bias_floor: float = _f(0.2, 0.0, 1.0, "lowest bias")
    bias_patience: int = _f(30, 0, 1_000_000, "stalled growth iterations tolerated before decaying")
    delta: float = _f(0.5, 1e-3, 100.0, "robot within delta of a waypoint: bias 1 and re-inference, m")
    waypoint_radius: float = _f(0.4, 1e-3, 100.0, "a root node this close to a waypoint ahead is progress, m")
    stray_radius: float = _f(1.0, 1e-3, 1e6, "robot this far from the waypoint path: bias 1 and re-inference, m")
    region_window: int = _f(
        2,
        0,
        10_000,
        "while nobody is predicted, region samples: points at the next this many waypoints past the farthest the tree reaches (0: all)",
    )
    stall_reinfer: int = _f(
        2000,
        0,
        1_000_000,
        "while nobody is predicted, this many growth iterations without progress: netInfer again from the robot (0: never)",
    )


def _validate(cfg: RiskRRTConfig) -> None:
    validate(cfg)
    if cfg.name != default_name(type(cfg)):
        raise ValueError(f"{type(cfg).__name__}.name must be {default_name(type(cfg))!r}, got {cfg.name!r}")


def default_name(cls: type[RiskRRTConfig]) -> str:
    """The registry name a config class belongs to."""
    return str(next(f.default for f in dataclasses.fields(cls) if f.name == "name"))
