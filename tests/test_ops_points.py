"""Point ops vs brute-force references: kNN, FPS, ball query, grouping, interpolation, scatter."""
import importlib

import numpy as np
import pytest
import torch

from lidar3d.ops import (ball_query, farthest_point_sample, group_points, knn, scatter_max, scatter_mean,
                         scatter_sum, three_nn_interpolate)

knn_module = importlib.import_module("lidar3d.ops.knn")  # the module (the package attribute is the function)


def _cloud(n, batches, seed):
    g = torch.Generator().manual_seed(seed)
    xyz = torch.rand(n, 3, generator=g, dtype=torch.float64)
    batch = torch.randint(0, batches, (n,), generator=g)
    return xyz, batch


def _brute_knn(q, qb, r, rb, k):
    d = ((q[:, None] - r[None]) ** 2).sum(-1)
    d[qb[:, None] != rb[None]] = float("inf")
    dist, idx = torch.sort(d, dim=1, stable=True)
    dist, idx = dist[:, :k], idx[:, :k]
    idx[torch.isinf(dist)] = -1
    return idx, dist


@pytest.mark.parametrize("k", [1, 5, 40])
def test_knn_matches_brute_force(k, monkeypatch):
    monkeypatch.setattr(knn_module, "CHUNK_ELEMENTS", 3 * 64 * 7)  # force several chunks
    q, qb = _cloud(150, 3, 0)
    r, rb = _cloud(90, 3, 1)
    idx, d2 = knn(q, r, k, qb, rb)
    ref_idx, ref_d = _brute_knn(q, qb, r, rb, k)
    assert idx.shape == (150, k) and d2.shape == (150, k)
    assert torch.equal(torch.isinf(d2), torch.isinf(ref_d))
    fin = torch.isfinite(ref_d)
    torch.testing.assert_close(d2[fin], ref_d[fin])
    assert torch.equal(idx == -1, ref_idx == -1)
    # the returned indices really are at the returned distances and in the same batch
    ok = idx >= 0
    torch.testing.assert_close(((q[:, None] - r[idx.clamp_min(0)]) ** 2).sum(-1)[ok], d2[ok])
    assert torch.equal(rb[idx.clamp_min(0)][ok], qb[:, None].expand_as(idx)[ok])


def test_knn_empty_and_missing_batch():
    q = torch.rand(4, 3)
    idx, d2 = knn(q, torch.zeros(0, 3), 2)
    assert idx.shape == (4, 2) and (idx == -1).all() and torch.isinf(d2).all()
    idx, d2 = knn(torch.zeros(0, 3), q, 2)
    assert idx.shape == (0, 2)
    idx, _ = knn(q, q, 2, torch.tensor([0, 0, 1, 1]), torch.tensor([0, 0, 0, 0]))
    assert (idx[2:] == -1).all() and (idx[:2] >= 0).all()
    with pytest.raises(ValueError, match="query"):
        knn(torch.rand(3, 2), q, 1)


def _brute_fps(xyz, s):
    chosen = [0]
    d = np.full(len(xyz), np.inf)
    for _ in range(s - 1):
        d = np.minimum(d, ((xyz - xyz[chosen[-1]]) ** 2).sum(1))
        chosen.append(int(np.argmax(d)))
    return chosen


def _assert_brute_force_per_sample(out, xyz, batch, counts):
    """``out`` holds each sample's brute-force FPS picks, grouped by sample in batch order."""
    pos = 0
    for b in range(len(counts)):
        rows = torch.nonzero(batch == b).squeeze(1)
        ref = rows[_brute_fps(xyz[rows].numpy(), int(counts[b]))]
        assert torch.equal(out[pos:pos + int(counts[b])], ref)
        pos += int(counts[b])


