"""A closed loop on a map of your own: a ROS map file, your robot's kinematics, your people.

Run from any folder after installing the package (``pip install .``; the plugin alone suffices)::

    python examples/own_map_loop.py                      # writes a small office map and drives through it
    python examples/own_map_loop.py --map my_map.yaml --start 1 1 0 --goal 8 6

Without ``--map`` it writes a 12 x 8 m office (two rooms joined by a 1.2 m door) as a real
``map_server`` pair (``office.pgm`` + ``office.yaml``) into a temporary folder and loads it from
there, as your stack would. Two people walk back and forth through the door. The robot here is a
stand-in for yours: it executes each command exactly for one control period (``planner.config.dt``);
replace :func:`drive` and :func:`people_at` with your odometry and your people tracker.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import cv2
import numpy as np

import plugin


def write_office(folder: Path, resolution: float = 0.05) -> Path:
    """A 12 x 8 m office: outer walls, a wall at x = 6 m with a 1.2 m door; returns the map.yaml."""
    h, w = int(8.0 / resolution), int(12.0 / resolution)
    img = np.full((h, w), 254, np.uint8)  # 254 = free, 0 = occupied (map_server's trinary image)
    wall = int(0.15 / resolution)
    img[:wall, :] = img[-wall:, :] = img[:, :wall] = img[:, -wall:] = 0
    x = int(6.0 / resolution)
    img[:, x - wall // 2 : x + wall // 2 + 1] = 0
    door = slice(int(3.4 / resolution), int(4.6 / resolution))  # rows: the image's top is y = 8 m
    img[door, x - wall // 2 : x + wall // 2 + 1] = 254
    cv2.imwrite(str(folder / "office.pgm"), img)
    yaml_path = folder / "office.yaml"
    yaml_path.write_text(
        f"image: office.pgm\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return yaml_path


def people_at(t: float) -> np.ndarray:
    """``(2, 3)`` ``[id, x, y]``: two people pacing through the door at 0.8 m/s (your tracker goes here)."""
    phase = (0.8 * t) % 8.0
    x = 2.0 + (phase if phase < 4.0 else 8.0 - phase) * 2.0  # 2 m .. 10 m and back
    return np.array([[1.0, x, 4.0], [2.0, 12.0 - x, 3.6]])


def drive(pose: np.ndarray, command: tuple[float, float], dt: float) -> np.ndarray:
    """The robot after ``dt`` s of ``(v, w)``: exact unicycle motion (your odometry goes here)."""
    v, w = command
    x, y, th = pose
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), th])
    return np.array(
        [
            x + v / w * (math.sin(th + w * dt) - math.sin(th)),
            y - v / w * (math.cos(th + w * dt) - math.cos(th)),
            th + w * dt,
        ]
    )


def run(
    map_yaml: Path, start: np.ndarray, goal: np.ndarray, max_time: float = 60.0, planner_name: str = "namr_rrt"
) -> plugin.Status:
    """Drive from ``start`` (x, y, theta) to ``goal`` (x, y) on ``map_yaml``; returns the final status."""
    occ = plugin.OccupancyMap.from_ros_yaml(map_yaml)
    robot = plugin.RobotModel(v_max=0.8, w_max=1.5, a_max=1.0, length=0.5, width=0.4)  # your robot's limits
    heuristic = plugin.NeuralHeuristic(plugin.OnnxRegionModel(plugin.MAP_AWARE_MODEL), occ)
    try:
        planner = plugin.make_planner(planner_name, occ, robot=robot, heuristic=heuristic, rng=0)
        status = planner.reset(start, goal)
        if status is not plugin.Status.RUNNING:
            print(f"{status.value}: {planner.status_detail}")
            return status
        dt, t, pose = planner.config.dt, 0.0, start.copy()
        while t < max_time:
            res = planner.step(t, pose, people_at(t))
            status = res.status
            if status is plugin.Status.REACHED:
                break
            if (
                res.info.holding_for_people
                and res.info.held_s >= 5.0
                and math.isclose(res.info.held_s % 5.0, 0.0, abs_tol=dt / 2)
            ):
                print(f"t = {t:5.1f} s: waiting for people for {res.info.held_s:.0f} s")
            pose = drive(pose, res.command, dt)
            t += dt
        print(
            f"{status.value} after {t:.1f} s at ({pose[0]:.2f}, {pose[1]:.2f}); "
            f"{res.info.inference_count} network inferences"
        )
        return status
    finally:
        heuristic.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--map", type=Path, default=None, help="a ROS map.yaml (default: write a small office)")
    parser.add_argument("--start", type=float, nargs=3, default=[1.5, 2.0, 0.0], metavar=("X", "Y", "THETA"))
    parser.add_argument("--goal", type=float, nargs=2, default=[10.5, 6.0], metavar=("X", "Y"))
    parser.add_argument("--max-time", type=float, default=60.0, help="simulated seconds before giving up")
    parser.add_argument("--planner", default="namr_rrt", choices=sorted(plugin.PLANNER_NAMES))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        map_yaml = args.map if args.map is not None else write_office(Path(tmp))
        status = run(map_yaml, np.array(args.start), np.array(args.goal), args.max_time, args.planner)
    raise SystemExit(
        0 if status in (plugin.Status.REACHED, plugin.Status.RUNNING, plugin.Status.STOPPED_NO_SAFE_TRAJECTORY) else 1
    )


if __name__ == "__main__":
    main()
