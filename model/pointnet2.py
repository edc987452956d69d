"""PointNet++ segmentation of 2-D point sets into guidance region / background.

The network never samples or groups itself: farthest point sampling, ball query and the 3-NN
interpolation indices come from :func:`plugin.guidance.pointnet_indices.compute_indices` (the same numpy
function the planner runs at inference) and enter :meth:`PointNet2Seg.forward` as tensors.

Shapes: B clouds, N points, F input features (``plugin.guidance.features.NUM_FEATURES``), level ``l``
has ``S_l`` centroids grouping ``K_l`` neighbours; channels are last everywhere (``(B, S, K, C)``),
so every shared MLP layer is one ``nn.Linear`` matmul over all points of the batch.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from plugin.guidance.features import FEATURE_SETS, num_features
from plugin.guidance.pointnet_indices import NUM_INTERP, index_names, validate_levels
from plugin.params import param, validate


@dataclass(frozen=True)
class LevelConfig:
    """One set abstraction level.

    Attributes:
        npoint: centroids S_l picked by farthest point sampling from the level below.
        radius: ball query radius, normalised coordinate units (the cloud spans [-1, 1]).
        nsample: neighbours K_l per centroid.
        mlp: widths of the shared MLP applied to every (relative position, feature) neighbour.
    """

    npoint: int
    radius: float
    nsample: int
    mlp: tuple[int, ...]


def _default_levels() -> tuple[LevelConfig, ...]:
    return (
        LevelConfig(256, 0.1, 16, (32, 64)),
        LevelConfig(64, 0.25, 16, (64, 128)),
        LevelConfig(16, 0.5, 16, (128, 256)),
    )


@dataclass(frozen=True)
class PointNet2Config:
    """Architecture of :class:`PointNet2Seg`; stored (as :meth:`to_dict`) in every checkpoint.

    The scalar fields declare their type and range with :func:`plugin.params.param`; a bad value
    fails at construction in one line naming the field (``model.dropout must be < 1, got 1.5``),
    the level list and the rules between fields are checked after them.

    Attributes:
        levels: set abstraction levels, finest first.
        fp_mlps: feature propagation widths, one tuple per level, **coarsest first** (the first
            maps level L back onto level L-1 points, the last onto the N input points).
        head_width: hidden width of the per-point classifier.
        dropout: dropout before the last classifier layer (training only).
        features: the input feature set (``plugin.guidance.features.FEATURE_SETS``: ``paper``, 9
            columns, or ``geodesic``, 12); stored in checkpoints and ONNX metadata, so the plugin
            featurises as the network was trained.
        in_features: F, input feature columns per point; None = the feature set's count (a
            given value must equal it).
        point_dim: the first ``point_dim`` feature columns are the coordinates used for grouping.
        num_classes: output classes (2: background, region).
    """

    levels: tuple[LevelConfig, ...] = field(default_factory=_default_levels)
    fp_mlps: tuple[tuple[int, ...], ...] = ((128,), (64,), (32,))
    head_width: int = param(32, 1, None, "hidden width of the per-point classifier")
    dropout: float = param(0.0, 0.0, None, "dropout before the last classifier layer (training only)", below=1.0)
    features: str = param("paper", choices=tuple(sorted(FEATURE_SETS)), doc="the input feature set")
    in_features: int | None = param(None, 1, None, "input feature columns (None: the feature set's count)", kind=int)
    point_dim: int = param(2, 1, None, "leading feature columns used for grouping (<= in_features)")
    num_classes: int = param(2, 2, None, "output classes")

    def __post_init__(self) -> None:
        validate(self, "model")  # every param() field: type and range, "model.<field> must be ..."
        width = num_features(self.features)
        if self.in_features is None:
            object.__setattr__(self, "in_features", width)
        elif self.in_features != width:
            raise ValueError(
                f"model.in_features={self.in_features} does not match the {self.features!r} feature set's {width} columns"
            )
        try:
            validate_levels(self.index_levels())
        except ValueError as err:
            raise ValueError(f"model.{err}") from None
        if len(self.fp_mlps) != len(self.levels):
            raise ValueError(f"model.fp_mlps needs one entry per level ({len(self.levels)}), got {len(self.fp_mlps)}")
        for name, widths in [(f"levels[{i}].mlp", lv.mlp) for i, lv in enumerate(self.levels)] + [
            (f"fp_mlps[{i}]", w) for i, w in enumerate(self.fp_mlps)
        ]:
            if len(widths) == 0 or any(int(w) < 1 for w in widths):
                raise ValueError(f"model.{name} must be a non-empty list of positive widths, got {widths}")
        if self.point_dim > width:
            raise ValueError(f"model.point_dim must be <= in_features={self.in_features}, got {self.point_dim}")

    def index_levels(self) -> list[dict[str, Any]]:
        """The ``levels`` argument of :func:`plugin.guidance.pointnet_indices.compute_indices`."""
        return [{"npoint": lv.npoint, "radius": lv.radius, "nsample": lv.nsample} for lv in self.levels]

    def index_names(self) -> list[str]:
        """Names (and order) of the index tensors :meth:`PointNet2Seg.forward` takes."""
        return index_names(len(self.levels))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (lists, numbers) that :meth:`from_dict` reads back."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PointNet2Config:
        """Inverse of :meth:`to_dict`; also accepts OmegaConf-style containers of lists.

        Raises:
            ValueError: unknown or missing fields, or values :meth:`__post_init__` rejects.
        """
        data = dict(data)
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown model config fields {sorted(unknown)}")
        if "levels" in data:
            levels = []
            for i, lv in enumerate(data["levels"]):
                lv = dict(lv)
                missing = {"npoint", "radius", "nsample", "mlp"} - set(lv)
                if missing:
                    raise ValueError(f"model levels[{i}] lacks {sorted(missing)}")
                levels.append(
                    LevelConfig(
                        int(lv["npoint"]), float(lv["radius"]), int(lv["nsample"]), tuple(int(w) for w in lv["mlp"])
                    )
                )
            data["levels"] = tuple(levels)
        if "fp_mlps" in data:
            data["fp_mlps"] = tuple(tuple(int(w) for w in widths) for widths in data["fp_mlps"])
        return cls(**data)


def gather_rows(values: Tensor, index: Tensor) -> Tensor:
    """Batched row gather: ``out[b, ...] = values[b, index[b, ...]]``.

    Args:
        values: ``(B, M, C)``.
        index: ``(B, *I)`` int64 into ``[0, M)``.

    Returns:
        ``(B, *I, C)``. One ``index_select`` over the flattened batch (no per-sample loop).
    """
    batch, rows, channels = values.shape
    offset = (torch.arange(batch, device=index.device) * rows).view(batch, *([1] * (index.dim() - 1)))
    flat = (index + offset).reshape(-1)
    return values.reshape(batch * rows, channels).index_select(0, flat).view(*index.shape, channels)


class _LinearBN(nn.Module):
    """Linear -> BatchNorm -> ReLU over the last axis of any ``(..., C)`` tensor."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.linear = nn.Linear(c_in, c_out, bias=False)
        self.norm = nn.BatchNorm1d(c_out)

    def forward(self, x: Tensor) -> Tensor:
        return F.relu(self._norm(self.linear(x)))

    def _norm(self, x: Tensor) -> Tensor:
        shape = x.shape
        return self.norm(x.reshape(-1, shape[-1])).view(shape)


