"""The ONNX region networks shipped with the plugin (package data).

* :data:`PAPER_MODEL` (``namr_pointnet2.onnx``): the paper's 9-feature PointNet++.
* :data:`MAP_AWARE_MODEL` (``namr_pointnet2_geodesic.onnx``): the map-aware network (12 features
  with geodesic distance to start and goal); the better one on maps of one's own.
* ``walker_model.npz``: the learned crowd predictor's weights (``model: learned``,
  :mod:`plugin.world.learned`; fitted by ``python -m studies.walker_model``, docs/prediction.md).

``checkpoints/*.onnx`` in the repository are links to these files; their model card is
``checkpoints/README.md``. Only the standard library is imported here.

Example::

    import plugin
    model = plugin.OnnxRegionModel(plugin.models.MAP_AWARE_MODEL)
"""

from __future__ import annotations

from pathlib import Path

#: The folder the shipped ``.onnx`` files lie in.
MODELS_DIR: Path = Path(__file__).resolve().parent
#: The paper's network (9 point features).
PAPER_MODEL: Path = MODELS_DIR / "namr_pointnet2.onnx"
#: The map-aware network (12 point features, geodesic distances).
MAP_AWARE_MODEL: Path = MODELS_DIR / "namr_pointnet2_geodesic.onnx"
#: Prefix of a config path that names a shipped model: ``shipped:namr_pointnet2_geodesic.onnx``.
SHIPPED_PREFIX = "shipped:"


def shipped_names() -> list[str]:
    """File names of the shipped models, sorted."""
    return sorted(p.name for p in MODELS_DIR.glob("*.onnx"))


def resolve_model_path(path: str | Path) -> Path:
    """The file a model path names: ``shipped:<name>`` -> the shipped file; any other path as given.

    Raises:
        FileNotFoundError: ``shipped:<name>`` with a name that is not shipped (the message lists them).
    """
    text = str(path)
    if not text.startswith(SHIPPED_PREFIX):
        return Path(text)
    name = text[len(SHIPPED_PREFIX) :]
    if name not in shipped_names() or "/" in name:
        raise FileNotFoundError(f"no shipped model {name!r}: shipped are {shipped_names()}")
    return MODELS_DIR / name


__all__ = ["MAP_AWARE_MODEL", "MODELS_DIR", "PAPER_MODEL", "SHIPPED_PREFIX", "resolve_model_path", "shipped_names"]
