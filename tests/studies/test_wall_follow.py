"""studies.wall_follow: who gets the second path, and that it rounds a block's corner at the
distance the person keeps, at their walking speed."""

from __future__ import annotations

import numpy as np
import pytest

from plugin.world.occupancy import OccupancyMap
from studies.wall_follow import WallFollow


def _block_map() -> OccupancyMap:
    """10 x 10 m at 0.05 m, a block filling x < 5 m, y < 5 m (its convex corner at (5, 5))."""
    free = np.ones((200, 200), bool)
    free[100:, :100] = False  # rows 100.. are y < 5 m
    return OccupancyMap(free, 0.05)


def test_who_gets_a_second_path() -> None:
    follow = WallFollow(_block_map(), reach=0.9)
    pos = np.array([[3.0, 5.4], [3.0, 5.4], [3.0, 5.4], [3.0, 7.5], [3.0, 5.4]])
    vel = np.array([[1.2, 0.0], [-1.0, 0.2], [0.0, -1.2], [1.2, 0.0], [0.05, 0.0]])
    # along the face either way: yes; straight at it: no (walk_round's case); far from it: no; standing: no
    assert follow.select(pos, vel, stop_speed=0.1).tolist() == [True, True, False, False, False]
    with pytest.raises(ValueError, match="reach"):
        WallFollow(_block_map(), reach=0.0)


def test_the_second_path_rounds_the_corner_at_the_kept_distance() -> None:
    occ = _block_map()
    follow = WallFollow(occ, reach=0.9)
    ahead = 0.2 * np.arange(1, 16)  # 3 s
    path = follow.walk(np.array([[4.2, 5.4]]), np.array([[1.2, 0.0]]), ahead)[0]
    # round the corner (5, 5) and down the block's right face, 0.4 m from it (0.24 m steps on a
    # 0.4 m arc swing out by up to 0.11 m at the corner, then steer back)
    assert path[-1, 0] == pytest.approx(5.4, abs=0.01) and path[-1, 1] < 4.0
    np.testing.assert_allclose(occ.distance_m(path), 0.4, atol=0.12)
    step = np.hypot(*np.diff(path, axis=0).T)
    np.testing.assert_allclose(step, 1.2 * 0.2, rtol=0.02)  # at the walking speed
