"""The inference form of a trained :class:`model.pointnet2.PointNet2Seg`, the graph ``model.export`` writes.

:class:`DeployGraph` computes the same function as ``PointNet2Seg.region_prob`` (up to float
rounding; ``model.export`` checks it against the training module on real clouds) with fewer and
cheaper operations for onnxruntime on one CPU thread:

* every BatchNorm (eval statistics) is folded into the linear layer before it: ``BN(x W^T) =
  x (W^T s) + t`` with ``s = gamma / sqrt(var + eps)`` and ``t = beta - mean * s`` (computed in
  float64, stored float32); in a set abstraction level the shift goes onto the per-point term
  before the grouping gather (``BN(g(p) - c) = g(s p + t) - s c``), in feature propagation onto
  the skip term;
* the three-nearest interpolation is three row gathers and a weighted sum of ``(B, M, C)``
  tensors instead of a ``(B, M, 3, C)`` product reduced over its size-3 axis (onnxruntime's
  reduction over a short middle axis was the slowest node of the training graph);
* the two-class softmax is a sigmoid of the logit difference, ``softmax(l)[1] =
  sigmoid(l_1 - l_0)``, from one ``(C, 1)`` matmul;
* at level 1 the coordinate projection is folded into the feature projection (the coordinates
  are feature columns ``0 .. point_dim - 1``).

It holds copies of the (folded) weights: a later change to the training module does not reach it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from model.pointnet2 import FeaturePropagation, PointNet2Seg, SetAbstraction, _LinearBN


def _bn_scale_shift(norm: nn.BatchNorm1d) -> tuple[Tensor, Tensor]:
    """``(s, t)`` float64 with ``norm(x) == x * s + t`` in eval mode."""
    if norm.running_mean is None or norm.running_var is None:
        raise ValueError("BatchNorm without running statistics cannot be folded")
    var = norm.running_var.detach().double()
    gamma = norm.weight.detach().double() if norm.weight is not None else torch.ones_like(var)
    beta = norm.bias.detach().double() if norm.bias is not None else torch.zeros_like(var)
    scale = gamma / torch.sqrt(var + norm.eps)
    return scale, beta - norm.running_mean.detach().double() * scale


def _folded(weight: Tensor, scale: Tensor) -> Tensor:
    """``(C_in, C_out)`` float32 matrix ``W^T diag(s)`` of an ``nn.Linear`` weight ``(C_out, C_in)``."""
    return (weight.detach().double().t() * scale[None, :]).float().contiguous()


def _const(value: Tensor) -> nn.Parameter:
    return nn.Parameter(value.detach().float().contiguous(), requires_grad=False)


class _Dense(nn.Module):
    """``relu(x @ w + b)`` of a 2-D ``(rows, C)`` tensor: a folded :class:`_LinearBN` (onnxruntime
    fuses it into one Gemm with the activation)."""

    def __init__(self, layer: _LinearBN) -> None:
        super().__init__()
        scale, shift = _bn_scale_shift(layer.norm)
        self.weight = _const(_folded(layer.linear.weight, scale))
        self.bias = _const(shift)

    def forward(self, x: Tensor) -> Tensor:
        return torch.relu(torch.matmul(x, self.weight) + self.bias)


class _DeploySA(nn.Module):
    def __init__(self, sa: SetAbstraction, first_level: bool, point_dim: int) -> None:
        super().__init__()
        scale, shift = _bn_scale_shift(sa.norm)
        point = _folded(sa.point_proj.weight, scale) / sa.radius  # (D, C1), on raw coordinates
        feat = _folded(sa.feat_proj.weight, scale)  # (C_in, C1)
        self.first_level = first_level
        if first_level:  # coordinates are feature columns 0 .. D-1: one matmul
            feat = feat.clone()
            feat[:point_dim] += point
        self.feat = _const(feat)
        self.point = _const(point)
        self.shift = _const(shift)
        self.rest = nn.ModuleList(_Dense(layer) for layer in sa.rest)

    def forward(self, xy: Tensor, feats: Tensor, fps: Tensor, group: Tensor, offset: Tensor) -> tuple[Tensor, Tensor]:
        """``xy (B*M, D)``, ``feats (B*M, C)`` rows of all clouds, ``fps (B, S)``, ``group (B, S, K)``,
        ``offset (B, 1)`` first row of every cloud -> centroids ``(B*S, D)``, features ``(B*S, C_out)``."""
        batch, centroids_per_cloud, neighbours = group.shape
        centroids = F.embedding((fps + offset).reshape(-1), xy)  # (B*S, D)
        per_point = torch.matmul(feats, self.feat) + self.shift
        if not self.first_level:
            per_point = per_point + torch.matmul(xy, self.point)
        per_centroid = torch.matmul(centroids, self.point)  # (B*S, C1)
        grouped = F.embedding((group + offset.unsqueeze(-1)).reshape(-1, neighbours), per_point)  # (B*S, K, C1)
        x = torch.relu(grouped - per_centroid.unsqueeze(1))
        x = x.reshape(-1, x.shape[-1])
        for layer in self.rest:
            x = layer(x)
        return centroids, torch.amax(x.reshape(batch * centroids_per_cloud, neighbours, -1), dim=1)


class _DeployFP(nn.Module):
    def __init__(self, fp: FeaturePropagation) -> None:
        super().__init__()
        scale, shift = _bn_scale_shift(fp.norm)
        self.coarse = _const(_folded(fp.coarse_proj.weight, scale))
        self.skip = _const(_folded(fp.skip_proj.weight, scale))
        self.shift = _const(shift)
        self.rest = nn.ModuleList(_Dense(layer) for layer in fp.rest)

    def forward(self, coarse: Tensor, skip: Tensor, interp: Tensor, weight: Tensor, offset: Tensor) -> Tensor:
        """``coarse (B*S, Cc)``, ``skip (B*M, Cs)``, ``interp``/``weight (B, M, 3)``, ``offset (B, 1)``
        first coarse row of every cloud -> ``(B*M, C_out)``."""
        projected = torch.matmul(coarse, self.coarse)  # (B*S, C1)
        x = torch.matmul(skip, self.skip) + self.shift
        rows = (interp + offset.unsqueeze(-1)).reshape(-1, interp.shape[-1])
        w = weight.reshape(-1, weight.shape[-1])
        for k in range(interp.shape[-1]):
            x = x + F.embedding(rows[:, k], projected) * w[:, k : k + 1]
        x = torch.relu(x)
        for layer in self.rest:
            x = layer(x)
        return x


class DeployGraph(nn.Module):
    """``(features, fps_1, group_1, interp_1, weight_1, ...) -> prob (B, N)``: the exported signature.

    Args:
        model: a trained network; its eval-mode function is what this module computes.
    """

    def __init__(self, model: PointNet2Seg) -> None:
        super().__init__()
        config = model.config
        if config.num_classes != 2:
            raise ValueError(
                f"the exported graph is a two-class region classifier, got num_classes={config.num_classes}"
            )
        self.names = config.index_names()
        self.point_dim = config.point_dim
        self.num_levels = len(config.levels)
        self.sa = nn.ModuleList(_DeploySA(sa, level == 0, config.point_dim) for level, sa in enumerate(model.sa))
        self.fp = nn.ModuleList(_DeployFP(fp) for fp in model.fp)
        self.head = _Dense(model.head)
        weight = model.classifier.weight.detach().double()
        bias = model.classifier.bias.detach().double()
        self.logit = _const((weight[1] - weight[0])[:, None])  # (C, 1)
        self.logit_bias = _const((bias[1] - bias[0]).reshape(1))
        self.eval()

    def forward(self, features: Tensor, *indices: Tensor) -> Tensor:
        idx = dict(zip(self.names, indices))
        batch, num_points, channels = features.shape
        sizes = [num_points] + [int(idx[f"fps_{level}"].shape[1]) for level in range(1, self.num_levels + 1)]
        clouds = torch.arange(batch, device=features.device).unsqueeze(1)  # (B, 1)
        offsets = [clouds * size for size in sizes]  # first row of every cloud at each level
        feats = features.reshape(batch * num_points, channels)
        xy = feats[:, : self.point_dim]
        skips = [feats]
        for level, module in enumerate(self.sa, start=1):
            xy, feats = module(xy, feats, idx[f"fps_{level}"], idx[f"group_{level}"], offsets[level - 1])
            skips.append(feats)
        for step, module in enumerate(self.fp):
            level = self.num_levels - step
            feats = module(feats, skips[level - 1], idx[f"interp_{level}"], idx[f"weight_{level}"], offsets[level])
        hidden = self.head(feats)
        return torch.sigmoid(torch.matmul(hidden, self.logit) + self.logit_bias).reshape(batch, num_points)
