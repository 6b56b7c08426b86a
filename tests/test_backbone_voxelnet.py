"""VoxelNet / SECOND: VFE -> sparse encoder -> BEV -> SECOND -> SECOND-FPN shapes, strides, inferred
channels, batch == per-sample, empty samples; 2D parts on their own."""
import pytest
import torch

from lidar3d.registry import BACKBONES, NECKS, build
from lidar3d.datasets.collate import collate

RANGE = (-6.4, -6.4, -2.0, 6.4, 6.4, 2.0)
SMALL = dict(type="VoxelNet", in_channels=4, voxel_size=(0.2, 0.2, 0.2), point_cloud_range=RANGE,
             middle_encoder=dict(type="SparseEncoder", base_channels=8, output_channels=16,
                                 encoder_channels=((8,), (16, 16), (16, 16), (16, 16)),
                                 encoder_paddings=((1,), (1, 1), (1, 1), ((1, 1, 1), 1))),
             backbone=dict(type="SECOND", out_channels=(16, 32), layer_nums=(1, 1), layer_strides=(1, 2)),
             neck=dict(type="SECONDFPN", out_channels=(16, 16), upsample_strides=(1, 2)))


def _points(n, seed):
    g = torch.Generator().manual_seed(seed)
    lo, hi = torch.tensor(RANGE[:3]), torch.tensor(RANGE[3:])
    return torch.cat([torch.rand(n, 3, generator=g) * (hi - lo) + lo, torch.rand(n, 1, generator=g)], 1)


def _eval_net(cfg=SMALL):
    torch.manual_seed(0)
    net = build(cfg, BACKBONES)
    for m in net.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.uniform_(-0.1, 0.1)
            m.running_var.uniform_(0.5, 1.5)
    return net.eval()


def test_inferred_geometry_and_channels():
    net = build(SMALL, BACKBONES)
    assert net.grid_size == (64, 64, 20)
    # x, y: 64 -> 32 -> 16 -> 8 ; z: 20 -> 10 -> 5 -> 3 -> output conv (k 3, s 2) -> 1
    assert net.middle_encoder.out_shape == (8, 8, 1)
    assert net.middle_encoder.out_channels == 16 * net.middle_encoder.out_shape[2]
    assert net.backbone.in_channels == net.middle_encoder.out_channels
    assert net.out_channels == 32 and net.out_stride == 8


@pytest.mark.parametrize("sizes", [(800,), (800, 300)], ids=["batch1", "batch2"])
def test_bev_shapes(sizes):
    net = build(SMALL, BACKBONES)
    pts = collate([dict(points=_points(n, i)) for i, n in enumerate(sizes)])["points"]
    out = net(pts, len(sizes))
    assert out.shape == (len(sizes), net.out_channels, 8, 8)
    out.mean().backward()
    assert net.voxel_encoder.out_channels == 4


def test_batch_of_two_equals_each_alone_and_empty_sample():
    net = _eval_net(dict(SMALL, voxel_encoder=dict(type="VFE", feat_channels=(8, 8))))
    a, b = _points(600, 1), _points(200, 2)
    with torch.no_grad():
        both = net(collate([dict(points=a), dict(points=b)])["points"], 2)
        alone = [net(collate([dict(points=p)])["points"], 1)[0] for p in (a, b)]
        with_empty = net(collate([dict(points=a), dict(points=torch.zeros(0, 4))])["points"], 2)
        single_point = net(collate([dict(points=a[:1])])["points"], 1)
    torch.testing.assert_close(both, torch.stack(alone), atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(with_empty[0], alone[0], atol=1e-5, rtol=1e-4)
    assert with_empty.shape[0] == 2 and torch.isfinite(with_empty).all()
    assert torch.isfinite(single_point).all()


def test_second_and_fpn_alone():
    second = build(dict(type="SECOND", in_channels=8, out_channels=(8, 16, 16), layer_nums=(1, 1, 1),
                        layer_strides=(2, 2, 2)), BACKBONES)
    outs = second(torch.randn(2, 8, 32, 48))
    assert [tuple(o.shape) for o in outs] == [(2, 8, 16, 24), (2, 16, 8, 12), (2, 16, 4, 6)]
    assert second.strides == [2, 4, 8]
    fpn = build(dict(type="SECONDFPN", in_channels=(8, 16, 16), out_channels=(4, 4, 4), upsample_strides=(0.5, 1, 2)),
                NECKS)
    out = fpn(outs)
    assert out.shape == (2, 12, 8, 12) and fpn.out_channels == 12
    with pytest.raises(ValueError, match="disagree"):
        fpn([outs[0], outs[1], outs[1]])


def test_too_small_grid_is_an_error():
    with pytest.raises(ValueError, match="too small"):
        build(dict(SMALL, point_cloud_range=(-6.4, -6.4, -0.2, 6.4, 6.4, 0.2)), BACKBONES)


@pytest.mark.parametrize("attention", ["Local", "GHA"])
def test_attention_at_the_end_of_the_sparse_encoder(attention):
    cfg = dict(SMALL, middle_encoder=dict(SMALL["middle_encoder"], attention=dict(
        type="AttentionBlock", attention=dict(type=attention), channels=16, ffn_channels=16, num_layers=1,
        num_heads=2)))
    torch.manual_seed(0)
    net = build(cfg, BACKBONES)
    assert net.middle_encoder.attention.in_channels == 16
    out = net(collate([dict(points=_points(500, 0)), dict(points=_points(200, 1))])["points"], 2)
    out.mean().backward()
    assert out.shape == (2, net.out_channels, 8, 8)
    assert net.middle_encoder.attention.layers[0].qkv.weight.grad.abs().sum() > 0


def test_base_config_builds_the_centerpoint_layout():
    from pathlib import Path
    from lidar3d.config import Config

    cfg = Config.fromfile(str(Path(__file__).resolve().parents[1] / "configs/_base_/models/second_voxelnet.py"))
    net = build(cfg.voxelnet_backbone.to_dict(), BACKBONES)
    assert net.grid_size == (1024, 1024, 40)
    assert net.middle_encoder.out_shape == (128, 128, 2) and net.middle_encoder.out_channels == 256
    assert net.out_channels == 512 and net.out_stride == 8
