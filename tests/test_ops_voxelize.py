"""Voxelisation vs a numpy reference (dynamic mean/max, hard caps), bad input, voxel encoders."""
import numpy as np
import pytest
import torch

from lidar3d.ops import voxelize
from lidar3d.registry import BACKBONES, build

VS = (0.5, 0.5, 0.25)
PCR = (0.0, -1.0, -0.5, 3.0, 1.0, 0.5)


def _points(n=500, seed=0):
    g = torch.Generator().manual_seed(seed)
    xyz = torch.rand(n, 3, generator=g) * torch.tensor([3.6, 2.4, 1.2]) - torch.tensor([0.3, 1.2, 0.6])
    pts = torch.cat([torch.randint(0, 3, (n, 1), generator=g).float(), xyz, torch.rand(n, 2, generator=g)], 1)
    pts[5, 2] = float("nan")
    pts[7, 4] = float("inf")
    return pts


def _numpy_voxelize(points, max_points=None, max_voxels=None):
    """Reference: a python dict per sample in input order (hard-mode semantics when caps are given)."""
    p = points.numpy()
    lo, vs = np.array(PCR[:3], np.float32), np.array(VS, np.float32)
    size = np.round((np.array(PCR[3:]) - np.array(PCR[:3])) / np.array(VS)).astype(int)
    voxels = {}
    order = []
    for i, row in enumerate(p):
        if not np.isfinite(row).all():
            continue
        cell = np.floor((row[1:4] - lo) / vs).astype(int)
        if (cell < 0).any() or (cell >= size).any():
            continue
        key = (int(row[0]),) + tuple(cell)
        if key not in voxels:
            voxels[key] = []
            order.append(key)
        voxels[key].append(i)
    if max_voxels is not None:
        kept, per = [], {}
        for key in order:
            per[key[0]] = per.get(key[0], 0) + 1
            if per[key[0]] <= max_voxels:
                kept.append(key)
        order = sorted(kept, key=lambda k: (k[0], voxels[k][0]))
    if max_points is not None:
        voxels = {k: v[:max_points] for k, v in voxels.items()}
    return voxels, order


def test_dynamic_mean_and_max_match_numpy():
    pts = _points()
    ref, _ = _numpy_voxelize(pts)
    for reduce in ("mean", "max"):
        res = voxelize(pts, VS, PCR, mode="dynamic", reduce=reduce)
        assert res.grid_size == (6, 4, 4)
        got = {tuple(c): i for i, c in enumerate(res.coords.tolist())}
        assert set(got) == set(ref)
        keys = res.coords.long()
        assert torch.equal(keys, torch.unique(keys, dim=0))  # sorted by (batch, x, y, z)
        for key, rows in ref.items():
            v = got[key]
            exp = pts[rows, 1:].mean(0) if reduce == "mean" else pts[rows, 1:].max(0).values
            torch.testing.assert_close(res.features[v], exp)
            assert torch.equal(res.point2voxel[rows], torch.full((len(rows),), v))
            assert int(res.num_points[v]) == len(rows)
        dropped = set(range(len(pts))) - {i for r in ref.values() for i in r}
        assert (res.point2voxel[sorted(dropped)] == -1).all() and 5 in dropped and 7 in dropped


def test_hard_mode_caps_match_numpy():
    pts = _points(seed=1)
    res = voxelize(pts, VS, PCR, mode="hard", max_points=3, max_voxels=20)
    ref, order = _numpy_voxelize(pts, max_points=3, max_voxels=20)
    assert [tuple(c) for c in res.coords.tolist()] == order
    assert res.voxels.shape == (len(order), 3, 5)
    for v, key in enumerate(order):
        rows = ref[key]
        assert int(res.num_points[v]) == len(rows)
        torch.testing.assert_close(res.voxels[v, :len(rows)], pts[rows, 1:])
        assert (res.voxels[v, len(rows):] == 0).all()
        assert (res.point2voxel[rows] == v).all()
    assert int((res.point2voxel >= 0).sum()) == sum(len(ref[k]) for k in order)


def test_empty_and_bad_input():
    res = voxelize(torch.zeros(0, 5), VS, PCR)
    assert res.coords.shape == (0, 4) and res.features.shape == (0, 4) and res.point2voxel.shape == (0,)
    res = voxelize(torch.zeros(0, 5), VS, PCR, mode="hard", max_points=4)
    assert res.voxels.shape == (0, 4, 4) and res.num_points.shape == (0,)
    far = torch.tensor([[0.0, 100.0, 0.0, 0.0, 1.0]])
    assert voxelize(far, VS, PCR).coords.shape == (0, 4)
    with pytest.raises(ValueError, match="points must be"):
        voxelize(torch.zeros(4, 3), VS, PCR)
    with pytest.raises(ValueError, match="mode"):
        voxelize(torch.zeros(4, 4), VS, PCR, mode="soft")
    with pytest.raises(ValueError, match="point_cloud_range"):
        voxelize(torch.zeros(4, 4), VS, PCR[:4])


@pytest.mark.parametrize("mode", ["dynamic", "hard"])
def test_voxel_encoders(mode):
    pts = _points(seed=2)
    mean = build(dict(type="MeanVFE", voxel_size=VS, point_cloud_range=PCR, in_channels=5, mode=mode,
                      max_points=4, max_voxels=50), BACKBONES)
    st = mean(pts)
    assert mean.out_channels == 5 and st.features.shape[1] == 5 and st.spatial_shape == (6, 4, 4)
    res = voxelize(pts, VS, PCR, mode=mode, max_points=4, max_voxels=50)
    assert torch.equal(st.coords, res.coords)
    if mode == "hard":
        torch.testing.assert_close(st.features, res.voxels.sum(1) / res.num_points[:, None])
    vfe = build(dict(type="VFE", voxel_size=VS, point_cloud_range=PCR, in_channels=5, feat_channels=(16, 32),
                     mode=mode, max_points=4, max_voxels=50), BACKBONES)
    out = vfe(pts)
    assert vfe.out_channels == 32 and out.features.shape == (st.num_voxels, 32)
    out.features.sum().backward()
    assert all(p.grad is not None for p in vfe.parameters())
    # permutation of the points inside the batch does not change a dynamic-mode voxel feature
    if mode == "dynamic":
        vfe.eval()
        perm = torch.randperm(len(pts), generator=torch.Generator().manual_seed(0))
        torch.testing.assert_close(vfe(pts[perm]).features, vfe(pts).features)
    empty = vfe(torch.zeros(0, 6), batch_size=2)
    assert empty.features.shape == (0, 32) and empty.batch_size == 2


def test_without_a_range_every_sample_starts_at_its_own_corner():
    import torch
    from lidar3d.ops.voxelize import voxelize

    pts = torch.tensor([[0, 10.2, 5.0, 1.0], [0, 10.9, 5.4, 1.0], [1, -3.0, -2.0, 0.0], [1, -2.4, -2.0, 0.1]])
    v = voxelize(pts, [0.5, 0.5, 0.5], None)
    assert (v.point2voxel >= 0).all() and v.grid_size is None
    assert v.coords.tolist() == [[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0], [1, 1, 0, 0]]
    pts[1, 1] = float("nan")                          # non-finite points are still dropped
    assert voxelize(pts, [0.5, 0.5, 0.5], None).point2voxel[1] == -1
