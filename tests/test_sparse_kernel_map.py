"""Neighbour tables and kernel maps vs a dictionary brute force; coordinate downsampling."""
import sys
from pathlib import Path

import pytest
import torch

from lidar3d.sparse import (SparseTensor, SubmanifoldMap, build_strided_map, build_submanifold_map, coord_keys,
                            downsample_coords, kernel_offsets, submanifold_table)
from lidar3d.sparse.kernel_map import _padded_table_t

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from benchmarks.surface_scene import surface_voxels  # noqa: E402  (the benchmarks' scene fixture)


def _sorted(coords):
    return coords[torch.argsort(coord_keys(coords))]


def _random_coords(n=400, batches=3, extent=9, seed=0):
    g = torch.Generator().manual_seed(seed)
    c = torch.cat([torch.randint(0, batches, (n, 1), generator=g), torch.randint(0, extent, (n, 3), generator=g)], 1)
    c = torch.unique(c, dim=0)
    return c[torch.randperm(len(c), generator=g)].int()


def _brute_table(coords, ks, dil):
    off = kernel_offsets(ks, dil).tolist()
    where = {tuple(c): i for i, c in enumerate(coords.tolist())}
    return torch.tensor([[where.get((b, x + o[0], y + o[1], z + o[2]), -1) for o in off]
                         for b, x, y, z in coords.tolist()], dtype=torch.long).view(len(coords), len(off))


@pytest.mark.parametrize("presorted", [False, True])
@pytest.mark.parametrize("ks,dil", [(1, 1), (3, 1), (5, 1), (3, 2), ((3, 1, 5), (1, 2, 1))])
def test_submanifold_table_matches_brute_force(ks, dil, presorted):
    c = _random_coords()
    if presorted:  # the builder skips its sort for (batch, x, y, z)-sorted input
        c = c[torch.argsort(coord_keys(c))]
    assert torch.equal(submanifold_table(c, ks, dil), _brute_table(c, ks, dil))


def test_neighbors_contract_and_cache():
    c = _random_coords(seed=1)
    st = SparseTensor(torch.randn(len(c), 2), c)
    nb = st.neighbors()
    assert nb.shape == (len(c), 27) and nb.dtype == torch.long
    assert torch.equal(nb[:, 13], torch.arange(len(c)))
    st2 = st.replace_feature(torch.randn(len(c), 5))
    assert st2.neighbors() is nb and st2.cache is st.cache
    assert st.cache.shared.builds["subm"] == 1


@pytest.mark.parametrize("presorted", [False, True])
def test_submanifold_map_pairs_match_table(presorted):
    c = surface_voxels(3000, batch_size=2, seed=3)
    if presorted:  # sorted keys take the half-kernel search with mirrored pair lists
        c = c[torch.argsort(coord_keys(c))]
    km = build_submanifold_map(c)
    tab = submanifold_table(c)
    assert km.identity_offset == 13
    for k in range(27):
        i, o = km.pairs(k)
        if k == 13:
            assert i.numel() == 0
            continue
        assert torch.equal(torch.sort(o).values, torch.nonzero(tab[:, k] >= 0).squeeze(1))
        assert torch.equal(tab[o, k], i)
    assert torch.equal(km.out_table(), tab)


def test_strided_map_matches_definition():
    c = _random_coords(300, 2, 7, seed=4)
    out, km = build_strided_map(c, 3, 2, 1)
    where = {tuple(v): i for i, v in enumerate(c.tolist())}
    expected = set()
    for b, x, y, z in c.tolist():
        for ox in range(-1, 5):
            for oy in range(-1, 5):
                for oz in range(-1, 5):
                    if min(ox, oy, oz) >= 0 and all(abs(2 * o - v) <= 1 for o, v in zip((ox, oy, oz), (x, y, z))):
                        expected.add((b, ox, oy, oz))
    assert set(map(tuple, out.tolist())) == expected
    for k, (dx, dy, dz) in enumerate(torch.cartesian_prod(*[torch.arange(3)] * 3).tolist()):
        i, o = km.pairs(k)
        for ii, oo in zip(i.tolist(), o.tolist()):
            b, x, y, z = out[oo].tolist()
            assert where[(b, 2 * x - 1 + dx, 2 * y - 1 + dy, 2 * z - 1 + dz)] == ii


def test_downsample_coords():
    c = torch.tensor([[0, 0, 1, 3], [0, 1, 0, 2], [1, 0, 0, 0], [0, -1, 5, 2]], dtype=torch.int32)
    coarse, parent = downsample_coords(c, 2)
    assert coarse.dtype == torch.int32 and parent.dtype == torch.long
    assert torch.equal(coarse[parent], torch.tensor([[0, 0, 0, 1], [0, 0, 0, 1], [1, 0, 0, 0], [0, -1, 2, 1]],
                                                    dtype=torch.int32))
    assert len(coarse) == 3
    empty, p = downsample_coords(torch.zeros(0, 4, dtype=torch.int32))
    assert empty.shape == (0, 4) and p.shape == (0,)


def test_bad_coords_raise():
    with pytest.raises(ValueError, match="coords must be"):
        SparseTensor(torch.zeros(3, 1), torch.zeros(3, 3, dtype=torch.int32))
    with pytest.raises(ValueError, match="rows"):
        SparseTensor(torch.zeros(2, 1), torch.zeros(3, 4, dtype=torch.int32))
    with pytest.raises(ValueError, match="voxel coordinates must lie"):
        SparseTensor(torch.zeros(1, 1), torch.tensor([[0, 0, 0, 40000]]))
    with pytest.raises(TypeError, match="integer"):
        SparseTensor(torch.zeros(1, 1), torch.zeros(1, 4))


