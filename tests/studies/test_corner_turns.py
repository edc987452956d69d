"""studies.corner_turns finds a walker's turn round a block's corner and measures both predictions."""

from __future__ import annotations

import numpy as np
import pytest

from plugin.world.occupancy import OccupancyMap
from studies.corner_turns import _predictors, _summary, predictions, robot_wall_distance, sharpest_turn


class _RoundTheCorner:
    """One person (id 4) walking +x at 1.2 m/s 0.4 m above a block's top face (y = 5.4), then,
    from x = 5.4 on (t = 2 s), down its right face: a 90 degree turn beside the corner (5, 5)."""

    def positions(self, t: float) -> np.ndarray:
        s = 1.2 * t  # metres walked from (3, 5.4)
        xy = (3.0 + s, 5.4) if s <= 2.4 else (5.4, 5.4 - (s - 2.4))
        return np.array([[4.0, xy[0], xy[1]]])


def _map() -> OccupancyMap:
    free = np.ones((200, 200), bool)  # 10 x 10 m at 0.05 m
    free[100:, :100] = False  # the block: x < 5 m, y < 5 m
    return OccupancyMap(free, 0.05)


def test_the_corner_turn_and_the_second_path_that_foresees_it() -> None:
    occ, crowd = _map(), _RoundTheCorner()
    deg, wall, kind = sharpest_turn(occ, crowd, 4, t_end=3.0)
    assert deg > 80.0 and wall < 0.6 and kind == "keeps"  # round the corner, beside the block
    truth = crowd.positions(3.0)[0, 1:]
    first, second = predictions(*_predictors(occ, 0.9), crowd, 4, t=1.5, look=1.5)  # 0.6 m before the corner
    assert second is not None
    assert np.hypot(*(second - truth)) < 0.3 < np.hypot(*(first - truth))  # straight on misses it
    _, none = predictions(*_predictors(occ, 0.3), crowd, 4, t=1.5, look=1.5)  # 0.4 m from the block: out of reach
    assert none is None
    assert predictions(*_predictors(occ, 0.9), crowd, 9, t=2.0, look=1.0) == (None, None)  # nobody of that id


class _LeavesTheWall:
    """Person 4 walks +x at 1.2 m/s 0.4 m above the block's top face, then at t = 1.6 s turns
    straight up, away from it (at a 0.2 s sample, so the turn is one step)."""

    def positions(self, t: float) -> np.ndarray:
        xy = (3.0 + 1.2 * t, 5.4) if t <= 1.6 else (4.92, 5.4 + 1.2 * (t - 1.6))
        return np.array([[4.0, xy[0], xy[1]]])


def test_a_turn_away_from_the_wall_leaves_it() -> None:
    deg, wall, kind = sharpest_turn(_map(), _LeavesTheWall(), 4, t_end=3.0)
    assert deg > 80.0 and wall == pytest.approx(0.4, abs=0.02) and kind == "leaves"


def test_summary_counts_the_nearer_of_both() -> None:
    out = _summary([(0.8, 0.1), (0.2, None), (0.6, 0.9)])
    assert out["n"] == 3 and out["with_second_path"] == 2
    assert out["default_over_0.5m"] == 2 and out["nearer_of_both_over_0.5m"] == 1
    assert out["second_path_nearer_share"] == 0.5


def test_robot_wall_distance_at_the_contact_and_over_the_paths() -> None:
    from types import SimpleNamespace

    occ = _map()
    factory = SimpleNamespace(scenario=lambda *_: SimpleNamespace(map=occ))
    hit = {"map": "m", "size": 0, "run": 0, "outcome": "collision_pedestrian", "trajectory": [[0, 7, 7], [1, 5.5, 4.0]]}
    ok = {"map": "m", "size": 0, "run": 1, "outcome": "reached", "trajectory": [[0, 8, 8], [1, 8, 8.5]]}
    out = robot_wall_distance(factory, [hit, ok, {"map": "m", "size": 0, "run": 2, "outcome": "reached"}])  # type: ignore[arg-type]
    assert out["robot_wall_m_at_contact"] == pytest.approx(0.5, abs=0.03)  # (5.5, 4): 0.5 m from the block
    assert out["robot_wall_m_other_runs"] == pytest.approx(1.75, abs=0.05)  # (8, 8) and (8, 8.5) from the map's edge
