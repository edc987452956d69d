"""Risk model (paper eqs. 3-4) and transition cost (eq. 5) against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugin.world.crowd import CrowdTracker
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import (
    RiskConfig,
    RiskModel,
    combine_moving,
    combine_risk,
    pedestrian_risk,
    static_risk,
    least_cost_nodes,
    transition_cost,
)


def test_static_risk_hand_values() -> None:
    d = np.array([0.0, 0.3, 0.35, 0.4, 10.0])
    p = static_risk(d, robot_radius=0.3, decay=0.05)
    np.testing.assert_allclose(p, [1.0, 1.0, math.exp(-1.0), math.exp(-2.0), math.exp(-194.0)])


def test_pedestrian_risk_hand_values() -> None:
    robot = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 1.3]])
    ped = np.zeros(2)
    p = pedestrian_risk(robot, ped, sigma=np.full(4, 0.2), contact_radius=0.6)
    # gaps: 0 (inside), 0 (inside), 0.4 -> exp(-0.5 * 2^2), 0.7 -> exp(-0.5 * 3.5^2)
    np.testing.assert_allclose(p, [1.0, 1.0, math.exp(-2.0), math.exp(-6.125)])


def test_pedestrian_risk_with_exact_positions() -> None:
    p = pedestrian_risk(np.array([[0.5, 0.0], [0.7, 0.0]]), np.zeros(2), np.zeros(2), contact_radius=0.6)
    assert p.tolist() == [1.0, 0.0]
    with pytest.raises(ValueError, match="sigma"):
        pedestrian_risk(np.zeros(2), np.zeros(2), np.array(-1.0), 0.6)


def test_pedestrian_risk_bounds_true_overlap_probability() -> None:
    """The closed form is conservative: at least the Monte Carlo overlap probability."""
    rng = np.random.default_rng(0)
    R, sigma = 0.6, 0.3
    samples = rng.normal(0.0, sigma, size=(200_000, 2))
    for d in (0.7, 0.9, 1.2, 1.5):
        robot = np.array([d, 0.0])
        mc = (np.hypot(*(samples - robot).T) < R).mean()
        bound = float(pedestrian_risk(robot, np.zeros(2), np.array(sigma), R))
        assert bound >= mc
        assert bound < 1.0


def test_combination_formulas() -> None:
    pairs = np.array([[0.5, 0.5], [0.0, 0.0], [1.0, 0.2]])
    np.testing.assert_allclose(combine_moving(pairs), [0.75, 0.0, 1.0])
    assert combine_moving(np.zeros((3, 0))).tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(combine_risk(np.array([0.2, 0.0, 1.0]), np.array([0.5, 0.3, 0.7])), [0.6, 0.3, 1.0])


def _open_map() -> OccupancyMap:
    free = np.ones((100, 100), dtype=bool)
    free[:, 80:] = False  # wall from x = 8.0 m (resolution 0.1)
    return OccupancyMap(free, resolution=0.1)


def test_risk_model_static_and_collision() -> None:
    m = _open_map()
    risk = RiskModel(m, robot_radius=0.3, pedestrian_radius=0.3, config=RiskConfig(static_decay=0.1))
    # x = 7.45 m is cell column 74, 5.5 cells from the wall edge -> d = 0.55 m
    xy = np.array([[7.45, 5.05], [7.85, 5.05], [50.0, 5.0]])
    np.testing.assert_allclose(risk.static(xy), [math.exp(-2.5), 1.0, 1.0], rtol=1e-6)  # float32 field
    # one pedestrian at (5, 5) standing, sigma 0.2 at every time
    means = np.tile(np.array([5.0, 5.05]), (1, 3, 1))  # (M=1, T=3, 2)
    sigmas = np.full((1, 3), 0.2)
    nodes = np.array([[5.8, 5.05], [3.0, 5.05]])
    p = risk.collision(nodes, np.array([0, 2]), means, sigmas)
    ps = risk.static(nodes)
    pm = np.array([math.exp(-0.5 * (0.2 / 0.2) ** 2), math.exp(-0.5 * (1.4 / 0.2) ** 2)])
    np.testing.assert_allclose(p, ps + (1 - ps) * pm)
    assert ((p >= 0) & (p <= 1)).all()
    # no pedestrians: just the static part
    np.testing.assert_allclose(risk.collision(nodes, np.zeros(2, int), np.zeros((0, 3, 2)), np.zeros((0, 3))), ps)


def test_risk_model_uses_time_index_and_crowd_prediction() -> None:
    m = _open_map()
    risk = RiskModel(m, robot_radius=0.3, pedestrian_radius=0.3)
    tr = CrowdTracker()
    tr.update(0.0, np.array([[1, 1.0, 5.0], [2, 5.0, 1.0]]))
    tr.update(0.5, np.array([[1, 1.5, 5.0], [2, 5.0, 1.0]]))  # 1 walks +x at 1 m/s
    times = 0.5 + 0.5 * np.arange(8)
    means, sigmas = tr.predict(times)
    node = np.array([[4.0, 5.0]])  # person 1 arrives there at t = 3.0 (index 5)
    per_t = np.array([risk.collision(node, np.array([n]), means, sigmas)[0] for n in range(8)])
    assert per_t[5] == 1.0 and per_t[0] < 1e-6  # inside the contact distance at index 5
    assert (np.diff(per_t[:5]) > 0).all() and per_t[7] < 1.0  # rises as it nears, falls after
    # vectorised over many nodes x pedestrians equals the per-node loop
    rng = np.random.default_rng(0)
    xy = rng.uniform(0.5, 7.5, size=(200, 2))
    idx = rng.integers(0, 8, size=200)
    batch = risk.collision(xy, idx, means, sigmas)
    loop = np.array([risk.collision(xy[k : k + 1], idx[k : k + 1], means, sigmas)[0] for k in range(200)])
    np.testing.assert_allclose(batch, loop)
    assert ((batch >= 0) & (batch <= 1)).all()


def test_risk_model_validation() -> None:
    m = _open_map()
    with pytest.raises(ValueError, match="robot_radius"):
        RiskModel(m, robot_radius=0.0, pedestrian_radius=0.3)
    with pytest.raises(ValueError, match="RiskConfig.static_decay"):
        RiskConfig(static_decay=0.0)
    risk = RiskModel(m, 0.3, 0.3)
    with pytest.raises(ValueError, match="time_index"):
        risk.collision(np.zeros((2, 2)), np.zeros(3, int), np.zeros((1, 2, 2)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="ped_means"):
        risk.moving(np.zeros((2, 2)), np.zeros((3, 1, 2)), np.ones((3, 1)))


def test_transition_cost_hand_values() -> None:
    x1 = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, math.pi / 2], [2.0, 2.0, 1.0]])
    x2 = np.array([[3.0, 4.0], [-2.0, 0.0], [1.0, 3.0], [2.0, 2.0]])
    cost = transition_cost(x1, x2, w1=1.0, w2=2.0)
    np.testing.assert_allclose(
        cost,
        [5.0 + 2.0 * math.acos(3.0 / 5.0), 2.0 + 2.0 * math.pi, 2.0, 0.0],  # last: zero length
        atol=1e-12,
    )
    assert transition_cost(x1[0], np.array([1.0, 0.0, 9.0]), 1.0, 1.0) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="x1"):
        transition_cost(np.zeros(2), np.zeros(2), 1.0, 1.0)


def _argmin_reference(poses, eligible, targets, w1, w2):
    """Extend's nearest node as it was computed before :func:`least_cost_nodes`: the full cost."""
    cost = transition_cost(poses[None, :, :], targets[:, None, :], w1, w2)
    cost[:, ~eligible] = np.inf
    best = np.argmin(cost, axis=1)
    return np.where(np.isfinite(cost[np.arange(targets.shape[0]), best]), best, -1)


