"""fuse_conv_bn: folded conv + BN pairs compute what the unfolded eval-mode model computes."""
import pytest
import torch
from torch import nn

from lidar3d.models import fuse_conv_bn
from lidar3d.models.backbones.second import SECOND
from lidar3d.models.necks.second_fpn import SECONDFPN


def _randomise_bn(model, seed=0):
    """Running statistics and affine terms far from their init, so a wrong fold shows."""
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            c = m.num_features
            m.running_mean.copy_(torch.randn(c, generator=g))
            m.running_var.copy_(torch.rand(c, generator=g) * 2 + 0.1)
            m.weight.data.copy_(torch.randn(c, generator=g))
            m.bias.data.copy_(torch.randn(c, generator=g))


def test_second_and_fpn_fold_every_pair_and_keep_their_outputs():
    torch.manual_seed(0)
    model = nn.Sequential(SECOND(in_channels=8, out_channels=(8, 16), layer_nums=(1, 1), layer_strides=(1, 2)),
                          SECONDFPN(in_channels=(8, 16), out_channels=(8, 8), upsample_strides=(1, 2)))
    _randomise_bn(model)
    model.eval()
    x = torch.randn(2, 8, 16, 12).contiguous(memory_format=torch.channels_last)
    with torch.no_grad():
        before = model[1](model[0](x))
        n_bn = sum(isinstance(m, nn.BatchNorm2d) for m in model.modules())
        folded = fuse_conv_bn(model)
        after = model[1](model[0](x))
    assert folded == n_bn > 0
    assert not any(isinstance(m, nn.BatchNorm2d) for m in model.modules())
    assert any(isinstance(m, nn.ConvTranspose2d) and m.bias is not None for m in model.modules())
    torch.testing.assert_close(after, before, rtol=1e-4, atol=1e-4)


def test_only_adjacent_matching_pairs_fold():
    seq = nn.Sequential(nn.Conv1d(3, 4, 1), nn.ReLU(), nn.BatchNorm1d(4),      # not adjacent
                        nn.Conv2d(4, 4, 1), nn.BatchNorm1d(4),                   # dimension mismatch
                        nn.Conv1d(4, 4, 1), nn.BatchNorm1d(4, track_running_stats=False))
    assert fuse_conv_bn(seq.eval()) == 0
    assert sum(isinstance(m, nn.BatchNorm1d) for m in seq.modules()) == 3


def test_refuses_training_mode():
    with pytest.raises(RuntimeError, match="eval"):
        fuse_conv_bn(nn.Sequential(nn.Conv2d(1, 1, 1), nn.BatchNorm2d(1)))


def test_centerpoint_head_outputs_are_unchanged():
    """The CPU CenterPoint config end to end (sparse encoder, SECOND, FPN, head): every dense
    conv + BN folds and the head outputs stay the same."""
    import os

    from lidar3d.config import Config
    from lidar3d.registry import MODELS, build

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    cfg = Config.fromfile(os.path.join(repo, "configs/centerpoint/centerpoint_voxelnet_sim3d_jrdb_cpu.py"))
    torch.manual_seed(0)
    model = build(cfg.to_dict()["model"], MODELS)
    _randomise_bn(model, seed=1)
    model.eval()
    g = torch.Generator().manual_seed(0)
    pts = torch.cat([torch.rand(3000, 3, generator=g) * torch.tensor([20.0, 20.0, 3.0]) - torch.tensor([10.0, 10.0, 1.5]),
                     torch.rand(3000, 1, generator=g)], 1)
    batch = dict(points=torch.cat([pts.new_zeros(len(pts), 1), pts], 1))   # (batch, x, y, z, intensity)

    def head_outputs():
        vn = model.backbone
        bev = vn.middle_encoder(vn.voxel_encoder(model._points(batch), 1))
        feats = vn.neck(vn.backbone(bev))
        return torch.utils._pytree.tree_leaves(model.head(feats))

    with torch.no_grad():
        before = head_outputs()
        assert fuse_conv_bn(model) > 0
        after = head_outputs()
    assert len(after) == len(before)
    for a, b in zip(after, before):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-4)
