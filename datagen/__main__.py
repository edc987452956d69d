"""``python -m datagen [field=value ...]``: thin Hydra entry point over :func:`datagen.generate.generate`."""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from datagen.config import ConfigError
from datagen.generate import OutputConflictError, generate
from datagen.sampling import UnsolvableError


@hydra.main(config_path="../conf", config_name="datagen", version_base=None)
def main(cfg: DictConfig) -> None:
    """Generate, resume or merge the dataset described by ``conf/datagen.yaml`` + overrides."""
    try:
        result = generate(cfg)
    except (ConfigError, OutputConflictError, FileNotFoundError, UnsolvableError) as err:
        raise SystemExit(f"datagen: error: {err}") from None  # a user error: no traceback
    where = result.merged if result.merged is not None else result.out_dir
    print(
        f"datagen: {result.samples} samples in {result.seconds:.1f} s "
        f"(shards written {list(result.written)}, already complete {list(result.skipped)}) -> {where}"
    )


if __name__ == "__main__":
    main()
