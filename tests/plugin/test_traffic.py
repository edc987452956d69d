"""TrafficMap: person-seconds per cell, forgetting with the half-life, density in people per m^2."""

from __future__ import annotations

import numpy as np
import pytest

from plugin.world.traffic import TrafficMap


def test_density_is_people_per_square_metre_where_they_walk() -> None:
    tm = TrafficMap((0.0, 10.0, 0.0, 10.0), cell_m=1.0, half_life_s=1e9)
    for k in range(11):  # one person standing in cell (2, 3) for 10 s, observed at 1 Hz
        tm.update(float(k), np.array([[2.5, 3.5]]))
    d = tm.density(np.array([[2.5, 3.5], [3.5, 3.5], [8.5, 8.5], [-1.0, 0.0]]))
    # one person always in one of the 9 cells around the query: 1 / 9 people per m^2
    assert d[0] == pytest.approx(1 / 9) and d[1] == pytest.approx(1 / 9)
    assert d[2] == 0.0 and d[3] == 0.0


def test_old_observations_fade_with_the_half_life() -> None:
    tm = TrafficMap((0.0, 10.0, 0.0, 10.0), cell_m=1.0, half_life_s=5.0)
    tm.update(0.0, np.zeros((0, 2)))
    for k in range(1, 11):
        tm.update(float(k), np.array([[1.5, 1.5]]))  # 10 s at (1, 1)
    for k in range(11, 21):
        tm.update(float(k), np.array([[7.5, 7.5]]))  # then 10 s at (7, 7)
    early, late = tm.density(np.array([[1.5, 1.5], [7.5, 7.5]]))
    assert late > 3 * early > 0  # two half-lives later the first place counts a quarter
    tm.reset()
    assert tm.density(np.array([[7.5, 7.5]]))[0] == 0.0


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="cell_m"):
        TrafficMap((0, 0, 1, 1), cell_m=0.0)
    with pytest.raises(ValueError, match="half_life_s"):
        TrafficMap((0, 0, 1, 1), half_life_s=float("nan"))


def test_covers_an_occupancy_map_by_its_bounds() -> None:
    from plugin.world.occupancy import OccupancyMap

    grid = np.ones((40, 60), dtype=bool)  # 6 m wide, 4 m high at 0.1 m
    occ = OccupancyMap(grid, resolution=0.1, origin=(-1.0, 2.0))
    tm = TrafficMap(occ.bounds_m, cell_m=0.5)
    assert tm.shape == (8, 12)
    tm.update(0.0, np.array([[4.9, 5.9]]))
    tm.update(1.0, np.array([[4.9, 5.9]]))  # the far corner of the map
    assert tm.density(np.array([[4.9, 5.9]]))[0] > 0


def test_planner_cost_rises_on_the_lane_people_use() -> None:
    """With ``w_traffic`` the planner learns the lane from its observations and charges branches
    through it; with the default 0 the map stays empty (no cost, no work)."""
    import plugin
    from plugin.interfaces import Status
    from plugin.world.occupancy import OccupancyMap

    occ = OccupancyMap(np.ones((80, 80), dtype=bool), resolution=0.1)  # 8 m x 8 m, open
    pose = np.array([1.0, 4.0, 0.0])
    for w in (0.0, 50.0):
        planner = plugin.make_planner("risk_rrt", occ, rng=0, config={"w_traffic": w})
        assert planner.reset(pose, np.array([7.0, 4.0])) is Status.RUNNING
        for k in range(10):  # a person walks along the lane x = 3 m
            planner.step(0.2 * k, pose, np.array([[1, 3.0, 1.0 + 0.6 * k]]))
        on_lane, off_lane = planner.traffic.density(np.array([[3.0, 3.0], [1.0, 3.0]]))
        if w == 0:
            assert on_lane == 0.0
            continue
        assert on_lane > 0.0 and off_lane == 0.0
        cost = planner._traffic_cost()
        xy = planner.tree.states[:, :2]
        assert cost[np.abs(xy[:, 0] - 1.0) < 0.3].max(initial=0.0) == 0.0  # near the start: no one walked there
        assert cost.max() > 0.0
