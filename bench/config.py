"""The benchmark's settings as frozen, validated dataclasses (mirroring ``conf/bench.yaml``).

:func:`bench_config_from_mapping` turns a plain mapping (for instance a Hydra config converted
with ``OmegaConf.to_container``) into a :class:`BenchConfig`; unknown keys and bad values fail with
the field named, and unknown planner / map / crowd names list the valid ones, all before any work.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from executors import EXECUTORS
from plugin.models import resolve_model_path
from plugin.guidance.heuristic import DEFAULT_LINK_RADIUS_PX, DEFAULT_MAX_ITER, DEFAULT_RELAXED_THRESHOLD
from plugin.planners import PLANNER_NAMES
from plugin.params import param, validate
from plugin.planners.config import config_from_mapping
from bench.placement import OBSTACLE_RULES, RECORDED_CROWDS, RECORDED_DEFAULTS
from bench.recorded import axis_matrix
from bench.crowds import CROWD_MODELS, CROWD_SIZES, DEFAULT_CROWDS, crowd_spec_class
from bench.filemaps import map_file_format
from bench.scenarios import SCENARIO_MAPS

__all__ = [
    "BenchConfig",
    "BenchSetupError",
    "MissingInputError",
    "HeuristicSettings",
    "PictureSettings",
    "bench_config_from_mapping",
    "RESULT_KEYS",
]

#: Settings that change results: a resumed sweep must match them (see ``runner``).
RESULT_KEYS = (
    "mode",
    "oneshot_iterations",
    "seed",
    "budget",
    "max_time",
    "robot",
    "sim",
    "prediction",
    "planner_configs",
    "map_configs",
    "crowd_configs",
    "heuristic",
)


class BenchSetupError(ValueError):
    """A benchmark that cannot start: bad settings, unknown names, unusable inputs (raised before any run)."""


class MissingInputError(BenchSetupError, FileNotFoundError):
    """A file the benchmark needs (model, crowd trajectories) does not exist."""


@dataclass(frozen=True)
class HeuristicSettings:
    """Where NMR-RRT / NAMR-RRT get their region.

    Attributes:
        kind: ``onnx`` (the exported network at ``model_path``), ``standin`` (the shortest-path
            band of :class:`plugin.guidance.standin.ShortestPathHeuristic`, no network) or ``auto``
            (``onnx`` when ``model_path`` exists, else ``standin``; the report says which ran).
        model_path: the ``.onnx`` file, relative to the working directory, or
            ``shipped:<name>`` for a network shipped in :mod:`plugin.models` (found from any folder).
        threshold: region-class probability threshold; None = the model's metadata value.
        max_iter: most network passes per ``netInfer`` (iterative re-inference).
        link_radius_px: longest BFS link between region points, px at the training size.
        relaxed_threshold: retry a pass that does not connect with the points above this lower
            threshold, without a network call; None = no retry (the paper's Algorithm 3).
        threads: onnxruntime intra-op threads per worker process.
        standin_band_m: half-width of the stand-in's region band, m.
        robot_clearance: the network sees the map where the robot's disc fits
            (``NeuralHeuristic(clearance_m=robot.radius)``), so no waypoint leads through a gap
            narrower than the robot; False (the default): the whole free map, as the paper. On
            recorded walkers who see the robot it raised the runs with a contact while moving
            from 3 to 12 of 180 (docs/results/robot_clearance).
    """

    kind: str = param("onnx", choices=("onnx", "standin", "auto"), doc="region source")
    model_path: str = "shipped:namr_pointnet2.onnx"
    threshold: float | None = param(None, 0.0, 1.0, "region-class probability threshold (None: the model's)")
    max_iter: int = param(DEFAULT_MAX_ITER, 1, 1000, "most network passes per netInfer")
    link_radius_px: float = param(DEFAULT_LINK_RADIUS_PX, 1e-6, None, "longest BFS link, px at the training size")
    relaxed_threshold: float | None = param(
        DEFAULT_RELAXED_THRESHOLD, 0.0, 1.0, "threshold of the relaxed retry (None: no retry)", optional=True
    )
    threads: int = param(1, 1, 256, "onnxruntime intra-op threads per worker process")
    standin_band_m: float = param(0.54, 1e-6, None, "half-width of the stand-in's region band, m")
    robot_clearance: bool = param(False, doc="the network sees the map where the robot's disc fits (False: the paper)")

    def __post_init__(self) -> None:
        validate(self, "heuristic")
        if not isinstance(self.model_path, str) or not self.model_path:
            raise ValueError(f"heuristic.model_path must be a non-empty path, got {self.model_path!r}")
        try:
            self.model_file()
        except FileNotFoundError as err:
            raise ValueError(f"heuristic.model_path: {err}") from None

    def resolved_kind(self) -> str:
        """``onnx`` or ``standin`` (``auto`` decided by whether ``model_path`` exists)."""
        if self.kind == "auto":
            return "onnx" if self.model_file().is_file() else "standin"
        return self.kind

    def model_file(self) -> Path:
        """The ``.onnx`` file ``model_path`` names (``shipped:<name>`` resolved into the package).

        Raises:
            FileNotFoundError: ``shipped:<name>`` naming no shipped model.
        """
        return resolve_model_path(self.model_path)


@dataclass(frozen=True)
class PictureSettings:
    """Which pictures the benchmark draws after the sweep (into ``<out_dir>/pictures``).

    Attributes:
        bars: success / time / length bar charts with error bars per map and size (Figs. 8-10).
        trajectories: every planner's trajectory of run ``run`` on one picture per map and crowd
            at the first size (Fig. 6).
        snapshots: search-process pictures of ``snapshot_planner`` (root tree, sub-trees, region,
            waypoints) at ``snapshot_count`` instants of run ``run`` in the first cell (Fig. 4);
            the episode is re-run in the main process (it repeats exactly in deterministic mode).
        video: also write that episode as an MP4.
        run: which run index the trajectory and snapshot pictures show.
        snapshot_planner: planner of the snapshot pictures.
        snapshot_count: number of snapshot instants, evenly spread over the episode.
        scale: image pixels per map cell.
    """

    bars: bool = param(True, doc="success / time / length bar charts")
    trajectories: bool = param(True, doc="every planner's trajectory per map and crowd")
    snapshots: bool = param(True, doc="search-process pictures")
    video: bool = param(False, doc="the snapshot episode as an MP4")
    run: int = param(0, 0, None, "run index the trajectory and snapshot pictures show")
    snapshot_planner: str = param("namr_rrt", choices=PLANNER_NAMES, doc="planner of the snapshot pictures")
    snapshot_count: int = param(6, 1, 100, "number of snapshot instants")
    scale: int = param(2, 1, 8, "image pixels per map cell")

    def __post_init__(self) -> None:
        validate(self, "pictures")


@dataclass(frozen=True)
class BenchConfig:
    """One benchmark sweep: every ``planner x map x size x crowd`` cell, ``runs`` runs each.

    Attributes:
        planners: registry names (``plugin.planners.PLANNER_NAMES``).
        maps: names of ``map_configs`` entries or built-in scenario maps (``map1``, ...).
        sizes: map sizes in pixels per side (300 base; 500, 600, 700 in the paper).
        crowds: names of ``crowd_configs`` entries or built-in crowds (``static``, ``dynamic1``...).
        runs: runs per cell (the paper: 100). Run ``i`` of a cell has the same crowd for every
            planner (paired comparison); planners draw from their own seeded generators.
        seed: base seed of every run's crowd and planner generator.
        budget: ``iterations`` (deterministic: fixed growth iterations per cycle; runs repeat
            exactly) or ``time`` (wall-clock growth per cycle, as on a robot). Overrides the
            planners' ``budget`` field.
        max_time: simulated seconds before a run is a timeout (the paper: 720).
        workers: worker processes; 0 = all CPU cores; 1 = in this process. With ``executor: ray``,
            Ray workers (one CPU each): 0 = one per CPU of the cluster, and a local cluster started
            for the sweep gets ``workers`` CPUs (0: every core).
        executor: ``local`` (worker processes on this machine) or ``ray`` (Ray workers on a
            cluster, :mod:`executors`; the same runs, records and resume).
        ray_address: with ``executor: ray``, the cluster to connect to (``host:6379`` of a
            ``ray start --head``, ``ray://host:10001``, ``auto``); null = the ``RAY_ADDRESS``
            environment variable when set, else a local cluster started for the sweep.
        out_dir: output folder (``results.jsonl``, ``summary.csv``, ``report.md``, ``pictures/``).
        resume: keep the finished runs of ``out_dir/results.jsonl`` and run only the missing ones
            (False: start over, discarding that file).
        progress: show a tqdm bar over runs.
        title: report title.
        mode: ``closed_loop`` (episodes among people, the paper's experiments) or ``oneshot`` (one
            plan from a standing start until the tree first reaches the goal region, no motion and
            no people: planning efficiency as motion-planning benchmarks measure it,
            :mod:`bench.oneshot`; ``crowds`` is ignored).
        oneshot_iterations: ``mode: oneshot``: growth iterations before a run counts as unsolved.
        robot: :class:`plugin.world.robot.RobotModel` fields.
        sim: :class:`bench.sim.SimConfig` fields other than ``dt``, ``goal_tolerance`` (taken
            from each planner's config) and ``max_time``.
        prediction: :class:`plugin.world.crowd.CrowdConfig` fields of the planners' pedestrian tracker
            and predictor (``sigma0``, ``sigma_growth``, ...) other than ``pedestrian_radius``,
            which is ``sim.pedestrian_radius``.
        planner_configs: per planner name, fields of its config dataclass (``conf/planner``).
        map_configs: per map name, ``{scenario: <built-in map>, resolution: m/px}`` or a map of
            your own, ``{kind: file, path, resolution, origin, start, goal}`` or ``{kind: file,
            path, resolution, origin, scen, scen_index, scen_per_run}`` (``conf/map``,
            ``conf/map/file.yaml``, ``docs/benchmark.md``). A file map runs at the first of
            ``sizes`` only.
        crowd_configs: per crowd name, ``{kind: builtin, name: <built-in crowd>, spec: {overrides of
            bench.pedestrians.SocialForceSpec (dynamic*) or bench.replay.CrowdSpec (replay*)},
            react_to_robot: bool}`` or ``{kind: file, path, offset, scale, rotation_deg, axes,
            time_window, seconds_per_frame, run_offset_s, loop, duration}`` for an ETH/UCY file, or
            ``{kind: recorded, people, data_dir, time_scales, window_s, ...}`` for windows of the
            recordings of a folder (``recorded1/2/3`` need no entry; ``conf/crowd/recorded1.yaml``)
            (``conf/crowd``, ``docs/crowds.md``).
        heuristic: :class:`HeuristicSettings`.
        pictures: :class:`PictureSettings`.
    """

    planners: tuple[str, ...] = PLANNER_NAMES
    maps: tuple[str, ...] = SCENARIO_MAPS
    sizes: tuple[int, ...] = (300,)
    crowds: tuple[str, ...] = DEFAULT_CROWDS
    runs: int = param(100, 1, 1_000_000, "runs per cell")
    seed: int = param(0, 0, 2**63 - 1, "base seed of every run's crowd and planner generator")
    budget: str = param("iterations", choices=("iterations", "time"), doc="growth budget per cycle")
    max_time: float = param(720.0, 1e-6, None, "simulated seconds before a run is a timeout")
    workers: int = param(0, 0, 4096, "worker processes (0: all CPU cores)")
    executor: str = param("local", choices=EXECUTORS, doc="where the runs execute")
    ray_address: str | None = None
    out_dir: str = "outputs/bench"
    resume: bool = param(True, doc="keep the finished runs of out_dir")
    progress: bool = param(True, doc="a progress bar over runs")
    title: str = "NAMR-RRT benchmark"
    mode: str = param("closed_loop", choices=("closed_loop", "oneshot"), doc="episodes or one-shot planning")
    oneshot_iterations: int = param(20_000, 1, 10**9, "mode oneshot: growth iterations before a run is unsolved")
    robot: dict[str, Any] = field(default_factory=dict)
    sim: dict[str, Any] = field(default_factory=dict)
    prediction: dict[str, Any] = field(default_factory=dict)
    planner_configs: dict[str, dict[str, Any]] = field(default_factory=dict)
    map_configs: dict[str, dict[str, Any]] = field(default_factory=dict)
    crowd_configs: dict[str, dict[str, Any]] = field(default_factory=dict)
    heuristic: HeuristicSettings = field(default_factory=HeuristicSettings)
    pictures: PictureSettings = field(default_factory=PictureSettings)

    def __post_init__(self) -> None:
        for name, valid in (
            ("planners", list(PLANNER_NAMES)),
            ("maps", self.valid_maps()),
            ("crowds", self.valid_crowds()),
        ):
            values = getattr(self, name)
            if not values:
                raise ValueError(f"{name} must name at least one entry; valid: {', '.join(valid)}")
            unknown = [v for v in values if v not in valid]
            if unknown:
                raise ValueError(f"unknown {name[:-1]} name(s) {unknown}; valid: {', '.join(valid)}")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} lists a name twice: {list(values)}")
        for size in self.sizes:
            if isinstance(size, bool) or not isinstance(size, int) or not 8 <= size <= 10_000:
                raise ValueError(f"sizes[] must be integers in [8, 10000] (pixels per side), got {size!r}")
        if not self.sizes:
            raise ValueError("sizes must hold at least one map size in pixels")
        validate(self, "")
        if self.ray_address is not None and (not isinstance(self.ray_address, str) or not self.ray_address):
            raise ValueError(f"ray_address must be null or a Ray cluster address (host:6379), got {self.ray_address!r}")
        if self.pictures.run >= self.runs:
            raise ValueError(f"pictures.run must be < runs ({self.runs}), got {self.pictures.run}")
        if not isinstance(self.out_dir, str) or not self.out_dir:
            raise ValueError(f"out_dir must be a non-empty path, got {self.out_dir!r}")
        unknown_planners = sorted(set(self.planner_configs) - set(PLANNER_NAMES))
        if unknown_planners:
            raise ValueError(
                f"planner_configs has unknown planner(s) {unknown_planners}; valid: {', '.join(PLANNER_NAMES)}"
            )
        for name in self.maps:
            _check_map(name, self.map_spec(name), _given(self.map_configs.get(name, {})))
        for name in self.crowds:
            spec = self.crowd_spec(name)
            kind = spec.get("kind", "builtin")
            if kind == "builtin" and spec.get("name", name) not in CROWD_SIZES:
                raise ValueError(
                    f"crowd_configs.{name}.name {spec.get('name')!r} is unknown; valid: {', '.join(CROWD_SIZES)}"
                )
            if kind == "file" and not isinstance(spec.get("path"), str):
                raise ValueError(
                    f"crowd_configs.{name}.path must be the trajectory file's path, got {spec.get('path')!r}"
                )
            if kind not in ("builtin", "file", "recorded"):
                raise ValueError(f"crowd_configs.{name}.kind must be 'builtin', 'file' or 'recorded', got {kind!r}")
            _check_crowd(name, kind, spec, self.crowd_configs.get(name, {}))

    def valid_maps(self) -> list[str]:
        """Map names this config accepts: its ``map_configs`` and the built-in scenario maps."""
        return list(dict.fromkeys([*self.map_configs, *SCENARIO_MAPS]))

    def valid_crowds(self) -> list[str]:
        """Crowd names this config accepts: its ``crowd_configs`` and the built-in crowds."""
        return list(dict.fromkeys([*self.crowd_configs, *CROWD_SIZES, *RECORDED_CROWDS]))

    def map_spec(self, name: str) -> dict[str, Any]:
        """The settings of map ``name``: ``{scenario, resolution}`` for a built-in map, or the
        ``kind: file`` entry with the defaults filled in (``origin`` ``[0, 0]``, ``scen_index``
        0, ``scen_per_run`` false)."""
        entry = self.map_configs.get(name, {})
        if entry.get("kind") == "file":
            return {"origin": [0.0, 0.0], "scen_index": 0, "scen_per_run": False, **_given(entry)}
        spec = {"scenario": name, "resolution": 0.054}
        spec.update(entry)
        return spec

    def map_sizes(self, name: str) -> tuple[int, ...]:
        """The sizes map ``name`` runs at: every entry of ``sizes`` for a built-in map, the first
        only for a file map (its size is the file's; its runs carry ``sizes[0]`` in their key)."""
        return self.sizes[:1] if self.map_spec(name).get("kind") == "file" else self.sizes

    def crowd_spec(self, name: str) -> dict[str, Any]:
        """The crowd settings of crowd ``name`` (a built-in one when it has no entry; ``recorded1/2/3``
        and ``kind: recorded`` entries with every setting of :data:`bench.placement.RECORDED_DEFAULTS`
        filled in, ``people`` from :data:`bench.placement.RECORDED_CROWDS` by name)."""
        entry = self.crowd_configs.get(name, {})
        if entry.get("kind", "recorded" if name in RECORDED_CROWDS else "builtin") == "recorded":
            spec: dict[str, Any] = {"kind": "recorded", **RECORDED_DEFAULTS}
            spec.update({k: v for k, v in entry.items() if v is not None})
            if spec.get("people") is None:
                spec["people"] = RECORDED_CROWDS.get(str(spec.get("name", name)))
            return spec
        spec = {"kind": "builtin", "name": name, "spec": {}}
        spec.update(entry)
        return spec

    def result_settings(self) -> dict[str, Any]:
        """The settings that determine results (:data:`RESULT_KEYS`), JSON-ready; the one-shot keys
        only in ``mode: oneshot`` (so closed-loop folders written before the mode existed resume)."""
        skip = () if self.mode == "oneshot" else ("mode", "oneshot_iterations")
        return {k: _plain(getattr(self, k)) for k in RESULT_KEYS if k not in skip}

    def to_dict(self) -> dict[str, Any]:
        """All settings, JSON-ready."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


_FILE_MAP_KEYS = (
    "kind",
    "path",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "start",
    "goal",
    "scen",
    "scen_index",
    "scen_per_run",
)
_IMAGE_ONLY_KEYS = ("negate", "occupied_thresh", "free_thresh")


def _given(entry: Mapping[str, Any]) -> dict[str, Any]:
    """A map config without its null values (``conf/map/file.yaml`` leaves unused keys null)."""
    return {k: v for k, v in entry.items() if v is not None}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_map(name: str, spec: Mapping[str, Any], entry: Mapping[str, Any]) -> None:
    """One-line errors naming the field for one map config (``entry`` as written, ``spec`` with
    the defaults filled in), before any work; the files themselves are read by the runner's
    input check."""
    field_of = f"map_configs.{name}"
    kind = spec.get("kind", "builtin")
    if kind not in ("builtin", "file"):
        raise ValueError(f"{field_of}.kind must be 'builtin' or 'file', got {kind!r}")
    if kind == "builtin":
        if spec["scenario"] not in SCENARIO_MAPS:
            raise ValueError(f"{field_of}.scenario {spec['scenario']!r} is unknown; valid: {', '.join(SCENARIO_MAPS)}")
        return
    unknown = sorted(set(entry) - set(_FILE_MAP_KEYS))
    if unknown:
        raise ValueError(f"{field_of} has unknown key(s) {unknown}; valid keys: {', '.join(_FILE_MAP_KEYS)}")
    path = spec.get("path")
    if not isinstance(path, str) or not path:
        raise ValueError(f"{field_of}.path must be the map file's path (map.yaml, .png, .map), got {path!r}")
    _check_map_format(field_of, map_file_format(path), entry)
    _check_map_poses(field_of, entry)


def _check_map_format(field_of: str, fmt: str, entry: Mapping[str, Any]) -> None:
    """The keys that place the grid: a ROS YAML has its own, a ``.map`` / image needs them."""
    placing = [k for k in ("resolution", "origin", *_IMAGE_ONLY_KEYS) if k in entry]
    if fmt == "ros":
        if placing:
            raise ValueError(
                f"{field_of}.{placing[0]}: a ROS map YAML carries its own resolution, origin and thresholds; remove the key"
            )
        return
    if fmt == "movingai" and any(k in entry for k in _IMAGE_ONLY_KEYS):
        raise ValueError(
            f"{field_of}: negate, occupied_thresh and free_thresh apply to images, not to Moving AI .map files"
        )
    resolution: Any = entry.get("resolution")
    if not (_is_number(resolution) and resolution > 0):
        what = "an image" if fmt == "image" else "a Moving AI .map"
        raise ValueError(f"{field_of}.resolution must be given for {what} map: metres per cell > 0, got {resolution!r}")
    origin = entry.get("origin", [0.0, 0.0])
    if origin != "center" and not (
        isinstance(origin, (list, tuple)) and len(origin) == 2 and all(map(_is_number, origin))
    ):
        raise ValueError(f"{field_of}.origin must be [x, y] metres or 'center', got {origin!r}")
    if not isinstance(entry.get("negate", False), bool):
        raise ValueError(f"{field_of}.negate must be true or false, got {entry.get('negate')!r}")
    for key in ("occupied_thresh", "free_thresh"):
        if key in entry and not (_is_number(entry[key]) and 0.0 <= entry[key] <= 1.0):
            raise ValueError(f"{field_of}.{key} must be a number in [0, 1], got {entry[key]!r}")


def _check_map_poses(field_of: str, entry: Mapping[str, Any]) -> None:
    """``start`` and ``goal`` (metres), or a Moving AI ``scen`` file with ``scen_index`` /
    ``scen_per_run``: one of the two."""
    if "scen" in entry:
        both = [k for k in ("start", "goal") if k in entry]
        if both:
            raise ValueError(f"{field_of}: give start and goal, or scen, not both ({both[0]} and scen)")
        if not isinstance(entry["scen"], str) or not entry["scen"]:
            raise ValueError(f"{field_of}.scen must be a Moving AI .scen file's path, got {entry['scen']!r}")
        index = entry.get("scen_index", 0)
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ValueError(f"{field_of}.scen_index must be an integer >= 0 (a row of the .scen file), got {index!r}")
        if not isinstance(entry.get("scen_per_run", False), bool):
            raise ValueError(f"{field_of}.scen_per_run must be true or false, got {entry.get('scen_per_run')!r}")
        return
    for key in ("scen_index", "scen_per_run"):
        if key in entry:
            raise ValueError(f"{field_of}.{key} needs scen (a Moving AI .scen file)")
    for key, sizes, form in (("start", (2, 3), "[x, y, theta] (or [x, y])"), ("goal", (2,), "[x, y]")):
        value = entry.get(key)
        if value is None:
            raise ValueError(
                f"{field_of}.{key} must be given ({form}, metres / radians), or a scen file instead of start and goal"
            )
        if not (isinstance(value, (list, tuple)) and len(value) in sizes and all(map(_is_number, value))):
            raise ValueError(f"{field_of}.{key} must be {form} numbers (metres / radians), got {value!r}")


_BUILTIN_CROWD_KEYS = ("kind", "name", "spec", "react_to_robot")
_FILE_CROWD_KEYS = (
    "kind",
    "path",
    "offset",
    "scale",
    "rotation_deg",
    "axes",
    "time_window",
    "seconds_per_frame",
    "run_offset_s",
    "loop",
    "duration",
)


_RECORDED_CROWD_KEYS = ("kind", "name", *RECORDED_DEFAULTS)


def _check_recorded_crowd(field_of: str, spec: Mapping[str, Any]) -> None:
    """The settings of a ``kind: recorded`` crowd (the folder itself is read by the runner's input check)."""
    people = spec.get("people")
    if people is None:
        raise ValueError(
            f"{field_of}.people must be given (mean people in view) for a crowd not named {', '.join(RECORDED_CROWDS)}"
        )
    for key, low, high in (
        ("people", 1e-9, 1e4),
        ("seconds_per_frame", 1e-9, 1e4),
        ("window_s", 1e-9, 1e6),
        ("window_step_s", 1e-9, 1e6),
        ("duration", 1e-9, 1e7),
        ("extent_quantile", 0.0, 0.49),
        ("max_scale", 1e-9, 1e3),
        ("keep_clear_m", 0.0, 1e3),
        ("lead_in_s", 0.0, 1e4),
    ):
        value: Any = spec.get(key)
        if not (_is_number(value) and low <= value <= high):
            raise ValueError(f"{field_of}.{key} must be a number in [{low:g}, {high:g}], got {value!r}")
    attempts = spec.get("attempts")
    if isinstance(attempts, bool) or not isinstance(attempts, int) or not 1 <= attempts <= 1000:
        raise ValueError(f"{field_of}.attempts must be an integer in [1, 1000], got {attempts!r}")
    for key in ("rotate", "mirror", "react_to_robot"):
        if not isinstance(spec.get(key), bool):
            raise ValueError(f"{field_of}.{key} must be true or false, got {spec.get(key)!r}")
    if spec.get("obstacles") not in OBSTACLE_RULES:
        raise ValueError(
            f"{field_of}.obstacles must be one of {', '.join(OBSTACLE_RULES)}, got {spec.get('obstacles')!r}"
        )
    data_dir = spec.get("data_dir")
    if data_dir is not None and not (isinstance(data_dir, str) and data_dir):
        raise ValueError(f"{field_of}.data_dir must be a folder's path or null ($NAMR_ETHUCY_DIR), got {data_dir!r}")
    scales = spec.get("time_scales")
    if not isinstance(scales, Mapping) or not all(_is_number(v) and v > 0 for v in scales.values()):
        raise ValueError(f"{field_of}.time_scales must map file stems to factors > 0 on time, got {scales!r}")


def _check_crowd(name: str, kind: str, spec: Mapping[str, Any], entry: Mapping[str, Any]) -> None:
    """One-line errors naming the field for one crowd config (``entry`` as written, ``spec`` with
    the defaults filled in), before any work."""
    valid = {"builtin": _BUILTIN_CROWD_KEYS, "file": _FILE_CROWD_KEYS, "recorded": _RECORDED_CROWD_KEYS}[kind]
    unknown = sorted(set(entry) - set(valid))
    if unknown:
        raise ValueError(f"crowd_configs.{name} has unknown key(s) {unknown}; valid keys: {', '.join(valid)}")
    field_of = f"crowd_configs.{name}"
    if kind == "builtin":
        react = spec.get("react_to_robot", False)
        if not isinstance(react, bool):
            raise ValueError(f"{field_of}.react_to_robot must be true or false, got {react!r}")
        crowd = str(spec.get("name", name))
        if react and CROWD_MODELS[crowd] != "social_force":
            raise ValueError(
                f"{field_of}.react_to_robot needs a social-force crowd (dynamic1/2/3), not {crowd!r}: replayed routes cannot react"
            )
        overrides = spec.get("spec") or {}
        if not isinstance(overrides, Mapping):
            raise ValueError(
                f"{field_of}.spec must be a mapping of {crowd_spec_class(crowd).__name__} fields, got {overrides!r}"
            )
        known = [f.name for f in dataclasses.fields(crowd_spec_class(crowd)) if f.name != "num_people"]
        bad = sorted(set(overrides) - set(known))
        if bad:
            raise ValueError(
                f"{field_of}.spec has unknown {crowd_spec_class(crowd).__name__} field(s) {bad}; valid: {', '.join(known)}"
            )
        return
    if kind == "recorded":
        _check_recorded_crowd(field_of, spec)
        return
    try:
        axis_matrix(spec.get("axes", ("x", "y")))
    except ValueError as exc:
        raise ValueError(f"{field_of}.axes: {exc}") from None
    for key, low in (("rotation_deg", None), ("run_offset_s", 0.0), ("duration", 1e-9), ("scale", 1e-12)):
        value = spec.get(key, 0.0 if key != "duration" and key != "scale" else 1.0)
        if not (
            isinstance(value, (int, float))
            and not isinstance(value, bool)
            and math.isfinite(value)
            and (low is None or value >= low)
        ):
            what = "a finite number" + ("" if low is None else (" >= 0" if low == 0.0 else " > 0"))
            raise ValueError(f"{field_of}.{key} must be {what}, got {value!r}")
    if not isinstance(spec.get("loop", False), bool):
        raise ValueError(f"{field_of}.loop must be true or false, got {spec.get('loop')!r}")


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _names(value: Any, key: str) -> tuple[Any, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        if isinstance(value, (str, int)):
            return (value,)
        raise ValueError(f"{key} must be a list, got {value!r}")
    return tuple(value)


def bench_config_from_mapping(values: Mapping[str, Any] | BenchConfig) -> BenchConfig:
    """A :class:`BenchConfig` from a mapping (e.g. a resolved Hydra config as a dict).

    Raises:
        ValueError: unknown keys (named with the valid ones), bad values, unknown planner / map /
            crowd names (the valid ones listed).
    """
    if isinstance(values, BenchConfig):
        return values
    if not isinstance(values, Mapping):
        raise TypeError(f"benchmark config must be a mapping or a BenchConfig, got {type(values).__name__}")
    kwargs = dict(values)
    kwargs.pop("hydra", None)
    if "heuristic" in kwargs:
        kwargs["heuristic"] = config_from_mapping(HeuristicSettings, kwargs["heuristic"] or {}, "heuristic")
    if "pictures" in kwargs:
        kwargs["pictures"] = config_from_mapping(PictureSettings, kwargs["pictures"] or {}, "pictures")
    for key in ("planners", "maps", "crowds", "sizes"):
        if key in kwargs:
            kwargs[key] = _names(kwargs[key], key)
    for key in ("robot", "sim", "prediction", "planner_configs", "map_configs", "crowd_configs"):
        if key in kwargs:
            v = kwargs[key] or {}
            if not isinstance(v, Mapping):
                raise ValueError(f"{key} must be a mapping, got {v!r}")
            kwargs[key] = {str(k): (dict(x) if isinstance(x, Mapping) else x) for k, x in v.items()}
    return config_from_mapping(BenchConfig, kwargs, "benchmark config")
