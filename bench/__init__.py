"""The benchmark that reproduces the paper's experiments (Section V), outside the runtime.

Imports :mod:`plugin`, never the other way. Rooms: ``sim`` (episodes: the robot executes the
planner's commands among people), ``scenarios`` (Map-1/2/3), ``crowds`` (the built-in crowds),
``recorded`` (ETH/UCY trajectory files), ``episodes`` / ``runner`` (the sweep), ``metrics`` /
``report`` / ``plots`` / ``draw`` (figures), ``cli`` (Hydra); the timing scripts are in ``studies/``, outside the package.

``run_benchmark(cfg)`` runs a sweep of planners x maps x sizes x crowds x runs through the episode
simulator (:mod:`bench.sim`) and writes ``results.jsonl``, ``summary.csv``, ``report.md`` and
pictures. ``python -m bench`` is its command line: ``bench/__main__.py`` only calls
``bench.cli.main()``, which holds the ``@hydra.main`` over ``conf/bench.yaml`` and calls
:func:`run_benchmark` with the composed config as a dict; the plugin package never imports Hydra.
"""

from bench.config import (
    BenchConfig,
    BenchSetupError,
    HeuristicSettings,
    MissingInputError,
    PictureSettings,
    bench_config_from_mapping,
)
from bench.recorded import TrajectoryCrowd, load_eth_ucy
from bench.runner import BenchResult, run_benchmark
from bench.crowds import make_crowd
from bench.scenarios import make_scenario, make_scenario_map
from bench.sim import EpisodeResult, Outcome, SimConfig, run_episode

__all__ = [
    "BenchConfig",
    "BenchResult",
    "BenchSetupError",
    "EpisodeResult",
    "HeuristicSettings",
    "MissingInputError",
    "Outcome",
    "PictureSettings",
    "SimConfig",
    "TrajectoryCrowd",
    "bench_config_from_mapping",
    "load_eth_ucy",
    "make_crowd",
    "make_scenario",
    "make_scenario_map",
    "run_benchmark",
    "run_episode",
]
