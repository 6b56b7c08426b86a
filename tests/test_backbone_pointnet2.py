"""PointNet++: level shapes, SSG and MSG, batch == per-sample, variable sizes, empty and tiny samples."""
import pytest
import torch

from lidar3d.registry import BACKBONES, MODELS, build
from lidar3d.datasets.collate import collate

SMALL = dict(type="PointNet2", in_channels=4, num_points=(64, 16, 4), radii=(0.3, 0.6, 1.2),
             num_samples=(8, 8, 8), sa_channels=((8, 16), (16, 32), (32, 32)),
             fp_channels=((32,), (32, 16), (16, 16)))
MSG = dict(SMALL, radii=((0.2, 0.4), (0.5, 1.0), 1.2), num_samples=((4, 8), (8, 8), 8),
           sa_channels=(((8, 8), (8, 16)), ((16, 16), (16, 16)), (32, 32)))


def _net(cfg, seed=0):
    torch.manual_seed(seed)
    net = build(cfg, BACKBONES)
    for m in net.modules():  # non-trivial BN statistics so eval mode is a real test
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.uniform_(-0.1, 0.1)
            m.running_var.uniform_(0.5, 1.5)
    return net.eval()


@pytest.mark.parametrize("cfg", [SMALL, MSG], ids=["ssg", "msg"])
@pytest.mark.parametrize("batch_size", [1, 2])
def test_batched_shapes(cfg, batch_size):
    net = _net(cfg)
    xyz = torch.rand(batch_size, 200, 3) * 2
    out = net(xyz, torch.randn(batch_size, 200, 1))
    assert [tuple(x.shape) for x in out["sa_xyz"]] == [(batch_size, n, 3) for n in (200, 64, 16, 4)]
    assert [f.shape[1] for f in out["sa_features"]] == [1] + net.sa_out_channels
    assert [tuple(f.shape[::2]) for f in out["sa_features"]] == [(batch_size, n) for n in (200, 64, 16, 4)]
    for lvl, (pts, idx) in enumerate(zip(out["sa_xyz"], out["sa_indices"])):
        # indices point back to the input rows of the same sample
        assert torch.equal(torch.gather(xyz, 1, idx[..., None].expand(-1, -1, 3)), pts), lvl
    assert tuple(out["fp_features"][-1].shape) == (batch_size, net.out_channels, 200)
    assert [x.shape[1] for x in out["fp_xyz"]] == [4, 16, 64, 200]


@pytest.mark.parametrize("cfg", [SMALL, MSG], ids=["ssg", "msg"])
def test_batch_of_two_equals_each_alone(cfg):
    net = _net(cfg)
    a = torch.cat([torch.rand(150, 3) * 2, torch.randn(150, 1)], 1)
    b = torch.cat([torch.rand(90, 3) * 3, torch.randn(90, 1)], 1)
    both = collate([dict(points=a), dict(points=b)])["points"]
    with torch.no_grad():
        f_both = net.forward_points(both, 2)
        f_a = net.forward_points(collate([dict(points=a)])["points"], 1)
        f_b = net.forward_points(collate([dict(points=b)])["points"], 1)
    assert f_both.shape == (240, net.out_channels)
    torch.testing.assert_close(f_both, torch.cat([f_a, f_b]), atol=1e-5, rtol=1e-5)


def test_empty_and_tiny_samples():
    net = _net(SMALL)
    one = torch.tensor([[0.5, 0.5, 0.5, 1.0]])
    few = torch.rand(3, 4)
    pts = collate([dict(points=one), dict(points=torch.zeros(0, 4)), dict(points=few)])["points"]
    with torch.no_grad():
        out = net.forward_points(pts, 3)
    assert out.shape == (4, net.out_channels) and torch.isfinite(out).all()
    empty = collate([dict(points=torch.zeros(0, 4))])["points"]
    assert net.forward_points(empty, 1).shape == (0, net.out_channels)


def test_segmentor_with_pointnet2_trains_and_predicts():
    torch.manual_seed(0)
    model = build(dict(type="Segmentor", num_classes=3, in_channels=4, backbone=SMALL,
                       head=dict(type="SegHead")), MODELS)
    samples = [dict(points=torch.rand(120, 4), pts_semantic_mask=torch.randint(-1, 3, (120,))),
               dict(points=torch.rand(80, 4), pts_semantic_mask=torch.randint(0, 3, (80,)))]
    batch = collate(samples)
    losses = model.loss(batch)
    losses["loss_sem"].backward()
    assert all(p.grad is not None for p in model.parameters() if p.requires_grad)
    model.eval()
    preds = model.predict(batch)
    assert [p["pts_semantic_mask"].shape[0] for p in preds] == [120, 80]
    assert preds[0]["pts_semantic_mask"].dtype == torch.int64


def test_bad_config_names_the_problem():
    with pytest.raises(ValueError, match="one entry per level"):
        build(dict(SMALL, radii=(0.3, 0.6)), BACKBONES)
    with pytest.raises(ValueError, match="in_channels"):
        build(dict(SMALL, in_channels=2), BACKBONES)
