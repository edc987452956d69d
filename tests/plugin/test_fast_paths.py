"""The planning cycle's fast paths (issue 13) compute bit for bit what the code before them did.

Frozen copies of the old code: Extend's checks (``MotionChecker.candidates`` as the composition
of ``static_ok``, ``node_risk``, ``risk_ok``, ``speed_ok`` and ``rest_risk`` on the arcs of
``propagate``), the bilinear ``OccupancyMap.distance_m`` and the crowd tracker's map-aware walk.
Every comparison is exact (``np.array_equal``): a last-bit difference could flip a planner's
decision and break the benchmark's run-by-run reproducibility.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from plugin.planners.config import RiskRRTConfig
from plugin.planners.validity import MotionChecker, motion_arrays
from plugin.world.crowd import CrowdConfig, CrowdTracker
from plugin.world.occupancy import OccupancyMap
from plugin.world.risk import RiskModel, combine_risk, pedestrian_risk, static_risk
from plugin.world.robot import RobotModel, propagate


# ----------------------------------------------------------------- frozen old code
def old_distance_m(occ: OccupancyMap, xy: np.ndarray) -> np.ndarray:
    g = occ.world_to_grid(xy)
    field = occ.distance_field_m
    h, w = field.shape
    gx = np.clip(g[..., 0], 0.0, w - 1.0)
    gy = np.clip(g[..., 1], 0.0, h - 1.0)
    x0 = np.minimum(np.floor(gx).astype(np.int64), max(w - 2, 0))
    y0 = np.minimum(np.floor(gy).astype(np.int64), max(h - 2, 0))
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    fx = gx - x0
    fy = gy - y0
    top = field[y0, x0] * (1.0 - fx) + field[y0, x1] * fx
    bottom = field[y1, x0] * (1.0 - fx) + field[y1, x1] * fx
    d = top * (1.0 - fy) + bottom * fy
    return np.where(occ.in_bounds(xy), d, 0.0)


def old_moving(risk: RiskModel, xy: np.ndarray, mu: np.ndarray, sig: np.ndarray) -> np.ndarray:
    pair = pedestrian_risk(xy[:, None, :], mu, sig, risk.contact_radius)
    return 1.0 - np.prod(1.0 - np.clip(pair, 0.0, 1.0), axis=1)


class OldChecker:
    """The MotionChecker before issue 13 (its static and risk checks, verbatim)."""

    def __init__(self, occ: OccupancyMap, robot: RobotModel, config: RiskRRTConfig, risk: RiskModel) -> None:
        self.occ, self.robot, self.config, self.risk = occ, robot, config, risk
        self.clearance = robot.radius + config.clearance_margin
        decay = risk.config.static_decay
        self.braking_clearance = max(self.clearance, robot.radius + decay * math.log(1.0 / config.risk_threshold))
        self._field = np.maximum(occ.distance_field_m - occ.resolution / math.sqrt(2.0), 0.0)
        self._h, self._w = occ.shape
        self._ox, self._oy = occ.origin
        self._inv_res = 1.0 / occ.resolution

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        col = np.floor((xy[..., 0] - self._ox) * self._inv_res).astype(np.int64)
        row = self._h - 1 - np.floor((xy[..., 1] - self._oy) * self._inv_res).astype(np.int64)
        inside = (col >= 0) & (col < self._w) & (row >= 0) & (row < self._h)
        row = np.minimum(np.maximum(row, 0), self._h - 1)
        col = np.minimum(np.maximum(col, 0), self._w - 1)
        return np.where(inside, self._field[row, col], 0.0)

    def braking_points(self, ends: np.ndarray, v: np.ndarray) -> np.ndarray:
        dist = np.maximum(v, 0.0) ** 2 / (2.0 * self.robot.a_max)
        heading = np.stack([np.cos(ends[..., 2]), np.sin(ends[..., 2])], axis=-1)
        frac = np.array([0.5, 1.0])[:, None]
        return ends[..., None, :2] + (dist[..., None, None] * frac) * heading[..., None, :]

    def static_ok(self, arc_xy: np.ndarray, end_pose: np.ndarray, v: np.ndarray) -> np.ndarray:
        s = arc_xy.shape[-2]
        pts = arc_xy
        if self.config.braking_check:
            pts = np.concatenate([arc_xy, self.braking_points(end_pose, v)], axis=-2)
        dist = self.clearance_at(pts)
        ok = dist[..., :s].min(axis=-1) >= self.clearance
        if self.config.braking_check:
            ok &= dist[..., s:].min(axis=-1) >= self.braking_clearance
        return ok

    def node_risk(
        self, xy: np.ndarray, depth: np.ndarray, means: np.ndarray, sigmas: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        p_static = static_risk(old_distance_m(self.occ, xy), self.risk.robot_radius, self.risk.config.static_decay)
        if means.shape[0] == 0 or xy.shape[0] == 0:
            return p_static, p_static
        k = np.minimum(depth, means.shape[1] - 1)
        mu = np.swapaxes(means[:, k], 0, 1)
        sig = sigmas[:, k].T
        return combine_risk(p_static, old_moving(self.risk, xy, mu, sig)), p_static

    def risk_ok(self, risk: np.ndarray, p_static: np.ndarray, parent_static: np.ndarray) -> np.ndarray:
        cfg = self.config
        return (p_static <= np.maximum(cfg.risk_threshold, parent_static)) & (
            risk <= np.maximum(cfg.people_risk_threshold, parent_static)
        )

    def _moving_at(self, xy: np.ndarray, k: np.ndarray, means: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
        k = np.minimum(k, means.shape[1] - 1)
        return old_moving(self.risk, xy, np.swapaxes(means[:, k], 0, 1), sigmas[:, k].T)

    def rest_risk(
        self, poses: np.ndarray, v: np.ndarray, depth: np.ndarray, means: np.ndarray, sigmas: np.ndarray
    ) -> np.ndarray:
        if means.shape[0] == 0 or poses.shape[0] == 0:
            return np.zeros(poses.shape[0])
        cfg = self.config
        stop = np.maximum(v, 0.0) / self.robot.a_max
        pts = self.braking_points(poses, v)
        taus = (stop * (1.0 - 1.0 / math.sqrt(2.0)), stop, stop + cfg.rest_hold)
        where = (pts[:, 0], pts[:, 1], pts[:, 1])
        worst = np.zeros(poses.shape[0])
        for tau, xy in zip(taus, where):
            k = depth + np.ceil(tau / cfg.dt - 1e-9).astype(np.int64)
            worst = np.maximum(worst, self._moving_at(xy, k, means, sigmas))
        return worst

    def speed_ok(
        self, xy: np.ndarray, v: np.ndarray, v_parent: np.ndarray, depth: np.ndarray, means: np.ndarray
    ) -> np.ndarray:
        cfg = self.config
        if cfg.slow_gap <= 0 or means.shape[0] == 0 or xy.shape[0] == 0:
            return np.ones(xy.shape[0], dtype=bool)
        k = np.minimum(depth, means.shape[1] - 1)
        mu = means[:, k]
        gap = np.hypot(mu[..., 0] - xy[:, 0], mu[..., 1] - xy[:, 1]).min(axis=0) - self.risk.contact_radius
        frac = np.clip(gap / cfg.slow_gap, 0.0, 1.0)
        limit = cfg.slow_speed + (self.robot.v_max - cfg.slow_speed) * frac
        braking = v <= v_parent - 0.99 * self.robot.a_max * cfg.dt
        return (v <= limit + 1e-9) | braking

    def candidates(self, parent_states, parent_depths, parent_static, parent_speed, controls, means, sigmas):  # type: ignore[no-untyped-def]
        cfg = self.config
        b, k_cand = controls.shape[:2]
        poses = np.broadcast_to(parent_states[:, None, None, :], (b, k_cand, 1, 3))
        times = cfg.dt * np.arange(1, cfg.arc_samples + 1) / cfg.arc_samples
        arcs = propagate(poses, controls[:, :, None, :], times)
        ends = arcs[:, :, -1, :]
        ok = self.static_ok(arcs[..., :2], ends, controls[..., 0])
        depth = np.broadcast_to((parent_depths + 1)[:, None], ok.shape)
        risk, p_static = self.node_risk(ends[..., :2][ok], depth[ok], means, sigmas)
        risk_full = np.full(ok.shape, np.inf)
        risk_full[ok] = risk
        static_full = np.zeros(ok.shape)
        static_full[ok] = p_static
        ok &= self.risk_ok(risk_full, static_full, parent_static[:, None])
        if means.shape[0] and ok.any():
            v = controls[..., 0][ok]
            v_parent = np.broadcast_to(parent_speed[:, None], ok.shape)[ok]
            keep = self.speed_ok(ends[..., :2][ok], v, v_parent, depth[ok], means)
            shallow = depth[ok] <= cfg.rest_steps
            if cfg.rest_check == "hard" and shallow.any():
                rest = self.rest_risk(ends[ok][shallow], v[shallow], depth[ok][shallow], means, sigmas)
                keep[shallow] &= rest <= cfg.people_risk_threshold
            ok[ok] = keep
        return ends, ok, risk_full, static_full


# ----------------------------------------------------------------- scenarios
def _map(seed: int) -> OccupancyMap:
    rng = np.random.default_rng(seed)
    free = np.ones((80, 120), dtype=bool)
    for _ in range(25):
        r, c = rng.integers(0, 80), rng.integers(0, 120)
        free[r : r + rng.integers(1, 10), c : c + rng.integers(1, 10)] = False
    return OccupancyMap(free, resolution=0.05, origin=(-0.7, 0.3))


def _crowd(rng: np.random.Generator, m: int, steps: int = 31) -> tuple[np.ndarray, np.ndarray]:
    start = rng.uniform([-3.0, -2.0], [8.0, 7.0], size=(m, 1, 2))  # some off the map
    start[:1] = rng.uniform([0.0, 1.0], [4.6, 3.6], size=(min(m, 1), 1, 2))  # someone on it
    vel = rng.uniform(-1.2, 1.2, size=(m, 1, 2))
    t = 0.2 * np.arange(steps)[None, :, None]
    means = start + vel * t
    sigmas = 0.1 + 0.05 * t[..., 0] * np.ones((m, 1))
    return means, sigmas


def _parents(rng: np.random.Generator, occ: OccupancyMap, b: int) -> tuple[np.ndarray, ...]:
    states = np.column_stack([rng.uniform(-0.9, 5.5, b), rng.uniform(0.1, 4.5, b), rng.uniform(-np.pi, np.pi, b)])
    depths = rng.integers(0, 31, size=b)
    depths[: b // 2] = rng.integers(0, 4, size=b // 2)  # many shallow ones: passive safety
    controls = np.column_stack([rng.choice([0.0, 0.3, 0.45, 0.7, 1.0], b), rng.choice([-2.0, -0.4, 0.0, 0.8, 2.0], b)])
    static = static_risk(occ.distance_m(states[:, :2]), 0.318, 0.05)
    return states, depths, static, controls


CONFIGS = [
    {},
    {"braking_check": False},
    {"rest_check": "off", "slow_gap": 0.0},
    {"rest_check": "hard", "arc_samples": 7, "rest_hold": 0.3},
    {"people_risk_threshold": 0.9, "risk_threshold": 0.05, "slow_gap": 2.0},
]


@pytest.mark.parametrize("dense_pairs", [0, 10**9])  # robot x person pairs: only the near ones / all
@pytest.mark.parametrize("cfg_index", range(len(CONFIGS)))
@pytest.mark.parametrize("people", [0, 1, 20])
def test_candidates_match_the_old_checks_bit_for_bit(
    cfg_index: int, people: int, dense_pairs: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(MotionChecker, "DENSE_PAIRS", dense_pairs)
    robot = RobotModel()
    cfg = RiskRRTConfig(**CONFIGS[cfg_index])  # type: ignore[arg-type]
    accepted = rejected = 0
    for seed in range(8):
        rng = np.random.default_rng(100 * cfg_index + 10 * people + seed)
        occ = _map(seed)
        risk = RiskModel(occ, robot.radius, 0.3)
        new, old = MotionChecker(occ, robot, cfg, risk), OldChecker(occ, robot, cfg, risk)
        means, sigmas = _crowd(rng, people)
        if seed % 2:
            new.prepare_crowd(means, sigmas)  # the per-cycle layout (the planners' path)
        b = int(rng.integers(1, 20)) if seed else 1
        states, depths, static, parent_controls = _parents(rng, occ, b)
        if people:  # a third of the parents next to someone's predicted path
            near = np.arange(max(b // 3, 1))
            who = rng.integers(0, min(people, 3), size=near.size)
            states[near, :2] = means[who, np.minimum(depths[near] + 1, 30)] + rng.uniform(
                -1.0, 1.0, size=(near.size, 2)
            )
        controls = np.stack([robot.control_set(v, w, cfg.dt) for v, w in parent_controls])
        want = old.candidates(states, depths, static, parent_controls[:, 0], controls, means, sigmas)
        got = new.candidates(states, depths, static, parent_controls[:, 0], controls, means, sigmas)
        table = new.check_motions(
            states, depths, static, parent_controls[:, 0], new.motions.gather(parent_controls), means, sigmas
        )
        for w_arr, g_arr, t_arr in zip(want, got, table):
            assert np.array_equal(w_arr, g_arr) and np.array_equal(w_arr, t_arr)
        accepted += int(want[1].sum())
        rejected += int(np.isfinite(want[2]).sum() - want[1].sum())
    assert accepted > 0 and (rejected > 0 or people == 0)  # both outcomes of the risk checks occur


@pytest.mark.parametrize("dense_pairs", [0, 10**9])
@pytest.mark.parametrize("people", [0, 3, 20])
def test_node_and_rest_risk_match_the_old_code(people: int, dense_pairs: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(MotionChecker, "DENSE_PAIRS", dense_pairs)
    robot = RobotModel()
    cfg = RiskRRTConfig()
    rng = np.random.default_rng(people)
    occ = _map(people)
    risk = RiskModel(occ, robot.radius, 0.3)
    new, old = MotionChecker(occ, robot, cfg, risk), OldChecker(occ, robot, cfg, risk)
    means, sigmas = _crowd(rng, people)
    xy = rng.uniform([-1.0, 0.0], [6.0, 5.0], size=(500, 2))  # some off the map
    depth = rng.integers(0, 40, size=500)  # some beyond the horizon
    poses = np.column_stack([xy, rng.uniform(-4, 4, 500)])
    v = rng.uniform(-0.2, 1.0, 500)
    for prepared in (False, True):
        if prepared:
            new.prepare_crowd(means, sigmas)
        for a, b in zip(new.node_risk(xy, depth, means, sigmas), old.node_risk(xy, depth, means, sigmas)):
            assert np.array_equal(a, b)
        assert np.array_equal(
            new.rest_risk(poses, v, depth, means, sigmas), old.rest_risk(poses, v, depth, means, sigmas)
        )
        assert np.array_equal(new.speed_ok(xy, v, v + 0.2, depth, means), old.speed_ok(xy, v, v + 0.2, depth, means))


def test_motion_table_matches_fresh_arrays_and_starts_over_when_full() -> None:
    robot, cfg = RobotModel(), RiskRRTConfig()
    occ = _map(0)
    chk = MotionChecker(occ, robot, cfg, RiskModel(occ, robot.radius, 0.3))
    chk.motions.capacity = 5
    rng = np.random.default_rng(3)
    for _ in range(30):
        parent = np.column_stack([rng.choice([0.0, 0.3, 1.0], 4), rng.choice([-2.0, 0.0, 0.4], 4)])
        got = chk.motions.gather(parent)
        want = motion_arrays(np.stack([robot.control_set(v, w, cfg.dt) for v, w in parent]), robot, cfg)
        for f in ("controls", "half_turn", "chord", "turn_end", "brake", "rest_steps"):
            assert np.array_equal(getattr(got, f), getattr(want, f))
        assert len(chk.motions) <= 5 + 4


def test_distance_m_matches_the_old_bilinear_lookup() -> None:
    occ = _map(4)
    rng = np.random.default_rng(0)
    xy = rng.uniform([-2.0, -1.0], [8.0, 6.0], size=(3000, 2))
    origin = np.array([-0.7, 0.3])
    xy[:50] = origin + np.round((xy[:50] - origin) / 0.05) * 0.05  # on cell edges
    xy[50:100] = origin + (np.round((xy[50:100] - origin) / 0.05) + 0.5) * 0.05  # on cell centres
    for pts in (xy, xy[:1], xy.reshape(30, 100, 2), xy[::3]):
        assert np.array_equal(occ.distance_m(pts), old_distance_m(occ, pts))
    one = np.ones((1, 1), bool)
    tiny = OccupancyMap(one, resolution=0.1)
    assert np.array_equal(tiny.distance_m(xy[:10] * 0.01), old_distance_m(tiny, xy[:10] * 0.01))


def test_crowd_prediction_is_the_old_walk() -> None:
    occ = _map(2)
    rng = np.random.default_rng(5)
    tracker = CrowdTracker(CrowdConfig(model="map_aware"), occ)
    ids = np.arange(12)
    pos = rng.uniform([-0.5, 0.5], [5.0, 4.0], size=(12, 2))
    vel = rng.uniform(-1.0, 1.0, size=(12, 2))
    for step in range(6):
        now = 0.2 * step
        tracker.update(now, np.column_stack([ids, pos + vel * now]))
        times = now + 0.2 * np.arange(31)
        means, sigmas = tracker.predict(times)
        assert tracker._flow is not None
        last, velocity = tracker._last, tracker._velocity.copy()
        velocity[np.hypot(velocity[:, 0], velocity[:, 1]) < tracker.config.stop_speed] = 0.0
        ahead = np.maximum(times[None, :] - last[:, :1], 0.0)
        want = old_walk(
            tracker._flow, last[:, 1:], velocity, ahead, tracker.config.wall_margin, tracker.config.pedestrian_radius
        )
        assert np.array_equal(means, want)


def old_walk(flow, start, vel, ahead, margin, radius):  # type: ignore[no-untyped-def]
    field, occ = flow._field, flow._map
    h, w = field.shape

    def cells(xy):  # type: ignore[no-untyped-def]
        g = occ.world_to_grid(xy)
        col = np.rint(g[..., 0]).astype(np.int64)
        row = np.rint(g[..., 1]).astype(np.int64)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        return np.clip(row, 0, h - 1), np.clip(col, 0, w - 1), inside

    def gradient(row, col):  # type: ignore[no-untyped-def]
        c0, c1 = np.maximum(col - 1, 0), np.minimum(col + 1, w - 1)
        r0, r1 = np.maximum(row - 1, 0), np.minimum(row + 1, h - 1)
        d_col = (field[row, c1] - field[row, c0]) / np.maximum(c1 - c0, 1)
        d_row = (field[r1, col] - field[r0, col]) / np.maximum(r1 - r0, 1)
        g = np.stack([d_col, -d_row], axis=1)
        return g / np.maximum(np.hypot(g[:, 0], g[:, 1]), 1e-6)[:, None]

    m, t = ahead.shape
    pos = np.array(start, dtype=np.float64)
    v = np.array(vel, dtype=np.float64)
    speed = np.hypot(v[:, 0], v[:, 1])
    out = np.empty((m, t, 2))
    prev = np.zeros(m)
    for k in range(t):
        step = (ahead[:, k] - prev)[:, None]
        prev = ahead[:, k]
        nxt = pos + v * step
        row, col, inside = cells(nxt)
        near = inside & (field[row, col] < margin) & (speed > 0)
        if near.any():
            n = gradient(row, col)
            vn = (v * n).sum(axis=1)
            turn = near & (vn < 0)
            if turn.any():
                v[turn] -= vn[turn, None] * n[turn]
                along = np.hypot(v[turn, 0], v[turn, 1])
                scale = np.where(along > 0.3 * speed[turn], speed[turn] / np.maximum(along, 1e-9), 1.0)
                v[turn] *= scale[:, None]
                nxt = pos + v * step
                row, col, inside = cells(nxt)
            blocked = ~inside | (field[row, col] < 0.5 * radius)
            nxt[blocked] = pos[blocked]
            v[blocked] = 0.0
        pos = nxt
        out[:, k] = pos
    return out


def test_subtree_cell_tests_match_world_to_cell() -> None:
    from plugin.planners.subtrees import SubTreeForest

    occ = _map(7)
    forest = SubTreeForest(occ, np.array([2.0, 2.0]), 0.318, 0.6, 0.3)
    rng = np.random.default_rng(1)
    inflated = forest._inflated
    h, w = inflated.shape

    def old_free(xy: np.ndarray) -> bool:
        c = occ.world_to_cell(xy)
        return bool(0 <= c[0] < w and 0 <= c[1] < h and inflated[c[1], c[0]])

    def old_segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        length = np.hypot(a[:, 0] - b[0], a[:, 1] - b[1])
        n = max(int(np.ceil(float(length.max(initial=0.0)) / (0.5 * occ.resolution))) + 1, 2)
        t = np.linspace(0.0, 1.0, n)[None, :, None]
        cells = occ.world_to_cell(a[:, None, :] + t * (b - a)[:, None, :])
        inside = (cells[..., 0] >= 0) & (cells[..., 0] < w) & (cells[..., 1] >= 0) & (cells[..., 1] < h)
        ok = inflated[np.minimum(np.maximum(cells[..., 1], 0), h - 1), np.minimum(np.maximum(cells[..., 0], 0), w - 1)]
        return (ok & inside).all(axis=1)

    pts = rng.uniform([-1.5, -0.5], [6.5, 5.0], size=(4000, 2))
    origin = np.array([-0.7, 0.3])
    pts[:400] = origin + np.round((pts[:400] - origin) / 0.05) * 0.05  # on cell edges
    assert [forest._node_free(p) for p in pts] == [old_free(p) for p in pts]
    for i in range(200):
        a = pts[rng.integers(0, 4000, size=int(rng.integers(1, 30)))]
        b = pts[i] if i % 3 else a[0] + rng.uniform(-0.6, 0.6, 2)
        assert np.array_equal(forest._segments_free(a, b), old_segments(a, b))


def test_grid_to_world_of_one_cell_is_the_array_arithmetic() -> None:
    occ = _map(3)
    rng = np.random.default_rng(2)
    cells = np.concatenate([rng.integers(-5, 130, size=(500, 2)).astype(float), rng.uniform(-5, 130, size=(500, 2))])
    many = occ.grid_to_world(cells)
    assert np.array_equal(np.array([occ.grid_to_world(c) for c in cells]), many)
    assert occ.grid_to_world(cells[0]).shape == (2,) and occ.grid_to_world(cells[0]).dtype == np.float64


@pytest.mark.parametrize("seed", range(4))
def test_forest_bucket_queries_match_the_full_scans(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    from plugin.planners.subtrees import SubTreeForest

    monkeypatch.setattr(SubTreeForest, "FULL_SCAN", 8)  # the buckets from the ninth node on
    rng = np.random.default_rng(seed)
    occ = _map(seed)
    free = np.argwhere(occ.free & (occ.distance_field_m >= 0.5))
    goal = occ.grid_to_world(free[len(free) // 2][::-1].astype(float))
    forest = SubTreeForest(occ, goal, 0.318, 0.6, 0.3, max_nodes=900)
    goal_tree = SubTreeForest(occ, goal, 0.318, 0.5, 0.3, max_nodes=900)

    def old_nearest(f: SubTreeForest, xy: np.ndarray, label: int | None = None) -> tuple[int, float]:
        p = f.positions
        d = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1])
        bad = ~f.alive if label is None else ~(f.alive & (f.labels == label))
        d[bad] = np.inf
        k = int(np.argmin(d))
        return (k, float(d[k])) if np.isfinite(d[k]) else (-1, float("inf"))

    def old_near(f: SubTreeForest, xy: np.ndarray) -> dict[int, int]:
        idx = np.flatnonzero(f.alive)
        d = np.hypot(*(f.positions[idx] - xy).T)
        close = d <= f.connect_radius
        idx, d = idx[close], d[close]
        if idx.size == 0:
            return {}
        ok = f._segments_free(f.positions[idx], xy)
        idx, d = idx[ok], d[ok]
        out: dict[int, int] = {}
        for k in np.argsort(d, kind="stable"):
            out.setdefault(int(f.labels[idx[k]]), int(idx[k]))
        return out

    for it in range(1200):
        xy = rng.uniform([-1.5, -0.5], [6.5, 5.0])
        if it % 7 == 0 and forest.size > 1:
            xy = forest.positions[rng.integers(0, forest.size)] + rng.choice([0.0, 0.6, 0.599999, 1e-12])  # ties
        if it % 11 == 0 and forest.size > 2:
            forest.delete(int(rng.integers(1, forest.size)))
        assert forest.nearest(xy) == old_nearest(forest, xy)
        assert list(forest.near_trees(xy).items()) == list(old_near(forest, xy).items())  # the order counts
        forest.multi_search(xy)
        # the goal tree: its RRT step from the nearest goal-tree node, as before
        want_k, want_d = old_nearest(goal_tree, xy, goal_tree.goal_label)
        size = goal_tree.size
        new = goal_tree.extend_goal_tree(xy, 0.5)
        if new >= 0:
            assert goal_tree.parents[new] == want_k
            near = goal_tree.positions[want_k]
            want = xy if want_d <= 0.5 else near + (xy - near) * (0.5 / want_d)
            assert np.array_equal(goal_tree.positions[new], want)
        else:
            assert goal_tree.size == size
    assert forest.size > SubTreeForest.FULL_SCAN and goal_tree.size > SubTreeForest.FULL_SCAN


def test_far_pairs_change_nothing() -> None:
    """The premise of the sparse pairs: beyond ``far`` a pair's factor ``1 - risk`` is exactly 1.0
    and its distance is past the speed limit's reach."""
    robot, cfg = RobotModel(), RiskRRTConfig()
    occ = _map(0)
    chk = MotionChecker(occ, robot, cfg, RiskModel(occ, robot.radius, 0.3))
    rng = np.random.default_rng(9)
    means, sigmas = _crowd(rng, 20)
    mx, my, sg, far = chk._crowd_arrays(means, sigmas)
    k = rng.integers(0, 31, 200000)
    m = rng.integers(0, 20, 200000)
    angle = rng.uniform(-np.pi, np.pi, 200000)
    reach = far[k, m] * np.sqrt(2.0) * rng.uniform(0.7, 1.3, 200000)  # around the threshold
    x, y = mx[k, m] + reach * np.cos(angle), my[k, m] + reach * np.sin(angle)
    dx, dy = x - mx[k, m], y - my[k, m]
    beyond = np.maximum(np.abs(dx), np.abs(dy)) >= far[k, m]
    assert 10000 < beyond.sum() < 190000
    d = np.hypot(dx, dy)[beyond]
    gap = np.maximum(d - chk.risk.contact_radius, 0.0)
    factor = 1.0 - np.where(gap > 0, np.exp(-0.5 * (gap / sg[k, m][beyond]) ** 2), 1.0)
    assert (factor == 1.0).all()
    assert (d - chk.risk.contact_radius >= cfg.slow_gap).all()
