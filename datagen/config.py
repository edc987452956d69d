"""The datagen config (``conf/datagen.yaml``) as one validated, frozen dataclass.

:func:`DatagenConfig.from_dict` checks every field before any work: unknown keys and
out-of-range values raise :class:`ConfigError` naming the field. The fields declare their ranges
with :func:`plugin.params.param` (the mechanism of every stage's config); the rules between fields
are checked after them in :meth:`DatagenConfig.validate`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from datagen.families import FAMILY_NAMES
from datagen.maps import MapSpec
from executors import EXECUTORS
from plugin.params import param, validate

#: Fields that change how a run executes, not what it writes: ignored when an existing output is
#: compared with the requested config (a resume may use other workers or another out_dir path).
RUNTIME_FIELDS = frozenset({"out_dir", "shard", "merge", "workers", "executor", "chunksize", "progress"})
COMPRESSIONS = ("gzip", "lzf", "none")


class ConfigError(ValueError):
    """A datagen config value is missing, unknown or out of range (the message names the field)."""


def _validate(cfg: Any, where: str) -> None:
    """:func:`plugin.params.validate`, its error raised as :class:`ConfigError` (same one line)."""
    try:
        validate(cfg, where)
    except ValueError as err:
        raise ConfigError(str(err)) from None


@dataclass(frozen=True)
class MapsConfig:
    """``maps:`` group; sizes in pixels at ``reference_size`` (scaled by map_size / reference_size)."""

    reference_size: int = param(224, 1, None, "map size at which the sizes below are given, px")
    num_rects: tuple[int, int] = param((8, 12), 0, None, "inclusive range of the rectangle count (not scaled)")
    num_circles: tuple[int, int] = param((8, 12), 0, None, "inclusive range of the disc count (not scaled)")
    rect_side: tuple[float, float] = param((16.0, 24.0), 1, None, "rectangle width and height, px at reference_size")
    circle_diameter: tuple[float, float] = param((16.0, 24.0), 1, None, "disc diameter, px at reference_size")
    min_start_goal_dist: float = param(90.0, 0.0, None, "Euclidean start-goal distance, px at reference_size")
    max_draws: int = param(100, 1, None, "maps drawn per sample before giving up")

    def __post_init__(self) -> None:
        _validate(self, "maps")


@dataclass(frozen=True)
class SplitsConfig:
    """``splits:`` fractions (sum 1) of contiguous index blocks train / val / test."""

    train: float = param(0.8, 0.0, 1.0, "fraction of the samples in the train block")
    val: float = param(0.1, 0.0, 1.0, "fraction of the samples in the val block")
    test: float = param(0.1, 0.0, 1.0, "fraction of the samples in the test block")

    def __post_init__(self) -> None:
        _validate(self, "splits")

    def as_tuple(self) -> tuple[float, float, float]:
        """(train, val, test)."""
        return (self.train, self.val, self.test)


@dataclass(frozen=True)
class DatagenConfig:
    """Everything ``python -m datagen`` needs (field docs in ``conf/datagen.yaml``).

    Fields declare their type and range with :func:`plugin.params.param`; :meth:`validate` (run at
    construction) checks them and then the rules between fields, raising :class:`ConfigError`.
    """

    seed: int = param(0, 0, None, "sample i is a pure function of (seed, i)")
    num_maps: int = param(10000, 1, None, "samples in the dataset")
    map_size: int = param(300, 4, 32767, "map side H = W, px (int16 pixel coordinates)")
    num_points: int = param(2048, 2, None, "points per cloud (point 0 = start, point 1 = goal)")
    clearance: float = param(3.0, 0.0, None, "A* blocks cells this close to an obstacle, px (< map_size / 2)")
    label_radius: float = param(10.0, 0.0, None, "label 1 within this distance of an A* path cell, px")
    maps: MapsConfig = MapsConfig()
    families: dict[str, float] = field(default_factory=lambda: {"random": 1.0})
    splits: SplitsConfig = SplitsConfig()
    out_dir: str = param("data/dataset", doc="output folder (non-empty)")
    num_shards: int = param(10, 1, None, "shard files (<= num_maps)")
    shard: tuple[int, ...] | None = None
    merge: bool = param(False, doc="only build dataset.h5 from the shards present")
    compression: str = param("gzip", choices=COMPRESSIONS, doc="compression of maps, points, labels, path")
    compression_level: int = param(1, 0, 9, "gzip level")
    workers: int | None = param(None, 1, None, "worker processes (None: every core)", kind=int)
    executor: str = param("local", choices=EXECUTORS, doc="local (a process pool) or ray")
    chunksize: int = param(8, 1, None, "samples per task sent to a worker")
    progress: bool = param(True, doc="tqdm progress bar")

    def __post_init__(self) -> None:
        self.validate()

    @classmethod
    def from_dict(cls, cfg: Mapping[str, Any]) -> DatagenConfig:
        """Build and validate from a plain mapping (e.g. ``OmegaConf.to_container(cfg)``).

        Raises:
            ConfigError: naming the first unknown, missing-typed or out-of-range field.
        """
        raw = _plain(cfg)
        _no_unknown(raw, cls, "")
        maps_raw = raw.pop("maps", {}) or {}
        splits_raw = raw.pop("splits", {}) or {}
        if not isinstance(maps_raw, Mapping):
            raise ConfigError(f"maps must be a mapping, got {maps_raw!r}")
        if not isinstance(splits_raw, Mapping):
            raise ConfigError(f"splits must be a mapping, got {splits_raw!r}")
        _no_unknown(dict(maps_raw), MapsConfig, "maps.")
        _no_unknown(dict(splits_raw), SplitsConfig, "splits.")
        maps = MapsConfig(**{k: _tuple(v) for k, v in maps_raw.items()})
        splits = SplitsConfig(**splits_raw)
        if "shard" in raw:
            raw["shard"] = _shard_tuple(raw["shard"])
        if "families" in raw:
            if not isinstance(raw["families"], Mapping):
                raise ConfigError(f"families must be a mapping of family name to weight, got {raw['families']!r}")
            raw["families"] = dict(raw["families"])
        return cls(maps=maps, splits=splits, **raw)

    def validate(self) -> None:
        """Check every field (:func:`plugin.params.validate`), then the rules between fields;
        raise :class:`ConfigError` naming the first bad one."""
        _validate(self, "")
        if self.clearance >= self.map_size / 2:
            raise ConfigError(
                f"clearance = {self.clearance} px leaves no passable cell in a "
                f"{self.map_size} px map (must be < map_size / 2)"
            )
        m = self.maps
        for name in ("rect_side", "circle_diameter"):
            if getattr(m, name)[1] * self.map_size / m.reference_size >= self.map_size:
                raise ConfigError(
                    f"maps.{name} = {list(getattr(m, name))} at reference_size "
                    f"{m.reference_size} scales to >= map_size {self.map_size} px"
                )
        if self.map_spec().min_start_goal_dist * self.map_spec().scale >= self.map_size * math.sqrt(2):
            raise ConfigError(
                f"maps.min_start_goal_dist = {m.min_start_goal_dist} (at reference_size) "
                f"exceeds the diagonal of a {self.map_size} px map"
            )
        for name, weight in self.families.items():
            if name not in FAMILY_NAMES:
                raise ConfigError(f"families.{name} is not a map family; known: {', '.join(FAMILY_NAMES)}")
            if (
                isinstance(weight, bool)
                or not isinstance(weight, (int, float))
                or not math.isfinite(weight)
                or weight < 0
            ):
                raise ConfigError(f"families.{name} must be a finite number >= 0, got {weight!r}")
        if not any(w > 0 for w in self.families.values()):
            raise ConfigError(f"families needs a family of weight > 0, got {self.families!r}")
        if abs(sum(self.splits.as_tuple()) - 1.0) > 1e-9:
            raise ConfigError(f"splits.train + splits.val + splits.test must sum to 1, got {self.splits.as_tuple()}")
        if not self.out_dir:
            raise ConfigError(f"out_dir must be a non-empty path, got {self.out_dir!r}")
        if self.num_shards > self.num_maps:
            raise ConfigError(f"num_shards = {self.num_shards} exceeds num_maps = {self.num_maps}")
        if self.shard is not None:
            for k in self.shard:
                if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < self.num_shards:
                    raise ConfigError(
                        f"shard must be null, an int or a list of ints in "
                        f"[0, num_shards={self.num_shards}), got {list(self.shard)}"
                    )

    def map_spec(self) -> MapSpec:
        """The :class:`datagen.maps.MapSpec` of this config."""
        m = self.maps
        return MapSpec(
            map_size=self.map_size,
            num_rects=(int(m.num_rects[0]), int(m.num_rects[1])),
            num_circles=(int(m.num_circles[0]), int(m.num_circles[1])),
            rect_side=(float(m.rect_side[0]), float(m.rect_side[1])),
            circle_diameter=(float(m.circle_diameter[0]), float(m.circle_diameter[1])),
            reference_size=int(m.reference_size),
            min_start_goal_dist=float(m.min_start_goal_dist),
        )

    def family_weights(self) -> tuple[tuple[str, float], ...]:
        """``(name, probability)`` of the families of weight > 0, in :data:`FAMILY_NAMES` order."""
        total = sum(self.families.values())
        return tuple((n, self.families[n] / total) for n in FAMILY_NAMES if self.families.get(n, 0) > 0)

    def shards(self) -> tuple[int, ...]:
        """The shard numbers this run produces (all when ``shard`` is null)."""
        return tuple(range(self.num_shards)) if self.shard is None else tuple(sorted(set(self.shard)))

    def num_workers(self) -> int:
        """Worker processes: ``workers`` or, when null, every core this process may use."""
        if self.workers is not None:
            return self.workers
        try:
            return len(os.sched_getaffinity(0))
        except AttributeError:  # not Linux
            return os.cpu_count() or 1

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (tuples become lists), as stored in the ``config`` attribute."""
        return _lists(asdict(self))

    def content_dict(self) -> dict[str, Any]:
        """:meth:`to_dict` without :data:`RUNTIME_FIELDS`: what determines the files' content."""
        return {k: v for k, v in self.to_dict().items() if k not in RUNTIME_FIELDS}