@pytest.mark.parametrize("kind", ["subm_sorted", "subm_unsorted", "strided"])
@pytest.mark.parametrize("transposed", [False, True])
@pytest.mark.parametrize("budget", [64, 10 ** 6])
@pytest.mark.parametrize("tile", [None, 8])
def test_chunk_layout_is_a_destination_sorted_permutation_of_the_pairs(kind, transposed, budget, tile):
    """The conv's chunk layout holds every pair once, chunk-major by offset, and its embedding-bag
    order lists each chunk's buffer rows by destination (a submanifold map's transposed layout is
    its forward one with mirrored offsets, so there offsets descend within a destination). Its
    tiled copy starts every offset's segment on a tile boundary and names each tile's offset."""
    c = surface_voxels(1500, batch_size=2, seed=5)
    if kind == "subm_sorted":
        km = build_submanifold_map(c[torch.argsort(coord_keys(c))])
    elif kind == "subm_unsorted":   # the table built straight from unsorted keys (as submanifold_table does)
        km = SubmanifoldMap(_padded_table_t(c, 3, 1))
    else:
        km = build_strided_map(c, 3, 2, 1)[1]
    n_dst = km.n_in if transposed else km.n_out
    ks = torch.cat([torch.full((km.ptr[k + 1] - km.ptr[k],), k) for k in range(km.kernel_volume)])
    src, dst = (km.out_idx, km.in_idx) if transposed else (km.in_idx, km.out_idx)
    expected = sorted(zip(dst.tolist(), ks.tolist(), src.tolist()))
    layout = km.dst_chunks(transposed, budget)
    if tile is not None:
        layout = layout.tiled(tile)
    mirrored = transposed and kind != "strided"
    assert layout.tile == tile and (len(layout.chunks) > 1) == (budget == 64)
    rows, seen = 0, []
    for r0, r1, p0, n_rows, segments, order, offsets, tile_k in layout.chunks:
        assert r0 == rows and r1 > r0
        rows = r1
        lay_src = layout.src[p0:p0 + n_rows].tolist()
        lay_dst = layout.dst[p0:p0 + n_rows].tolist()
        lay_k, covered = [None] * n_rows, []
        for k, s, e in segments:
            assert all(r0 <= d < r1 for d in lay_dst[s:e]) and lay_dst[s:e] == sorted(lay_dst[s:e])
            lay_k[s:e] = [k] * (e - s)
            covered += range(s, e)
            if tile is not None:
                assert s % tile == 0 and tile_k[s // tile:-(-e // tile)].eq(k).all()
        if tile is None:
            assert tile_k is None and covered == list(range(n_rows))
        else:
            assert n_rows % tile == 0 and len(tile_k) == n_rows // tile
            assert all(lay_src[q] == 0 for q in set(range(n_rows)) - set(covered))   # padding reads row 0
        assert sorted(order.tolist()) == covered
        by_dst = [(lay_dst[q], lay_k[q], lay_src[q]) for q in order.tolist()]
        assert by_dst == sorted(by_dst, key=lambda t: (t[0], -t[1] if mirrored else t[1]))
        counts = torch.bincount(torch.tensor([lay_dst[q] for q in covered], dtype=torch.long) - r0,
                                minlength=r1 - r0)
        assert torch.equal(offsets.long(), torch.cumsum(counts, 0) - counts)
        seen += by_dst
    assert rows == n_dst and sorted(seen) == expected


def test_conv_layout_is_untiled_first_then_tiled():
    """A map's first conv runs through the untiled layout; later ones through its tiled copy."""
    km = build_submanifold_map(_sorted(surface_voxels(500, seed=2)))
    first = km.conv_layout(False, 1000, tile=16)
    assert first.tile is None and km.conv_layout(False, 1000, tile=None) is first
    second = km.conv_layout(False, 1000, tile=16)
    assert second.tile == 16 and km.conv_layout(False, 1000, tile=16) is second


def test_submanifold_transposed_tiled_layout_mirrors_the_forward_one():
    """A training step tiles a submanifold map once: its transposed tiled layout is the forward tiled
    one with mirrored offsets (the same tensors), and equals tiling the mirrored layout directly."""
    km = build_submanifold_map(_sorted(surface_voxels(800, seed=4)))
    K = km.kernel_volume
    km.conv_layout(False, 300, tile=8)                      # forward: first untiled, then tiled
    forward = km.conv_layout(False, 300, tile=8)
    assert km.conv_layout(True, 300, tile=8).tile is None   # the first backward runs untiled
    backward = km.conv_layout(True, 300, tile=8)
    assert backward.tile == 8 and backward.src is forward.src and km.conv_layout(True, 300, tile=8) is backward
    direct = km.dst_chunks(True, 300).tiled(8)
    assert torch.equal(direct.src, backward.src) and torch.equal(direct.dst, backward.dst)
    for a, b, pa, pb, f in zip(direct.chunks, backward.chunks, direct.pads, backward.pads, forward.chunks):
        assert a[:5] == b[:5] and all(torch.equal(x, y) for x, y in zip(a[5:], b[5:])) and torch.equal(pa, pb)
        assert torch.equal(b[7], K - 1 - f[7])
