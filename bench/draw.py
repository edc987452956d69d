"""Pictures with OpenCV: maps, trajectories, search trees, heuristic regions, crowds, videos.

Every function draws in world metres on an image of an :class:`plugin.world.occupancy.OccupancyMap`
scaled by an integer ``scale`` (image pixel = ``scale`` x map cell); images are BGR ``uint8``
``(H * scale, W * scale, 3)`` arrays. Colours follow the paper's figures: start red, goal green,
pedestrians orange, heuristic region yellow, waypoints small red dots, root tree blue; planners
Risk-RRT green, Bi-Risk-RRT purple, Multi-Risk-RRT orange, NMR-RRT blue, NAMR-RRT pink.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from plugin.world.occupancy import OccupancyMap

__all__ = [
    "PLANNER_COLORS",
    "SearchSnapshot",
    "SnapshotRecorder",
    "VideoRecorder",
    "capture_planner",
    "capture_search",
    "draw_pedestrians",
    "draw_points",
    "draw_polyline",
    "draw_robot",
    "draw_start_goal",
    "draw_tree",
    "label",
    "render_map",
    "search_snapshot",
    "tile",
    "trajectory_overlay",
    "write_image",
]

Color = tuple[int, int, int]

#: BGR colour of each planner's trajectory (the paper's Fig. 6 legend).
PLANNER_COLORS: dict[str, Color] = {
    "risk_rrt": (60, 170, 40),
    "bi_risk_rrt": (170, 50, 140),
    "multi_risk_rrt": (0, 140, 255),
    "nmr_rrt": (220, 110, 20),
    "namr_rrt": (180, 80, 255),
}
START_COLOR: Color = (40, 40, 230)
GOAL_COLOR: Color = (60, 180, 60)
PEDESTRIAN_COLOR: Color = (0, 150, 255)
REGION_COLOR: Color = (0, 215, 255)
WAYPOINT_COLOR: Color = (30, 30, 220)
ROOT_TREE_COLOR: Color = (200, 90, 30)
PLANNED_COLOR: Color = (40, 40, 230)
EXECUTED_COLOR: Color = (90, 90, 90)
SUBTREE_COLORS: tuple[Color, ...] = (
    (80, 170, 60),
    (160, 60, 160),
    (40, 120, 200),
    (150, 150, 40),
    (90, 60, 200),
    (60, 160, 160),
    (200, 120, 120),
)


def _pixels(occupancy_map: OccupancyMap, xy: np.ndarray, scale: int) -> np.ndarray:
    """``(..., 2)`` metres -> ``(..., 2)`` int32 image pixels (cell centres at the pixel block centre)."""
    g = occupancy_map.world_to_grid(np.asarray(xy, dtype=np.float64))
    return np.rint((g + 0.5) * scale - 0.5).astype(np.int32)


def render_map(occupancy_map: OccupancyMap, scale: int = 2) -> np.ndarray:
    """The map as an image: free white, obstacles grey. ``scale`` >= 1 image pixels per cell."""
    if isinstance(scale, bool) or not isinstance(scale, int) or scale < 1:
        raise ValueError(f"scale must be an integer >= 1, got {scale!r}")
    gray = np.where(occupancy_map.free, 255, 150).astype(np.uint8)
    img = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    if scale > 1:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    return img


def draw_polyline(
    img: np.ndarray, occupancy_map: OccupancyMap, xy: np.ndarray, color: Color, scale: int, thickness: int = 2
) -> np.ndarray:
    """Draw the ``(K, 2)`` metre polyline ``xy`` (in place; returns ``img``)."""
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] >= 2:
        cv2.polylines(img, [_pixels(occupancy_map, pts, scale)], False, color, thickness, cv2.LINE_AA)
    return img


def draw_points(
    img: np.ndarray, occupancy_map: OccupancyMap, xy: np.ndarray, color: Color, scale: int, radius: int = 1
) -> np.ndarray:
    """Filled dots of ``radius`` image pixels at the ``(K, 2)`` metre points ``xy``."""
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    for p in _pixels(occupancy_map, pts, scale):
        cv2.circle(img, (int(p[0]), int(p[1])), radius, color, -1, cv2.LINE_AA)
    return img


def draw_tree(
    img: np.ndarray,
    occupancy_map: OccupancyMap,
    positions: np.ndarray,
    parents: np.ndarray,
    color: Color,
    scale: int,
    thickness: int = 1,
) -> np.ndarray:
    """Edges of a tree: ``positions (n, 2)`` metres and either ``parents (n,)`` int indices (-1 =
    root) or ``parents (n, 2)`` parent positions in metres (NaN for a root)."""
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    par = np.asarray(parents)
    if par.ndim == 1:
        idx = par.astype(np.int64)
        keep = idx >= 0
        a, b = pos[keep], pos[idx[keep]]
    else:
        par = par.astype(np.float64).reshape(-1, 2)
        finite = np.asarray(np.isfinite(par).all(axis=1))
        a, b = pos[finite], par[finite]
    if a.shape[0]:
        lines = np.stack([_pixels(occupancy_map, a, scale), _pixels(occupancy_map, b, scale)], axis=1)
        cv2.polylines(img, list(lines), False, color, thickness, cv2.LINE_AA)
    return img


def draw_pedestrians(
    img: np.ndarray, occupancy_map: OccupancyMap, pedestrians: np.ndarray, radius_m: float, scale: int
) -> np.ndarray:
    """Orange discs of ``radius_m`` at the ``(M, 3)`` ``[id, x, y]`` pedestrians."""
    peds = np.asarray(pedestrians, dtype=np.float64).reshape(-1, 3)
    r = max(1, int(round(radius_m / occupancy_map.resolution * scale)))
    for p in _pixels(occupancy_map, peds[:, 1:3], scale):
        cv2.circle(img, (int(p[0]), int(p[1])), r, PEDESTRIAN_COLOR, -1, cv2.LINE_AA)
        cv2.circle(img, (int(p[0]), int(p[1])), r, (0, 90, 170), 1, cv2.LINE_AA)
    return img


def draw_robot(
    img: np.ndarray,
    occupancy_map: OccupancyMap,
    pose: np.ndarray,
    length: float,
    width: float,
    scale: int,
    color: Color = (200, 60, 20),
) -> np.ndarray:
    """The robot's rectangular footprint ``length x width`` metres at ``pose (x, y, theta)``."""
    x, y, th = (float(v) for v in np.asarray(pose, dtype=np.float64)[:3])
    c, s = math.cos(th), math.sin(th)
    corners = np.array(
        [[length / 2, width / 2], [length / 2, -width / 2], [-length / 2, -width / 2], [-length / 2, width / 2]]
    )
    world = np.column_stack([x + c * corners[:, 0] - s * corners[:, 1], y + s * corners[:, 0] + c * corners[:, 1]])
    px = _pixels(occupancy_map, world, scale)
    cv2.polylines(img, [px], True, color, 2, cv2.LINE_AA)
    tip = _pixels(occupancy_map, np.array([[x + c * length / 2, y + s * length / 2]]), scale)[0]
    centre = _pixels(occupancy_map, np.array([[x, y]]), scale)[0]
    cv2.line(img, (int(centre[0]), int(centre[1])), (int(tip[0]), int(tip[1])), color, 2, cv2.LINE_AA)
    return img


