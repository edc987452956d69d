"""What the ``python -m`` stages share (``datagen``, ``model.train``, ``model.evaluate``, ``model.export``).

* :func:`run_stage`: a user error (bad config, conflicting output, unusable input) ends the run
  with ONE line ``<stage>: error: <message>`` on stderr and exit status :data:`EXIT_ERROR`, not
  a Hydra traceback. Other exceptions (bugs) keep their traceback.
* :func:`check_config_keys`: a config composed from ``conf/<name>.yaml`` may hold only the keys
  that file defines (Hydra accepts any ``+colour=red``) and no unset ``???`` value.

Only omegaconf and :mod:`datagen.config` are imported, so any stage can use this module.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar, cast

from omegaconf import DictConfig, OmegaConf

from datagen.config import ConfigError, refuse_unknown
from plugin.filelock import OutputLocationError, writable_dir as _writable_dir
from namr_conf import CONF_DIR as NAMR_CONF_DIR

#: Exit status of a run stopped by a user error (as ``raise SystemExit("message")`` gives).
EXIT_ERROR = 1
#: The Hydra config directory of every entry point: the package ``namr_conf`` (``conf/`` in the repository).
CONF_DIR: Path = NAMR_CONF_DIR

T = TypeVar("T")


def run_stage(
    stage: str, func: Callable[[DictConfig], T], cfg: DictConfig, errors: tuple[type[BaseException], ...]
) -> T:
    """Return ``func(cfg)``; an exception of one of ``errors`` becomes a one-line exit.

    Args:
        stage: the name the line starts with (the module run: ``datagen``, ``model.train``...).
        func: the stage function.
        cfg: its config.
        errors: the exception types that are the user's to fix.

    Raises:
        SystemExit: status :data:`EXIT_ERROR`, after ``<stage>: error: <message>`` (line breaks
            of the message folded into spaces) was printed to stderr.
    """
    try:
        return func(cfg)
    except errors as err:
        message = " ".join(line.strip() for line in str(err).splitlines() if line.strip())
        print(f"{stage}: error: {message}", file=sys.stderr, flush=True)
        raise SystemExit(EXIT_ERROR) from None


def check_config_keys(cfg: DictConfig, config_name: str, conf_dir: Path = CONF_DIR) -> None:
    """Refuse keys that ``<conf_dir>/<config_name>.yaml`` does not define, and unset ``???`` values.

    The contents of a config group of the file's defaults list (``model`` in ``train.yaml``)
    are not compared here: the group's own validator checks them (``PointNet2Config.from_dict``).
    The ``hydra`` node is Hydra's.

    Raises:
        ConfigError: naming the unknown fields (dotted) or the unset ones.
    """
    missing = sorted(OmegaConf.missing_keys(cfg))
    if missing:
        raise ConfigError(f"config field(s) {', '.join(repr(k) for k in missing)} must be set, e.g. {missing[0]}=...")
    reference = cast(dict[str, Any], OmegaConf.to_container(OmegaConf.load(conf_dir / f"{config_name}.yaml")))
    given = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=False))
    groups = _group_names(reference.pop("defaults", []))
    for tree in (reference, given):
        tree.pop("hydra", None)
    _check_level(given, reference, groups, "")


def _group_names(defaults: Iterable[Any]) -> set[str]:
    """Top-level keys filled by config groups (``- model: pointnet2``), not overrides of Hydra's own."""
    names = set()
    for entry in defaults:
        if isinstance(entry, dict):
            for key in entry:
                name = str(key).split()[-1].split("@")[0]  # "optional model@x" -> "model"
                if not str(key).startswith("override") and "/" not in name:
                    names.add(name)
    return names


def _check_level(given: dict[str, Any], reference: dict[str, Any], opaque: set[str], prefix: str) -> None:
    refuse_unknown(given, set(reference) | opaque, prefix)
    for key, value in given.items():
        known = reference.get(key)
        if isinstance(value, dict) and isinstance(known, dict):
            _check_level(value, known, set(), f"{prefix}{key}.")


def writable_dir(path: Path, field: str, keep: bool = True) -> Path:
    """:func:`plugin.filelock.writable_dir` for the data and model stages.

    Raises:
        ConfigError: ``config field '<field>' = '<path>': <reason>``.
    """
    try:
        return _writable_dir(path, field, keep)
    except OutputLocationError as err:
        raise ConfigError(str(err)) from None
