"""Shared test fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
CONF_DIR = REPO_ROOT / "namr_conf"  # conf/ links to it


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root (where pyproject.toml lives)."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def conf_dir() -> Path:
    """The Hydra config directory ``conf/``."""
    return CONF_DIR


def write_tiny_dataset(
    out_dir: Path, num_maps: int = 48, map_size: int = 64, num_points: int = 256, seed: int = 0
) -> Path:
    """A small real dataset written by ``datagen.generate``, for model-stage tests."""
    from datagen.generate import generate

    generate(
        {
            "seed": seed,
            "num_maps": num_maps,
            "map_size": map_size,
            "num_points": num_points,
            "num_shards": 2,
            "out_dir": str(out_dir),
            "compression": "none",
            "workers": 1,
            "progress": False,
        }
    )
    return out_dir


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Directory of a 48-map, 64 px, 256-point dataset (train 38 / val 5 / test 5)."""
    return write_tiny_dataset(tmp_path_factory.mktemp("tiny_dataset") / "data")


@pytest.fixture(scope="session")
def tiny_checkpoint(tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``last.pt`` of a 3-epoch tiny-model run on :func:`tiny_dataset` (model-stage tests)."""
    from hydra import compose, initialize_config_dir

    from model.train import train

    out = tmp_path_factory.mktemp("tiny_run")
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=tiny", f"dataset={tiny_dataset}", f"out_dir={out}", "epochs=3"])
    train(cfg)
    return out / "last.pt"


@pytest.fixture(params=["compiled", "numpy"])
def kernel_backend(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """A test once with the plugin's compiled kernels (``plugin.world.compiled``; skipped without
    numba) and once with the numpy code they must reproduce bit for bit."""
    from plugin.guidance import pointnet_indices
    from plugin.world import compiled

    if request.param == "compiled":
        if compiled.kernels() is None or pointnet_indices._compiled_fps() is None:
            pytest.skip("numba is not installed (or NAMR_NUMBA=0)")
    else:
        monkeypatch.setattr(compiled, "_module", None)
        monkeypatch.setattr(pointnet_indices, "_fps_kernel", None)
    return str(request.param)
