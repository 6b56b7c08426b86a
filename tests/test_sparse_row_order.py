"""Sites in any row order: same results as sorted sites, rows in the caller's order (lidar3d.sparse.row_order)."""
import torch

from lidar3d.models.backbones.minkunet import MinkUNet
from lidar3d.sparse import SparseTensor, SubMConv3d, SubmanifoldMap, build_submanifold_map, coord_keys, submanifold_table
from lidar3d.sparse.kernel_map import _padded_table_t
from lidar3d.sparse.row_order import ReorderedMap, caller_rows, sort_keys, sorted_rows


def _sites(n=3000, seed=0):
    """Unique surface-like sites of 2 samples, sorted, and a random permutation of them."""
    g = torch.Generator().manual_seed(seed)
    xyz = torch.randint(0, 24, (n, 3), generator=g)
    xyz[:, 2] = (xyz[:, 0] // 3 + xyz[:, 1] // 5) % 24            # a bumpy surface, so sites have neighbours
    c = torch.unique(torch.cat([torch.randint(0, 2, (n, 1), generator=g), xyz], 1), dim=0).int()
    c = c[torch.argsort(coord_keys(c))]
    return c, torch.randperm(len(c), generator=g)


def test_sorted_sites_get_a_plain_map_and_unsorted_ones_a_reordered_map():
    c, perm = _sites()
    keys, order = sort_keys(c)
    assert order is None and torch.equal(keys, coord_keys(c)) and isinstance(build_submanifold_map(c), SubmanifoldMap)
    keys, order = sort_keys(c[perm])
    assert torch.equal(keys, coord_keys(c))                        # ascending keys of the shuffled sites
    km = build_submanifold_map(c[perm])
    assert isinstance(km, ReorderedMap) and isinstance(km.inner, SubmanifoldMap)
    assert isinstance(build_submanifold_map(c[perm], 1), SubmanifoldMap)   # 1x1x1: rows are independent
    assert torch.equal(c[perm][km.in_order.order], c)              # order lists the caller rows sorted
    assert torch.equal(km.in_order.order[km.in_order.rank], torch.arange(len(c)))


def test_reordered_map_pairs_and_neighbours_are_in_caller_rows():
    c, perm = _sites(seed=1)
    shuffled = c[perm]
    for ks, dil in [(3, 1), (5, 1), ((3, 1, 5), (2, 1, 1))]:
        km = build_submanifold_map(shuffled, ks, dil)
        # reference: the table searched directly on the unsorted keys
        assert torch.equal(km.out_table(), submanifold_table(shuffled, ks, dil))
        ref = SubmanifoldMap(_padded_table_t(shuffled, ks, dil))
        for k in range(km.kernel_volume):
            got = sorted(zip(*(t.tolist() for t in km.pairs(k))))
            want = sorted(zip(*(t.tolist() for t in ref.pairs(k))))
            assert got == want, f"offset {k} of kernel {ks}"
        assert km.num_pairs() == ref.num_pairs()
        assert torch.equal(SparseTensor(torch.zeros(len(c), 1), shuffled).neighbors(ks, dil), km.out_table())


def test_submconv_in_any_row_order_gives_the_sorted_result_in_caller_rows():
    """Forward and every gradient equal the sorted computation, row for row in the caller's order."""
    c, perm = _sites(seed=2)
    torch.manual_seed(0)
    conv = SubMConv3d(4, 6, 3, bias=True)
    feats = torch.randn(len(c), 4)
    results = []
    for coords, f in [(c, feats), (c[perm], feats[perm])]:
        f = f.clone().requires_grad_()
        out = conv(SparseTensor(f, coords))
        assert torch.equal(out.coords, coords)
        weights = torch.arange(out.features.numel(), dtype=torch.float32).view_as(out.features).sin()
        rows = weights if coords is c else weights[perm]
        conv.zero_grad()
        (out.features * rows).sum().backward()
        results.append((out.features.detach(), f.grad, conv.weight.grad.clone(), conv.bias.grad.clone()))
    (out_s, gx_s, gw_s, gb_s), (out_r, gx_r, gw_r, gb_r) = results
    torch.testing.assert_close(out_r, out_s[perm], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(gx_r, gx_s[perm], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(gw_r, gw_s, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(gb_r, gb_s, rtol=1e-5, atol=1e-5)


def test_minkunet_output_rows_follow_the_input_order():
    """A whole U-Net (stem, strided and inverse convs, concat skips) on shuffled sites: the sorted
    network's output, permuted like the input, in eval and in training (input gradient too)."""
    c, perm = _sites(n=4000, seed=3)
    torch.manual_seed(0)
    net = MinkUNet(in_channels=3, depth=14, planes=(8, 8, 8, 8, 8, 8, 8, 8), init_channels=8, stem_kernel=3)
    feats = torch.randn(len(c), 3)
    net.eval()
    with torch.no_grad():
        a = net(SparseTensor(feats, c)).features
        b = net(SparseTensor(feats[perm], c[perm])).features
    torch.testing.assert_close(b, a[perm], rtol=1e-4, atol=1e-5)
    shuffled = SparseTensor(feats[perm], c[perm])
    with torch.no_grad():
        out = net(shuffled)
    # sorted once at the entry: no kernel map was built on the unsorted sites
    assert torch.equal(out.coords, shuffled.coords) and not shuffled.cache.entries
    net.train()
    grads = []
    for coords, f in [(c, feats), (c[perm], feats[perm])]:
        f = f.clone().requires_grad_()
        net(SparseTensor(f, coords)).features.square().sum().backward()
        grads.append(f.grad)
    # batch-norm statistics sum in another order, so only float rounding differs
    torch.testing.assert_close(grads[1], grads[0][perm], rtol=1e-3, atol=1e-4)


def test_sorted_rows_and_caller_rows_round_trip():
    c, perm = _sites(seed=4)
    x = SparseTensor(torch.randn(len(c), 3), c[perm], batch_size=2)
    xs, order = sorted_rows(x)
    assert torch.equal(xs.coords, c) and torch.equal(xs.features, x.features[order.order])
    back = caller_rows(xs, x, order)
    assert torch.equal(back.features, x.features) and back.coords is x.coords and back.cache is x.cache
    same, none = sorted_rows(SparseTensor(torch.zeros(len(c), 1), c))
    assert none is None and torch.equal(same.coords, c)
