"""The benchmark's composed config as plain values, for studies that build episodes themselves.

``bench_values(["seed=1000", ...])`` composes ``conf/bench.yaml`` with Hydra overrides, as
``python -m bench`` does, and returns the resolved top-level values: change what the study sets
(planners, maps, crowds) and pass them to :func:`bench.config.bench_config_from_mapping`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from namr_conf import CONF_DIR


def bench_values(overrides: Sequence[str] = ()) -> dict[str, Any]:
    """``conf/bench.yaml`` composed with ``overrides`` (Hydra ``key=value``), resolved, by top-level key."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        composed = compose("bench", overrides=list(overrides))
    container = OmegaConf.to_container(composed, resolve=True)
    assert isinstance(container, dict)
    return {str(k): v for k, v in container.items()}