def draw_start_goal(
    img: np.ndarray, occupancy_map: OccupancyMap, start_xy: np.ndarray, goal_xy: np.ndarray, scale: int
) -> np.ndarray:
    """Start (red) and goal (green) dots."""
    r = max(3, 3 * scale)
    draw_points(img, occupancy_map, np.asarray(start_xy)[:2], START_COLOR, scale, r)
    draw_points(img, occupancy_map, np.asarray(goal_xy)[:2], GOAL_COLOR, scale, r)
    return img


def label(img: np.ndarray, text: str, origin: tuple[int, int] = (6, 18), color: Color = (20, 20, 20)) -> np.ndarray:
    """Text with a white halo at ``origin`` (image pixels)."""
    cv2.putText(img, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 3, cv2.LINE_AA)
    cv2.putText(img, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.5, color, 1, cv2.LINE_AA)
    return img


#: One legend entry: ``(symbol, colour, text)``; symbol is ``line``, ``thin``, ``disc``, ``dot``,
#: ``cross`` or ``box``.
LegendEntry = tuple[str, Color, str]

#: What every map picture shows besides the planners: people, their paths, start, goal.
SCENE_LEGEND: tuple[LegendEntry, ...] = (
    ("dot", START_COLOR, "start"),
    ("dot", GOAL_COLOR, "goal"),
    ("disc", PEDESTRIAN_COLOR, "person"),
)


