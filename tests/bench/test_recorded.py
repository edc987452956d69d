"""TrajectoryCrowd interpolation and the ETH/UCY loader, on files the tests write."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bench.recorded import RecordedCrowd, TrajectoryCrowd, axis_matrix, load_eth_ucy


def _crowd() -> TrajectoryCrowd:
    return TrajectoryCrowd(
        [5, 2, 9],
        [
            (np.array([0.0, 1.0, 3.0]), np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])),
            (np.array([2.0, 2.0, 4.0]), np.array([[5.0, 5.0], [5.0, 5.0], [7.0, 5.0]])),  # pause
            (np.array([1.5]), np.array([[3.0, 3.0]])),  # a single sighting
        ],
    )


def test_positions_interpolate_and_omit_absent() -> None:
    c = _crowd()
    np.testing.assert_allclose(c.positions(0.5), [[5, 0.5, 0.0]])
    np.testing.assert_allclose(c.positions(2.0), [[5, 1.0, 1.0], [2, 5.0, 5.0]])
    np.testing.assert_allclose(c.positions(1.5), [[5, 1.0, 0.5], [9, 3.0, 3.0]])
    np.testing.assert_allclose(c.positions(3.5), [[2, 6.5, 5.0]])
    assert c.positions(-1.0).shape == (0, 3)
    assert c.positions(10.0).shape == (0, 3)
    assert c.time_span == (0.0, 4.0) and len(c) == 3


def test_positions_at_matches_scalar_queries() -> None:
    c = _crowd()
    times = np.linspace(-0.5, 4.5, 41)
    xy, present = c.positions_at(times)
    assert xy.shape == (3, 41, 2) and present.shape == (3, 41)
    for k, t in enumerate(times):
        rows = c.positions(t)
        np.testing.assert_array_equal(rows[:, 0], c.ids[present[:, k]])
        np.testing.assert_allclose(rows[:, 1:], xy[present[:, k], k])


def test_trajectory_crowd_validation() -> None:
    with pytest.raises(ValueError, match="distinct"):
        TrajectoryCrowd([1, 1], [(np.zeros(1), np.zeros((1, 2)))] * 2)
    with pytest.raises(ValueError, match="non-decreasing"):
        TrajectoryCrowd([1], [(np.array([1.0, 0.0]), np.zeros((2, 2)))])
    with pytest.raises(ValueError, match="K >= 1"):
        TrajectoryCrowd([1], [(np.zeros(0), np.zeros((0, 2)))])
    with pytest.raises(ValueError, match="entries"):
        TrajectoryCrowd([1, 2], [(np.zeros(1), np.zeros((1, 2)))])
    empty = TrajectoryCrowd([], [])
    assert empty.positions(0.0).shape == (0, 3)


ETH_TEXT = (
    "0\t1.0\t1.0\t2.0\n"
    "0\t2.0\t5.0\t5.0\n"
    "10\t1.0\t1.4\t2.0\n"
    "10\t2.0\t5.0\t4.6\n"
    "20\t1.0\t1.8\t2.4\n"
    "30  3  0.0  0.0\n"  # spaces also separate columns
)


def test_load_eth_ucy_interpolates_in_time(tmp_path: Path) -> None:
    f = tmp_path / "eth.txt"
    f.write_text(ETH_TEXT)
    c = load_eth_ucy(f)
    assert c.ids.tolist() == [1, 2, 3]
    np.testing.assert_allclose(c.positions(0.2), [[1, 1.2, 2.0], [2, 5.0, 4.8]])  # halfway: frame 5
    np.testing.assert_allclose(c.positions(0.6), [[1, 1.6, 2.2]])
    np.testing.assert_allclose(c.positions(1.2), [[3, 0.0, 0.0]])


def test_load_eth_ucy_placement_and_window(tmp_path: Path) -> None:
    f = tmp_path / "eth.txt"
    f.write_text("# comment\n\n100 1 1.0 2.0\n110 1 2.0 2.0\n120 1 3.0 2.0\n")
    c = load_eth_ucy(f, offset=(10.0, -1.0), scale=2.0)
    np.testing.assert_allclose(c.positions(0.0), [[1, 12.0, 3.0]])  # first frame is t = 0
    w = load_eth_ucy(f, time_window=(0.4, 0.8))
    np.testing.assert_allclose(w.positions(0.0), [[1, 2.0, 2.0]])
    assert w.time_span == pytest.approx((0.0, 0.4))
    with pytest.raises(ValueError, match="no observation inside"):
        load_eth_ucy(f, time_window=(5.0, 6.0))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0 1 1.0 2.0\n10 1 2.0\n", ":2: expected 4 columns"),
        ("0 1 1.0 2.0\n10 1 2.0 abc\n", ":2: non-numeric"),
        ("0 1 1.0 2.0\n10 1 2.0 nan\n", ":2: non-finite"),
        ("0 1.5 1.0 2.0\n", ":1: frame and id must be integers"),
        ("10 1 1.0 2.0\n0 1 2.0 2.0\n", ":2: .*unsorted frames"),
        ("0 1 1.0 2.0\n0 1 2.0 2.0\n", ":2: id 1 appears twice"),
        ("\n# nothing\n", "empty file"),
    ],
)
def test_load_eth_ucy_errors_name_the_line(tmp_path: Path, text: str, match: str) -> None:
    f = tmp_path / "bad.txt"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_eth_ucy(f)


def test_load_eth_ucy_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        load_eth_ucy(tmp_path / "missing.txt")
    f = tmp_path / "ok.txt"
    f.write_text("0 1 0 0\n")
    with pytest.raises(ValueError, match="scale"):
        load_eth_ucy(f, scale=0.0)
    with pytest.raises(ValueError, match="offset"):
        load_eth_ucy(f, offset=(1.0,))
    with pytest.raises(ValueError, match="time_window"):
        load_eth_ucy(f, time_window=(2.0, 1.0))


# ---------------------------------------------------------------------- placement, runs, loops


def _walk_file(tmp_path: Path) -> Path:
    """Person 1 walks +x at 1 m/s over frames 0..90 (3.6 s); person 2 appears at frame 40 at
    (5, 5) and walks +y until frame 70; person 3 is seen from frame 80 to 90."""
    lines = [f"{f}\t1\t{0.04 * f:.2f}\t0.0" for f in range(0, 100, 10)]
    lines += [f"{f}\t2\t5.0\t{5.0 + 0.04 * (f - 40):.2f}" for f in range(40, 80, 10)]
    lines += [f"{f}\t3\t-1.0\t-1.0" for f in (80, 90)]
    lines.sort(key=lambda s: int(s.split()[0]))
    f = tmp_path / "walk.txt"
    f.write_text("\n".join(lines) + "\n")
    return f


def test_axes_scale_rotation_and_offset_compose_in_order(tmp_path: Path) -> None:
    f = tmp_path / "one.txt"
    f.write_text("0 1 1.0 2.0\n")
    at = lambda **kw: load_eth_ucy(f, **kw).positions(0.0)[0, 1:]  # noqa: E731
    np.testing.assert_allclose(at(axes=["y", "x"]), [2.0, 1.0])
    np.testing.assert_allclose(at(axes=["-x", "y"]), [-1.0, 2.0])
    np.testing.assert_allclose(at(axes=["x", "-y"]), [1.0, -2.0])
    np.testing.assert_allclose(at(rotation_deg=90.0), [-2.0, 1.0], atol=1e-12)
    # axes, then scale, then rotation about the file's origin, then the offset
    np.testing.assert_allclose(
        at(axes=["y", "x"], scale=2.0, rotation_deg=90.0, offset=(10.0, 20.0)), [10.0 - 2.0, 20.0 + 4.0], atol=1e-12
    )
    assert axis_matrix(("x", "y")).tolist() == [[1.0, 0.0], [0.0, 1.0]]
    for bad in (["x", "x"], ["x"], ["x", "z"], "xy"):
        with pytest.raises(ValueError, match="axes must name x and y once each"):
            load_eth_ucy(f, axes=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rotation_deg"):
        load_eth_ucy(f, rotation_deg=float("nan"))


def test_each_run_starts_at_its_own_offset(tmp_path: Path) -> None:
    base = load_eth_ucy(_walk_file(tmp_path))
    rec = RecordedCrowd(base, run_offset_s=1.0)
    assert rec.period == pytest.approx(3.6 + 0.4)  # span + one frame step
    assert rec.for_run(0) is base  # run 0 replays the file as before
    assert [rec.offset(r) for r in (0, 1, 3, 4, 5)] == pytest.approx([0.0, 1.0, 3.0, 0.0, 1.0])  # modulo the period
    run1 = rec.for_run(1)
    for t in (0.0, 0.5, 1.3, 2.5):
        np.testing.assert_allclose(run1.positions(t), base.positions(t + 1.0), atol=1e-12)
    assert run1.time_span == pytest.approx((0.0, 2.6))  # without loop: the rest of the recording
    with pytest.raises(ValueError, match="run_offset_s"):
        RecordedCrowd(base, run_offset_s=-1.0)
    with pytest.raises(ValueError, match="loop"):
        RecordedCrowd(base, loop="yes")  # type: ignore[arg-type]


def test_loop_never_carries_anyone_across_the_seam(tmp_path: Path) -> None:
    base = load_eth_ucy(_walk_file(tmp_path))
    rec = RecordedCrowd(base, run_offset_s=1.0, loop=True, duration=20.0)
    crowd = rec.for_run(1)
    assert crowd.time_span == pytest.approx((0.0, 20.0))
    # nobody jumps: every track moves at the recorded 1 m/s at most
    for t, xy in crowd.tracks():
        if t.size > 1:
            step = np.hypot(*np.diff(xy, axis=0).T)
            dt = np.diff(t)
            assert (step <= 1.0 * dt + 1e-9).all()
    # who is present, and where, is the recording at (t + offset) mod period, under new ids
    for t in np.arange(0.0, 20.0, 0.13) + 0.005:  # off the frame times (no ties at appearances)
        file_t = math.fmod(t + 1.0, rec.period)
        want = base.positions(file_t)
        got = crowd.positions(t)
        assert sorted(got[:, 0] % rec.id_stride) == sorted(want[:, 0])
        np.testing.assert_allclose(
            got[np.argsort(got[:, 0] % rec.id_stride), 1:], want[np.argsort(want[:, 0]), 1:], atol=1e-9
        )
    # each repetition is a different person to the tracker
    assert len(set(crowd.ids.tolist())) == len(crowd) > len(base)
    # in the seam (file times 3.6..4.0) nobody is present
    assert crowd.positions(2.8).shape == (0, 3) and crowd.positions(2.8 + rec.period).shape == (0, 3)


def test_appearances_and_people_appearing_near_the_robot(tmp_path: Path) -> None:
    crowd = load_eth_ucy(_walk_file(tmp_path))
    ids, times, xy = crowd.appearances(-1.0, 10.0)
    assert ids.tolist() == [1, 2, 3]
    np.testing.assert_allclose(times, [0.0, 1.6, 3.2])
    np.testing.assert_allclose(xy, [[0.0, 0.0], [5.0, 5.0], [-1.0, -1.0]])
    assert crowd.appearances(0.0, 1.6)[0].tolist() == [2]  # (t0, t1]
    assert crowd.appears_near(1.6, [5.5, 5.0]).tolist() == [2]  # within 1 m, in the last 0.2 s
    assert crowd.appears_near(1.6, [5.5, 5.0], radius=0.4).tolist() == []
    assert crowd.appears_near(1.9, [5.5, 5.0]).tolist() == []  # appeared before (1.7, 1.9]
    assert crowd.appears_near(1.9, [5.5, 5.0], since=1.5).tolist() == [2]
    assert crowd.appears_near(0.0, [0.5, 0.0]).tolist() == [1]  # present at the start: appears at 0
    looped = RecordedCrowd(crowd, loop=True, duration=10.0).for_run(0)
    again = looped.appearances(0.0, 10.0)
    assert (again[0] % 10).tolist() == [2, 3, 1, 2, 3, 1, 2]  # every repetition appears anew
    np.testing.assert_allclose(again[1], [1.6, 3.2, 4.0, 5.6, 7.2, 8.0, 9.6])


def test_the_benchmark_replays_a_file_crowd_per_run(tmp_path: Path) -> None:
    from bench.config import bench_config_from_mapping
    from bench.episodes import EpisodeFactory, Job

    path = _walk_file(tmp_path)
    crowd_cfg = {
        "kind": "file",
        "path": str(path),
        "run_offset_s": 1.0,
        "loop": True,
        "duration": 12.0,
        "axes": ["y", "x"],
        "rotation_deg": 0.0,
        "offset": [2.0, 3.0],
    }
    factory = EpisodeFactory(
        bench_config_from_mapping({"crowds": ["eth"], "crowd_configs": {"eth": crowd_cfg}, "runs": 3})
    )
    run0 = factory.crowd(Job("map1", 300, "eth", 0, "risk_rrt"))
    run1 = factory.crowd(Job("map1", 300, "eth", 1, "risk_rrt"))
    np.testing.assert_allclose(run0.positions(0.0)[:, 1:], [[2.0, 3.0]])  # person 1 at file (0, 0)
    np.testing.assert_allclose(run1.positions(0.0)[:, 1:], [[2.0, 3.0 + 1.0]])  # 1 s later: x_file 1 -> y
    assert factory.crowd(Job("map1", 300, "eth", 1, "nmr_rrt")) is run1  # shared by the planners of a run


def test_coordinates_beyond_a_million_metres_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "huge.txt"
    path.write_text("0 1 1e308 0.0\n10 1 1e308 0.0\n")
    with pytest.raises(ValueError, match=r"huge.txt:1: coordinate beyond 1e\+06 m"):
        load_eth_ucy(path)
    path.write_text("0 1 1.0 0.0\n10 1 2.0 0.0\n")
    with pytest.raises(ValueError, match=r"scale 1e\+300 and offset .* put people beyond"):
        load_eth_ucy(path, scale=1e300)
