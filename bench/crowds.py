"""The built-in crowds of the benchmark and the factory that puts one on a scenario.

``static`` (nobody); ``dynamic1`` / ``dynamic2`` / ``dynamic3`` (6 / 12 / 20 people), the social
force model of :mod:`bench.pedestrians` (people avoid each other and the walls, with inertia; see
``docs/crowds.md``); ``replay1`` / ``replay2`` / ``replay3`` (6 / 12 / 20 people), the replay
crowds of :mod:`bench.replay` that were ``dynamic1/2/3`` before the social force model
(bit-identical for the same seed); ``recorded1`` / ``recorded2`` / ``recorded3`` (about 6 / 12 / 20
people in view), windows of real recordings (:data:`RECORDED_CROWD_SIZES`,
:func:`bench.placement.place_recorded_crowd`; the data are read from ``$NAMR_ETHUCY_DIR``, not
shipped). The synthetic ones walk between the same anchor points of free space along
collision-free routes (:mod:`bench.routes`).

Social-force crowds are non-reactive by default (:func:`make_crowd`: simulated once, replayed);
:func:`make_reactive_crowd` gives one that treats the robot as one more person.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from bench.pedestrians import ReactiveCrowd, SocialForceSpec, social_force_crowd
from bench.placement import RECORDED_CROWDS
from bench.recorded import TrajectoryCrowd
from bench.replay import CrowdSpec, synthetic_crowd
from bench.routes import RouteNetwork, route_network
from bench.scenarios import Scenario, normalise_name

#: Built-in crowd names and their number of people.
CROWD_SIZES = {"static": 0, "dynamic1": 6, "dynamic2": 12, "dynamic3": 20, "replay1": 6, "replay2": 12, "replay3": 20}
#: The benchmark's crowds (the paper's): nobody, then 6 / 12 / 20 social-force pedestrians.
DEFAULT_CROWDS = ("static", "dynamic1", "dynamic2", "dynamic3")
#: The pedestrian model of each built-in crowd: ``social_force`` (:mod:`bench.pedestrians`) or
#: ``replay`` (:func:`synthetic_crowd`); ``static`` has nobody.
CROWD_MODELS = {
    "static": "social_force",
    "dynamic1": "social_force",
    "dynamic2": "social_force",
    "dynamic3": "social_force",
    "replay1": "replay",
    "replay2": "replay",
    "replay3": "replay",
}
#: Recorded crowds (``kind: recorded``, :func:`bench.placement.place_recorded_crowd`) and their target
#: mean number of people in view: windows of the ETH/UCY files in ``$NAMR_ETHUCY_DIR`` (not shipped,
#: so not in :data:`DEFAULT_CROWDS`; docs/crowds.md, "Recorded crowds").
RECORDED_CROWD_SIZES = dict(RECORDED_CROWDS)


def crowd_spec_class(kind: str) -> type[CrowdSpec] | type[SocialForceSpec]:
    """The spec dataclass whose fields a built-in crowd accepts as overrides
    (:class:`bench.pedestrians.SocialForceSpec` or :class:`CrowdSpec`).

    Raises:
        ValueError: unknown kind (the valid ones are listed).
    """
    key = normalise_name(kind, list(CROWD_SIZES), "crowd")
    return SocialForceSpec if CROWD_MODELS[key] == "social_force" else CrowdSpec


def _builtin_spec(kind: str, spec_overrides: dict[str, object]) -> tuple[str, CrowdSpec | SocialForceSpec]:
    key = normalise_name(kind, list(CROWD_SIZES), "crowd")
    if "num_people" in spec_overrides:
        raise ValueError("num_people is set by the crowd kind; use synthetic_crowd for other counts")
    cls = crowd_spec_class(key)
    known = {f.name for f in fields(cls)} - {"num_people"}
    unknown = sorted(set(spec_overrides) - known)
    if unknown:
        valid = ", ".join(sorted(known))
        raise ValueError(f"unknown {cls.__name__} field(s) {', '.join(unknown)}; valid: {valid}")
    return key, cls(num_people=CROWD_SIZES[key], **spec_overrides)  # type: ignore[arg-type]


def _network_of(scenario: Scenario, spec: CrowdSpec | SocialForceSpec) -> RouteNetwork:
    route_spec = CrowdSpec(
        num_people=spec.num_people,
        num_anchors=spec.num_anchors,
        anchor_seed=spec.anchor_seed,
        clearance=spec.clearance,
        keep_out=spec.keep_out,
        spacing=spec.spacing,
    )
    return route_network(scenario.map, route_spec, np.stack([scenario.start_pose[:2], scenario.goal_xy]))


def make_crowd(
    kind: str,
    scenario: Scenario,
    seed: int = 0,
    **spec_overrides: object,
) -> TrajectoryCrowd:
    """A built-in crowd (``static``, ``dynamic1/2/3``, ``replay1/2/3``) for a scenario, non-reactive.

    ``dynamic*`` crowds are simulated with the social force model (:mod:`bench.pedestrians`) for
    the spec's ``duration`` and returned for replay; ``replay*`` crowds are
    :func:`synthetic_crowd` (the crowds ``dynamic*`` were before the social force model).

    Args:
        kind: crowd name (``Dynamic-1`` etc. accepted).
        scenario: the world; anchors keep clear of its start and goal.
        seed: random seed; the same ``(scenario, kind, seed)`` gives the same crowd.
        spec_overrides: fields of :class:`bench.pedestrians.SocialForceSpec` (``dynamic*``) or
            :class:`CrowdSpec` (``replay*``) other than ``num_people``.

    Raises:
        ValueError: unknown kind (the valid ones are listed), bad overrides.
    """
    key, spec = _builtin_spec(kind, dict(spec_overrides))
    keep = np.stack([scenario.start_pose[:2], scenario.goal_xy])
    if isinstance(spec, CrowdSpec):
        return synthetic_crowd(scenario.map, spec, seed, keep_clear=keep)
    if spec.num_people == 0:
        return TrajectoryCrowd([], [])
    return social_force_crowd(scenario.map, _network_of(scenario, spec), spec, seed)


def make_reactive_crowd(
    kind: str,
    scenario: Scenario,
    seed: int = 0,
    **spec_overrides: object,
) -> ReactiveCrowd:
    """A social-force crowd that treats the robot as one more person (``react_to_robot: true``).

    Stateful: build one per episode (the simulator reports the robot through
    :meth:`bench.pedestrians.ReactiveCrowd.observe_robot`). Without robot observations it walks
    exactly as ``make_crowd(kind, scenario, seed)``.

    Raises:
        ValueError: a ``replay*`` kind (replayed routes cannot react), or as :func:`make_crowd`.
    """
    key, spec = _builtin_spec(kind, dict(spec_overrides))
    if not isinstance(spec, SocialForceSpec):
        raise ValueError(
            f"react_to_robot needs a social-force crowd (dynamic1/2/3 or static), not {key!r}: replayed routes cannot react"
        )
    network = _network_of(scenario, spec) if spec.num_people else None
    return ReactiveCrowd(scenario.map, network, spec, seed)