@pytest.mark.parametrize("min_pairs", [0, None])  # every call pruned / the default switch
@pytest.mark.parametrize("weights", [(1.0, 0.3), (1.0, 5.0), (0.0, 1.0), (2.0, 0.0)])
def test_least_cost_nodes_is_the_full_argmin(weights, min_pairs, monkeypatch) -> None:
    import plugin.world.risk as risk_module

    if min_pairs is not None:
        monkeypatch.setattr(risk_module, "PRUNE_MIN_PAIRS", min_pairs)
    w1, w2 = weights
    rng = np.random.default_rng(7)
    for trial in range(300):
        n = int(rng.integers(1, 400))
        b = int(rng.integers(1, 20))
        poses = np.c_[rng.uniform(0, 12, (n, 2)), rng.uniform(-4, 4, n)]
        if n > 3 and trial % 3 == 0:  # exact ties: repeated poses, and a target on a node
            poses[n // 2] = poses[0]
        eligible = rng.random(n) < (1.0 if trial % 4 == 0 else 0.7)
        targets = rng.uniform(-2, 14, (b, 2))
        if trial % 5 == 0:
            targets[0] = poses[0, :2]
        got = least_cost_nodes(poses, eligible, targets, w1, w2)
        np.testing.assert_array_equal(got, _argmin_reference(poses, eligible, targets, w1, w2))
    none = least_cost_nodes(poses, np.zeros(n, bool), targets, w1, w2)
    assert (none == -1).all() and none.dtype == np.int64
