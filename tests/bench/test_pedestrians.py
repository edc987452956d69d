"""The social force crowds (bench.pedestrians): clear of walls, avoiding each other, bounded
acceleration, human desired speeds, deterministic, reactive to a robot; the replay crowds unchanged."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from bench.config import bench_config_from_mapping
from bench.episodes import derive_seed
from bench.pedestrians import ReactiveCrowd, SocialForceSpec, desired_speeds
from bench.recorded import TrajectoryCrowd
from bench.crowds import CROWD_SIZES, DEFAULT_CROWDS, make_crowd, make_reactive_crowd
from bench.replay import CrowdSpec
from bench.routes import route_network
from bench.scenarios import SCENARIO_MAPS, Scenario, make_scenario
from bench.sim import SimConfig, run_episode
from plugin.interfaces import Status, StepResult
from plugin.world.robot import RobotModel

SPEC = SocialForceSpec(num_people=1)
DURATION = 120.0


@lru_cache(maxsize=None)
def _scenario(name: str) -> Scenario:
    return make_scenario(name)


@lru_cache(maxsize=None)
def _crowd(name: str, kind: str, seed: int) -> TrajectoryCrowd:
    return make_crowd(kind, _scenario(name), seed=seed, duration=DURATION)


def _knots(crowd: TrajectoryCrowd) -> np.ndarray:
    """``(M, K, 2)`` positions at the crowd's integration steps."""
    times = np.arange(0.0, DURATION + 1e-9, SPEC.dt)
    return crowd.positions_at(times)[0]


def _encounters(xy: np.ndarray, on: float, off: float) -> int:
    """Pairs coming within ``on`` metres (again only after separating beyond ``off``)."""
    i, j = np.triu_indices(xy.shape[0], 1)
    dist = np.hypot(*(xy[i] - xy[j]).transpose(2, 0, 1))
    armed = np.ones(dist.shape[0], dtype=bool)
    count = 0
    for k in range(dist.shape[1]):
        enter = armed & (dist[:, k] < on)
        count += int(enter.sum())
        armed = (armed & ~enter) | (dist[:, k] > off)
    return count


def test_defaults_are_the_social_force_crowds_and_the_replays_are_kept() -> None:
    assert DEFAULT_CROWDS == ("static", "dynamic1", "dynamic2", "dynamic3")
    for n, size in ((1, 6), (2, 12), (3, 20)):
        assert CROWD_SIZES[f"dynamic{n}"] == CROWD_SIZES[f"replay{n}"] == size
    crowd = _crowd("map1", "dynamic1", 0)
    assert len(crowd) == 6 and crowd.time_span == pytest.approx((0.0, DURATION))
    assert crowd.positions(DURATION).shape == (6, 3) and crowd.positions(DURATION + 0.1).shape == (0, 3)
    assert bench_config_from_mapping({}).crowds == DEFAULT_CROWDS


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_people_keep_clear_of_obstacles(name: str) -> None:
    """A whole dynamic3 crowd: every centre keeps more than a person's radius (0.3 m) from every
    obstacle, at the integration steps and between them (the replayed interpolation)."""
    sc = _scenario(name)
    crowd = _crowd(name, "dynamic3", 0)
    knots = _knots(crowd)
    assert sc.map.distance_m(knots).min() >= SPEC.min_wall_distance - 1e-3
    xy, present = crowd.positions_at(np.arange(0.0, DURATION, 0.025))
    assert present.all()
    assert sc.map.is_free_m(xy, radius=SPEC.person_radius).all()
    # and they do walk: people cross the map
    assert np.hypot(*(knots[:, -1] - knots[:, 0]).T).max() > 3.0


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_people_mostly_avoid_each_other(name: str) -> None:
    """Pairs closer than 0.4 m (discs overlapping by a third) per minute: the replay crowd walks
    through people all the time, the social-force crowd almost never."""
    minutes = DURATION / 60.0
    social = _encounters(_knots(_crowd(name, "dynamic3", 0)), 0.4, 0.6) / minutes
    replay = _encounters(_knots(_crowd(name, "replay3", 0)), 0.4, 0.6) / minutes
    assert replay > 20.0
    assert social <= 0.05 * replay
    touching = _encounters(_knots(_crowd(name, "dynamic3", 0)), 0.6, 0.8) / minutes  # discs touch
    assert touching <= 0.15 * _encounters(_knots(_crowd(name, "replay3", 0)), 0.6, 0.8) / minutes


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_speed_and_acceleration_are_bounded(name: str) -> None:
    """Finite differences of the replayed positions: no instant starts, stops or turns."""
    xy = _knots(_crowd(name, "dynamic3", 0))
    v = np.diff(xy, axis=1) / SPEC.dt
    speed = np.hypot(*v.transpose(2, 0, 1))
    assert speed.max() <= SPEC.max_speed_factor * SPEC.speed_range[1] + 1e-9
    acc = np.hypot(*(np.diff(v, axis=1) / SPEC.dt).transpose(2, 0, 1))
    # the cap holds except where the wall safety had to turn someone harder (rare; still bounded)
    assert (acc > SPEC.max_accel + 1e-6).mean() < 1e-3
    assert acc.max() < 4.0 * SPEC.max_accel
    # people start from rest at t = 0 and need time to reach walking speed
    assert speed[:, 0].max() <= SPEC.max_accel * SPEC.dt + 1e-9
    assert np.median(speed[:, 50:]) > 0.8  # and then walk