def _mlp(c_in: int, widths: tuple[int, ...]) -> nn.Sequential:
    layers = []
    for width in widths:
        layers.append(_LinearBN(c_in, width))
        c_in = width
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """Group ``K`` neighbours around ``S`` centroids, shared MLP, max-pool over the neighbours.

    The first MLP layer acts on ``[(p_j - c) / r, f_j]``. Being linear, it is split into a
    per-point term ``W_f f_j + W_p p_j / r`` (computed on the M points before grouping) minus a
    per-centroid term ``W_p c / r``, which is the same function at a fraction of the cost.
    """

    def __init__(self, level: LevelConfig, point_dim: int, c_in: int) -> None:
        super().__init__()
        self.radius = float(level.radius)
        first = level.mlp[0]
        self.point_proj = nn.Linear(point_dim, first, bias=False)
        self.feat_proj = nn.Linear(c_in, first, bias=False)
        self.norm = nn.BatchNorm1d(first)
        self.rest = _mlp(first, level.mlp[1:])
        self.c_out = level.mlp[-1]

    def forward(self, xy: Tensor, feats: Tensor, fps: Tensor, group: Tensor) -> tuple[Tensor, Tensor]:
        """``xy (B, M, D)``, ``feats (B, M, C)``, ``fps (B, S)``, ``group (B, S, K)`` ->
        centroid coordinates ``(B, S, D)`` and features ``(B, S, C_out)``."""
        centroids = gather_rows(xy, fps)
        scaled = xy * (1.0 / self.radius)
        per_point = self.feat_proj(feats) + self.point_proj(scaled)  # (B, M, C1)
        per_centroid = self.point_proj(centroids * (1.0 / self.radius))  # (B, S, C1)
        x = gather_rows(per_point, group) - per_centroid.unsqueeze(2)  # (B, S, K, C1)
        shape = x.shape
        x = F.relu(self.norm(x.reshape(-1, shape[-1])).view(shape))
        x = self.rest(x)
        return centroids, x.max(dim=2).values  # max with indices: cheaper backward than amax


