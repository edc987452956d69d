"""Build and run one benchmark episode: scenario, crowd, heuristic, planner, simulator.

:class:`EpisodeFactory` holds one :class:`bench.config.BenchConfig` and caches what is
shared between runs of one process (scenarios, file maps and their ``.scen`` problems, the ONNX
session, file crowds, shortest-path bounds, the most recent synthetic crowds). The runner's workers and the picture stage (which
re-runs an episode to look inside the planner) both use it, so a re-run is the same episode.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
import zlib
from pathlib import Path
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from bench.config import BenchConfig
from bench.oneshot import OneShotResult, oneshot_config, plan_once, unsolved_picture_name
from plugin.interfaces import CrowdPredictor, HeuristicStats
from plugin.world.crowd import CrowdConfig
from plugin.world.occupancy import OccupancyMap
from plugin.planners import config_class, make_planner
from plugin.planners.config import RiskRRTConfig, config_from_mapping
from plugin.world.robot import RobotModel
from bench.crowds import make_crowd, make_reactive_crowd
from bench.filemaps import file_scenario, load_map_file
from bench.scenarios import Scenario, make_scenario
from bench.sim import CrowdSource, EpisodeResult, SimConfig, run_episode
from bench.yielding import YieldingCrowd
from plugin.guidance.standin import ShortestPathHeuristic, cost_to_go
from bench.placement import RecordingSet, place_recorded_crowd, recorded_data_dir
from bench.recorded import RecordedCrowd, recorded_crowd
from plugin.world.movingai import ScenProblem, load_scen, problem_start_goal

__all__ = ["EpisodeFactory", "Job", "derive_seed", "shortest_path_length"]

#: Planners that need a region heuristic.
NEURAL_PLANNERS = ("nmr_rrt", "namr_rrt")


def derive_seed(seed: int, *parts: str | int) -> int:
    """A 63-bit seed that depends only on ``seed`` and ``parts`` (names hashed with CRC-32)."""
    words = [int(seed)] + [zlib.crc32(p.encode()) if isinstance(p, str) else int(p) for p in parts]
    return int(np.random.SeedSequence(words).generate_state(1, np.uint64)[0] >> np.uint64(1))


def shortest_path_length(
    occupancy_map: OccupancyMap, start_xy: np.ndarray, goal_xy: np.ndarray, clearance: float
) -> float | None:
    """Length in metres of the shortest 8-connected grid path whose cells keep ``clearance``
    metres from obstacles (octile Dijkstra of :func:`plugin.guidance.standin.cost_to_go`, no corner
    cutting), from the start cell to the goal cell; None when there is none.

    It bounds a trajectory's length from below up to the grid metric: octile paths are up to
    ~8 % longer than any-angle ones, and the goal region's radius is not subtracted.
    """
    passable = occupancy_map.free & (occupancy_map.distance_field_m >= clearance)
    gx, gy = (int(v) for v in occupancy_map.world_to_cell(np.asarray(goal_xy, float)))
    sx, sy = (int(v) for v in occupancy_map.world_to_cell(np.asarray(start_xy, float)[:2]))
    h, w = passable.shape
    if not (0 <= gx < w and 0 <= gy < h and 0 <= sx < w and 0 <= sy < h) or not passable[gy, gx]:
        return None
    cost = cost_to_go(passable, (gx, gy))[sy, sx]
    return float(cost * occupancy_map.resolution) if math.isfinite(cost) else None


@dataclass(frozen=True, order=True)
class Job:
    """One run of one cell."""

    map: str
    size: int
    crowd: str
    run: int
    planner: str

    @property
    def key(self) -> str:
        """Unique id of the run in ``results.jsonl``: ``map/size/crowd/planner/run``."""
        return f"{self.map}/{self.size}/{self.crowd}/{self.planner}/{self.run}"

    def fields(self) -> dict[str, Any]:
        """The identifying fields every ``results.jsonl`` line starts with."""
        return {
            "key": self.key,
            "map": self.map,
            "size": self.size,
            "crowd": self.crowd,
            "planner": self.planner,
            "run": self.run,
        }


class EpisodeFactory:
    """Everything needed to run the episodes of one benchmark config, with per-process caches."""

    def __init__(self, cfg: BenchConfig, crowd_cache: int = 4) -> None:
        self.cfg = cfg
        self.robot = config_from_mapping(RobotModel, cfg.robot, "robot")
        sim_extra = dict(cfg.sim)
        for key in ("dt", "goal_tolerance", "max_time"):
            if key in sim_extra:
                raise ValueError(
                    f"sim.{key} is not a benchmark setting (dt and goal_tolerance come from each planner's config, max_time is top-level)"
                )
        valid = [f.name for f in dataclasses.fields(SimConfig) if f.name not in ("dt", "goal_tolerance", "max_time")]
        unknown = sorted(set(sim_extra) - set(valid))
        if unknown:
            raise ValueError(f"unknown sim key(s) {unknown}; valid keys: {valid}")
        self._sim_extra = sim_extra
        self.pedestrian_radius = float(SimConfig(**sim_extra).pedestrian_radius)
        if "pedestrian_radius" in cfg.prediction:
            raise ValueError(
                "prediction.pedestrian_radius is not a benchmark setting (the planners use sim.pedestrian_radius)"
            )
        self.crowd_config = config_from_mapping(
            CrowdConfig, {**cfg.prediction, "pedestrian_radius": self.pedestrian_radius}, "prediction"
        )
        self.heuristic_kind = cfg.heuristic.resolved_kind()
        self._scenarios: dict[tuple[str, int, int | None], Scenario] = {}
        self._file_maps: dict[str, OccupancyMap] = {}
        self._scen_files: dict[str, list[ScenProblem]] = {}
        self._file_crowds: dict[str, RecordedCrowd] = {}
        self._recordings: dict[str, RecordingSet] = {}
        self._crowds: OrderedDict[tuple[str, int, str, int], CrowdSource] = OrderedDict()
        self._crowd_cache = int(crowd_cache)
        self._bounds: dict[tuple[str, int, int | None], float | None] = {}
        self._model: Any = None
        self._planner_cfgs: dict[str, RiskRRTConfig] = {name: self.planner_config(name) for name in cfg.planners}

    # ------------------------------------------------------------------ parts
    def planner_config(self, name: str) -> RiskRRTConfig:
        """Planner ``name``'s config: ``planner_configs[name]`` with the sweep's ``budget``."""
        values = dict(self.cfg.planner_configs.get(name, {}))
        values["budget"] = self.cfg.budget
        return config_from_mapping(config_class(name), values)

    def sim_config(self, planner: str) -> SimConfig:
        """The simulator settings of a run of ``planner`` (its ``dt`` and ``goal_tolerance``)."""
        pc = self._planner_cfgs.get(planner) or self.planner_config(planner)
        return SimConfig(dt=pc.dt, goal_tolerance=pc.goal_tolerance, max_time=self.cfg.max_time, **self._sim_extra)

    def scenario(self, map_name: str, size: int, run: int = 0) -> Scenario:
        """The map, start and goal of ``map_name`` at ``size`` px for run ``run`` (cached).

        A file map ignores ``size``; its start and goal are the config's, or row
        :meth:`scen_row` of its ``.scen`` file.
        """
        spec = self.cfg.map_spec(map_name)
        if spec.get("kind") != "file":
            key: tuple[str, int, int | None] = (map_name, int(size), None)
            if key not in self._scenarios:
                self._scenarios[key] = make_scenario(spec["scenario"], int(size), float(spec["resolution"]))
            return self._scenarios[key]
        row = self.scen_row(map_name, run)
        key = (map_name, 0, row)
        if key not in self._scenarios:
            self._scenarios[key] = self._file_scenario(map_name, spec, row)
        return self._scenarios[key]

    def scen_row(self, map_name: str, run: int) -> int | None:
        """The ``.scen`` row of run ``run`` on a file map with ``scen`` (``scen_index``, plus
        ``run`` with ``scen_per_run``); None for other maps."""
        spec = self.cfg.map_spec(map_name)
        if spec.get("kind") != "file" or "scen" not in spec:
            return None
        return int(spec["scen_index"]) + (int(run) if spec["scen_per_run"] else 0)

    def file_map(self, map_name: str) -> OccupancyMap:
        """A file map's grid (loaded once; errors name the config field and the file)."""
        if map_name not in self._file_maps:
            spec = self.cfg.map_spec(map_name)
            image = {k: spec[k] for k in ("negate", "occupied_thresh", "free_thresh") if k in spec}
            try:
                self._file_maps[map_name] = load_map_file(
                    spec["path"], spec.get("resolution"), spec.get("origin", (0.0, 0.0)), **image
                )
            except FileNotFoundError as exc:
                raise FileNotFoundError(f"map_configs.{map_name}.path: {exc}") from None
            except ValueError as exc:
                raise ValueError(f"map_configs.{map_name}.path: {exc}") from None
        return self._file_maps[map_name]

    def scen_problems(self, map_name: str) -> list[ScenProblem]:
        """The problems of a file map's ``.scen`` file (loaded once)."""
        if map_name not in self._scen_files:
            path = self.cfg.map_spec(map_name)["scen"]
            try:
                self._scen_files[map_name] = load_scen(path)
            except FileNotFoundError as exc:
                raise FileNotFoundError(f"map_configs.{map_name}.scen: {exc}") from None
            except ValueError as exc:
                raise ValueError(f"map_configs.{map_name}.scen: {exc}") from None
        return self._scen_files[map_name]

    def _file_scenario(self, map_name: str, spec: dict[str, Any], row: int | None) -> Scenario:
        occ = self.file_map(map_name)
        if row is None:
            start, goal = spec["start"], spec["goal"]
        else:
            problems = self.scen_problems(map_name)
            if row >= len(problems):
                raise ValueError(
                    f"map_configs.{map_name}: row {row} of {spec['scen']} is needed (scen_index {spec['scen_index']}"
                    f"{', one row per run' if spec['scen_per_run'] else ''}) but the file holds {len(problems)} problems"
                )
            made_for, given = Path(problems[row].map_name).name, Path(spec["path"]).name
            if Path(made_for).stem != Path(given).stem:  # room.map and its image room.png are one map
                raise ValueError(
                    f"map_configs.{map_name}.scen: row {row} of {spec['scen']} was made for {made_for!r}, "
                    f"but map_configs.{map_name}.path is {given!r}; give the .scen of this map"
                )
            start, goal = problem_start_goal(problems[row], occ)
        try:
            return file_scenario(occ, start, goal, map_name)
        except ValueError as exc:
            raise ValueError(f"map_configs.{map_name}: {exc}") from None

    def map_label(self, map_name: str, size: int) -> str:
        """How pictures and reports name a map: ``map1, 300 px (16.2 x 16.2 m)`` for a built-in map,
        ``office, 400 x 240 cells (20.0 x 12.0 m)`` for a map file (whose size is its own)."""
        occ = self.scenario(map_name, size).map
        h, w = occ.shape
        metres = f"({occ.width_m:.1f} x {occ.height_m:.1f} m)"
        if self.cfg.map_spec(map_name).get("kind") == "file":
            return f"{map_name}, {w} x {h} cells {metres}"
        return f"{map_name}, {size} px {metres}"

    def check_map(self, map_name: str) -> None:
        """Build a file map's scenarios of the first and last run, so a missing or malformed map
        or ``.scen`` file, a start or goal off the map or too few ``.scen`` rows fail before any run."""
        if self.cfg.map_spec(map_name).get("kind") == "file":
            for run in (0, self.cfg.runs - 1):
                self.scenario(map_name, self.cfg.sizes[0], run)

    def crowd_seed(self, job: Job) -> int:
        """The crowd's seed of a run: the same for every planner of that run."""
        return derive_seed(self.cfg.seed, "crowd", job.map, job.size, job.crowd, job.run)

    def planner_seed(self, job: Job) -> int:
        """The planner's (and heuristic's) seed of a run."""
        return derive_seed(self.cfg.seed, "planner", job.map, job.size, job.crowd, job.run, job.planner)

    def crowd(self, job: Job) -> CrowdSource:
        """The crowd of a run (the last few cached, shared across planners; a reactive one is new
        for every episode: a social-force crowd that sees the robot, or recorded walkers who wait
        for it, :class:`bench.yielding.YieldingCrowd`, over the cached recorded crowd)."""
        spec = self.cfg.crowd_spec(job.crowd)
        if spec.get("react_to_robot") and spec["kind"] == "recorded":  # stateful: one per episode
            return YieldingCrowd(self._replayed(job, spec), self.pedestrian_radius)  # type: ignore[arg-type]
        if spec.get("react_to_robot"):  # stateful (it sees this episode's robot): never shared
            return make_reactive_crowd(
                spec["name"],
                self.scenario(job.map, job.size, job.run),
                self.crowd_seed(job),
                **dict(spec.get("spec") or {}),
            )
        return self._replayed(job, spec)

    def _replayed(self, job: Job, spec: dict[str, Any]) -> CrowdSource:
        """A crowd that does not see the robot: the last few are cached, shared across planners."""
        key = (job.map, job.size, job.crowd, job.run)
        if key in self._crowds:
            self._crowds.move_to_end(key)
            return self._crowds[key]
        if spec["kind"] == "file":
            crowd = self.file_crowd(job.crowd).for_run(job.run)
        elif spec["kind"] == "recorded":
            crowd = self.recorded_crowd(job)
        else:
            crowd = make_crowd(
                spec["name"],
                self.scenario(job.map, job.size, job.run),
                self.crowd_seed(job),
                **dict(spec.get("spec") or {}),
            )
        self._crowds[key] = crowd
        while len(self._crowds) > self._crowd_cache:
            self._crowds.popitem(last=False)
        return crowd

    def file_crowd(self, name: str) -> RecordedCrowd:
        """An ETH/UCY file crowd (loaded once; errors name the file and line); ``.for_run(run)``
        is run ``run``'s crowd (its time offset into the recording, looped or not)."""
        if name not in self._file_crowds:
            spec = self.cfg.crowd_spec(name)
            window = spec.get("time_window")
            self._file_crowds[name] = recorded_crowd(
                spec["path"],
                offset=tuple(spec.get("offset", (0.0, 0.0))),
                scale=float(spec.get("scale", 1.0)),
                time_window=None if window is None else (float(window[0]), float(window[1])),
                seconds_per_frame=float(spec.get("seconds_per_frame", 0.04)),
                rotation_deg=float(spec.get("rotation_deg", 0.0)),
                axes=tuple(spec.get("axes", ("x", "y"))),
                run_offset_s=float(spec.get("run_offset_s", 0.0)),
                loop=bool(spec.get("loop", False)),
                duration=float(spec.get("duration", 730.0)),
            )
        return self._file_crowds[name]

    def recordings(self, name: str) -> RecordingSet:
        """The ETH/UCY files of a ``kind: recorded`` crowd's folder (``data_dir``, else
        ``$NAMR_ETHUCY_DIR``), read once; a missing or unset folder, or one without a usable
        ``*.txt`` file, is a one-line error naming the folder and the variable."""
        if name not in self._recordings:
            spec = self.cfg.crowd_spec(name)
            what = f"crowd {name}"
            folder = recorded_data_dir(spec.get("data_dir"), what, f"crowd_configs.{name}.data_dir")
            self._recordings[name] = RecordingSet(
                folder,
                {str(k): float(v) for k, v in dict(spec["time_scales"]).items()},
                float(spec["seconds_per_frame"]),
                float(spec["extent_quantile"]),
                what,
            )
        return self._recordings[name]

    def recorded_crowd(self, job: Job) -> Any:
        """Run ``job.run``'s recorded crowd (:func:`bench.placement.place_recorded_crowd`): drawn from
        the run's crowd seed, so the same for every planner of the run; its ``info`` says which
        file, window, rotation and mirror were drawn and how many walkers and stretches were left out."""
        spec = self.cfg.crowd_spec(job.crowd)
        sc = self.scenario(job.map, job.size, job.run)
        return place_recorded_crowd(
            self.recordings(job.crowd),
            sc.map,
            float(spec["people"]),
            self.crowd_seed(job),
            keep_clear=np.stack([sc.start_pose[:2], sc.goal_xy]),
            radius=self.pedestrian_radius,
            window_s=float(spec["window_s"]),
            window_step_s=float(spec["window_step_s"]),
            duration=float(spec["duration"]),
            max_scale=float(spec["max_scale"]),
            keep_clear_m=float(spec["keep_clear_m"]),
            rotate=bool(spec["rotate"]),
            mirror=bool(spec["mirror"]),
            attempts=int(spec["attempts"]),
            obstacles=str(spec["obstacles"]),
            lead_in_s=float(spec["lead_in_s"]),
        )

    def bound(self, map_name: str, size: int, run: int = 0) -> float | None:
        """Shortest collision-free path length (m) of a scenario at the robot's clearance (per
        ``.scen`` row for a file map with ``scen_per_run``)."""
        key = (map_name, int(size), self.scen_row(map_name, run))
        if key not in self._bounds:
            sc = self.scenario(map_name, size, run)
            self._bounds[key] = shortest_path_length(sc.map, sc.start_pose, sc.goal_xy, self.robot.radius)
        return self._bounds[key]

    def set_bounds(self, bounds: dict[tuple[str, int], float | None]) -> None:
        """Use precomputed :meth:`bound` values of run 0 (computed once in the main process)."""
        for (map_name, size), value in bounds.items():
            self._bounds[(map_name, int(size), self.scen_row(map_name, 0))] = value

    def load_model(self) -> Any:
        """The ONNX region model (one session per process); raises a clear error when unusable."""
        if self._model is None:
            from plugin.guidance.heuristic import OnnxRegionModel

            self._model = OnnxRegionModel(self.cfg.heuristic.model_file(), threads=self.cfg.heuristic.threads)
        return self._model

    def heuristic(self, job: Job, occupancy_map: OccupancyMap) -> Any:
        """A fresh region heuristic for a neural planner's run (None for the others)."""
        if job.planner not in NEURAL_PLANNERS:
            return None
        h = self.cfg.heuristic
        if self.heuristic_kind == "standin":
            return ShortestPathHeuristic(occupancy_map, self.robot.radius, band_m=h.standin_band_m)
        from plugin.guidance.heuristic import NeuralHeuristic

        return NeuralHeuristic(
            self.load_model(),
            occupancy_map,
            threshold=h.threshold,
            max_iter=h.max_iter,
            link_radius_px=h.link_radius_px,
            relaxed_threshold=h.relaxed_threshold,
            deterministic=self.cfg.budget == "iterations",
            seed=self.planner_seed(job) % (2**32),
            clearance_m=self.robot.radius if h.robot_clearance else 0.0,
        )

    def heuristic_label(self) -> str:
        """What the neural planners use, for records and the report."""
        if self.heuristic_kind == "standin":
            return "standin (shortest-path band, no network)"
        return f"onnx:{self.cfg.heuristic.model_path}"

    # ------------------------------------------------------------------ runs
    def run(
        self, job: Job, on_cycle: Any = None, predictor: Callable[[CrowdSource], CrowdPredictor] | None = None
    ) -> tuple[EpisodeResult, dict[str, Any]]:
        """Run one episode; returns the result and the extra record fields (seeds, heuristic stats).

        ``predictor(crowd)``, when given, builds the planner's crowd predictor from the run's crowd
        (the planner's ``crowd`` slot: e.g. ``studies.foresight``'s oracle that knows the true
        future); None = the default tracker with the sweep's ``prediction`` settings."""
        sc = self.scenario(job.map, job.size, job.run)
        tic = time.perf_counter()
        crowd = self.crowd(job)
        setup = time.perf_counter() - tic
        heuristic = self.heuristic(job, sc.map)
        sim_cfg = self.sim_config(job.planner)
        try:
            planner = make_planner(
                job.planner,
                sc.map,
                robot=self.robot,
                heuristic=heuristic,
                config=self._planner_cfgs.get(job.planner) or self.planner_config(job.planner),
                rng=np.random.default_rng(self.planner_seed(job)),
                crowd_config=None if predictor is not None else self.crowd_config,
                crowd=None if predictor is None else predictor(crowd),
            )
            tic = time.perf_counter()
            result = run_episode(planner, sc.map, self.robot, crowd, sc.start_pose, sc.goal_xy, sim_cfg, on_cycle)
            wall = time.perf_counter() - tic
        finally:
            if heuristic is not None:
                heuristic.close()
        extra: dict[str, Any] = {
            "crowd_seed": self.crowd_seed(job),
            "planner_seed": self.planner_seed(job),
            "wall_s": wall,
            "setup_s": setup,
            "v_max": self.robot.v_max,
            "dt": sim_cfg.dt,
        }
        info = getattr(crowd, "info", None)
        if info is not None:  # a recorded crowd: what was drawn, what was left out
            extra["recorded_crowd"] = dict(info)
        if isinstance(crowd, YieldingCrowd):  # recorded walkers who wait for the robot: how long, in all
            extra["walker_wait_s"] = round(crowd.waited_s, 3)
        if heuristic is not None:
            extra["heuristic"] = self.heuristic_label()
            stats = heuristic.stats() if isinstance(heuristic, HeuristicStats) else {}
            extra["network_passes"] = int(stats.get("network_passes", 0))
        return result, extra

    def input_files(self) -> dict[str, list[Path]]:
        """Every input file a record depends on, by the config field that names it: the network
        (when a neural planner runs it), map files and their ``.scen``, crowd files, and the
        ``*.txt`` of a recorded crowd's folder."""
        cfg = self.cfg
        files: dict[str, list[Path]] = {}
        if any(p in ("nmr_rrt", "namr_rrt") for p in cfg.planners) and self.heuristic_kind == "onnx":
            files["heuristic.model_path"] = [cfg.heuristic.model_file()]
        for name in cfg.maps:
            spec = cfg.map_spec(name)
            if spec.get("kind") == "file":
                files[f"map_configs.{name}.path"] = [Path(spec["path"])]
                if spec.get("scen"):
                    files[f"map_configs.{name}.scen"] = [Path(spec["scen"])]
        crowds = () if cfg.mode == "oneshot" else cfg.crowds
        for name in crowds:
            spec = cfg.crowd_spec(name)
            if spec["kind"] == "file":
                files[f"crowd_configs.{name}.path"] = [Path(spec["path"])]
            elif spec["kind"] == "recorded":
                files[f"crowd_configs.{name}.data_dir"] = [rec.path for rec in self.recordings(name).recordings]
        return files

    def oneshot_record(self, job: Job) -> dict[str, Any]:
        """``mode: oneshot``: plan run ``job`` once from a standing start (:func:`bench.oneshot.plan_once`
        with :func:`bench.oneshot.oneshot_config`); its ``results.jsonl`` line (``outcome``
        ``solved`` / ``unsolved`` / the reset status, ``iterations``, ``planning_time_s``, ``nodes``,
        ``trajectory_length_m``). With ``pictures.snapshots`` an unsolved run's search is drawn to
        ``<out_dir>/pictures/`` (:func:`bench.oneshot.unsolved_picture_name`)."""
        sc = self.scenario(job.map, job.size, job.run)
        heuristic = self.heuristic(job, sc.map)
        overrides = dict(self.cfg.planner_configs.get(job.planner, {}))
        try:
            planner = make_planner(
                job.planner,
                sc.map,
                robot=self.robot,
                heuristic=heuristic,
                config=oneshot_config(job.planner, overrides),
                rng=np.random.default_rng(self.planner_seed(job)),
            )
            result = plan_once(planner, sc.start_pose, sc.goal_xy, self.cfg.oneshot_iterations)
            if not result.solved and result.status == "running" and self.cfg.pictures.snapshots:
                try:
                    self._draw_unsolved(job, sc, planner, result)
                except OSError as exc:  # a picture is an extra: the run's record is kept
                    warnings.warn(f"{job.key}: the unsolved run's picture was not written ({exc})", stacklevel=1)
        finally:
            if heuristic is not None:
                heuristic.close()
        outcome = ("solved" if result.solved else "unsolved") if result.status == "running" else result.status
        rec: dict[str, Any] = {**job.fields(), "mode": "oneshot", "outcome": outcome, "success": result.solved}
        rec.update(result.record())
        rec["planner_seed"] = self.planner_seed(job)
        rec["shortest_path_m"] = self.bound(job.map, job.size, job.run)
        if heuristic is not None:
            rec["heuristic"] = self.heuristic_label()
        return rec

    def _draw_unsolved(self, job: Job, sc: Scenario, planner: Any, result: OneShotResult) -> Path:
        """The search picture of an unsolved one-shot run: the tree, sub-trees, region and
        waypoints as they stood when the budget ran out."""
        from bench import draw  # pictures are optional extras

        snap = draw.capture_planner(planner, sc.goal_xy, now=0.0, pose=sc.start_pose)
        img = draw.search_snapshot(
            sc.map,
            snap,
            sc.start_pose[:2],
            robot_size=(self.robot.length, self.robot.width),
            pedestrian_radius=self.pedestrian_radius,
            scale=self.cfg.pictures.scale,
            title=f"unsolved: {result.iterations} iterations, {result.nodes} nodes",
        )
        name = unsolved_picture_name(job.planner, job.map, job.size, job.run)
        return draw.write_image(Path(self.cfg.out_dir) / "pictures" / name, draw.with_legend(img, draw.SEARCH_LEGEND))

    def record(self, job: Job, result: EpisodeResult, extra: dict[str, Any]) -> dict[str, Any]:
        """The ``results.jsonl`` line of a run (trajectory ``[t, x, y]`` rounded to mm / ms)."""
        rec: dict[str, Any] = {**job.fields(), "budget": self.cfg.budget}
        rec.update(result.summary())
        rec.update(extra)
        rec["shortest_path_m"] = self.bound(job.map, job.size, job.run)
        rec["trajectory"] = np.round(result.trajectory[:, :3], 3).tolist()
        return rec