def test_desired_speeds_are_those_of_real_walkers() -> None:
    spec = SocialForceSpec(num_people=20)
    speeds = np.concatenate([desired_speeds(spec, seed) for seed in range(60)])
    # the defaults calibrated against recorded walkers (docs/crowds.md): mean 1.5, sd 0.26, clip [0.85, 2.15]
    assert speeds.min() >= 0.85 and speeds.max() <= 2.15
    assert speeds.mean() == pytest.approx(1.5, abs=0.03)
    assert speeds.std() == pytest.approx(0.26, abs=0.04)  # the clip trims the tails a little


def test_crowd_is_deterministic_per_seed_and_differs_between_runs() -> None:
    sc = _scenario("map2")
    a = _knots(_crowd("map2", "dynamic2", 7))
    again = _knots(make_crowd("dynamic2", sc, seed=7, duration=DURATION))
    np.testing.assert_array_equal(a, again)
    seeds = [derive_seed(0, "crowd", "map2", 300, "dynamic2", run) for run in (0, 1)]
    run0 = _knots(make_crowd("dynamic2", sc, seed=seeds[0], duration=DURATION))
    run1 = _knots(make_crowd("dynamic2", sc, seed=seeds[1], duration=DURATION))
    assert np.abs(run0 - run1).max() > 1.0


def test_spec_validation_and_overrides() -> None:
    sc = _scenario("map1")
    with pytest.raises(ValueError, match="unknown SocialForceSpec field.*speed_rnage"):
        make_crowd("dynamic1", sc, speed_rnage=(0.5, 1.0))
    with pytest.raises(ValueError, match="unknown CrowdSpec field.*speed_mean"):
        make_crowd("replay1", sc, speed_mean=1.0)
    for kwargs, field in [
        ({"tau": 0.0}, "tau"),
        ({"dt": 0.5}, "dt"),
        ({"speed_range": (1.0, 0.5)}, "speed_range"),
        ({"pause_range": 1.0}, "pause_range"),
        ({"max_speed_factor": 0.9}, "max_speed_factor"),
        ({"num_anchors": 1}, "num_anchors"),
    ]:
        with pytest.raises(ValueError, match=f"SocialForceSpec.{field}"):
            SocialForceSpec(num_people=1, **kwargs)  # type: ignore[arg-type]
    slow = _knots(
        make_crowd("dynamic1", sc, seed=0, duration=DURATION, speed_mean=0.9, speed_sd=0.0, speed_range=[0.9, 0.9])
    )
    assert np.hypot(*np.diff(slow, axis=1).transpose(2, 0, 1)).max() / SPEC.dt <= 1.3 * 0.9 + 1e-9