def config_differences(stored: Mapping[str, Any], wanted: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Dotted names of the content fields (not :data:`RUNTIME_FIELDS`) that differ."""
    out: list[str] = []
    for key in sorted(set(stored) | set(wanted)):
        if not prefix and key in RUNTIME_FIELDS:
            continue
        a, b = stored.get(key), wanted.get(key)
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            out += config_differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key} (stored {a!r}, requested {b!r})")
    return out


def _plain(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A mapping, possibly an OmegaConf ``DictConfig`` (Hydra), as plain dicts and lists."""
    try:
        from omegaconf import DictConfig, OmegaConf
    except ImportError:  # pragma: no cover - omegaconf ships with hydra
        return dict(cfg)
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_container(cfg, resolve=True)  # type: ignore[assignment]
    if not isinstance(cfg, Mapping):
        raise ConfigError(f"the datagen config must be a mapping, got {type(cfg).__name__}")
    out = {}
    for key, value in cfg.items():
        if isinstance(value, Mapping) or type(value).__name__ == "DictConfig":
            value = _plain(value)
        elif type(value).__name__ == "ListConfig":
            value = list(value)
        out[str(key)] = value
    return out


def _no_unknown(raw: dict[str, Any], cls: type, prefix: str) -> None:
    refuse_unknown(raw, {f.name for f in fields(cls)}, prefix)


def refuse_unknown(keys: Iterable[str], known: Iterable[str], prefix: str = "") -> None:
    """Raise :class:`ConfigError` naming the ``keys`` not in ``known`` (and listing the known ones).

    Args:
        keys: the fields given at one level of a config.
        known: the fields that level accepts.
        prefix: dotted path of that level (``"maps."``), prepended to every name.
    """
    known = set(known)
    unknown = sorted(set(keys) - known)
    if unknown:
        raise ConfigError(
            f"unknown config field(s) {', '.join(repr(prefix + k) for k in unknown)}; "
            f"known: {', '.join(sorted(prefix + k for k in known))}"
        )


def _tuple(value: Any) -> Any:
    return tuple(value) if isinstance(value, (list, tuple)) else value


def _shard_tuple(value: Any) -> tuple[int, ...] | None:
    if value is None:
        return None
    if isinstance(value, (list, tuple)):
        return tuple(value)
    return (value,)


def _lists(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_lists(v) for v in value]
    return value