def with_legend(
    img: np.ndarray, entries: Sequence[LegendEntry], title: str = "", width: int | None = None
) -> np.ndarray:
    """``img`` with a white band below it holding ``title`` and one key per entry (wrapped to the width)."""
    w = img.shape[1] if width is None else width
    rows: list[list[LegendEntry]] = [[]]
    x = 8
    for entry in entries:
        need = 30 + int(cv2.getTextSize(entry[2], cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)[0][0]) + 14
        if rows[-1] and x + need > w:
            rows.append([])
            x = 8
        rows[-1].append(entry)
        x += need
    line_h = 18
    band = np.full((8 + line_h * (len(rows) + (1 if title else 0)), w, 3), 255, np.uint8)
    y = 18
    if title:
        cv2.putText(band, title, (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
        y += line_h
    for row in rows:
        x = 8
        for symbol, color, text in row:
            c = (x + 11, y - 5)
            if symbol in ("line", "thin"):
                cv2.line(band, (x, y - 5), (x + 22, y - 5), color, 3 if symbol == "line" else 1, cv2.LINE_AA)
            elif symbol == "disc":
                cv2.circle(band, c, 6, color, -1, cv2.LINE_AA)
                cv2.circle(band, c, 6, (0, 90, 170), 1, cv2.LINE_AA)
            elif symbol == "dot":
                cv2.circle(band, c, 4, color, -1, cv2.LINE_AA)
            elif symbol == "cross":
                cv2.drawMarker(band, c, color, cv2.MARKER_TILTED_CROSS, 10, 2)
            else:
                cv2.rectangle(band, (x + 5, y - 11), (x + 17, y + 1), color, 2)
            cv2.putText(band, text, (x + 30, y), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)
            x += 30 + int(cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)[0][0]) + 14
        y += line_h
    if img.shape[1] < w:
        img = np.hstack([img, np.full((img.shape[0], w - img.shape[1], 3), 255, np.uint8)])
    return np.vstack([img, band])


def trajectory_overlay(
    occupancy_map: OccupancyMap,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    trajectories: Mapping[str, np.ndarray],
    *,
    pedestrians: np.ndarray | None = None,
    pedestrian_radius: float = 0.3,
    crowd_tracks: Sequence[np.ndarray] = (),
    title: str = "",
    labels: Mapping[str, str] | None = None,
    failed: Sequence[str] = (),
    scale: int = 2,
) -> np.ndarray:
    """All planners' executed trajectories on one map (the paper's Fig. 6).

    Args:
        trajectories: planner name -> ``(K, 2+)`` metres (``x, y`` in the first two columns, or
            ``t, x, y, ...`` when there are 4 columns).
        pedestrians: ``(M, 3)`` ``[id, x, y]`` drawn as discs (e.g. the crowd at t = 0).
        crowd_tracks: pedestrians' paths ``(K_i, 2)`` metres, drawn thin.
        labels: planner name -> legend text (defaults to the name).
        failed: planners whose run failed: a cross marks where their trajectory ended.
    """
    img = render_map(occupancy_map, scale)
    for track in crowd_tracks:
        draw_polyline(img, occupancy_map, track, (170, 200, 240), scale, 1)
    if pedestrians is not None:
        draw_pedestrians(img, occupancy_map, pedestrians, pedestrian_radius, scale)
    for name, traj in trajectories.items():
        arr = np.asarray(traj, dtype=np.float64)
        xy = arr[:, 1:3] if arr.ndim == 2 and arr.shape[1] == 4 else arr.reshape(-1, 2)
        draw_polyline(img, occupancy_map, xy, PLANNER_COLORS.get(name, (0, 0, 0)), scale, 2)
        if name in failed and xy.shape[0]:
            end = _pixels(occupancy_map, xy[-1], scale)
            cv2.drawMarker(img, (int(end[0]), int(end[1])), (0, 0, 0), cv2.MARKER_TILTED_CROSS, 6 * scale, 2)
    draw_start_goal(img, occupancy_map, start_xy, goal_xy, scale)
    entries: list[LegendEntry] = [
        ("line", PLANNER_COLORS.get(name, (0, 0, 0)), (labels or {}).get(name, name)) for name in trajectories
    ]
    entries += list(SCENE_LEGEND)
    if crowd_tracks:
        entries.append(("thin", (170, 200, 240), "people's paths"))
    if failed:
        entries.append(("cross", (0, 0, 0), "where a failed run ended"))
    return with_legend(img, entries, title, width=max(img.shape[1], 420))


@dataclass(frozen=True)
class SearchSnapshot:
    """The planner's search state at one cycle (for the paper's Fig. 4).

    All coordinates in metres. ``root_positions (n, 2)`` with ``root_parents (n,)`` int (-1 root);
    ``subtrees``: per sub-tree ``(positions (k, 2), parent positions (k, 2), NaN for a root)``;
    ``region (P, 2)`` and ``waypoints (W, 2)`` or None; ``planned (K, 3)`` selected branch;
    ``executed (J, 2)`` robot path so far; ``pedestrians (M, 3)``.
    """

    now: float
    pose: np.ndarray
    goal: np.ndarray
    root_positions: np.ndarray
    root_parents: np.ndarray
    subtrees: list[tuple[np.ndarray, np.ndarray]]
    region: np.ndarray | None
    waypoints: np.ndarray | None
    planned: np.ndarray
    executed: np.ndarray
    pedestrians: np.ndarray
    bias: float | None = None


def capture_search(record: Any, goal_xy: np.ndarray, executed: np.ndarray) -> SearchSnapshot:
    """A :class:`SearchSnapshot` of a :class:`bench.sim.CycleRecord` (:func:`capture_planner` of its
    planner at the cycle's instant, pose, plan and crowd)."""
    return capture_planner(
        record.planner,
        goal_xy,
        now=float(record.now),
        pose=record.pose,
        planned=record.result.trajectory,
        executed=executed,
        pedestrians=record.pedestrians,
        bias=record.result.info.bias,
    )


def capture_planner(
    planner: Any,
    goal_xy: np.ndarray,
    *,
    now: float,
    pose: np.ndarray,
    planned: np.ndarray | None = None,
    executed: np.ndarray | None = None,
    pedestrians: np.ndarray | None = None,
    bias: float | None = None,
) -> SearchSnapshot:
    """A :class:`SearchSnapshot` of ``planner``'s search as it stands, via its introspection
    (``root_tree()``, ``subtrees()``, ``region``, ``waypoints``; missing parts empty).

    Args:
        goal_xy: ``(2,)`` m. now: s. pose: ``(3,)`` robot pose (m, rad).
        planned: ``(T, >= 2)`` the chosen branch (m); None: none. executed: ``(K, 2)`` driven
            path (m); None: the pose alone. pedestrians: ``(M, >= 3)`` ``[id, x, y]``; None: nobody.
        bias: the guide's bias, for the title.
    """
    if hasattr(planner, "root_tree"):
        root_pos, root_par = planner.root_tree()
    else:
        root_pos, root_par = np.zeros((0, 2)), np.zeros(0, np.int64)
    subtrees = list(planner.subtrees()) if hasattr(planner, "subtrees") else []
    region = getattr(planner, "region", None)
    waypoints = getattr(planner, "waypoints", None)
    pose_arr = np.asarray(pose, dtype=np.float64).copy()
    return SearchSnapshot(
        now=float(now),
        pose=pose_arr,
        goal=np.asarray(goal_xy, dtype=np.float64).copy(),
        root_positions=np.asarray(root_pos, dtype=np.float64).copy(),
        root_parents=np.asarray(root_par).copy(),
        subtrees=[(np.asarray(a, float).copy(), np.asarray(b, float).copy()) for a, b in subtrees],
        region=None if region is None else np.asarray(region, dtype=np.float64).copy(),
        waypoints=None if waypoints is None else np.asarray(waypoints, dtype=np.float64).copy(),
        planned=np.zeros((0, 3)) if planned is None else np.asarray(planned, dtype=np.float64).copy(),
        executed=(pose_arr[None, :2] if executed is None else np.asarray(executed, dtype=np.float64))
        .reshape(-1, 2)
        .copy(),
        pedestrians=np.zeros((0, 3)) if pedestrians is None else np.asarray(pedestrians, dtype=np.float64).copy(),
        bias=None if bias is None else float(bias),
    )


class SnapshotRecorder:
    """An ``on_cycle`` hook for :func:`bench.sim.run_episode` keeping search snapshots evenly
    spread over an episode of unknown length, in bounded memory.

    It keeps a snapshot every ``every`` cycles, doubling ``every`` (and dropping every other
    snapshot) whenever more than ``2 * count`` are held, plus the latest cycle's.
    :meth:`select` then picks ``count`` of them, the last one at the final cycle.
    """

    def __init__(self, goal_xy: np.ndarray, count: int = 6) -> None:
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"count must be an integer >= 1, got {count!r}")
        self.goal = np.asarray(goal_xy, dtype=np.float64)
        self.count = count
        self.every = 1
        self.kept: list[SearchSnapshot] = []
        self.latest: SearchSnapshot | None = None
        self._executed: list[np.ndarray] = []

    def __call__(self, record: Any) -> None:
        self._executed.append(np.asarray(record.pose[:2], float))
        snap = capture_search(record, self.goal, np.asarray(self._executed))
        self.latest = snap
        if record.cycle % self.every == 0:
            self.kept.append(snap)
            if len(self.kept) > 2 * self.count:
                self.kept = self.kept[::2]
                self.every *= 2

    def select(self) -> list[SearchSnapshot]:
        """``count`` snapshots in time order (fewer for a shorter episode), ending at the final cycle."""
        if self.latest is None:
            return []
        pool = [s for s in self.kept if s.now < self.latest.now]
        want = self.count - 1
        if want == 0:
            return [self.latest]
        if len(pool) > want:
            pool = [pool[int(round(i))] for i in np.linspace(0, len(pool) - 1, want)]
        return pool + [self.latest]