def test_reactive_crowd_without_a_robot_is_the_replayed_crowd() -> None:
    sc = _scenario("map3")
    crowd = make_reactive_crowd("dynamic2", sc, seed=5, duration=30.0)
    replay = make_crowd("dynamic2", sc, seed=5, duration=30.0)
    assert isinstance(crowd, ReactiveCrowd) and len(crowd) == 12
    for t in np.arange(0.0, 30.0, 0.37):
        np.testing.assert_allclose(crowd.positions(t), replay.positions(t), atol=1e-9)
    assert crowd.positions(2.0).shape == (12, 3)  # earlier times come from the history
    assert crowd.positions(30.5).shape == (0, 3)
    assert len(make_reactive_crowd("static", sc)) == 0 and make_reactive_crowd("static", sc).positions(1.0).shape == (
        0,
        3,
    )
    with pytest.raises(ValueError, match="replay"):
        make_reactive_crowd("replay2", sc)


def _walked_into(xy: np.ndarray, point: np.ndarray, reach: float) -> int:
    gap = np.hypot(*(xy - point).transpose(2, 0, 1))
    return int(((gap[:, 1:] < reach) & (gap[:, :-1] >= reach)).sum())


def test_reactive_crowd_moves_away_from_a_robot_standing_in_its_path() -> None:
    sc = _scenario("map2")
    duration = 60.0
    times = np.arange(0.0, duration, 0.1)
    blind, _ = make_crowd("dynamic2", sc, seed=3, duration=duration).positions_at(times)
    radius = 0.32
    reach = radius + SPEC.person_radius
    walked_into_blind = walked_into_seen = 0
    for t_on_path in (10.0, 25.0, 40.0):
        point = blind[0, int(round(t_on_path / 0.1))]  # where person 0 walks at that time
        walked_into_blind += _walked_into(blind, point, reach)
        crowd = make_reactive_crowd("dynamic2", sc, seed=3, duration=duration)
        seen = np.empty_like(blind)
        for k, t in enumerate(times):
            crowd.observe_robot(float(t), point, radius)
            seen[:, k] = crowd.positions(float(t))[:, 1:]
        walked_into_seen += _walked_into(seen, point, reach)
        # person 0 now walks around the robot instead of through it
        assert np.hypot(*(seen[0] - point).T).min() > reach - 0.05
    assert walked_into_blind >= 5
    assert walked_into_seen == 0


class _Stand:
    """A planner that never moves the robot."""

    def reset(self, start_pose: np.ndarray, goal_xy: np.ndarray) -> Status:
        return Status.RUNNING

    def step(self, now: float, robot_pose: np.ndarray, pedestrians: np.ndarray) -> StepResult:
        return StepResult(Status.RUNNING, (0.0, 0.0), np.zeros((0, 3)), np.zeros(0))


def test_the_simulator_shows_the_robot_to_a_reactive_crowd() -> None:
    """run_episode reports the robot to a crowd that has observe_robot: standing on person 0's
    path, the robot is walked into by the blind crowd and not by the reactive one."""
    sc = _scenario("map2")
    robot = RobotModel()
    duration = 40.0
    blind = make_crowd("dynamic2", sc, seed=3, duration=duration)
    t_hit = 12.0
    xy = blind.positions(t_hit)[0, 1:]
    pose = np.array([xy[0], xy[1], 0.0])
    cfg = SimConfig(dt=0.2, max_time=duration - 1.0)
    goal = np.array([xy[0] + 5.0, xy[1]])
    hit = run_episode(_Stand(), sc.map, robot, blind, pose, goal, cfg)
    assert hit.outcome.value == "collision_pedestrian"
    seen = make_reactive_crowd("dynamic2", sc, seed=3, duration=duration)
    calls: list[float] = []
    observe = seen.observe_robot

    def spy(t: float, where: np.ndarray, radius: float) -> None:
        calls.append(t)
        assert np.allclose(where, pose[:2]) and radius == robot.radius
        observe(t, where, radius)

    seen.observe_robot = spy  # type: ignore[method-assign]
    safe = run_episode(_Stand(), sc.map, robot, seen, pose, goal, cfg)
    assert safe.outcome.value == "timeout", safe.message
    assert len(calls) == int(math.ceil(cfg.max_time / cfg.dt - 1e-9)) and calls == sorted(calls)


# ---------------------------------------------------------------------- replay crowds unchanged


