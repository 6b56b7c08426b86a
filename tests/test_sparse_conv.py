"""Sparse convs vs dense F.conv3d on the occupied sites (values and gradients), gradcheck, adjointness."""
import pytest
import torch
import torch.nn.functional as F

from lidar3d.sparse import SparseConv3d, SparseInverseConv3d, SparseTensor, SubMConv3d

SHAPE = (7, 6, 5)


def _sparse_input(batch=2, c_in=3, density=0.3, seed=0, dtype=torch.float32, shape=SHAPE):
    g = torch.Generator().manual_seed(seed)
    occ = torch.rand((batch,) + shape, generator=g) < density
    coords = torch.nonzero(occ).int()
    coords = coords[torch.randperm(len(coords), generator=g)]
    feats = torch.randn(len(coords), c_in, generator=g, dtype=dtype)
    return SparseTensor(feats, coords, batch_size=batch, spatial_shape=shape)


def _dense_weight(conv):
    kx, ky, kz = conv.kernel_size
    return conv.weight.view(kx, ky, kz, conv.in_channels, conv.out_channels).permute(4, 3, 0, 1, 2)


def _at(dense, coords):
    c = coords.long()
    return dense[c[:, 0], :, c[:, 1], c[:, 2], c[:, 3]]


@pytest.mark.parametrize("tiling", ["untiled", "tiled", "small_tiles"])
@pytest.mark.parametrize("ks,dil", [(1, 1), (3, 1), (5, 1), (3, 2), ((3, 1, 5), (2, 1, 1))])
def test_subm_matches_dense_conv3d(ks, dil, tiling, monkeypatch):
    """Forward and gradients against F.conv3d. A map's first conv is untiled (one mm per offset;
    kept so here for k5 maps too, which otherwise tile at once); later convs through it run its tiled layout (one bmm per chunk; 256-row tiles, or 4-row ones
    so that segments span several tiles)."""
    import lidar3d.sparse.conv_function as conv_function
    import lidar3d.sparse.kernel_map as kernel_map
    monkeypatch.setattr(torch, "get_num_threads", lambda: 2)   # one CPU thread never tiles
    if tiling == "small_tiles":
        monkeypatch.setattr(conv_function, "TILE_ROWS", 4)
    if tiling == "untiled":              # k5 maps would tile from their first conv
        monkeypatch.setattr(kernel_map, "EAGER_TILE_MIN_OFFSETS", 10 ** 6)
    torch.manual_seed(0)
    x = _sparse_input()
    conv = SubMConv3d(3, 4, ks, dilation=dil, bias=True)
    if tiling != "untiled":              # the map's first convs, both directions; the next ones run tiled
        conv(x.replace_feature(x.features.clone().requires_grad_())).features.sum().backward()
        conv.zero_grad()
    feats = x.features.clone().requires_grad_()
    out = conv(x.replace_feature(feats))
    kmap = x.submanifold_map(conv.kernel_size, conv.dilation)
    groups = getattr(kmap, "inner", kmap)._groups       # unsorted sites: the sorted map's layouts
    assert any(key[0] == "tiled" for key in groups) == (tiling != "untiled")
    assert torch.equal(out.coords, x.coords) and out.features.shape == (len(x.coords), 4)
    dense_in = x.dense().requires_grad_()
    pad = tuple(k // 2 * d for k, d in zip(conv.kernel_size, conv.dilation))
    ref = F.conv3d(dense_in, _dense_weight(conv), conv.bias, padding=pad, dilation=conv.dilation)
    torch.testing.assert_close(out.features, _at(ref, x.coords), rtol=1e-4, atol=1e-5)
    r = torch.randn_like(out.features)
    (out.features * r).sum().backward()
    w_grad, b_grad = conv.weight.grad.clone(), conv.bias.grad.clone()
    conv.weight.grad = conv.bias.grad = None
    assert any(key[:2] == ("tiled", True) for key in groups) == (tiling != "untiled")
    (_at(ref, x.coords) * r).sum().backward()
    torch.testing.assert_close(feats.grad, _at(dense_in.grad, x.coords), rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(w_grad, conv.weight.grad, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(b_grad, conv.bias.grad)


@pytest.mark.parametrize("ks,st,pad,dil", [(2, 2, 0, 1), (3, 2, 1, 1), (3, 1, 1, 1), (3, 2, 2, 2), (1, 2, 0, 1),
                                           (5, 2, 2, 1), ((3, 1, 1), (2, 1, 1), 0, 1)])
def test_sparse_conv_matches_dense_conv3d(ks, st, pad, dil):
    torch.manual_seed(1)
    x = _sparse_input(seed=1)
    conv = SparseConv3d(3, 5, ks, stride=st, padding=pad, dilation=dil)
    feats = x.features.clone().requires_grad_()
    out = conv(x.replace_feature(feats))
    dense_in = x.dense().requires_grad_()
    ref = F.conv3d(dense_in, _dense_weight(conv), None, stride=conv.stride, padding=conv.padding,
                   dilation=conv.dilation)
    assert out.spatial_shape == tuple(ref.shape[2:])
    assert out.stride == conv.stride
    # output sites: exactly where the dense receptive field holds an active voxel
    occ = F.conv3d((x.dense().abs().sum(1, keepdim=True) > 0).float(), torch.ones(1, 1, *conv.kernel_size), stride=conv.stride, padding=conv.padding,
                   dilation=conv.dilation)[:, 0] > 0
    assert torch.equal(torch.sort(torch.nonzero(occ).int(), dim=0).values, torch.sort(out.coords, dim=0).values)
    torch.testing.assert_close(out.features, _at(ref, out.coords), rtol=1e-4, atol=1e-5)
    r = torch.randn_like(out.features)
    (out.features * r).sum().backward()
    w_grad = conv.weight.grad.clone()
    conv.weight.grad = None
    (_at(ref, out.coords) * r).sum().backward()
    torch.testing.assert_close(feats.grad, _at(dense_in.grad, x.coords), rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(w_grad, conv.weight.grad, rtol=1e-4, atol=1e-4)


# (kernel, padding) of a stride-2 conv: overlapping cells, and the U-Net's k2 s2 (one cell per input)
DOWN_GEOMETRY = pytest.mark.parametrize("ks,pad", [(3, 1), (2, 0)])


@DOWN_GEOMETRY
def test_gradcheck_float64(ks, pad):
    x = _sparse_input(batch=2, c_in=2, density=0.4, seed=2, dtype=torch.float64, shape=(4, 3, 3))
    subm = SubMConv3d(2, 3, 3, bias=True).double()
    down = SparseConv3d(2, 3, ks, stride=2, padding=pad, indice_key="d").double()
    up = SparseInverseConv3d(3, 2, ks, indice_key="d").double()
    call = torch.func.functional_call

    def run(feats, w1, w2, w3):
        s = x.replace_feature(feats)
        o1 = call(subm, {"weight": w1, "bias": subm.bias}, (s,)).features
        o2 = call(up, {"weight": w3}, (call(down, {"weight": w2}, (s,)),)).features
        return o1.sum(1) + o2.sum(1)

    inputs = [x.features.clone()] + [m.weight.detach().clone() for m in (subm, down, up)]
    assert torch.autograd.gradcheck(run, [t.requires_grad_() for t in inputs], eps=1e-6, atol=1e-6)


@DOWN_GEOMETRY
def test_inverse_conv_restores_sites_and_is_adjoint(ks, pad):
    torch.manual_seed(3)
    x = _sparse_input(seed=3)
    down = SparseConv3d(3, 4, ks, stride=2, padding=pad, indice_key="down1")
    up = SparseInverseConv3d(4, 3, ks, indice_key="down1")
    with torch.no_grad():
        up.weight.copy_(down.weight.transpose(1, 2))
        y = down(x)
        r = torch.randn(y.num_voxels, 4)
        back = up(y.replace_feature(r))
    assert torch.equal(back.coords, x.coords) and back.stride == x.stride and back.cache is x.cache
    lhs = (y.features * r).sum()
    rhs = (x.features * back.features).sum()
    torch.testing.assert_close(lhs, rhs, rtol=1e-5, atol=1e-4)


def test_missing_indice_key_and_bad_channels():
    x = _sparse_input()
    with pytest.raises(KeyError, match="indice_key"):
        SparseInverseConv3d(3, 3, 3, indice_key="nope")(x)
    with pytest.raises(ValueError, match="input channels"):
        SubMConv3d(5, 3)(x)
    with pytest.raises(ValueError, match="odd"):
        SubMConv3d(3, 3, 2)


def test_many_destination_chunks_give_the_same_result(monkeypatch):
    """Force chunks of 256 pairs (hundreds of chunks) and compare with the single-chunk result."""
    import lidar3d.sparse.conv_function as conv_function

    def run():
        torch.manual_seed(5)
        x = _sparse_input(batch=2, c_in=3, density=0.5, seed=5, shape=(9, 8, 7))
        feats = x.features.clone().requires_grad_()
        layers = [SubMConv3d(3, 4, 3, bias=True), SparseConv3d(4, 4, 3, stride=2, padding=1, indice_key="s"),
                  SparseInverseConv3d(4, 2, 3, indice_key="s")]
        y = layers[0](x.replace_feature(feats))
        z = layers[2](layers[1](y))
        (z.features.sum() + (y.features ** 2).sum()).backward()
        return [z.features.detach(), feats.grad] + [l.weight.grad for l in layers]

    reference = run()
    monkeypatch.setattr(conv_function, "BUFFER_ELEMENTS", 4)
    for a, b in zip(run(), reference):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)


def test_tiled_layouts_give_the_untiled_results(monkeypatch):
    """On more than one CPU thread (or on CUDA) convs after a map's first one run tiled. With frozen weights the backward needs only input gradients, so a second forward and
    backward through the same maps run tiled layouts everywhere (submanifold, strided, inverse,
    both directions); outputs and input gradients equal the first, untiled pass."""
    import lidar3d.sparse.conv_function as conv_function
    monkeypatch.setattr(conv_function, "TILE_ROWS", 4)
    monkeypatch.setattr(torch, "get_num_threads", lambda: 2)   # one CPU thread never tiles
    torch.manual_seed(3)
    x = _sparse_input(batch=2, c_in=3, density=0.5, seed=3, shape=(9, 8, 7))
    layers = [SubMConv3d(3, 4, 3), SparseConv3d(4, 4, 3, stride=2, padding=1, indice_key="s"),
              SparseInverseConv3d(4, 2, 3, indice_key="s")]
    for layer in layers:
        layer.weight.requires_grad_(False)

    def run():
        feats = x.features.clone().requires_grad_()
        z = layers[2](layers[1](layers[0](x.replace_feature(feats))))
        (z.features ** 2).sum().backward()
        return z.features.detach(), feats.grad

    untiled, tiled = run(), run()
    maps = list(x.cache.entries.values())
    maps = [getattr(m, "inner", m) for m in maps]          # unsorted sites: the sorted map's layouts
    assert any(key[0] == "tiled" for m in maps if hasattr(m, "_groups") for key in m._groups)
    for a, b in zip(tiled, untiled):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


def test_one_cpu_thread_never_tiles(monkeypatch):
    """On one CPU thread the per-offset GEMMs measured as fast or faster, so no tiled layout is made."""
    monkeypatch.setattr(torch, "get_num_threads", lambda: 1)
    x = _sparse_input()
    conv = SubMConv3d(3, 4, 3)
    with torch.no_grad():
        first, second = conv(x).features, conv(x).features
    torch.testing.assert_close(first, second)
    kmap = x.submanifold_map(3, 1)
    assert not any(key[0] == "tiled" for key in getattr(kmap, "inner", kmap)._groups)


def test_convs_of_any_width_share_one_chunk_layout():
    """The chunk budget is in pairs, not channels: convs of 3->8, 8->96 and 96->300 channels through
    one submanifold map build one forward layout between them (a channel-dependent budget would
    build three), except past 256 channels where the buffer cap takes over."""
    from lidar3d.sparse import conv_function

    x = _sparse_input(c_in=3)
    widths = [(3, 8), (8, 96), (96, 256)]
    y = x
    with torch.no_grad():
        for c_in, c_out in widths:
            y = SubMConv3d(c_in, c_out, 3)(y)
    kmap = x.submanifold_map(3, 1)
    groups = getattr(kmap, "inner", kmap)._groups
    chunk_layouts = [key for key in groups if key[0] == "chunks"]
    assert chunk_layouts == [("chunks", False, conv_function.CHUNK_PAIRS)]
    assert conv_function.chunk_pairs(300, 300) == conv_function.BUFFER_ELEMENTS // 300 < conv_function.CHUNK_PAIRS


def test_large_kernels_run_tiled_from_their_first_conv(monkeypatch):
    """A k5 map (125 offsets) gets its tiled layout on the first conv (2 threads), a k3 map not;
    the k5 result equals the untiled computation."""
    from lidar3d.sparse import conv_function, kernel_map

    monkeypatch.setattr(torch, "get_num_threads", lambda: 2)
    x = _sparse_input(c_in=3, density=0.5)
    conv5, conv3 = SubMConv3d(3, 4, 5), SubMConv3d(3, 4, 3)
    with torch.no_grad():
        tiled = conv5(x).features
        conv3(x)
    maps = {k: getattr(x.submanifold_map(k, 1), "inner", x.submanifold_map(k, 1)) for k in (3, 5)}
    assert any(key[0] == "tiled" for key in maps[5]._groups)
    assert not any(key[0] == "tiled" for key in maps[3]._groups)
    monkeypatch.setattr(kernel_map, "EAGER_TILE_MIN_OFFSETS", 1000)
    monkeypatch.setattr(conv_function, "TILE_MAX_CHANNELS", 0)
    with torch.no_grad():
        untiled = conv5(x).features
    torch.testing.assert_close(tiled, untiled, rtol=1e-5, atol=1e-5)
