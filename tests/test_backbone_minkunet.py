"""MinkUNet: stage strides and widths, output on the input rows, depths 14/18/34, batch == per-sample,
empty and single-voxel inputs."""
import pytest
import torch

from lidar3d.registry import BACKBONES, MODELS, build
from lidar3d.datasets.collate import collate
from lidar3d.sparse import SparseTensor

TINY = dict(type="MinkUNet", in_channels=4, depth=14, planes=(8, 8, 16, 16, 16, 8, 8, 8), init_channels=8,
            stem_kernel=3)


def _random_stats(net):
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.uniform_(-0.1, 0.1)
            m.running_var.uniform_(0.5, 1.5)
    return net


def _scene(n, batch, extent=24, seed=0):
    g = torch.Generator().manual_seed(seed)
    xyz = torch.unique(torch.randint(0, extent, (n, 3), generator=g), dim=0)
    coords = torch.cat([torch.full((xyz.shape[0], 1), batch), xyz], 1).int()
    return coords, torch.randn(xyz.shape[0], 4, generator=g)


@pytest.mark.parametrize("depth,blocks", [(14, 8), (18, 16), (34, 23)])
def test_depths_build_with_minkowski_block_counts(depth, blocks):
    net = build(dict(TINY, depth=depth), BACKBONES)
    n = sum(len(s.blocks) for s in list(net.enc) + list(net.dec))
    assert n == blocks and net.out_channels == 8


@pytest.mark.parametrize("sizes", [(300,), (300, 120)], ids=["batch1", "batch2"])
def test_strides_widths_and_output_rows(sizes):
    net = build(TINY, BACKBONES).eval()
    parts = [_scene(n, b, seed=b) for b, n in enumerate(sizes)]
    coords = torch.cat([c for c, _ in parts])
    x = SparseTensor(torch.cat([f for _, f in parts]), coords, batch_size=len(sizes))
    seen = []
    hooks = [m.register_forward_hook(lambda mod, inp, out: seen.append((out.stride, out.features.shape[1],
                                                                         out.batch_size)))
             for m in list(net.enc) + list(net.dec)]
    with torch.no_grad():
        out = net(x)
    for h in hooks:
        h.remove()
    strides = [s[0][0] for s in seen]
    assert strides == [2, 4, 8, 16, 8, 4, 2, 1]
    assert [s[1] for s in seen] == [8, 8, 16, 16, 16, 8, 8, 8]
    assert all(s[2] == len(sizes) for s in seen)
    assert out.stride == (1, 1, 1) and torch.equal(out.coords, x.coords)
    assert out.features.shape == (coords.shape[0], net.out_channels)


def test_batch_of_two_equals_each_alone():
    torch.manual_seed(0)
    net = _random_stats(build(TINY, BACKBONES)).eval()
    (ca, fa), (cb, fb) = _scene(400, 0, seed=1), _scene(150, 1, seed=2)
    with torch.no_grad():
        both = net(SparseTensor(torch.cat([fa, fb]), torch.cat([ca, cb]), batch_size=2)).features
        a = net(SparseTensor(fa, ca, batch_size=1)).features
        cb0 = cb.clone()
        cb0[:, 0] = 0
        b = net(SparseTensor(fb, cb0, batch_size=1)).features
    torch.testing.assert_close(both, torch.cat([a, b]), atol=1e-5, rtol=1e-5)


def _segmentor(**kw):
    return build(dict(type="Segmentor", num_classes=3, in_channels=4, voxel_size=0.1,
                      backbone=dict(TINY, **kw), head=dict(type="SegHead")), MODELS)


def test_segmentor_batch_equals_single_and_projects_to_points():
    torch.manual_seed(0)
    model = _segmentor()
    _random_stats(model).eval()
    a = torch.cat([torch.rand(500, 3) * 2, torch.randn(500, 1)], 1)
    b = torch.cat([torch.rand(200, 3) + 5, torch.randn(200, 1)], 1)
    both = model.predict(collate([dict(points=a), dict(points=b)]), return_logits=True)
    alone = [model.predict(collate([dict(points=p)]), return_logits=True)[0] for p in (a, b)]
    for x, y, n in zip(both, alone, (500, 200)):
        assert x["pts_semantic_mask"].shape == (n,)
        torch.testing.assert_close(x["pts_semantic_logits"], y["pts_semantic_logits"], atol=1e-5, rtol=1e-5)
    # two points in one voxel get the same prediction
    pts = torch.tensor([[0.01, 0.01, 0.01, 0.0], [0.05, 0.02, 0.03, 1.0], [0.5, 0.5, 0.5, 0.0]])
    logits = model.predict(collate([dict(points=pts)]), return_logits=True)[0]["pts_semantic_logits"]
    torch.testing.assert_close(logits[0], logits[1])


def test_empty_and_single_voxel_samples_train_and_predict():
    torch.manual_seed(0)
    model = _segmentor()
    one = dict(points=torch.tensor([[0.3, 0.3, 0.3, 1.0], [0.31, 0.32, 0.33, 0.0]]),
               pts_semantic_mask=torch.tensor([1, 1]))
    empty = dict(points=torch.zeros(0, 4), pts_semantic_mask=torch.zeros(0, dtype=torch.long))
    for samples in ([one], [empty], [one, empty], [empty, one]):
        batch = collate(samples)
        model.train()
        losses = model.loss(batch)
        losses["loss_sem"].backward()
        assert torch.isfinite(losses["loss_sem"])
        model.eval()
        preds = model.predict(batch)
        assert [p["pts_semantic_mask"].shape[0] for p in preds] == [len(s["points"]) for s in samples]


def test_bad_inputs_name_the_problem():
    model = _segmentor()
    with pytest.raises(ValueError, match="NaN"):
        model.loss(collate([dict(points=torch.tensor([[0.0, float("nan"), 0.0, 1.0]]),
                                 pts_semantic_mask=torch.tensor([0]))]))
    with pytest.raises(ValueError, match="in_channels=4"):
        model.predict(collate([dict(points=torch.zeros(3, 3))]))
    with pytest.raises(ValueError, match="depth must be one of"):
        build(dict(TINY, depth=50), BACKBONES)
    with pytest.raises(ValueError, match="attention_stride"):
        build(dict(TINY, attention_stride=3), BACKBONES)