def test_fps_matches_brute_force_per_sample():
    xyz, batch = _cloud(300, 3, 2)
    counts = torch.tensor([5, 17, 9])
    out = farthest_point_sample(xyz, batch, counts)
    assert out.shape == (31,)
    _assert_brute_force_per_sample(out, xyz, batch, counts)
    same = farthest_point_sample(xyz, batch, 4)
    assert same.shape == (12,)
    one = farthest_point_sample(xyz[:50], None, 6)
    assert torch.equal(one, torch.tensor(_brute_fps(xyz[:50].numpy(), 6)))


def test_fps_ragged_batch_with_ties_matches_brute_force():
    # samples of very different sizes (padded slots must never be picked) on an integer grid (ties)
    g = torch.Generator().manual_seed(3)
    sizes = [7, 400, 60]
    xyz = torch.randint(-5, 6, (sum(sizes), 3), generator=g).float()
    batch = torch.repeat_interleave(torch.arange(3), torch.tensor(sizes))
    counts = torch.tensor([7, 50, 12])
    out = farthest_point_sample(xyz, batch, counts)
    _assert_brute_force_per_sample(out, xyz, batch, counts)


def test_fps_fewer_points_than_requested_repeats_first():
    xyz = torch.rand(3, 3)
    out = farthest_point_sample(xyz, None, 5)
    assert sorted(out[:3].tolist()) == [0, 1, 2] and out[3:].tolist() == [0, 0]
    assert farthest_point_sample(torch.zeros(0, 3), None, 4).numel() == 0


def _brute_ball(q, qb, r, rb, radius, k):
    """The PointNet++ ball query by the full distance matrix: first k refs inside, padded with the first."""
    d = ((q[:, None] - r[None]) ** 2).sum(-1)
    out = torch.full((len(q), k), -1, dtype=torch.long)
    for i in range(len(q)):
        inside = torch.nonzero((d[i] < radius ** 2) & (rb == qb[i])).squeeze(1)[:k]
        if len(inside):
            out[i] = torch.cat([inside, inside[:1].repeat(k - len(inside))])
    return out


@pytest.mark.parametrize("path", ["dense", "grid"])
def test_ball_query_matches_brute_force(path, monkeypatch):
    bq = importlib.import_module("lidar3d.ops.ball_query")
    monkeypatch.setattr(bq, "GRID_MIN_REFS", 1 << 40 if path == "dense" else 0)
    q, qb = _cloud(60, 2, 3)
    r, rb = _cloud(200, 2, 4)
    assert torch.equal(ball_query(q, r, 0.2, 6, qb, rb), _brute_ball(q, qb, r, rb, 0.2, 6))
    assert (ball_query(q, r, 1e-9, 3) == -1).all()
    # refs on a 0.1 m lattice (distances exactly at the radius), a tight cluster, queries far outside
    g = torch.Generator().manual_seed(7)
    lattice = torch.randint(-4, 5, (300, 3), generator=g).float() * 0.1
    cluster = torch.randn(300, 3, generator=g) * 0.05
    far = torch.tensor([[50.0, 0.0, 0.0], [-3.0, 9.0, 1.0]])
    for refs in (lattice, cluster):
        queries = torch.cat([refs[:40], far, torch.randn(20, 3, generator=g)])
        zeros_q, zeros_r = torch.zeros(len(queries), dtype=torch.long), torch.zeros(len(refs), dtype=torch.long)
        for radius, k in ((0.1, 8), (0.2, 64), (0.35, 3)):
            assert torch.equal(ball_query(queries, refs, radius, k),
                               _brute_ball(queries, zeros_q, refs, zeros_r, radius, k)), (radius, k)


def test_ball_query_grid_falls_back_for_nan_refs_and_huge_extents(monkeypatch):
    bq = importlib.import_module("lidar3d.ops.ball_query")
    monkeypatch.setattr(bq, "GRID_MIN_REFS", 0)
    r, _ = _cloud(100, 1, 8)
    q = r[:10].clone()
    zq, zr = torch.zeros(10, dtype=torch.long), torch.zeros(100, dtype=torch.long)
    with_nan = r.clone()
    with_nan[5] = float("nan")                  # a NaN ref is never inside, as with the distance matrix
    assert not bq._grid_fits(with_nan, 0.2)
    assert torch.equal(ball_query(q, with_nan, 0.2, 4), _brute_ball(q, zq, with_nan, zr, 0.2, 4))
    spread = r.clone()
    spread[0] = 1e18                            # more cells than int64 keys hold
    assert not bq._grid_fits(spread, 1e-3)
    assert bq._grid_fits(r, 0.2)


