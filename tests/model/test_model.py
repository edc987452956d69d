"""model.pointnet2: gather, set abstraction and feature propagation against naive references."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from model.pointnet2 import (
    FeaturePropagation,
    LevelConfig,
    PointNet2Config,
    PointNet2Seg,
    SetAbstraction,
    check_index_shapes,
    gather_rows,
)
from plugin.guidance.pointnet_indices import compute_indices_batch

TINY = PointNet2Config(
    levels=(LevelConfig(32, 0.3, 8, (8, 16)), LevelConfig(8, 0.6, 8, (16, 16))),
    fp_mlps=((16,), (8,)),
    head_width=8,
)


def _batch(
    config: PointNet2Config, batch: int = 3, n: int = 128, seed: int = 0
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, (batch, n, 2)).astype(np.float32)
    feats = np.concatenate([xy, rng.normal(size=(batch, n, config.in_features - 2)).astype(np.float32)], axis=-1)
    idx = compute_indices_batch(xy, config.index_levels())
    return torch.from_numpy(feats), {k: torch.from_numpy(v) for k, v in idx.items()}


def _randomise_bn(module: torch.nn.Module, seed: int = 0) -> None:
    gen = torch.Generator().manual_seed(seed)
    for m in module.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=gen) * 0.1)
            m.running_var.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
            m.bias.data.copy_(torch.randn(m.num_features, generator=gen) * 0.1)


def test_gather_rows_matches_loop() -> None:
    values = torch.randn(3, 10, 4)
    index = torch.randint(0, 10, (3, 5, 2))
    out = gather_rows(values, index)
    for b in range(3):
        torch.testing.assert_close(out[b], values[b][index[b]])


def test_set_abstraction_equals_concat_then_mlp() -> None:
    torch.manual_seed(0)
    level = LevelConfig(16, 0.4, 6, (8, 12))
    sa = SetAbstraction(level, point_dim=2, c_in=5).eval()
    _randomise_bn(sa)
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1, 1, (2, 64, 2)).astype(np.float32)
    idx = compute_indices_batch(xy, [{"npoint": 16, "radius": 0.4, "nsample": 6}])
    xy_t, feats = torch.from_numpy(xy), torch.randn(2, 64, 5)
    fps, group = torch.from_numpy(idx["fps_1"]), torch.from_numpy(idx["group_1"])
    with torch.no_grad():
        centroids, out = sa(xy_t, feats, fps, group)
        # naive: concat [(p - c) / r, f] per neighbour, one Linear with the stacked weights
        weight = torch.cat([sa.point_proj.weight, sa.feat_proj.weight], dim=1)
        ref = []
        for b in range(2):
            c = xy_t[b][fps[b]]
            rel = (xy_t[b][group[b]] - c[:, None, :]) / level.radius
            x = torch.cat([rel, feats[b][group[b]]], dim=-1) @ weight.T
            x = F.relu(
                F.batch_norm(
                    x.reshape(-1, 8),
                    sa.norm.running_mean,
                    sa.norm.running_var,
                    sa.norm.weight,
                    sa.norm.bias,
                    eps=sa.norm.eps,
                )
            ).view(16, 6, 8)
            ref.append(sa.rest(x).amax(dim=1))
    torch.testing.assert_close(centroids, xy_t[torch.arange(2)[:, None], fps])
    torch.testing.assert_close(out, torch.stack(ref), atol=1e-5, rtol=1e-5)


def test_feature_propagation_equals_interpolate_then_concat() -> None:
    torch.manual_seed(0)
    fp = FeaturePropagation(c_coarse=6, c_skip=4, widths=(5, 3)).eval()
    _randomise_bn(fp)
    coarse, skip = torch.randn(2, 8, 6), torch.randn(2, 20, 4)
    interp = torch.randint(0, 8, (2, 20, 3))
    weight = torch.rand(2, 20, 3)
    weight = weight / weight.sum(-1, keepdim=True)
    with torch.no_grad():
        out = fp(coarse, skip, interp, weight)
        interpolated = (gather_rows(coarse, interp) * weight[..., None]).sum(2)
        x = torch.cat([interpolated, skip], -1) @ torch.cat([fp.coarse_proj.weight, fp.skip_proj.weight], 1).T
        x = F.relu(
            F.batch_norm(
                x.reshape(-1, 5),
                fp.norm.running_mean,
                fp.norm.running_var,
                fp.norm.weight,
                fp.norm.bias,
                eps=fp.norm.eps,
            )
        ).view(2, 20, 5)
        ref = fp.rest(x)
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=1e-5)


def test_forward_shapes_probabilities_and_per_cloud_independence() -> None:
    torch.manual_seed(0)
    model = PointNet2Seg(TINY).eval()
    feats, idx = _batch(TINY)
    with torch.no_grad():
        logp = model(feats, idx)
        prob = model.region_prob(feats, idx)
        alone = model.region_prob(feats[1:2], {k: v[1:2] for k, v in idx.items()})
    assert logp.shape == (3, 128, 2) and prob.shape == (3, 128)
    torch.testing.assert_close(logp.exp().sum(-1), torch.ones(3, 128))
    torch.testing.assert_close(prob, logp[..., 1].exp(), atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(alone[0], prob[1], atol=1e-6, rtol=1e-5)


def test_gradients_reach_every_parameter() -> None:
    torch.manual_seed(0)
    model = PointNet2Seg(TINY).train()
    feats, idx = _batch(TINY)
    model(feats, idx)[..., 1].sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_config_round_trip_and_validation() -> None:
    cfg = PointNet2Config()
    assert PointNet2Config.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="fp_mlps needs one entry per level"):
        PointNet2Config(fp_mlps=((8,),))
    with pytest.raises(ValueError, match=r"levels\[1\].npoint=512 exceeds"):
        PointNet2Config.from_dict(
            {
                **cfg.to_dict(),
                "levels": [
                    {"npoint": 128, "radius": 0.1, "nsample": 8, "mlp": [8]},
                    {"npoint": 512, "radius": 0.2, "nsample": 8, "mlp": [8]},
                    {"npoint": 16, "radius": 0.4, "nsample": 8, "mlp": [8]},
                ],
            }
        )
    with pytest.raises(ValueError, match="unknown model config fields"):
        PointNet2Config.from_dict({"widths": [1]})
    with pytest.raises(ValueError, match="dropout"):
        PointNet2Config(dropout=1.5)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"head_width": 0}, "model.head_width must be >= 1, got 0"),
        ({"head_width": 8.0}, "model.head_width must be an integer, got 8.0"),
        ({"dropout": 1.0}, "model.dropout must be < 1, got 1.0"),
        ({"dropout": -0.5}, "model.dropout must be >= 0, got -0.5"),
        ({"features": "topology"}, "model.features must be one of ['geodesic', 'paper'], got 'topology'"),
        ({"in_features": 9.5}, "model.in_features must be an integer, got 9.5"),
        ({"point_dim": 0}, "model.point_dim must be >= 1, got 0"),
        ({"point_dim": 10}, "model.point_dim must be <= in_features=9, got 10"),
        ({"num_classes": 1}, "model.num_classes must be >= 2, got 1"),
        ({"fp_mlps": ((8,), (), (8,))}, "model.fp_mlps[1] must be a non-empty list of positive widths, got ()"),
        ({"levels": ()}, "model.levels must hold at least one level"),
    ],
)
def test_a_wrong_model_value_is_one_line_naming_the_field(values: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError) as info:
        PointNet2Config(**values)  # type: ignore[arg-type]
    assert str(info.value) == message
    with pytest.raises(ValueError) as info:  # the same from a checkpoint's or the YAML's mapping
        PointNet2Config.from_dict({k: list(v) if isinstance(v, tuple) else v for k, v in values.items()})
    assert str(info.value) == message


def test_feature_set_sets_the_input_width() -> None:
    assert PointNet2Config().in_features == 9
    geo = PointNet2Config(features="geodesic")
    assert geo.in_features == 12 and PointNet2Config.from_dict(geo.to_dict()) == geo
    # checkpoints written before feature sets existed carry in_features 9 and no features key
    old = {k: v for k, v in PointNet2Config().to_dict().items() if k != "features"}
    assert PointNet2Config.from_dict(old).features == "paper"
    with pytest.raises(ValueError, match=r"features must be one of \['geodesic', 'paper'\]"):
        PointNet2Config(features="topology")
    with pytest.raises(ValueError, match="in_features=9 does not match the 'geodesic' feature set's 12"):
        PointNet2Config(features="geodesic", in_features=9)
    model = PointNet2Seg(PointNet2Config(**{**TINY.__dict__, "features": "geodesic", "in_features": None}))
    feats, idx = _batch(model.config, n=64)
    assert feats.shape[-1] == 12 and model(feats, idx).shape[:2] == (feats.shape[0], 64)


def test_index_shape_check_names_the_array() -> None:
    feats, idx = _batch(TINY, n=128)
    check_index_shapes(TINY, 128, idx)
    idx["group_2"] = idx["group_2"][:, :, :4]
    with pytest.raises(ValueError, match="group_2"):
        check_index_shapes(TINY, 128, idx)


def test_conf_model_yaml_matches_dataclass_defaults(conf_dir) -> None:
    from omegaconf import OmegaConf

    yaml_cfg = OmegaConf.to_container(OmegaConf.load(conf_dir / "model" / "pointnet2.yaml"))
    assert PointNet2Config.from_dict(yaml_cfg) == PointNet2Config()
