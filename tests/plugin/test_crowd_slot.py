"""The planner's crowd slot: any object with the CrowdPredictor members is used as given."""

from __future__ import annotations

import numpy as np
import pytest

from plugin import make_planner
from plugin.interfaces import CrowdPredictor, Status
from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.occupancy import OccupancyMap


class WallOfPeople:
    """A predictor that (wrongly) expects a row of people standing across x = 2 m for ever."""

    radius = 0.3

    def __init__(self) -> None:
        self.updates = 0

    def reset(self) -> None:
        self.updates = 0

    def update(self, now: float, pedestrians: np.ndarray) -> None:
        self.updates += 1

    def predict(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ys = np.arange(0.0, 3.01, 0.3)
        means = np.repeat(np.column_stack([np.full(ys.size, 2.0), ys])[:, None, :], len(times), axis=1)
        return means, np.full((ys.size, len(times)), 0.05)


def test_a_predictor_of_ones_own_is_used_by_every_planner() -> None:
    m = OccupancyMap(np.ones((60, 80), bool), 0.05)  # 4 x 3 m, open
    start, goal = np.array([0.5, 1.5, 0.0]), np.array([3.5, 1.5])
    for name in ("risk_rrt", "multi_risk_rrt"):
        own = WallOfPeople()
        assert isinstance(own, CrowdPredictor)
        planner = make_planner(name, m, crowd=own, rng=0)
        assert planner.crowd is own and planner.reset(start, goal) is Status.RUNNING
        for k in range(10):
            res = planner.step(0.2 * k, start, np.zeros((0, 3)))
            # nobody is observed, yet the planner believes its predictor: no branch crosses x = 2 m
            assert res.trajectory.shape[0] == 0 or res.trajectory[:, 0].max() < 2.0 - 0.3
        assert own.updates == 10
        plain = make_planner(name, m, rng=0)
        assert isinstance(plain.crowd, CrowdTracker)


def test_crowd_and_crowd_config_exclude_each_other() -> None:
    m = OccupancyMap(np.ones((20, 20), bool), 0.05)
    with pytest.raises(ValueError, match="not both"):
        make_planner("risk_rrt", m, crowd=WallOfPeople(), crowd_config=CrowdConfig(), rng=0)
    with pytest.raises(TypeError, match="CrowdPredictor"):
        make_planner("risk_rrt", m, crowd=object(), rng=0)  # type: ignore[arg-type]


def test_thousands_of_people_off_the_map_and_out_of_reach_cost_nothing() -> None:
    m = OccupancyMap(np.ones((60, 80), bool), 0.05)  # 4 x 3 m
    planner = make_planner("risk_rrt", m, rng=0)
    start = np.array([0.5, 1.5, 0.0])
    planner.reset(start, np.array([3.5, 1.5]))
    rng = np.random.default_rng(0)
    far = np.column_stack([np.arange(10000.0), rng.uniform(100.0, 200.0, 10000), rng.uniform(-50.0, 50.0, 10000)])
    near_off_map = np.array([[20000.0, -1.0, 1.5]])  # off the map but within reach: kept
    on_map = np.array([[20001.0, 2.0, 2.5]])
    planner.step(0.0, start, np.vstack([far, near_off_map, on_map]))
    assert isinstance(planner.crowd, CrowdTracker)
    assert sorted(planner.crowd.ids.tolist()) == [20000, 20001]