def _legacy_synthetic_crowd(sc: Scenario, num_people: int, seed: int) -> TrajectoryCrowd:
    """The code path of ``make_crowd('dynamicN', ...)`` before the social force model (commit
    a46d884 / 5a8a7f4), copied verbatim apart from the names: the reference for ``replayN``."""
    spec = CrowdSpec(num_people=num_people)
    network = route_network(sc.map, spec, np.stack([sc.start_pose[:2], sc.goal_xy]))
    count = network.anchors.shape[0]
    tracks = []
    for person in range(spec.num_people):
        rng = np.random.default_rng([int(seed), 1, person])
        speed = float(rng.uniform(*spec.speed_range))
        here = int(rng.integers(count))
        times = [0.0]
        points = [network.anchors[here]]
        t = 0.0
        while t < spec.duration:
            nxt = int(rng.integers(count - 1))
            nxt += nxt >= here
            path = network.route(here, nxt)
            leg_times = t + np.cumsum(np.hypot(*np.diff(path, axis=0).T)) / speed
            times.extend(leg_times.tolist())
            points.extend(path[1:])
            t = float(leg_times[-1]) if leg_times.size else t
            pause = float(rng.uniform(*spec.pause_range))
            if pause > 0:
                t += pause
                times.append(t)
                points.append(path[-1])
            here = nxt
        tt, xy = np.array(times), np.array(points)
        k = int(np.searchsorted(tt, spec.duration, side="right"))
        if k < tt.size:
            t0, t1 = tt[k - 1], tt[k]
            f = 0.0 if t1 == t0 else (spec.duration - t0) / (t1 - t0)
            last = xy[k - 1] + f * (xy[k] - xy[k - 1])
            tt, xy = np.append(tt[:k], spec.duration), np.vstack([xy[:k], last])
        tracks.append((tt, xy))
    return TrajectoryCrowd(np.arange(spec.num_people), tracks)


@pytest.mark.parametrize("name", SCENARIO_MAPS)
def test_replay_crowds_are_bit_identical_to_the_old_dynamic_crowds(name: str) -> None:
    sc = _scenario(name)
    for n, size in ((1, 6), (2, 12), (3, 20)):
        for seed in (0, derive_seed(0, "crowd", name, 300, f"dynamic{n}", 4)):
            new = make_crowd(f"replay{n}", sc, seed=seed).tracks()
            old = _legacy_synthetic_crowd(sc, size, seed).tracks()
            assert len(new) == len(old) == size
            for (t_new, xy_new), (t_old, xy_old) in zip(new, old):
                np.testing.assert_array_equal(t_new, t_old)
                np.testing.assert_array_equal(xy_new, xy_old)


# ---------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    ("crowd", "message"),
    [
        (
            {"kind": "builtin", "name": "dynamic2", "react_to_robot": "yes"},
            "crowd_configs.c.react_to_robot must be true or false",
        ),
        (
            {"kind": "builtin", "name": "replay2", "react_to_robot": True},
            "crowd_configs.c.react_to_robot needs a social-force crowd",
        ),
        ({"kind": "builtin", "name": "dynamic2", "reactive": True}, "crowd_configs.c has unknown key(s) ['reactive']"),
        (
            {"kind": "builtin", "name": "dynamic2", "spec": {"speed": 1.0}},
            "crowd_configs.c.spec has unknown SocialForceSpec field(s) ['speed']",
        ),
        (
            {"kind": "builtin", "name": "replay2", "spec": {"speed_mean": 1.0}},
            "crowd_configs.c.spec has unknown CrowdSpec field(s)",
        ),
        ({"kind": "file", "path": "x.txt", "axes": ["x", "x"]}, "crowd_configs.c.axes"),
        ({"kind": "file", "path": "x.txt", "loop": "no"}, "crowd_configs.c.loop must be true or false"),
        ({"kind": "file", "path": "x.txt", "run_offset_s": -1.0}, "crowd_configs.c.run_offset_s must be"),
        ({"kind": "file", "path": "x.txt", "offest": [0, 0]}, "crowd_configs.c has unknown key(s) ['offest']"),
    ],
)
def test_crowd_config_errors_name_the_field(crowd: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError) as info:
        bench_config_from_mapping({"crowds": ["c"], "crowd_configs": {"c": crowd}})
    assert message in str(info.value) and "\n" not in str(info.value)


def test_reactive_config_is_accepted() -> None:
    cfg = bench_config_from_mapping(
        {"crowds": ["c"], "crowd_configs": {"c": {"kind": "builtin", "name": "dynamic1", "react_to_robot": True}}}
    )
    assert cfg.crowd_spec("c")["react_to_robot"] is True