def test_group_points_and_three_nn_interpolate():
    feats = torch.arange(12.0).view(4, 3)
    idx = torch.tensor([[0, 3], [-1, 1]])
    g = group_points(feats, idx)
    assert g.shape == (2, 2, 3)
    assert torch.equal(g[0, 1], feats[3]) and torch.equal(g[1, 0], torch.zeros(3))
    known, kb = _cloud(40, 2, 5)
    unknown, ub = _cloud(25, 2, 6)
    kf = torch.randn(40, 4, dtype=torch.float64, requires_grad=True)
    out = three_nn_interpolate(unknown, known, kf, ub, kb)
    ref_idx, ref_d = _brute_knn(unknown, ub, known, kb, 3)
    w = 1 / (ref_d.sqrt() + 1e-8)
    w = w / w.sum(1, keepdim=True)
    torch.testing.assert_close(out, (kf[ref_idx] * w[..., None]).sum(1))
    out.sum().backward()
    assert kf.grad is not None and torch.isfinite(kf.grad).all()


def test_scatter_mean_max():
    src = torch.tensor([[1.0, 5.0], [3.0, -1.0], [2.0, 2.0], [7.0, 0.0]], requires_grad=True)
    index = torch.tensor([0, 0, 2, 0])
    torch.testing.assert_close(scatter_sum(src, index, 3), torch.tensor([[11.0, 4.0], [0, 0], [2, 2]]))
    torch.testing.assert_close(scatter_mean(src, index, 3), torch.tensor([[11 / 3, 4 / 3], [0, 0], [2, 2]]))
    values, arg = scatter_max(src, index, 3)
    torch.testing.assert_close(values, torch.tensor([[7.0, 5.0], [0, 0], [2, 2]]))
    assert arg.tolist() == [[3, 0], [-1, -1], [2, 2]]
    values.sum().backward()
    assert src.grad.tolist() == [[0, 1], [0, 0], [1, 1], [1, 0]]
    with pytest.raises(ValueError, match="index values"):
        scatter_mean(src, torch.tensor([0, 0, 5, 0]), 3)


def test_knn_kdtree_backend_equals_torch():
    q, qb = _cloud(300, 2, 7)
    r, rb = _cloud(500, 2, 8)
    q, r = q.float(), r.float()
    i_t, d_t = knn(q, r, 8, qb, rb, backend="torch")
    i_k, d_k = knn(q, r, 8, qb, rb, backend="kdtree")
    torch.testing.assert_close(d_k, d_t)
    # indices agree except where two refs are (numerically) equidistant
    assert (i_k == i_t).float().mean() > 0.999
    i_a, d_a = knn(q, r[:3], 5, qb, rb[:3], backend="auto")
    assert torch.equal(i_a == -1, knn(q, r[:3], 5, qb, rb[:3], backend="torch")[0] == -1)
    with pytest.raises(ValueError, match="backend"):
        knn(q, r, 2, backend="faiss")


def test_squared_distances_exact_and_differentiable():
    from lidar3d.ops.knn import squared_distances
    g = torch.Generator().manual_seed(5)
    q, r = torch.randn(40, 3, generator=g) * 7, torch.randn(90, 3, generator=g) * 7
    ref = ((q[:, None, :] - r[None, :, :]) ** 2).sum(-1)
    assert torch.equal(squared_distances(q, r), ref)          # same arithmetic, so the same bits
    qq = q.clone().requires_grad_()
    squared_distances(qq, r).sum().backward()                 # no in-place step under autograd
    torch.testing.assert_close(qq.grad, 2 * (q[:, None, :] - r[None, :, :]).sum(1), rtol=1e-5, atol=1e-3)
