"""Recorded walkers who see the robot (``react_to_robot`` on a recorded crowd, bench.yielding)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.recorded import TrajectoryCrowd
from bench.yielding import GAP_M, PATIENCE_S, YieldingCrowd


def _walkers() -> TrajectoryCrowd:
    """Walker 0 walks at 1 m/s along y = 0 from x = 0 to 20 m; walker 1 along y = 5."""
    t = np.array([0.0, 20.0])
    return TrajectoryCrowd([0, 1], [(t, np.array([[0.0, 0.0], [20.0, 0.0]])), (t, np.array([[0.0, 5.0], [20.0, 5.0]]))])


def _walk(crowd: YieldingCrowd, robot: np.ndarray | None, until: float) -> np.ndarray:
    """``(T, 2, 2)`` both walkers' positions every 0.05 s, the robot observed every 0.2 s."""
    out = []
    for k, t in enumerate(np.arange(0.0, until, 0.05)):
        if robot is not None and k % 4 == 0:
            crowd.observe_robot(float(t), robot, 0.32)
        out.append(crowd.positions(float(t))[:, 1:])
    return np.array(out)


def test_a_walker_waits_for_a_robot_standing_in_their_way_then_walks_on() -> None:
    crowd = YieldingCrowd(_walkers(), 0.3)
    robot = np.array([6.0, 0.0])
    xy = _walk(crowd, robot, 15.0)
    gap = np.hypot(*(xy[:, 0] - robot).T) - 0.32 - 0.3
    waited = xy[:, 0, 0] < np.arange(xy.shape[0]) * 0.05 - 1e-6  # behind their recorded schedule
    first_wait = int(np.argmax(waited))
    # until their patience runs out they keep the gap (to within one decision step of walking)
    before = np.arange(xy.shape[0]) * 0.05 < first_wait * 0.05 + PATIENCE_S
    assert gap[before].min() >= GAP_M - 0.15
    assert crowd.waits * 0.1 == pytest.approx(PATIENCE_S, abs=0.11)  # then they walk on, into it
    assert gap.min() <= 0.0
    assert np.allclose(xy[:, 1, 0], np.arange(xy.shape[0]) * 0.05)  # the other walker never waits


def test_without_the_robot_they_walk_as_recorded() -> None:
    base = _walkers()
    crowd = YieldingCrowd(base, 0.3)
    xy = _walk(crowd, None, 10.0)
    ref, _ = base.positions_at(np.arange(0.0, 10.0, 0.05))
    assert np.allclose(xy, ref.transpose(1, 0, 2)) and crowd.waits == 0


def test_a_robot_behind_a_walker_does_not_stop_them() -> None:
    base = _walkers()
    crowd = YieldingCrowd(base, 0.3)
    xy = _walk(crowd, np.array([-1.0, 0.0]), 10.0)  # 1 m behind walker 0's start
    ref, _ = base.positions_at(np.arange(0.0, 10.0, 0.05))
    assert crowd.waits == 0 and np.allclose(xy, ref.transpose(1, 0, 2))
