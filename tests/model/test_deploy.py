"""model.deploy.DeployGraph computes what the training module computes (BatchNorm folded, 3-NN as gathers,
sigmoid of the logit difference), for several architectures, batch sizes and BatchNorm statistics."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from model.deploy import DeployGraph
from model.pointnet2 import LevelConfig, PointNet2Config, PointNet2Seg
from plugin.guidance.pointnet_indices import compute_indices_batch

CONFIGS = {
    "default": PointNet2Config(),
    "tiny": PointNet2Config(
        levels=(LevelConfig(32, 0.3, 8, (8, 16)), LevelConfig(8, 0.6, 8, (16, 16))),
        fp_mlps=((16,), (8,)),
        head_width=8,
    ),
    "deep mlps": PointNet2Config(
        levels=(
            LevelConfig(64, 0.2, 12, (16, 16, 24)),
            LevelConfig(16, 0.4, 6, (24,)),
            LevelConfig(4, 0.8, 4, (32, 32)),
        ),
        fp_mlps=((24, 16), (16,), (16, 8, 8)),
        head_width=12,
    ),
}


def _inputs(config: PointNet2Config, batch: int, n: int, seed: int) -> tuple[torch.Tensor, list[torch.Tensor]]:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, (batch, n, 2)).astype(np.float32)
    feats = np.concatenate([xy, rng.normal(size=(batch, n, config.in_features - 2)).astype(np.float32)], axis=-1)
    idx = compute_indices_batch(xy, config.index_levels())
    return torch.from_numpy(feats), [torch.from_numpy(idx[name]) for name in config.index_names()]


def _trained_like(config: PointNet2Config, seed: int) -> PointNet2Seg:
    """A network with non-trivial BatchNorm statistics and affine parameters, in eval mode."""
    torch.manual_seed(seed)
    model = PointNet2Seg(config)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm1d):
                m.running_mean.copy_(torch.randn(m.num_features, generator=gen) * 0.3)
                m.running_var.copy_(torch.rand(m.num_features, generator=gen) * 2.0 + 0.05)
                m.weight.copy_(torch.randn(m.num_features, generator=gen) * 0.5 + 1.0)
                m.bias.copy_(torch.randn(m.num_features, generator=gen) * 0.2)
        model.classifier.weight.mul_(4.0)
        model.classifier.bias.copy_(torch.tensor([0.3, -0.2]))
    return model.eval()


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("batch", [1, 3])
def test_deploy_graph_equals_the_training_module(name: str, batch: int) -> None:
    config = CONFIGS[name]
    n = 2048 if name == "default" else 160
    model = _trained_like(config, seed=len(name) + batch)
    deploy = DeployGraph(model)
    feats, indices = _inputs(config, batch, n, seed=batch)
    with torch.no_grad():
        expect = model.region_prob(feats, dict(zip(config.index_names(), indices)))
        got = deploy(feats, *indices)
    assert got.shape == expect.shape == (batch, n)
    np.testing.assert_allclose(got.numpy(), expect.numpy(), atol=2e-5, rtol=0)
    assert float(expect.std()) > 1e-4  # a non-constant output: the comparison means something


def test_deploy_graph_copies_the_weights() -> None:
    config = CONFIGS["tiny"]
    model = _trained_like(config, seed=0)
    deploy = DeployGraph(model)
    feats, indices = _inputs(config, 2, 160, seed=0)
    with torch.no_grad():
        before = deploy(feats, *indices).clone()
        model.head.linear.weight.mul_(3.0)  # a later change of the training module does not leak in
        np.testing.assert_array_equal(deploy(feats, *indices).numpy(), before.numpy())
    assert not any(p.requires_grad for p in deploy.parameters())


def test_deploy_graph_refuses_more_than_two_classes() -> None:
    config = PointNet2Config(
        levels=CONFIGS["tiny"].levels, fp_mlps=CONFIGS["tiny"].fp_mlps, head_width=8, num_classes=3
    )
    with pytest.raises(ValueError, match="two-class"):
        DeployGraph(PointNet2Seg(config).eval())