def search_snapshot(
    occupancy_map: OccupancyMap,
    snap: SearchSnapshot,
    start_xy: np.ndarray,
    *,
    robot_size: tuple[float, float] = (0.45, 0.45),
    pedestrian_radius: float = 0.3,
    scale: int = 2,
    title: str | None = None,
) -> np.ndarray:
    """One search-process picture: region (yellow), sub-trees (colours), root tree (blue),
    waypoints (small red), planned branch (red), executed path (grey), crowd, robot, start, goal."""
    img = render_map(occupancy_map, scale)
    if snap.region is not None and snap.region.size:
        draw_points(img, occupancy_map, snap.region, REGION_COLOR, scale, max(1, scale // 2))
    for i, (pos, par) in enumerate(snap.subtrees):
        color = SUBTREE_COLORS[i % len(SUBTREE_COLORS)]
        draw_tree(img, occupancy_map, pos, par, color, scale, 1)
        draw_points(img, occupancy_map, pos, color, scale, 1)
    draw_tree(img, occupancy_map, snap.root_positions, snap.root_parents, ROOT_TREE_COLOR, scale, 1)
    if snap.waypoints is not None and snap.waypoints.size:
        draw_points(img, occupancy_map, snap.waypoints, WAYPOINT_COLOR, scale, max(2, scale))
    draw_polyline(img, occupancy_map, snap.executed, EXECUTED_COLOR, scale, 2)
    if snap.planned.size:
        draw_polyline(img, occupancy_map, snap.planned[:, :2], PLANNED_COLOR, scale, 2)
    draw_pedestrians(img, occupancy_map, snap.pedestrians, pedestrian_radius, scale)
    draw_robot(img, occupancy_map, snap.pose, robot_size[0], robot_size[1], scale)
    draw_start_goal(img, occupancy_map, start_xy, snap.goal, scale)
    text = title if title is not None else f"t = {snap.now:.1f} s"
    if snap.bias is not None:
        text += f"  bias {snap.bias:.2f}"
    label(img, text)
    return img


#: The key of :func:`search_snapshot` pictures (drawn once below a tiled set).
SEARCH_LEGEND: tuple[LegendEntry, ...] = (
    ("dot", REGION_COLOR, "network region"),
    ("dot", WAYPOINT_COLOR, "waypoints"),
    ("thin", ROOT_TREE_COLOR, "root tree"),
    ("thin", SUBTREE_COLORS[0], "sub-trees"),
    ("line", PLANNED_COLOR, "chosen branch"),
    ("line", EXECUTED_COLOR, "driven path"),
    ("box", (200, 60, 20), "robot"),
) + SCENE_LEGEND


def tile(images: Sequence[np.ndarray], cols: int = 3, pad: int = 6) -> np.ndarray:
    """Images of equal size on a white grid of ``cols`` columns."""
    if not images:
        raise ValueError("tile needs at least one image")
    h, w = images[0].shape[:2]
    if any(im.shape[:2] != (h, w) for im in images):
        raise ValueError("tile needs images of equal size")
    cols = max(1, min(cols, len(images)))
    rows = math.ceil(len(images) / cols)
    out = np.full((rows * h + (rows + 1) * pad, cols * w + (cols + 1) * pad, 3), 255, np.uint8)
    for i, im in enumerate(images):
        r, c = divmod(i, cols)
        y, x = pad + r * (h + pad), pad + c * (w + pad)
        out[y : y + h, x : x + w] = im
    return out


def write_image(path: str | Path, img: np.ndarray) -> Path:
    """Write ``img`` (PNG by the suffix); the folder is created. Raises ``OSError`` on failure."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), img):
        raise OSError(f"could not write image {p}")
    return p


class VideoRecorder:
    """An ``on_cycle`` hook for :func:`bench.sim.run_episode` writing one frame per cycle (MP4).

    Args:
        path: output ``.mp4`` file.
        occupancy_map, start_xy, goal_xy: the episode's map and problem.
        fps: frames per second of the video (1 / dt plays in real time).
        every: keep every k-th cycle.
        robot_size, pedestrian_radius, scale: as in :func:`search_snapshot`.
    """

    def __init__(
        self,
        path: str | Path,
        occupancy_map: OccupancyMap,
        start_xy: np.ndarray,
        goal_xy: np.ndarray,
        *,
        fps: float = 10.0,
        every: int = 1,
        robot_size: tuple[float, float] = (0.45, 0.45),
        pedestrian_radius: float = 0.3,
        scale: int = 2,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.map = occupancy_map
        self.start = np.asarray(start_xy, float)
        self.goal = np.asarray(goal_xy, float)
        self.every = max(1, int(every))
        self.kw: dict[str, Any] = {"robot_size": robot_size, "pedestrian_radius": pedestrian_radius, "scale": scale}
        h, w = occupancy_map.shape
        self._size = (w * scale, h * scale)
        self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter.fourcc(*"mp4v"), float(fps), self._size)
        if not self._writer.isOpened():
            raise OSError(f"cannot open a video writer for {self.path}")
        self._executed: list[np.ndarray] = []
        self.frames = 0

    def __call__(self, record: Any) -> None:
        self._executed.append(np.asarray(record.pose[:2], float))
        if record.cycle % self.every:
            return
        snap = capture_search(record, self.goal, np.asarray(self._executed))
        self._writer.write(search_snapshot(self.map, snap, self.start, **self.kw))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file; returns its path."""
        self._writer.release()
        return self.path
