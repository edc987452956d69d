"""``python -m datagen [field=value ...]``: thin Hydra entry point over :func:`datagen.generate.generate`."""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from datagen.cli import CONF_DIR, run_stage
from datagen.config import ConfigError
from datagen.generate import OutputConflictError, generate
from datagen.sampling import UnsolvableError
from datagen.writer import NoSpaceError
from executors import ExecutorError

#: The errors that are the user's to fix: one line ``datagen: error: ...``, exit status 1.
USER_ERRORS = (ConfigError, OutputConflictError, FileNotFoundError, UnsolvableError, NoSpaceError, ExecutorError)


@hydra.main(config_path=str(CONF_DIR), config_name="datagen", version_base=None)
def main(cfg: DictConfig) -> None:
    """Generate, resume or merge the dataset described by ``conf/datagen.yaml`` + overrides."""
    result = run_stage("datagen", generate, cfg, USER_ERRORS)
    where = result.merged if result.merged is not None else result.out_dir
    print(
        f"datagen: {result.samples} samples in {result.seconds:.1f} s "
        f"(shards written {list(result.written)}, already complete {list(result.skipped)}) -> {where}"
    )


if __name__ == "__main__":
    main()
