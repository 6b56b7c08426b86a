"""Every sparse layer on empty, single-voxel and partly empty batches; pooling, dense/BEV, map reuse."""
import sys
from pathlib import Path

import pytest
import torch
from torch import nn

from lidar3d.sparse import (SparseAvgPool3d, SparseBatchNorm, SparseConv3d, SparseGlobalAvgPool,
                            SparseGlobalMaxPool, SparseInverseConv3d, SparseMaxPool3d, SparseReLU,
                            SparseSequential, SparseTensor, SparseUnpool3d, SubMConv3d, global_pool)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from benchmarks.surface_scene import surface_voxels  # noqa: E402  (the benchmarks' scene fixture)


def _net(c=3):
    return SparseSequential(
        SubMConv3d(c, 8, 3, bias=True), SparseBatchNorm(8), SparseReLU(),
        SubMConv3d(8, 8, 3, dilation=2), nn.BatchNorm1d(8), nn.ReLU(),
        SparseConv3d(8, 16, 3, stride=2, padding=1, indice_key="d1"),
        SparseMaxPool3d(2, indice_key="p1"), SparseUnpool3d("p1"),
        SparseAvgPool3d(2, indice_key="a1"), SparseConv3d(16, 16, 2, stride=2, indice_key="d2"),
        SparseInverseConv3d(16, 16, 2, indice_key="d2"), SparseUnpool3d("a1"))


@pytest.mark.parametrize("coords", [
    torch.zeros((0, 4), dtype=torch.int32),                       # empty batch
    torch.tensor([[1, 3, 2, 5]], dtype=torch.int32),              # one voxel (in sample 1 of 3)
    torch.tensor([[0, 0, 0, 0], [0, 1, 0, 0], [2, 5, 5, 5]], dtype=torch.int32),  # sample 1 empty
])
def test_every_layer_on_degenerate_inputs(coords):
    torch.manual_seed(0)
    x = SparseTensor(torch.randn(len(coords), 3, requires_grad=True), coords, batch_size=3, spatial_shape=(8, 8, 8))
    net = _net()
    net.train()
    y = net(x)
    assert y.features.shape[1] == 16 and torch.isfinite(y.features).all()
    up = SparseInverseConv3d(16, 4, 3, indice_key="d1")(y)
    assert torch.equal(up.coords, x.coords) and up.features.shape == (len(coords), 4)
    (up.features.sum() + y.features.sum()).backward()
    for pool in (SparseGlobalAvgPool(), SparseGlobalMaxPool()):
        g = pool(up)
        assert g.shape == (3, 4)
        assert (g[1] == 0).all() if (coords[:, 0] != 1).all() else True
    assert x.dense().shape == (3, 3, 8, 8, 8)
    assert x.to_bev().shape == (3, 3 * 8, 8, 8)


def test_dense_and_bev_layout():
    coords = torch.tensor([[0, 1, 2, 3], [1, 0, 4, 1]], dtype=torch.int32)
    feats = torch.tensor([[1.0, 2.0], [3.0, 4.0]])
    x = SparseTensor(feats, coords, spatial_shape=(2, 5, 4))
    d = x.dense()
    assert d.shape == (2, 2, 2, 5, 4) and d[0, :, 1, 2, 3].tolist() == [1, 2] and d.abs().sum() == 10
    bev = x.to_bev()
    assert bev.shape == (2, 2 * 4, 5, 2)                       # [B, C*Z, Y, X]
    assert bev[0, 0 * 4 + 3, 2, 1] == 1 and bev[0, 1 * 4 + 3, 2, 1] == 2 and bev[1, 1 * 4 + 1, 4, 0] == 4
    with pytest.raises(ValueError, match="outside spatial_shape"):
        x.dense((1, 1, 1))


def test_pooling_values():
    coords = torch.tensor([[0, 0, 0, 0], [0, 1, 1, 1], [0, 2, 0, 0], [1, 1, 0, 1]], dtype=torch.int32)
    feats = torch.tensor([[1.0, -1.0], [3.0, 5.0], [7.0, 0.0], [2.0, 2.0]])
    x = SparseTensor(feats, coords)
    mx = SparseMaxPool3d(2, indice_key="m")(x)
    av = SparseAvgPool3d(2)(x)
    got = {tuple(c): f.tolist() for c, f in zip(mx.coords.tolist(), mx.features)}
    assert got == {(0, 0, 0, 0): [3.0, 5.0], (0, 1, 0, 0): [7.0, 0.0], (1, 0, 0, 0): [2.0, 2.0]}
    got = {tuple(c): f.tolist() for c, f in zip(av.coords.tolist(), av.features)}
    assert got[(0, 0, 0, 0)] == [2.0, 2.0] and mx.stride == (2, 2, 2)
    back = SparseUnpool3d("m")(mx)
    assert torch.equal(back.coords, coords) and back.features[0].tolist() == [3.0, 5.0]
    torch.testing.assert_close(global_pool(x, "mean"), torch.tensor([[11 / 3, 4 / 3], [2.0, 2.0]]))
    torch.testing.assert_close(global_pool(x, "max"), torch.tensor([[7.0, 5.0], [2.0, 2.0]]))


def test_minkunet_sized_stack_builds_each_map_once():
    """Encoder-decoder like MinkUNet: per level two SubM blocks, a strided conv down, and back up."""
    coords = surface_voxels(4000, batch_size=2, seed=1)
    x = SparseTensor(torch.randn(len(coords), 4), coords)
    enc, dec, c = [], [], 4
    layers = []
    for level, width in enumerate([8, 16, 16, 32]):
        layers += [SubMConv3d(c, width, 3), SparseReLU(), SubMConv3d(width, width, 3), SparseReLU(),
                   SparseConv3d(width, width, 2, stride=2, indice_key=f"down{level}")]
        c = width
    for level in reversed(range(4)):
        layers += [SubMConv3d(c, c, 3), SparseInverseConv3d(c, c, 2, indice_key=f"down{level}"),
                   SubMConv3d(c, c, 3), SubMConv3d(c, c, 3)]
    net = SparseSequential(*layers)
    y = net(x)
    assert torch.equal(y.coords, x.coords)
    builds = x.cache.shared.builds
    # 5 resolutions x one 3x3x3 submanifold map each, 4 strided maps; inverse convs reuse them
    assert builds["subm"] == 5 and builds["conv"] == 4
