"""The datagen config (``conf/datagen.yaml``) as one validated, frozen dataclass.

:func:`DatagenConfig.from_dict` checks every field before any work: unknown keys and
out-of-range values raise :class:`ConfigError` naming the field.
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

#: Fields that change how a run executes, not what it writes: ignored when an existing output is
#: compared with the requested config (a resume may use other workers or another out_dir path).
RUNTIME_FIELDS = frozenset({"out_dir", "shard", "merge", "workers", "executor", "chunksize", "progress"})
COMPRESSIONS = ("gzip", "lzf", "none")


class ConfigError(ValueError):
    """A datagen config value is missing, unknown or out of range (the message names the field)."""


@dataclass(frozen=True)
class MapsConfig:
    """``maps:`` group; sizes in pixels at ``reference_size`` (scaled by map_size / reference_size)."""

    reference_size: int = 224
    num_rects: tuple[int, int] = (8, 12)
    num_circles: tuple[int, int] = (8, 12)
    rect_side: tuple[float, float] = (16.0, 24.0)
    circle_diameter: tuple[float, float] = (16.0, 24.0)
    min_start_goal_dist: float = 90.0
    max_draws: int = 100


@dataclass(frozen=True)
class SplitsConfig:
    """``splits:`` fractions (sum 1) of contiguous index blocks train / val / test."""

    train: float = 0.8
    val: float = 0.1
    test: float = 0.1

    def as_tuple(self) -> tuple[float, float, float]:
        """(train, val, test)."""
        return (self.train, self.val, self.test)


@dataclass(frozen=True)
class DatagenConfig:
    """Everything ``python -m datagen`` needs (field docs in ``conf/datagen.yaml``)."""

    seed: int = 0
    num_maps: int = 10000
    map_size: int = 300
    num_points: int = 2048
    clearance: float = 3.0
    label_radius: float = 10.0
    maps: MapsConfig = MapsConfig()
    families: dict[str, float] = field(default_factory=lambda: {"random": 1.0})
    splits: SplitsConfig = SplitsConfig()
    out_dir: str = "data/dataset"
    num_shards: int = 10
    shard: tuple[int, ...] | None = None
    merge: bool = False
    compression: str = "gzip"
    compression_level: int = 1
    workers: int | None = None
    executor: str = "local"
    chunksize: int = 8
    progress: bool = True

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
            raise ConfigError(f"config field 'maps' must be a mapping, got {maps_raw!r}")
        if not isinstance(splits_raw, Mapping):
            raise ConfigError(f"config field 'splits' must be a mapping, got {splits_raw!r}")
        _no_unknown(dict(maps_raw), MapsConfig, "maps.")
        _no_unknown(dict(splits_raw), SplitsConfig, "splits.")
        maps = MapsConfig(**{k: _tuple(v) for k, v in maps_raw.items()})
        splits = SplitsConfig(**splits_raw)
        if "shard" in raw:
            raw["shard"] = _shard_tuple(raw["shard"])
        if "families" in raw:
            if not isinstance(raw["families"], Mapping):
                raise ConfigError(
                    f"config field 'families' must be a mapping of family name to weight, got {raw['families']!r}"
                )
            raw["families"] = dict(raw["families"])
        out = cls(maps=maps, splits=splits, **raw)
        out.validate()
        return out

    def validate(self) -> None:
        """Check every field; raise :class:`ConfigError` naming the first bad one."""
        _int("seed", self.seed, 0)
        _int("num_maps", self.num_maps, 1)
        _int("map_size", self.map_size, 4)
        if self.map_size > 32767:
            raise ConfigError(f"config field 'map_size' must be <= 32767 (int16 pixel coordinates), got {self.map_size}")
        _int("num_points", self.num_points, 2, why="start and goal are points 0 and 1")
        _num("clearance", self.clearance, 0.0)
        if self.clearance >= self.map_size / 2:
            raise ConfigError(
                f"config field 'clearance' = {self.clearance} px leaves no passable cell in a "
                f"{self.map_size} px map (must be < map_size / 2)"
            )
        _num("label_radius", self.label_radius, 0.0)
        m = self.maps
        _int("maps.reference_size", m.reference_size, 1)
        for name in ("num_rects", "num_circles"):
            _range(f"maps.{name}", getattr(m, name), 0, integer=True)
        for name in ("rect_side", "circle_diameter"):
            lo, hi = _range(f"maps.{name}", getattr(m, name), 1)
            if hi * self.map_size / m.reference_size >= self.map_size:
                raise ConfigError(
                    f"config field 'maps.{name}' = {list(getattr(m, name))} at reference_size "
                    f"{m.reference_size} scales to >= map_size {self.map_size} px"
                )
        _num("maps.min_start_goal_dist", m.min_start_goal_dist, 0.0)
        if self.map_spec().min_start_goal_dist * self.map_spec().scale >= self.map_size * math.sqrt(2):
            raise ConfigError(
                f"config field 'maps.min_start_goal_dist' = {m.min_start_goal_dist} (at reference_size) "
                f"exceeds the diagonal of a {self.map_size} px map"
            )
        _int("maps.max_draws", m.max_draws, 1)
        for name, weight in self.families.items():
            if name not in FAMILY_NAMES:
                raise ConfigError(
                    f"config field 'families.{name}' is not a map family; known: {', '.join(FAMILY_NAMES)}"
                )
            _num(f"families.{name}", weight, 0.0)
        if not any(w > 0 for w in self.families.values()):
            raise ConfigError(f"config field 'families' needs a family of weight > 0, got {self.families!r}")
        for name, value in zip(("train", "val", "test"), self.splits.as_tuple()):
            _num(f"splits.{name}", value, 0.0)
            if value > 1:
                raise ConfigError(f"config field 'splits.{name}' must be in [0, 1], got {value}")
        if abs(sum(self.splits.as_tuple()) - 1.0) > 1e-9:
            raise ConfigError(f"config fields 'splits.*' must sum to 1, got {self.splits.as_tuple()}")
        if not isinstance(self.out_dir, str) or not self.out_dir:
            raise ConfigError(f"config field 'out_dir' must be a non-empty path, got {self.out_dir!r}")
        _int("num_shards", self.num_shards, 1)
        if self.num_shards > self.num_maps:
            raise ConfigError(
                f"config field 'num_shards' = {self.num_shards} exceeds num_maps = {self.num_maps}"
            )
        if self.shard is not None:
            for k in self.shard:
                if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < self.num_shards:
                    raise ConfigError(
                        f"config field 'shard' must be null, an int or a list of ints in "
                        f"[0, num_shards={self.num_shards}), got {list(self.shard)}"
                    )
        for name in ("merge", "progress"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"config field '{name}' must be true or false, got {getattr(self, name)!r}")
        if self.compression not in COMPRESSIONS:
            raise ConfigError(f"config field 'compression' must be one of {COMPRESSIONS}, got {self.compression!r}")
        _int("compression_level", self.compression_level, 0)
        if self.compression_level > 9:
            raise ConfigError(f"config field 'compression_level' must be in [0, 9], got {self.compression_level}")
        if self.workers is not None:
            _int("workers", self.workers, 1)
        if self.executor not in EXECUTORS:
            raise ConfigError(f"config field 'executor' must be one of {EXECUTORS}, got {self.executor!r}")
        _int("chunksize", self.chunksize, 1)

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


def _int(name: str, value: Any, low: int, why: str = "") -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        extra = f" ({why})" if why else ""
        raise ConfigError(f"config field '{name}' must be an integer >= {low}{extra}, got {value!r}")


def _num(name: str, value: Any, low: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < low:
        raise ConfigError(f"config field '{name}' must be a finite number >= {low}, got {value!r}")


def _range(name: str, value: Any, low: float, integer: bool = False) -> tuple[float, float]:
    ok = isinstance(value, tuple) and len(value) == 2
    ok = ok and all(not isinstance(v, bool) and isinstance(v, int if integer else (int, float)) for v in value)
    if not ok or not low <= value[0] <= value[1]:
        kind = "integers" if integer else "numbers"
        raise ConfigError(
            f"config field '{name}' must be [low, high] {kind} with {low} <= low <= high, got {value!r}"
        )
    return float(value[0]), float(value[1])
