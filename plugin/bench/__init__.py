"""The benchmark that reproduces the paper's experiments (Section V).

``run_benchmark(cfg)`` runs a sweep of planners x maps x sizes x crowds x runs through the episode
simulator (:mod:`plugin.sim`) and writes ``results.jsonl``, ``summary.csv``, ``report.md`` and
pictures. ``python -m plugin.bench`` is its command line: ``plugin/bench/__main__.py`` only calls
``benchmarks.bench_cli.main()``, which holds the ``@hydra.main`` over ``conf/bench.yaml`` and calls
:func:`run_benchmark` with the composed config as a dict; the plugin package never imports Hydra.
"""

from plugin.bench.config import (
    BenchConfig,
    BenchSetupError,
    HeuristicSettings,
    MissingInputError,
    PictureSettings,
    bench_config_from_mapping,
)
from plugin.bench.runner import BenchResult, run_benchmark

__all__ = [
    "BenchConfig",
    "BenchResult",
    "BenchSetupError",
    "HeuristicSettings",
    "MissingInputError",
    "PictureSettings",
    "bench_config_from_mapping",
    "run_benchmark",
]
