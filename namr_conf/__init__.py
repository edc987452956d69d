"""The Hydra configs of every stage, shipped inside the installed package.

``conf/`` at the top of the repository is a link to this folder, so ``conf/bench.yaml`` in the
docs and ``namr_conf/bench.yaml`` are one file. The stages find their configs through
:data:`CONF_DIR` (this package's folder), never through the working directory, so
``namr-bench`` / ``python -m bench`` run from any folder of an installed wheel.
"""

from __future__ import annotations

from pathlib import Path

#: The folder holding ``bench.yaml``, ``datagen.yaml``, ``train.yaml``, ... and the config groups.
CONF_DIR: Path = Path(__file__).resolve().parent

__all__ = ["CONF_DIR"]
