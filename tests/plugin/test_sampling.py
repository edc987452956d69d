"""Samplers: uniform free-space, goal bias, region jitter, adaptive bias, neural guide, stand-in heuristic."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from plugin.interfaces import GuideIntrospection, HeuristicStats, PositionSampler, RegionHeuristic, RegionResult
from plugin.world.occupancy import OccupancyMap
from plugin.world.geodesic import cost_to_go, descend
from plugin.guidance.neural import AdaptiveBias, AdaptiveNeuralGuide, NeuralGuide, polyline_distance
from plugin.guidance.samplers import GoalBiasSampler, RegionSampler, UniformSampler
from plugin.guidance.standin import ShortestPathHeuristic

RES = 0.05


def _wall_map() -> OccupancyMap:
    free = np.ones((80, 80), dtype=bool)
    free[10:80, 38:42] = False  # wall from the bottom up to y = 3.5 m, x in [1.9, 2.1]
    return OccupancyMap(free, resolution=RES)


def test_uniform_samples_have_clearance() -> None:
    m = _wall_map()
    s = UniformSampler(m, radius=0.3)
    rng = np.random.default_rng(0)
    pts = np.array([s.sample(rng) for _ in range(2000)])
    # cell centres have clearance >= 0.3, the in-cell offset moves at most half a diagonal
    assert (m.distance_m(pts) >= 0.3 - RES / np.sqrt(2) - 1e-9).all()
    assert pts[:, 0].min() < 1.0 and pts[:, 0].max() > 3.0  # both sides of the wall
    with pytest.raises(ValueError, match="clearance"):
        UniformSampler(m, radius=10.0)


def test_goal_bias_frequency() -> None:
    m = _wall_map()
    goal = np.array([3.5, 3.5])
    s = GoalBiasSampler(UniformSampler(m), goal, goal_bias=0.3)
    rng = np.random.default_rng(1)
    hits = np.mean([np.array_equal(s.sample(rng), goal) for _ in range(4000)])
    assert abs(hits - 0.3) < 0.03
    with pytest.raises(ValueError, match="goal_bias"):
        GoalBiasSampler(UniformSampler(m), goal, 1.5)


def test_region_sampler_jitter() -> None:
    pts = np.array([[1.0, 1.0], [2.0, 2.0]])
    s = RegionSampler(pts, jitter=0.05)
    rng = np.random.default_rng(2)
    draws = np.array([s.sample(rng) for _ in range(2000)])
    d = np.min(np.linalg.norm(draws[:, None] - pts[None], axis=2), axis=1)
    assert d.max() < 0.3 and 0.04 < np.std(draws - np.round(draws)) < 0.07
    with pytest.raises(ValueError, match="points"):
        RegionSampler(np.zeros((0, 2)), 0.1)


def test_adaptive_bias_decays_after_patience_with_floor_and_resets() -> None:
    b = AdaptiveBias(decay=0.5, floor=0.2, patience=2)
    assert b.bias == 1.0
    assert b.record_growth(False) == 1.0 and b.record_growth(False) == 1.0  # within patience
    assert b.record_growth(False) == 0.5
    assert b.record_growth(False) == 0.25
    assert b.record_growth(False) == 0.2  # floor
    assert b.record_growth(False) == 0.2
    assert b.record_growth(True) == 0.2 and b.stall == 0  # progress stops decay, keeps the value
    b.reset()
    assert b.bias == 1.0 and b.resets == 1
    for bad in (
        dict(decay=0.0, floor=0.1, patience=1),
        dict(decay=0.5, floor=1.5, patience=1),
        dict(decay=0.5, floor=0.1, patience=-1),
    ):
        with pytest.raises(ValueError):
            AdaptiveBias(**bad)


class _ScriptedHeuristic:
    """A RegionHeuristic returning fixed regions; records its calls."""

    def __init__(self) -> None:
        self.requests: list[np.ndarray] = []
        self._pending: RegionResult | None = None

    def _result(self, from_xy: np.ndarray, goal: np.ndarray) -> RegionResult:
        wps = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], goal])
        return RegionResult(np.array([[from_xy[0], 0.0], [3.0, 0.0]]), wps, True, 1, from_xy, goal)

    def infer(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> RegionResult:
        return self._result(np.asarray(from_xy), np.asarray(goal_xy))

    def request(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> None:
        self.requests.append(np.asarray(from_xy).copy())
        self._pending = self._result(np.asarray(from_xy), np.asarray(goal_xy))

    def poll(self) -> RegionResult | None:
        out, self._pending = self._pending, None
        return out

    def close(self) -> None:
        pass


def _guide(adaptive: bool, **kwargs: Any) -> tuple[Any, _ScriptedHeuristic]:
    h = _ScriptedHeuristic()
    assert isinstance(h, RegionHeuristic)
    uniform, goal = UniformSampler(_wall_map()), np.array([4.0, 0.0])
    g: NeuralGuide
    if adaptive:
        g = AdaptiveNeuralGuide(
            h, uniform, goal, jitter=0.0, decay=0.5, floor=0.1, patience=1, delta=0.3, waypoint_radius=0.2, **kwargs
        )
    else:
        g = NeuralGuide(h, uniform, goal, jitter=0.0, bias=0.5)
    g.start(np.array([0.0, 0.0]))
    return g, h


def test_neural_guide_bias_decays_without_progress_and_progress_stops_it() -> None:
    g, _ = _guide(adaptive=True)
    assert g.bias == 1.0 and g.inference_count == 1
    g.record_growth(None)  # stall 1 (within patience)
    g.record_growth(np.array([0.0, 3.0]))  # far from every waypoint: stall 2 -> decay
    assert g.bias == 0.5
    g.record_growth(np.array([1.05, 0.0]))  # reaches waypoint 0: progress
    assert g.frontier == 0 and g.bias == 0.5 and g.bias_state.stall == 0
    g.record_growth(np.array([1.0, 0.1]))  # same waypoint again: no new progress
    g.record_growth(None)
    assert g.bias == 0.25
    g.record_growth(np.array([3.0, 0.1]))  # jumps to waypoint 2
    assert g.frontier == 2
    assert list(g.bias_history) == [1.0, 0.5, 0.5, 0.5, 0.25, 0.25]


def test_with_a_window_a_reached_waypoint_resets_the_bias_and_getting_closer_is_progress() -> None:
    g, _ = _guide(adaptive=True, window=2)
    g.update_frontier(np.array([[0.0, 0.0]]))  # the root at the origin, 1 m from waypoint 0
    assert g.bias == 1.0 and g.inference_count == 1
    g.record_growth(None)  # stall 1 (within patience)
    g.record_growth(np.array([0.0, 3.0]))  # farther from waypoint 0 than the root: stall 2 -> decay
    assert g.bias == 0.5
    g.record_growth(np.array([1.05, 0.0]))  # reaches waypoint 0: the bias is back at 1
    assert g.frontier == 0 and g.bias == 1.0 and g.bias_state.stall == 0
    g.record_growth(np.array([1.0, 0.1]))  # 1.005 m from waypoint 1, the best so far 0.95: a stall
    g.record_growth(None)
    assert g.bias == 0.5
    g.record_growth(np.array([1.5, 0.0]))  # closer to waypoint 1 than any node before: progress
    assert g.bias == 0.5 and g.bias_state.stall == 0
    g.record_growth(np.array([3.0, 0.1]))  # jumps to waypoint 2
    assert g.frontier == 2 and g.bias == 1.0
    assert list(g.bias_history) == [1.0, 0.5, 1.0, 1.0, 0.5, 0.5, 1.0]


def test_neural_guide_samples_the_region_ahead_of_the_tree() -> None:
    g, _ = _guide(adaptive=True, window=1)  # region (0, 0) and (3, 0); waypoints 1, 2, 3 m and the goal 4 m
    rng = np.random.default_rng(4)
    g.update_frontier(np.array([[0.0, 0.0]]))  # no waypoint reached: the points nearest waypoint 0
    assert {tuple(g.sample(rng)) for _ in range(50)} == {(0.0, 0.0)}
    assert g.for_root_tree  # a sample ahead of the tree is for the root tree alone
    g.update_frontier(np.array([[0.0, 0.0], [2.0, 0.1]]))  # waypoint 1 reached: the points at waypoint 2
    assert g.frontier == 1 and {tuple(g.sample(rng)) for _ in range(50)} == {(3.0, 0.0)}
    g.update_frontier(np.array([[0.0, 0.0], [3.0, 0.1]]))  # the goal in the window, no region point beside it
    assert {tuple(g.sample(rng)) for _ in range(50)} == {(4.0, 0.0)} and g.for_root_tree
    g.bias_state.bias = 0.0
    g.sample(rng)
    assert not g.for_root_tree  # a uniform sample
    with pytest.raises(ValueError, match="window"):
        _guide(adaptive=True, window=-1)


class _GoalRegionHeuristic(_ScriptedHeuristic):
    """The scripted region with one more point beside the goal (4 m)."""

    def _result(self, from_xy: np.ndarray, goal: np.ndarray) -> RegionResult:
        res = super()._result(from_xy, goal)
        return RegionResult(np.vstack([res.region, [[3.9, 0.0]]]), res.waypoints, True, 1, from_xy, goal)


def test_the_goal_and_its_points_are_sampled_until_the_goal_region_is_reached() -> None:
    h, uniform, goal = _GoalRegionHeuristic(), UniformSampler(_wall_map()), np.array([4.0, 0.0])
    g = AdaptiveNeuralGuide(
        h, uniform, goal, jitter=0.0, decay=0.5, floor=0.1, patience=1, delta=0.3, waypoint_radius=0.2, window=1
    )
    g.start(np.array([0.0, 0.0]))
    rng = np.random.default_rng(6)
    g.update_frontier(np.array([[0.0, 0.0], [3.0, 0.1]]))  # waypoint 2 reached: the goal is next
    draws = [tuple(g.sample(rng)) for _ in range(400)]
    assert g.frontier == 2 and set(draws) == {(3.9, 0.0), (4.0, 0.0)}  # its region point and the goal itself
    assert 150 < draws.count((4.0, 0.0)) < 250  # half and half
    # within waypoint_radius of the goal, but not yet in a planner's goal region: the same
    g.update_frontier(np.array([[0.0, 0.0], [3.0, 0.1], [3.85, 0.0]]))
    assert g.frontier == 3 and {tuple(g.sample(rng)) for _ in range(50)} == {(3.9, 0.0), (4.0, 0.0)}
    assert g.for_root_tree


def test_with_people_predicted_the_window_is_off() -> None:
    g, _ = _guide(adaptive=True, window=1)
    g.people = 3  # the planner's prediction holds people: the paper's sampling and progress
    rng = np.random.default_rng(5)
    g.update_frontier(np.array([[0.0, 0.0]]))
    assert not g.focused and g.ahead_sampler() is None
    assert {tuple(g.sample(rng)) for _ in range(200)} == {(0.0, 0.0), (3.0, 0.0)} and not g.for_root_tree
    g.bias_state.bias = 0.5
    g.record_growth(np.array([1.05, 0.0]))  # reaches waypoint 0: progress, but the bias stays
    assert g.frontier == 0 and g.bias == 0.5


def test_neural_guide_samples_the_region_with_probability_bias() -> None:
    g, _ = _guide(adaptive=True)
    rng = np.random.default_rng(3)
    region = {(0.0, 0.0), (3.0, 0.0)}
    inside = np.mean([tuple(g.sample(rng)) in region for _ in range(500)])
    assert inside == 1.0  # bias 1: greedy region sampling
    g.bias_state.bias = 0.3
    inside = np.mean([tuple(g.sample(rng)) in region for _ in range(3000)])
    assert abs(inside - 0.3) < 0.04


def test_neural_guide_reinference_near_a_waypoint_and_swap_at_poll() -> None:
    g, h = _guide(adaptive=True)
    g.bias_state.bias = 0.2
    assert not g.observe_robot(np.array([0.5, 0.0]))  # 0.5 m from waypoint 0: nothing
    assert g.observe_robot(np.array([0.8, 0.0]))  # within delta of waypoint 0
    assert g.bias == 1.0 and g.inference_count == 2 and g.pending
    np.testing.assert_allclose(h.requests[-1], [0.8, 0.0])
    assert not g.observe_robot(np.array([0.85, 0.0]))  # swaps the new region in, no re-trigger
    assert not g.pending
    np.testing.assert_allclose(g.region.points, [[0.8, 0.0], [3.0, 0.0]])
    assert not g.observe_robot(np.array([3.95, 0.0]))  # near the goal waypoint only: no request


def test_polyline_distance() -> None:
    line = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert polyline_distance(line, np.array([1.0, 0.5])) == pytest.approx(0.5)
    assert polyline_distance(line, np.array([3.0, 1.0])) == pytest.approx(1.0)  # beside the 2nd segment
    assert polyline_distance(line, np.array([-3.0, -4.0])) == pytest.approx(5.0)  # past an end
    assert polyline_distance(line[:1], np.array([3.0, 4.0])) == pytest.approx(5.0)  # a single vertex
    assert polyline_distance(np.array([[1.0, 1.0], [1.0, 1.0]]), np.array([1.0, 2.0])) == pytest.approx(1.0)


def test_neural_guide_reinfers_when_the_robot_strays_from_the_waypoint_path() -> None:
    g, h = _guide(adaptive=True, stray_radius=0.5)
    g.bias_state.bias = 0.2
    assert not g.observe_robot(np.array([1.5, 0.45]))  # beside the path, within stray_radius
    assert g.observe_robot(np.array([1.5, 0.6]))  # a detour: re-infer from there
    assert g.bias == 1.0 and g.stray_requests == 1 and g.pending
    np.testing.assert_allclose(h.requests[-1], [1.5, 0.6])
    # the new path starts at the query point, so the robot is on it again: no second request
    assert not g.observe_robot(np.array([1.5, 0.6])) and g.stray_requests == 1
    g2, h2 = _guide(adaptive=True)  # default stray_radius inf: only delta triggers
    assert not g2.observe_robot(np.array([1.5, 3.0])) and h2.requests == []


def test_neural_guide_does_not_decay_once_the_waypoints_within_reach_are_reached() -> None:
    g, _ = _guide(adaptive=True, reach=1.5)
    g.update_frontier(np.array([[0.0, 0.0]]))  # root at the origin: waypoint 0 (1 m) within reach
    assert g.reachable == 0
    g.record_growth(np.array([1.05, 0.0]))  # reaches it
    for _ in range(5):
        g.record_growth(None)  # nothing within reach is left: no stall
    assert g.bias == 1.0 and g.bias_state.stall == 0
    g.update_frontier(np.array([[1.0, 0.0], [1.05, 0.0]]))  # root moved on: waypoints 0-1 within reach
    assert g.reachable == 1 and g.frontier == 0
    g.record_growth(None)
    g.record_growth(None)
    assert g.bias == 0.5  # waypoint 1 is reachable but not reached: stalls count again


def test_fixed_guide_never_adapts() -> None:
    g, h = _guide(adaptive=False)
    for _ in range(10):
        g.record_growth(None)
    assert g.bias == 0.5 and len(g.bias_history) == 0
    assert not g.begin_cycle(np.array([1.0, 0.0]), np.zeros((1, 2))) and h.requests == [] and g.inference_count == 1


def test_cost_to_go_is_octile_without_corner_cutting() -> None:
    free = np.ones((5, 5), dtype=bool)
    free[1:4, 2] = False
    cost = cost_to_go(free, (4, 2))
    assert cost[2, 4] == 0.0
    # around the wall's end: 4 straight + 2 diagonal moves; with corner cutting it would be 4 sqrt 2
    assert cost[2, 0] == pytest.approx(4 + 2 * np.sqrt(2))
    assert np.isinf(cost_to_go(np.pad(free[:, :2], ((0, 0), (0, 1))), (0, 0))[0, 2])
    path = descend(cost, (0, 2))
    assert tuple(path[0]) == (0, 2) and tuple(path[-1]) == (4, 2)
    assert all(free[y, x] for x, y in path)
    steps = np.abs(np.diff(path, axis=0))
    assert steps.max() == 1


def test_cost_to_go_memo_matches_a_fresh_search_and_is_read_only() -> None:
    free = np.ones((30, 40), dtype=bool)
    free[5:25, 20] = False
    first = cost_to_go(free, (2, 2))
    again = cost_to_go(free.copy(), (2, 2))  # an equal mask hits the memo
    assert again is first and not first.flags.writeable
    other = free.copy()
    other[5:25, 20] = True  # the wall removed: a different mask, a new search
    assert cost_to_go(other, (2, 2))[15, 30] < first[15, 30]
    assert cost_to_go(free, (3, 2))[2, 2] == 1.0  # another goal, another search


def test_standin_region_waypoints_and_async_contract() -> None:
    m = _wall_map()
    h = ShortestPathHeuristic(m, robot_radius=0.2, band_m=0.3, waypoint_spacing_m=0.5)
    assert isinstance(h, RegionHeuristic)
    start, goal = np.array([1.0, 1.0]), np.array([3.0, 1.0])
    res = h.infer(start, goal)
    assert res.connected
    np.testing.assert_allclose(res.waypoints[-1], goal)
    # the path goes over the wall's top (y >= 3.5 + radius)
    assert res.waypoints[:, 1].max() > 3.6
    assert (m.distance_m(res.region) > 0).all()
    d = np.min(np.linalg.norm(res.region[:, None] - res.waypoints[None], axis=2), axis=1)
    assert d.max() < 0.5 + 0.3 + RES * 2  # spacing + band (+ cell rounding)
    assert h.poll() is None
    h.request(np.array([1.0, 2.0]), goal)
    out = h.poll()
    assert out is not None and np.allclose(out.from_xy, [1.0, 2.0]) and h.poll() is None
    h.close()
    with pytest.raises(RuntimeError):
        h.infer(start, goal)


def test_sampler_protocol_is_narrow_and_introspection_optional() -> None:
    """The slot needs ``sample`` and the three hooks; a guide's introspection is a protocol of its
    own (the planner reads it only from a sampler that implements it)."""
    m = _wall_map()
    for s in (UniformSampler(m), GoalBiasSampler(UniformSampler(m), np.array([1.0, 1.0]), 0.5)):
        assert isinstance(s, PositionSampler) and not isinstance(s, GuideIntrospection)
    for adaptive in (False, True):
        g, h = _guide(adaptive)
        assert isinstance(g, PositionSampler) and isinstance(g, GuideIntrospection)
        assert not isinstance(h, HeuristicStats)
    heuristic = ShortestPathHeuristic(m, robot_radius=0.2)
    assert isinstance(heuristic, HeuristicStats)
    heuristic.infer(np.array([0.5, 0.5]), np.array([3.5, 0.5]))
    assert heuristic.stats() == {"network_passes": 1.0}


def test_a_long_stall_without_people_reinfers_from_the_robot() -> None:
    g, h = _guide(adaptive=True, window=2, stall_reinfer=3)
    g.observe_robot(np.array([0.0, 0.0]))  # the robot at the origin, nothing triggered
    g.update_frontier(np.array([[0.0, 0.0]]))
    for _ in range(2):
        g.record_growth(None)
    assert h.requests == [] and g.stall_requests == 0
    g.record_growth(None)  # the third iteration without progress: netInfer again from the robot
    assert g.stall_requests == 1 and g.pending and g.bias == 1.0 and g.bias_state.stall == 0
    np.testing.assert_allclose(h.requests[-1], [0.0, 0.0])
    for _ in range(5):
        g.record_growth(None)  # a request is pending: no second one
    assert g.stall_requests == 1
    assert not g.observe_robot(np.array([0.0, 0.0])) and not g.pending  # the new region swaps in
    with pytest.raises(ValueError, match="stall_reinfer"):
        _guide(adaptive=True, stall_reinfer=-1)


def test_with_people_predicted_or_without_a_window_a_stall_does_not_reinfer() -> None:
    for people, window in ((2, 2), (0, 0)):
        g, h = _guide(adaptive=True, window=window, stall_reinfer=3)
        g.people = people
        g.observe_robot(np.array([0.0, 0.0]))
        for _ in range(10):
            g.record_growth(None)
        assert h.requests == [] and g.stall_requests == 0
