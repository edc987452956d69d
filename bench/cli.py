"""Hydra front end of the benchmark: ``python -m bench [overrides]`` lands here.

Composes ``conf/bench.yaml`` (with the ``map``, ``crowd``, ``planner`` and ``experiment`` groups),
converts it to a plain dict and calls the pure :func:`bench.run_benchmark`. Examples::

    python -m bench experiment=demo
    python -m bench planners=[risk_rrt,namr_rrt] maps=[map2] crowds=[dynamic2] runs=10 workers=2
    python -m bench experiment=paper out_dir=runs/paper
"""

from __future__ import annotations

import shlex
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from bench import BenchSetupError, run_benchmark
from namr_conf import CONF_DIR as NAMR_CONF_DIR


#: The configs shipped in the package ``namr_conf`` (``conf/`` in the repository), found from any folder.
CONF_DIR = str(NAMR_CONF_DIR)


@hydra.main(version_base=None, config_path=CONF_DIR, config_name="bench")
def main(cfg: DictConfig) -> None:
    """Run the sweep described by ``cfg`` and print where the report is."""
    command = "python -m bench " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    try:
        result = run_benchmark(OmegaConf.to_container(cfg, resolve=True), command=command.strip())  # type: ignore[arg-type]
    except BenchSetupError as err:
        raise SystemExit(f"bench: error: {err}") from None  # a user error: one line, no traceback
    print(f"{result.ran} runs this call, {len(result.records)} in total; report: {result.out_dir / 'report.md'}")


if __name__ == "__main__":
    main()
