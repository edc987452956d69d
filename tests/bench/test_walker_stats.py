"""Walking statistics (bench.walker_stats) on synthetic trajectories with known answers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bench.recorded import TrajectoryCrowd, load_eth_ucy
from bench.walker_stats import (
    SAMPLE_DT_S,
    covered_area,
    crowd_samples,
    pooled_stats,
    walker_samples,
    walker_stats,
)

DT = SAMPLE_DT_S


def _line(speed: float, heading: float, start: tuple[float, float], steps: int) -> np.ndarray:
    """``(steps, 2)`` positions of a constant-velocity walker sampled every DT."""
    t = np.arange(steps) * DT
    d = np.array([math.cos(heading), math.sin(heading)])
    return np.asarray(start) + speed * t[:, None] * d


def test_constant_velocity_walkers() -> None:
    steps = 60
    xy = np.stack([_line(1.2, 0.0, (0, 0), steps), _line(1.2, math.pi / 2, (50, 0), steps)])
    present = np.ones((2, steps), dtype=bool)
    s = walker_stats(xy, present, DT)
    assert (
        s.speed_median == pytest.approx(1.2) and s.speed_p10 == pytest.approx(1.2) and s.speed_p90 == pytest.approx(1.2)
    )
    assert s.standing_fraction == 0.0
    assert s.cv_error_1s == pytest.approx(0.0, abs=1e-9)
    assert s.cv_error_2s == pytest.approx(0.0, abs=1e-9)
    assert s.cv_error_4s == pytest.approx(0.0, abs=1e-9)
    assert s.heading_rate == pytest.approx(0.0, abs=1e-9)
    assert s.people_mean == 2.0 and s.person_samples == 2 * steps


def test_speed_quantiles_and_standing() -> None:
    steps = 41  # 40 intervals each
    speeds = [0.0, 0.5, 1.0, 1.5, 2.0]
    xy = np.stack([_line(v, 0.0, (0, 10 * i), steps) for i, v in enumerate(speeds)])
    s = walker_stats(xy, np.ones((5, steps), dtype=bool), DT)
    assert s.speed_median == pytest.approx(1.0)
    assert s.speed_p10 == pytest.approx(np.quantile(np.repeat(speeds, 40), 0.1))
    assert s.speed_p90 == pytest.approx(np.quantile(np.repeat(speeds, 40), 0.9))
    assert s.standing_fraction == pytest.approx(0.2)  # the standing person: 1 of 5
    # someone standing has no heading; the moving ones go straight
    assert s.heading_rate == pytest.approx(0.0, abs=1e-9)


def test_turning_walker_heading_rate_and_cv_error() -> None:
    # a circle of radius r at speed v: heading turns at v / r rad/s
    r, v, steps = 5.0, 1.0, 200
    omega = v / r
    ang = omega * np.arange(steps) * DT
    xy = np.stack([r * np.column_stack([np.cos(ang), np.sin(ang)])])
    s = walker_stats(xy, np.ones((1, steps), dtype=bool), DT)
    assert s.heading_rate == pytest.approx(omega, rel=1e-6)
    # chord speed of the sampled circle
    assert s.speed_median == pytest.approx(2 * r * math.sin(omega * DT / 2) / DT, rel=1e-9)
    # constant-velocity error grows with the horizon on a curve
    assert 0 < s.cv_error_1s < s.cv_error_2s < s.cv_error_4s


def test_cv_error_known_stop() -> None:
    # walks at 1 m/s for 10 s then stands: predicting from the walking part overshoots
    steps = 60
    t = np.arange(steps) * DT
    x = np.minimum(t, 10.0)
    xy = np.stack([np.column_stack([x, np.zeros(steps)])])
    smp = walker_samples(xy, np.ones((1, steps), dtype=bool), DT, horizons=(1.0,))
    err = smp.cv_errors[1.0]
    # history 1 sample, horizon 2.5 samples (the future interpolated between the 2nd and 3rd)
    assert err.size == steps - 1 - 3
    # the worst window starts at the stop: 1 m/s from the past, then standing for the whole 1 s
    assert err.max() == pytest.approx(1.0)
    # walking before the stop and standing after it are predicted exactly
    assert (err < 1e-9).sum() == err.size - 3


def test_presence_masks_and_nearest_neighbour() -> None:
    steps = 20
    a = _line(1.0, 0.0, (0, 0), steps)
    b = _line(1.0, 0.0, (0, 3), steps)  # 3 m beside a
    c = _line(1.0, 0.0, (0, 4), steps)  # 1 m beside b, present only in the second half
    xy = np.stack([a, b, c])
    present = np.ones((3, steps), dtype=bool)
    present[2, :10] = False
    xy[2, :10] = 1e6  # garbage where absent must not count
    s = walker_stats(xy, present, DT)
    assert s.speed_median == pytest.approx(1.0) and s.speed_p90 == pytest.approx(1.0)
    smp = walker_samples(xy, present, DT)
    # first half: a and b see each other at 3 m; second half: a 3, b 1, c 1
    assert sorted(np.round(smp.nn, 9).tolist()) == sorted([3.0] * 20 + [3.0, 1.0, 1.0] * 10)
    assert s.nn_distance == pytest.approx(np.median(smp.nn))
    assert s.cv_error_1s == pytest.approx(0.0, abs=1e-9)
    assert s.people_mean == pytest.approx((2 * 10 + 3 * 10) / 20)


def test_nobody_alone_has_no_neighbour_and_density() -> None:
    # one person standing in a 1 m cell the whole time: 1 person on 1 m^2 = 100 per 100 m^2
    xy = np.full((1, 10, 2), 0.5)
    s = walker_stats(xy, np.ones((1, 10), dtype=bool), DT)
    assert math.isnan(s.nn_distance) and math.isnan(s.heading_rate)
    assert s.standing_fraction == 1.0 and s.speed_median == 0.0
    assert s.area_m2 == 1.0 and s.density == pytest.approx(100.0)


def test_covered_area_and_density() -> None:
    # two people walking 10 m along x in different rows of 1 m cells: 2 x 10 cells (+ the end cell)
    steps = 26  # 0 .. 10 m at 1 m/s, every 0.4 s
    xy = np.stack([_line(1.0, 0.0, (0.5, 0.5), steps), _line(1.0, 0.0, (0.5, 2.5), steps)])
    present = np.ones((2, steps), dtype=bool)
    assert covered_area(xy, present) == 2 * 11
    s = walker_stats(xy, present, DT)
    assert s.density == pytest.approx(100.0 * 2 / 22)
    # samples with nobody present do not dilute the density
    xy2 = np.concatenate([xy, xy[:, -1:].repeat(5, axis=1)], axis=1)
    present2 = np.concatenate([present, np.zeros((2, 5), dtype=bool)], axis=1)
    assert walker_stats(xy2, present2, DT).density == pytest.approx(s.density)


def test_pooling_weights_by_samples() -> None:
    steps = 41
    slow = walker_samples(np.stack([_line(0.5, 0.0, (0, 0), steps)]), np.ones((1, steps), dtype=bool), DT)
    fast = walker_samples(
        np.stack([_line(1.5, 0.0, (0, 0), steps), _line(1.5, 0.0, (0, 5), steps)]), np.ones((2, steps), dtype=bool), DT
    )
    p = pooled_stats([slow, fast])
    assert p.speed_median == pytest.approx(1.5)  # 80 fast intervals against 40 slow
    assert p.people_mean == pytest.approx(3 * steps / (2 * steps))
    assert p.density == pytest.approx(100.0 * 3 * steps / (slow.area_m2 * steps + fast.area_m2 * steps))
    assert p.person_samples == 3 * steps
    with pytest.raises(ValueError):
        pooled_stats([])


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="M, T"):
        walker_stats(np.zeros((2, 5)), np.ones((2, 5), dtype=bool))
    with pytest.raises(ValueError, match="dt"):
        walker_stats(np.zeros((1, 5, 2)), np.ones((1, 5), dtype=bool), dt=0.0)


def test_from_crowd_and_eth_ucy_file(tmp_path: Path) -> None:
    # a synthetic file in the ETH/UCY format: two people at 1 m/s and 2 m/s, 10 frame ids per 0.4 s
    rows = []
    for k in range(30):
        rows.append(f"{10 * k}\t1\t{0.4 * k:.3f}\t0.0")
        rows.append(f"{10 * k}\t2\t{0.8 * k:.3f}\t5.0")
    path = tmp_path / "walkers.txt"
    path.write_text("\n".join(rows) + "\n")
    crowd = load_eth_ucy(path)
    a, b = crowd.time_span
    p = pooled_stats([crowd_samples(crowd, a, b)])
    assert p.speed_p10 == pytest.approx(1.0) and p.speed_p90 == pytest.approx(2.0)
    assert p.cv_error_4s == pytest.approx(0.0, abs=1e-9) and p.nn_distance > 5.0
    # time scaled by 10/6 (as biwi_eth): speeds scale by 6/10
    slow = load_eth_ucy(path, seconds_per_frame=0.04 * 10 / 6)
    a, b = slow.time_span
    q = pooled_stats([crowd_samples(slow, a, b)])
    assert q.speed_p10 == pytest.approx(0.6, rel=1e-6) and q.speed_p90 == pytest.approx(1.2, rel=1e-6)
    # a TrajectoryCrowd built by hand (a pause at a knot repeated in time) gives standing samples
    hand = TrajectoryCrowd([7], [(np.array([0.0, 4.0, 8.0, 12.0]), np.array([[0, 0], [4, 0], [4, 0], [8, 0.0]]))])
    h = pooled_stats([crowd_samples(hand, 0.0, 12.0)])
    assert h.standing_fraction == pytest.approx(1 / 3, abs=0.02) and h.speed_median == pytest.approx(1.0)


def test_calibration_study_reads_the_folder_it_is_given(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """studies.crowd_calibration on three small synthetic scenes (never the real recordings)."""
    from studies import crowd_calibration as cal

    for name, (file, _) in cal.SCENES.items():
        rows = [f"{10 * k}\t{p}\t{0.5 * k:.3f}\t{2.0 * p:.3f}" for k in range(20) for p in (1, 2)]
        (tmp_path / file).write_text("\n".join(rows) + "\n")
    monkeypatch.setenv("NAMR_ETHUCY_DIR", str(tmp_path))
    folder = cal.data_dir(None)
    assert folder == tmp_path
    rec = cal.recorded_samples(folder)
    assert set(rec) == set(cal.SCENES) and "students001" not in cal.TUNING
    eth = pooled_stats([rec["eth"]])
    zara = pooled_stats([rec["zara02"]])
    # 0.5 m per 10 frame ids: 1.25 m/s at 0.04 s per frame, 0.75 m/s with eth's time scaled by 10/6
    assert zara.speed_median == pytest.approx(1.25) and eth.speed_median == pytest.approx(0.75)
    ref = pooled_stats([rec[k] for k in cal.TUNING])
    table = cal.ratio_table([("dynamic1", zara)], ref, {"dynamic1": eth})
    assert table.count("\n") == 2 and "dynamic1" in table
    assert "eth" in cal.stats_table([("eth", eth)])
    monkeypatch.delenv("NAMR_ETHUCY_DIR")
    with pytest.raises(SystemExit):
        cal.data_dir(None)