class FeaturePropagation(nn.Module):
    """Interpolate coarse features onto the finer level (3-NN inverse distance), concatenate the
    skip features, shared MLP. The first layer is applied to the coarse features before
    interpolation (a convex combination commutes with a linear map)."""

    def __init__(self, c_coarse: int, c_skip: int, widths: tuple[int, ...]) -> None:
        super().__init__()
        first = widths[0]
        self.coarse_proj = nn.Linear(c_coarse, first, bias=False)
        self.skip_proj = nn.Linear(c_skip, first, bias=False)
        self.norm = nn.BatchNorm1d(first)
        self.rest = _mlp(first, widths[1:])
        self.c_out = widths[-1]

    def forward(self, coarse: Tensor, skip: Tensor, interp: Tensor, weight: Tensor) -> Tensor:
        """``coarse (B, S, Cc)``, ``skip (B, M, Cs)``, ``interp (B, M, 3)``, ``weight (B, M, 3)``
        -> ``(B, M, C_out)``."""
        projected = gather_rows(self.coarse_proj(coarse), interp)  # (B, M, 3, C1)
        x = (projected * weight.unsqueeze(-1)).sum(dim=2) + self.skip_proj(skip)
        shape = x.shape
        x = F.relu(self.norm(x.reshape(-1, shape[-1])).view(shape))
        return self.rest(x)


class PointNet2Seg(nn.Module):
    """PointNet++ per-point segmentation (single-scale grouping).

    ``forward(features, indices)`` returns ``(B, N, num_classes)`` log-probabilities;
    :meth:`region_prob` the ``(B, N)`` probability of class 1 (the exported output ``prob``).
    """

    def __init__(self, config: PointNet2Config) -> None:
        super().__init__()
        self.config = config
        self.point_dim = config.point_dim
        self.num_levels = len(config.levels)
        self.sa = nn.ModuleList()
        widths = [num_features(config.features)]
        for level in config.levels:
            module = SetAbstraction(level, config.point_dim, widths[-1])
            self.sa.append(module)
            widths.append(module.c_out)
        self.fp = nn.ModuleList()
        coarse = widths[-1]
        for step, fp_widths in enumerate(config.fp_mlps):
            skip = widths[self.num_levels - 1 - step]
            propagation = FeaturePropagation(coarse, skip, fp_widths)
            self.fp.append(propagation)
            coarse = propagation.c_out
        self.head = _LinearBN(coarse, config.head_width)
        self.dropout = nn.Dropout(config.dropout)
        self.classifier = nn.Linear(config.head_width, config.num_classes)

    def forward(self, features: Tensor, indices: dict[str, Tensor]) -> Tensor:
        """Per-point class log-probabilities.

        Args:
            features: ``(B, N, F)`` float32, ``plugin.guidance.features.featurise`` rows; columns
                ``0 .. point_dim - 1`` are the normalised coordinates.
            indices: ``compute_indices`` arrays batched to ``(B, ...)``: ``fps_l`` int64,
                ``group_l`` int64, ``interp_l`` int64, ``weight_l`` float32.

        Returns:
            ``(B, N, num_classes)`` float32 log-softmax scores.
        """
        return F.log_softmax(self.logits(features, indices), dim=-1)

    def logits(self, features: Tensor, indices: dict[str, Tensor]) -> Tensor:
        """``(B, N, num_classes)`` unnormalised scores (see :meth:`forward`)."""
        xy = features[..., : self.point_dim]
        skips = [features]
        coords = [xy]
        feats = features
        for level, module in enumerate(self.sa, start=1):
            xy, feats = module(xy, feats, indices[f"fps_{level}"], indices[f"group_{level}"])
            coords.append(xy)
            skips.append(feats)
        for step, module in enumerate(self.fp):
            level = self.num_levels - step
            feats = module(feats, skips[level - 1], indices[f"interp_{level}"], indices[f"weight_{level}"])
        hidden = self.dropout(self.head(feats))
        return self.classifier(hidden)

    def region_prob(self, features: Tensor, indices: dict[str, Tensor]) -> Tensor:
        """``(B, N)`` probability of class 1 (the guidance region)."""
        scores = self.logits(features, indices)
        return torch.softmax(scores, dim=-1)[..., 1]


def check_index_shapes(config: PointNet2Config, num_points: int, indices: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the first index array whose trailing shape does not fit ``config``.

    Args:
        config: the model config.
        num_points: N, points per cloud.
        indices: batched ``(B, ...)`` arrays or tensors by name.
    """
    sizes = [num_points] + [lv.npoint for lv in config.levels]
    for level, lv in enumerate(config.levels, start=1):
        expect = {
            f"fps_{level}": (sizes[level],),
            f"group_{level}": (sizes[level], lv.nsample),
            f"interp_{level}": (sizes[level - 1], NUM_INTERP),
            f"weight_{level}": (sizes[level - 1], NUM_INTERP),
        }
        for name, shape in expect.items():
            if name not in indices:
                raise ValueError(f"index array {name!r} is missing")
            got = tuple(indices[name].shape[1:])
            if got != shape:
                raise ValueError(f"index array {name!r} has shape (B, {got}), the model expects (B, {shape})")


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
