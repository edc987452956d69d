"""One parameter mechanism for every config dataclass: fields declared once with their range.

A field is declared with :func:`param` (default, bounds, choices, a one-line doc); a frozen
dataclass calls :func:`validate` in ``__post_init__``, so a value of the wrong type or outside its
range fails at construction with ``ClassName.field`` in a one-line message. :func:`config_from_mapping`
builds a dataclass from a mapping (a loaded YAML file), naming unknown keys. Used by the planner
configs, the robot, the crowd predictor and the risk model, the benchmark's settings, the datagen
config, the network's architecture (``model.pointnet2.PointNet2Config``) and the scalar settings
of ``model.train``, ``model.evaluate`` and ``model.export`` (:func:`settings_from_config`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import field
from typing import Any, ClassVar, Protocol, TypeVar

__all__ = ["as_pairs", "config_from_mapping", "describe", "param", "settings_from_config", "validate"]

INF = math.inf


def param(
    default: Any,
    lo: float | None = None,
    hi: float | None = None,
    doc: str = "",
    choices: tuple[Any, ...] = (),
    above: float | None = None,
    optional: bool = False,
    below: float | None = None,
    kind: type | None = None,
) -> Any:
    """A dataclass field with its declared range.

    Args:
        default: the default value; its type (bool, int, float, str) is the field's type.
        lo, hi: inclusive bounds (None: unbounded on that side).
        doc: one line: meaning and unit.
        choices: the allowed values of a string field.
        above: exclusive lower bound (``value > above``), instead of ``lo``.
        optional: None is accepted too (a default of None makes a field optional by itself).
        below: exclusive upper bound (``value < below``), instead of ``hi``.
        kind: the field's type when the default does not show it (a default of None): ``int``
            or ``float`` (the default).
    """
    meta: dict[str, Any] = {"doc": doc}
    if optional:
        meta["optional"] = True
    if lo is not None or hi is not None:
        meta["range"] = (-INF if lo is None else lo, INF if hi is None else hi)
    if above is not None:
        meta["above"] = above
    if below is not None:
        meta["below"] = below
    if kind is not None:
        meta["kind"] = kind
    if choices:
        meta["choices"] = choices
    return field(default=default, metadata=meta)


class _Dataclass(Protocol):
    __dataclass_fields__: ClassVar[dict[str, Any]]


C = TypeVar("C", bound=_Dataclass)


def _range_text(lo: float, hi: float) -> str:
    if math.isinf(hi):
        return f">= {lo:g}"
    if math.isinf(lo):
        return f"<= {hi:g}"
    return f"in [{lo:g}, {hi:g}]"


def validate(cfg: Any, where: str | None = None) -> None:
    """Check every :func:`param` field of the dataclass instance ``cfg``.

    Args:
        cfg: the instance.
        where: how errors name the config: ``<where>.<field>``; None: the class name; ``""``: the
            bare field name (a top-level key of a config file).

    Raises:
        ValueError: ``<Class>.<field> must be ...`` for the first bad field.
    """
    owner = type(cfg).__name__ if where is None else where
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        default = f.default
        if "doc" not in f.metadata:
            continue  # not a param() field (e.g. a required one the class checks itself)
        name = f"{owner}.{f.name}" if owner else f.name
        if value is None and f.metadata.get("optional"):
            continue
        if default is None:
            if value is None:
                continue  # an optional number left unset
            default = f.metadata.get("kind", float)()
        if isinstance(default, tuple):
            _check_pair(name, f, value)
            continue
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ValueError(f"{name} must be true or false, got {value!r}")
            continue
        if isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{name} must be an integer, got {value!r}")
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        elif isinstance(default, str) and not isinstance(value, str):
            raise ValueError(f"{name} must be a string, got {value!r}")
        if "above" in f.metadata and not value > f.metadata["above"]:
            raise ValueError(f"{name} must be > {f.metadata['above']:g}, got {value!r}")
        if "below" in f.metadata and not value < f.metadata["below"]:
            raise ValueError(f"{name} must be < {f.metadata['below']:g}, got {value!r}")
        if "range" in f.metadata:
            lo, hi = f.metadata["range"]
            if not lo <= value <= hi:
                raise ValueError(f"{name} must be {_range_text(lo, hi)}, got {value!r}")
        if "choices" in f.metadata and value not in f.metadata["choices"]:
            raise ValueError(f"{name} must be one of {list(f.metadata['choices'])}, got {value!r}")


def _check_pair(name: str, f: dataclasses.Field[Any], value: Any) -> None:
    """A ``(low, high)`` field: two finite numbers (integers when the default holds integers),
    ``low <= high``, both within the range."""
    integer = isinstance(f.default, tuple) and all(isinstance(v, int) and not isinstance(v, bool) for v in f.default)
    kinds = int if integer else (int, float)
    ok = (
        isinstance(value, tuple)
        and len(value) == 2
        and all(isinstance(v, kinds) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    )
    if not ok or value[0] > value[1]:
        what = "integers" if integer else "finite numbers"
        raise ValueError(f"{name} must be a (low, high) pair of {what} with low <= high, got {value!r}")
    if "range" in f.metadata:
        lo, hi = f.metadata["range"]
        if not (lo <= value[0] and value[1] <= hi):
            raise ValueError(f"{name} must be {_range_text(lo, hi)} at both ends, got {value!r}")
    if "above" in f.metadata and not value[0] > f.metadata["above"]:
        raise ValueError(f"{name} must be > {f.metadata['above']:g} at both ends, got {value!r}")


def as_pairs(cfg: Any) -> None:
    """Turn the values of a frozen dataclass's ``(low, high)`` fields into float tuples (YAML gives
    lists of ints or floats); call before :func:`validate`, which refuses what is not a pair."""
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if isinstance(f.default, tuple) and isinstance(value, (list, tuple)) and len(value) == 2:
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                object.__setattr__(cfg, f.name, (float(value[0]), float(value[1])))


def describe(cls: type[Any]) -> list[tuple[str, Any, str]]:
    """``(name, default, doc)`` of every field of the dataclass ``cls`` (for docs and ``--help``)."""
    return [(f.name, f.default, str(f.metadata.get("doc", ""))) for f in dataclasses.fields(cls)]


def config_from_mapping(cls: type[C], values: Mapping[str, Any], where: str | None = None) -> C:
    """Build the dataclass ``cls`` from a mapping (a dict, or an omegaconf DictConfig converted to one).

    Args:
        cls: any dataclass (planner configs, robot, crowd, benchmark settings, ...).
        values: some of its fields; ints are accepted for float fields (YAML writes 1, not 1.0).
        where: how errors name the config (default: the class name).

    Raises:
        ValueError: unknown keys (named, with the valid ones listed) or a bad value (named).
    """
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ValueError(f"unknown {where or cls.__name__} field(s) {unknown}; valid fields: {names}")
    kwargs = dict(values)
    for f in dataclasses.fields(cls):
        # YAML writes 0.5 as float but 1 as int: accept ints for float fields
        if (
            f.name in kwargs
            and isinstance(f.default, float)
            and isinstance(kwargs[f.name], int)
            and not isinstance(kwargs[f.name], bool)
        ):
            kwargs[f.name] = float(kwargs[f.name])
    return cls(**kwargs)


def settings_from_config(cls: type[C], values: Mapping[str, Any]) -> C:
    """Build the dataclass ``cls`` from the keys of ``values`` it declares; the others are left alone
    (a stage's Hydra config holds more than one settings class; its key check names unknown keys).

    Args:
        cls: the settings dataclass (it validates itself in ``__post_init__``).
        values: a plain mapping (``OmegaConf.to_container(cfg, resolve=True)``); a missing field keeps its default.

    Raises:
        ValueError: a bad value, named by the class's ``validate`` call.
    """
    names = {f.name for f in dataclasses.fields(cls)}
    return config_from_mapping(cls, {key: value for key, value in values.items() if key in names})
