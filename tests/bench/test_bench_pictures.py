"""Pictures: snapshot selection over an episode of unknown length, overlays, video frames."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np

from bench import draw
from plugin.interfaces import CycleInfo, Status, StepResult
from plugin.world.occupancy import OccupancyMap


class FakePlanner:
    """Introspection as TreePlanner exposes it: root_tree(), subtrees(), region, waypoints."""

    region = np.array([[1.0, 1.0], [1.1, 1.0]])
    waypoints = np.array([[2.0, 2.0], [4.0, 2.0]])

    def root_tree(self):
        return np.array([[0.5, 0.5], [0.8, 0.6]]), np.array([-1, 0])

    def subtrees(self):
        return [(np.array([[3.0, 3.0], [3.2, 3.1]]), np.array([[np.nan, np.nan], [3.0, 3.0]]))]


def cycle(k: int, dt: float = 0.2) -> SimpleNamespace:
    result = StepResult(
        Status.RUNNING, (0.5, 0.0), np.array([[0.5, 0.5, 0.0], [0.6, 0.5, 0.0]]), np.zeros(2), CycleInfo(bias=0.7)
    )
    return SimpleNamespace(
        cycle=k,
        now=k * dt,
        pose=np.array([0.5 + 0.01 * k, 0.5, 0.0]),
        pedestrians=np.array([[3.0, 2.0, 2.0]]),
        result=result,
        planner=FakePlanner(),
    )


def test_snapshot_recorder_is_bounded_and_ends_at_the_last_cycle():
    rec = draw.SnapshotRecorder(np.array([4.0, 4.0]), count=6)
    for k in range(1000):
        rec(cycle(k))
        assert len(rec.kept) <= 12
    chosen = rec.select()
    assert len(chosen) == 6
    times = [s.now for s in chosen]
    assert times == sorted(times) and len(set(times)) == 6
    assert times[-1] == 999 * 0.2 and times[0] == 0.0
    assert max(np.diff(times)) < 2.5 * min(np.diff(times))  # evenly spread, up to the decimation
    assert chosen[-1].executed.shape == (1000, 2) and chosen[-1].bias == 0.7
    short = draw.SnapshotRecorder(np.array([4.0, 4.0]), count=6)
    for k in range(3):
        short(cycle(k))
    assert [s.now for s in short.select()] == [0.0, 0.2, 0.4]


def test_overlay_draws_each_planner_in_its_colour():
    m = OccupancyMap(np.ones((100, 100), bool), resolution=0.054)
    traj = np.column_stack([np.linspace(0.5, 4.5, 50), np.full(50, 2.7)])
    img = draw.trajectory_overlay(m, np.array([0.3, 0.3]), np.array([5.0, 5.0]), {"namr_rrt": traj}, scale=2)
    assert img.shape[0] > 200 and img.shape[1] == 420  # the 200 x 200 map, a legend band below, widened for it
    band = img[200:]
    assert (band < 200).any() and (img[:200, 200:] == 255).all()  # keys drawn below; white beside the map
    row = int(round(m.world_to_grid(np.array([2.5, 2.7]))[1] * 2 + 0.5))
    colour = np.array(draw.PLANNER_COLORS["namr_rrt"])
    assert (np.abs(img[row - 1 : row + 2, 60:140].astype(int) - colour).sum(axis=-1) < 60).any(axis=0).all()


def test_video_recorder_writes_one_frame_per_cycle(tmp_path):
    m = OccupancyMap(np.ones((80, 80), bool), resolution=0.054)
    video = draw.VideoRecorder(tmp_path / "ep.mp4", m, np.array([0.3, 0.3]), np.array([4.0, 4.0]), fps=5.0)
    for k in range(7):
        video(cycle(k))
    path = video.close()
    cap = cv2.VideoCapture(str(path))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, frame = cap.read()
    cap.release()
    assert frames == 7 and ok and frame.shape == (160, 160, 3)
