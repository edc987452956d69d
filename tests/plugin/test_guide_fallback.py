"""Issue 12 item 4: never worse than no network (a heuristic that does not connect -> uniform)."""

from __future__ import annotations

import numpy as np
import pytest

from plugin import make_planner
from plugin.guidance.neural import AdaptiveNeuralGuide, NeuralGuide
from plugin.guidance.samplers import UniformSampler
from plugin.interfaces import RegionResult, Status
from plugin.world.occupancy import OccupancyMap


class Scripted:
    """A RegionHeuristic that returns a region in one corner of the map and ``connected``."""

    def __init__(self, connected: bool, reason: str = "netInfer passes exhausted (5 of 5)") -> None:
        self.connected, self.reason = connected, reason
        self.calls = 0
        self._ready: RegionResult | None = None

    def infer(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> RegionResult:
        self.calls += 1
        region = np.full((50, 2), 0.3)  # a corner far from start and goal
        wps = np.vstack([region[:1], goal_xy[None]]) if self.connected else goal_xy[None].copy()
        return RegionResult(
            region, wps, self.connected, 5, from_xy.copy(), goal_xy.copy(), reason="" if self.connected else self.reason
        )

    def request(self, from_xy: np.ndarray, goal_xy: np.ndarray) -> None:
        self._ready = self.infer(from_xy, goal_xy)

    def poll(self) -> RegionResult | None:
        res, self._ready = self._ready, None
        return res

    def close(self) -> None:
        pass


def open_map() -> OccupancyMap:
    return OccupancyMap(np.ones((60, 60), bool))


@pytest.mark.parametrize("cls", [NeuralGuide, AdaptiveNeuralGuide])
def test_a_disconnected_result_means_uniform_samples(cls: type) -> None:
    m = open_map()
    uniform = UniformSampler(m)
    kw = (
        dict(decay=0.9, floor=0.1, patience=5, delta=0.3, waypoint_radius=0.3)
        if cls is AdaptiveNeuralGuide
        else dict(bias=0.9)
    )
    for connected in (False, True):
        guide = cls(Scripted(connected), uniform, np.array([3.0, 3.0]), 0.0, **kw)
        assert guide.guide_state is None
        guide.start(np.array([0.5, 3.0]))
        rng = np.random.default_rng(0)
        xy = np.array([guide.sample(rng) for _ in range(400)])
        on_region = np.mean(np.all(xy == 0.3, axis=1))
        if connected:
            assert guide.guide_state == "network" and guide.bias > 0 and on_region > 0.5
        else:
            assert guide.guide_state == "fallback:netInfer passes exhausted (5 of 5)"
            assert guide.bias == 0 and guide.region_points is None and on_region == 0


@pytest.mark.parametrize("name", ["namr_rrt", "nmr_rrt"])
def test_planner_reports_the_fallback_in_info(name: str) -> None:
    m = open_map()
    planner = make_planner(
        name,
        m,
        heuristic=Scripted(False, "start and goal are in different components at the network's input size"),
        rng=0,
    )
    assert planner.reset(np.array([0.5, 1.5, 0.0]), np.array([2.8, 1.5])) is Status.RUNNING
    res = planner.step(0.0, np.array([0.5, 1.5, 0.0]), np.zeros((0, 3)))
    assert res.info.guide == "fallback:start and goal are in different components at the network's input size"
    assert res.info.bias == 0
    ok = make_planner(name, m, heuristic=Scripted(True), rng=0)
    ok.reset(np.array([0.5, 1.5, 0.0]), np.array([2.8, 1.5]))
    assert ok.step(0.0, np.array([0.5, 1.5, 0.0]), np.zeros((0, 3))).info.guide == "network"
    plain = make_planner("risk_rrt", m, rng=0)
    plain.reset(np.array([0.5, 1.5, 0.0]), np.array([2.8, 1.5]))
    assert plain.step(0.0, np.array([0.5, 1.5, 0.0]), np.zeros((0, 3))).info.guide is None
