"""``python -m plugin.bench [hydra overrides]``: the benchmark's command line.

This module only calls ``benchmarks.bench_cli.main()``, which holds the ``@hydra.main`` over
``conf/bench.yaml`` and calls the pure :func:`plugin.bench.run_benchmark`; the plugin package itself
never imports Hydra (it lives in the ``full`` extra, with the ``benchmarks`` front ends).
"""

import importlib

if __name__ == "__main__":
    importlib.import_module("benchmarks.bench_cli").main()
