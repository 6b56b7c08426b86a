"""Attention blocks: exactness of GHA against full/local attention and closed forms, equivariance,
gradients, batch isolation, numerical stability and positional embeddings."""
import math

import pytest
import torch

from lidar3d.attention import Tokens
from lidar3d.attention.gha import GlobalHierarchicalAttention
from lidar3d.attention.neighborhood_kernel import neighborhood_attention, neighborhood_attention_reference
from lidar3d.attention.positional_embedding import FourierAbsolute, FourierRelative, NoPosEmbed
from lidar3d.registry import ATTENTION, build

TYPES = ["Full", "Local", "BigBird", "GHA"]


def make_block(att, channels=16, heads=2, layers=2, pos=dict(type="FourierRelative"), **kw):
    torch.manual_seed(0)
    cfg = dict(type="AttentionBlock", attention=att if isinstance(att, dict) else dict(type=att),
               channels=channels, ffn_channels=8, num_layers=layers, num_heads=heads, pos_embed=pos, **kw)
    return build(cfg, ATTENTION).double().eval()


def voxel_tokens(grids, channels=16, seed=0, voxel=0.2):
    gen = torch.Generator().manual_seed(seed)
    grid = torch.cat([torch.as_tensor(g) for g in grids]).int()
    batch = torch.cat([torch.full((len(g),), b) for b, g in enumerate(grids)]).long()
    feats = torch.randn(len(grid), channels, generator=gen, dtype=torch.float64)
    return Tokens(feats, (grid.double() + 0.5) * voxel, batch, grid)


def random_voxel_grid(n, extent, seed):
    gen = torch.Generator().manual_seed(seed)
    cells = torch.randperm(extent ** 3, generator=gen)[:n]
    return torch.stack([cells // (extent * extent), (cells // extent) % extent, cells % extent], 1)


def point_tokens(sizes, channels=16, seed=0, scale=2.0):
    gen = torch.Generator().manual_seed(seed)
    n = sum(sizes)
    pos = torch.rand(n, 3, generator=gen, dtype=torch.float64) * scale
    batch = torch.cat([torch.full((s,), b) for b, s in enumerate(sizes)]).long()
    return Tokens(torch.randn(n, channels, generator=gen, dtype=torch.float64), pos, batch)


def subset(tokens, rows):
    return Tokens(tokens.features[rows], tokens.pos[rows], tokens.batch[rows],
                  None if tokens.grid is None else tokens.grid[rows])


# --------------------------------------------------------------------------- kernel

def test_kernel_matches_plain_autograd_forward_and_backward():
    gen = torch.Generator().manual_seed(1)
    q = torch.randn(7, 2, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    k = torch.randn(9, 2, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    v = torch.randn(9, 2, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    idx = torch.randint(0, 9, (7, 5), generator=gen)
    idx[0, 1:] = -1
    idx[3, 2] = -1
    out = neighborhood_attention(q, k, v, idx, 0.4, chunk_elements=30)   # several chunks
    ref = neighborhood_attention_reference(q, k, v, idx, 0.4)
    for a, b in zip(out, ref):
        torch.testing.assert_close(a, b)
    w = torch.randn(7, 2, 3, dtype=torch.float64)
    g1 = torch.autograd.grad((out[0] * w).sum() + out[1].pow(2).sum(), (q, k, v))
    g2 = torch.autograd.grad((ref[0] * w).sum() + ref[1].pow(2).sum(), (q, k, v))
    for a, b in zip(g1, g2):
        torch.testing.assert_close(a, b)


def test_kernel_gradcheck_with_dropout():
    gen = torch.Generator().manual_seed(2)
    q = torch.randn(5, 2, 4, generator=gen, dtype=torch.float64, requires_grad=True)
    k = torch.randn(6, 2, 4, generator=gen, dtype=torch.float64, requires_grad=True)
    v = torch.randn(6, 2, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    idx = torch.randint(-1, 6, (5, 4), generator=gen)
    idx[:, 0] = torch.arange(5)

    def f(q, k, v):
        torch.manual_seed(0)  # same dropout seed on every call
        y, d, _ = neighborhood_attention(q, k, v, idx, 0.5, dropout_p=0.3, chunk_elements=16)
        return y / d.unsqueeze(-1)

    assert torch.autograd.gradcheck(f, (q, k, v))


# --------------------------------------------------------------------------- GHA exactness

def test_gha_equals_full_when_one_neighbourhood_holds_each_sample():
    # voxels: each sample fits in a 2x2x2 cube, so every 3x3x3 window holds the whole sample
    tok = voxel_tokens([[[0, 0, 0], [1, 0, 0], [0, 1, 1], [1, 1, 1], [0, 0, 1]], [[5, 5, 5], [6, 5, 5], [5, 6, 5]]])
    full = make_block("Full")(tok).features
    gha_block = make_block("GHA")
    assert len(gha_block.build_topology(tok)) == 1
    torch.testing.assert_close(gha_block(tok).features, full, atol=1e-5, rtol=0)
    # points: every sample has at most k tokens
    tok = point_tokens([6, 4])
    full = make_block("Full")(tok).features
    gha_block = make_block(dict(type="GHA", k=6))
    assert len(gha_block.build_topology(tok)) == 1
    torch.testing.assert_close(gha_block(tok).features, full, atol=1e-5, rtol=0)


def test_four_point_example_matches_closed_form():
    """Eq. 7.9-7.10: k = 2, sampling factor 2, two levels; V = identity exposes every weight."""
    pos = torch.tensor([[0.0, 0, 0], [0.1, 0, 0], [5.0, 0, 0], [5.1, 0.05, 0]], dtype=torch.float64)
    tok = Tokens(torch.zeros(4, 4, dtype=torch.float64), pos, torch.zeros(4, dtype=torch.long))
    gha = GlobalHierarchicalAttention(k=2, sample_factor=2)
    topo = gha.build_topology(tok)
    assert [len(level) for level in topo.levels] == [4, 2]
    gen = torch.Generator().manual_seed(3)
    d = 4
    Q = torch.randn(4, d, generator=gen, dtype=torch.float64)
    K = torch.randn(4, d, generator=gen, dtype=torch.float64)
    V = torch.eye(4, dtype=torch.float64)
    pe = NoPosEmbed()
    Z = gha(Q[:, None], K[:, None], V[:, None], topo, pe, [pe.encode(p) for p in topo.positions])[:, 0]
    sd = math.sqrt(d)
    w_near = torch.exp((Q[0] + Q[1]) @ (K[0] + K[1]) / (4 * sd))   # w_0^(1)
    w_far = torch.exp((Q[0] + Q[1]) @ (K[2] + K[3]) / (4 * sd))    # w_2^(1)
    for i in (0, 1):
        w0 = torch.exp(Q[i] @ K[0] / sd)
        w1 = torch.exp(Q[i] @ K[1] / sd)
        D = w0 + w1 + w_near + w_far
        expected = torch.stack([w0 + w_near / 2, w1 + w_near / 2, w_far / 2, w_far / 2]) / D
        torch.testing.assert_close(Z[i], expected, atol=1e-12, rtol=0)
    # and symmetrically for the far pair
    v_near = torch.exp((Q[2] + Q[3]) @ (K[2] + K[3]) / (4 * sd))
    v_far = torch.exp((Q[2] + Q[3]) @ (K[0] + K[1]) / (4 * sd))
    for i in (2, 3):
        w2, w3 = torch.exp(Q[i] @ K[2] / sd), torch.exp(Q[i] @ K[3] / sd)
        D = w2 + w3 + v_near + v_far
        expected = torch.stack([v_far / 2, v_far / 2, w2 + v_near / 2, w3 + v_near / 2]) / D
        torch.testing.assert_close(Z[i], expected, atol=1e-12, rtol=0)


def _gamma(freqs, dp):
    """Explicit gamma(dp) [..., H, d] from the frequencies of a FourierRelative embedding."""
    a = 2 * math.pi * torch.einsum("...c,hfc->...hf", dp, freqs)
    return torch.stack([torch.cos(a), torch.sin(a)], -1).flatten(-2)


def _voxel_gha_reference(q, k, v, grid, batch, pos, freqs):
    """Voxel GHA straight from eq. 7.3-7.5 with Python dicts: 2x2x2 parents, Chebyshev-1 windows,
    exp without any stabilisation (float64, small logits), relative Fourier embedding written as
    q_i . (k_j + gamma(p_i - p_j))."""
    n, h, d = q.shape
    levels = [dict(q=q, k=k, v=v, g=grid.long(), b=batch, p=pos, parent=None)]
    while True:
        L = levels[-1]
        done = {}
        for b in L["b"].unique().tolist():
            g = L["g"][L["b"] == b]
            done[b] = bool(((g.max(0).values - g.min(0).values) <= 1).all())
        if all(done.values()):
            break
        keys, parent = {}, torch.full((len(L["g"]),), -1)
        for i in range(len(L["g"])):
            b = int(L["b"][i])
            if done[b]:
                continue
            key = (b,) + tuple(int(c) // 2 for c in L["g"][i])
            parent[i] = keys.setdefault(key, len(keys))
        L["parent"] = parent
        m = len(keys)
        nxt = {}
        for name in ("q", "k", "v", "p"):
            x = L[name]
            out = torch.zeros((m,) + x.shape[1:], dtype=x.dtype)
            cnt = torch.zeros(m, dtype=x.dtype)
            for i in range(len(x)):
                if parent[i] >= 0:
                    out[parent[i]] += x[i]
                    cnt[parent[i]] += 1
            nxt[name] = out / cnt.reshape((-1,) + (1,) * (x.dim() - 1))
        nxt["g"] = torch.tensor([list(key[1:]) for key in keys])
        nxt["b"] = torch.tensor([key[0] for key in keys])
        nxt["parent"] = None
        levels.append(nxt)
    Y = D = None
    for L in reversed(levels):
        m = len(L["g"])
        Yl = torch.zeros(m, h, d, dtype=q.dtype)
        Dl = torch.zeros(m, h, dtype=q.dtype)
        for i in range(m):
            for j in range(m):
                if L["b"][i] != L["b"][j] or (L["g"][i] - L["g"][j]).abs().max() > 1:
                    continue
                kj = L["k"][j] + _gamma(freqs, L["p"][i] - L["p"][j])
                w = torch.exp((L["q"][i] * kj).sum(-1) / math.sqrt(d))
                Yl[i] += w[:, None] * L["v"][j]
                Dl[i] += w
            if Y is not None and L["parent"][i] >= 0:
                Yl[i] += Y[L["parent"][i]]
                Dl[i] += D[L["parent"][i]]
        Y, D = Yl, Dl
    return Y / D[..., None], len(levels)


def test_voxel_gha_matches_definition_over_several_levels():
    grids = [random_voxel_grid(14, 7, seed=4), random_voxel_grid(9, 5, seed=5) + 20]
    tok = voxel_tokens(grids, channels=8)
    gen = torch.Generator().manual_seed(6)
    n = len(tok)
    q, k, v = (torch.randn(n, 2, 4, generator=gen, dtype=torch.float64) * 0.5 for _ in range(3))
    gha = GlobalHierarchicalAttention()
    topo = gha.build_topology(tok)
    pe = FourierRelative(channels=8, num_heads=2, sigma=0.5, seed=0).double()
    z = gha(q, k, v, topo, pe, [pe.encode(p) for p in topo.positions])
    ref, num_levels = _voxel_gha_reference(q, k, v, tok.grid, tok.batch, tok.pos, pe.freqs)
    assert len(topo) == num_levels >= 3
    torch.testing.assert_close(z, ref, atol=1e-10, rtol=0)


@pytest.mark.parametrize("flavour", ["voxel", "point"])
def test_gha_truncated_to_level_zero_equals_local(flavour):
    if flavour == "voxel":
        tok = voxel_tokens([random_voxel_grid(40, 6, seed=7), random_voxel_grid(30, 6, seed=8)])
    else:
        tok = point_tokens([40, 25])
    local = make_block(dict(type="Local", k=6))(tok).features
    truncated_block = make_block(dict(type="GHA", k=6, max_levels=1))
    full_gha = make_block(dict(type="GHA", k=6))
    assert len(full_gha.build_topology(tok)) > 1
    torch.testing.assert_close(truncated_block(tok).features, local, atol=1e-12, rtol=0)
    assert (full_gha(tok).features - local).abs().max() > 1e-6   # the coarse levels do contribute


# --------------------------------------------------------------------------- invariances

@pytest.mark.parametrize("flavour", ["voxel", "point"])
@pytest.mark.parametrize("att", TYPES)
def test_permutation_equivariance(att, flavour):
    if flavour == "voxel":
        tok = voxel_tokens([random_voxel_grid(50, 6, seed=9), random_voxel_grid(20, 4, seed=10)])
    else:
        tok = point_tokens([45, 20])
    cfg = dict(type=att)
    if att == "BigBird":
        cfg.update(num_global=3, num_random=4, k=5)
    block = make_block(cfg)
    out = block(tok).features
    perm = torch.randperm(len(tok), generator=torch.Generator().manual_seed(11))
    torch.testing.assert_close(block(subset(tok, perm)).features, out[perm], atol=1e-10, rtol=0)


@pytest.mark.parametrize("flavour", ["voxel", "point"])
@pytest.mark.parametrize("att", TYPES)
def test_no_cross_sample_leakage(att, flavour):
    if flavour == "voxel":
        # two samples occupying the same voxel coordinates: only the batch index separates them
        tok = voxel_tokens([random_voxel_grid(40, 5, seed=12), random_voxel_grid(40, 5, seed=12)])
    else:
        tok = point_tokens([30, 30])
        tok.pos[30:] = tok.pos[:30] + 1e-3
    cfg = dict(type=att)
    if att == "BigBird":
        cfg.update(num_global=3, num_random=4, k=5)
    block = make_block(cfg)
    both = block(tok).features
    first = (tok.batch == 0).nonzero().squeeze(1)
    alone = block(subset(tok, first)).features
    torch.testing.assert_close(both[first], alone, atol=1e-10, rtol=0)
    changed = Tokens(tok.features.clone(), tok.pos, tok.batch, tok.grid)
    changed.features[tok.batch == 1] += 5.0
    torch.testing.assert_close(block(changed).features[first], both[first], atol=1e-10, rtol=0)


@pytest.mark.parametrize("flavour", ["voxel", "point"])
def test_gha_block_gradcheck(flavour):
    if flavour == "voxel":
        tok = voxel_tokens([random_voxel_grid(10, 5, seed=13), random_voxel_grid(6, 3, seed=14)], channels=4)
    else:
        tok = point_tokens([9, 5], channels=4)
    block = make_block(dict(type="GHA", k=3), channels=4, heads=2, layers=1)
    topo = block.build_topology(tok)
    assert len(topo) >= 2
    codes = [block.pos_embed.encode(p) for p in topo.positions]
    layer = block.layers[0]
    x = tok.features.clone().requires_grad_(True)
    # the attention sub-layer (qkv projection, relative Fourier embedding, all GHA levels, output
    # projection); the FFN's ReLU kinks would make finite differences of the whole layer unreliable
    assert torch.autograd.gradcheck(lambda f: layer._attention(f, block.attention, block.pos_embed, topo, codes),
                                    (x,), fast_mode=True)


# --------------------------------------------------------------------------- stability

def _big_logit_inputs(n_side=6, dtype=torch.float32):
    grid = random_voxel_grid(n_side ** 2 * 2, n_side, seed=15)
    tok = voxel_tokens([grid], channels=8)
    gen = torch.Generator().manual_seed(16)
    n = len(tok)
    q = torch.randn(n, 2, 4, generator=gen, dtype=torch.float64)
    k = torch.randn(n, 2, 4, generator=gen, dtype=torch.float64)
    q = 10.0 * q / q.norm(dim=-1, keepdim=True)          # |q.k| / sqrt(d) up to 100 / 2 * 2 = 100
    k = 20.0 * k / k.norm(dim=-1, keepdim=True)
    v = torch.randn(n, 2, 4, generator=gen, dtype=torch.float64)
    return tok, q, k, v


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
def test_gha_stable_for_logits_of_100(dtype):
    tok, q, k, v = _big_logit_inputs()
    gha = GlobalHierarchicalAttention()
    topo = gha.build_topology(tok)
    assert len(topo) >= 3
    pe = NoPosEmbed()
    codes = [None] * len(topo)
    s = torch.einsum("nhd,mhd->nhm", q, k) / 2
    assert s.abs().max() > 90                             # the logits really reach ~ +-100
    ref = gha(q, k, v, topo, pe, codes)
    qq, kk, vv = (t.to(dtype).requires_grad_(True) for t in (q, k, v))
    out = gha(qq, kk, vv, topo, pe, codes)
    assert out.dtype == dtype and torch.isfinite(out).all()
    tol = 2e-4 if dtype == torch.float32 else 0.25
    torch.testing.assert_close(out.double(), ref, atol=tol, rtol=0)
    out.float().sum().backward()
    assert all(torch.isfinite(t.grad).all() for t in (qq, kk, vv))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16])
def test_gha_stable_half_precision_cuda(dtype):
    tok, q, k, v = _big_logit_inputs()
    gha = GlobalHierarchicalAttention()
    topo = gha.build_topology(tok)
    ref = gha(q, k, v, topo, NoPosEmbed(), [None] * len(topo))
    dev = torch.device("cuda")
    topo = topo.to(dev)
    out = gha(*(t.to(dev, dtype) for t in (q, k, v)), topo, NoPosEmbed(), [None] * len(topo))
    assert torch.isfinite(out).all()
    torch.testing.assert_close(out.double().cpu(), ref, atol=0.25 if dtype == torch.bfloat16 else 0.05, rtol=0)


# --------------------------------------------------------------------------- positional embeddings

def _full_reference(q, k, v, scores_extra):
    s = (torch.einsum("nhd,mhd->nhm", q, k) + scores_extra) / math.sqrt(q.shape[-1])
    return torch.einsum("nhm,mhd->nhd", torch.softmax(s, -1), v)


def test_relative_fourier_embedding_is_eq_7_12():
    tok = point_tokens([12], channels=8)
    gen = torch.Generator().manual_seed(17)
    q, k, v = (torch.randn(12, 2, 4, generator=gen, dtype=torch.float64) for _ in range(3))
    pe = FourierRelative(channels=8, num_heads=2, seed=1).double()
    full = ATTENTION.get("Full")()
    topo = full.build_topology(tok)
    z = full(q, k, v, topo, pe, [pe.encode(tok.pos)])
    g = _gamma(pe.freqs, tok.pos[:, None] - tok.pos[None, :])        # [n, m, H, d]
    extra = torch.einsum("nhd,nmhd->nhm", q, g)
    torch.testing.assert_close(z, _full_reference(q, k, v, extra))
    # fewer frequencies than channels/2: only the first channels of each head see the position
    pe2 = FourierRelative(channels=8, num_heads=2, num_freqs=2, seed=1).double()
    z2 = full(q, k, v, topo, pe2, [pe2.encode(tok.pos)])
    g2 = _gamma(pe2.freqs, tok.pos[:, None] - tok.pos[None, :])      # [n, m, H, 2]
    extra2 = torch.einsum("nhd,nmhd->nhm", q[..., :2], g2)
    torch.testing.assert_close(z2, _full_reference(q, k, v, extra2))


def test_absolute_fourier_embedding_is_eq_7_13():
    tok = point_tokens([10], channels=8)
    gen = torch.Generator().manual_seed(18)
    q, k, v = (torch.randn(10, 2, 4, generator=gen, dtype=torch.float64) for _ in range(3))
    pe = FourierAbsolute(channels=8, num_heads=2, seed=2).double()
    full = ATTENTION.get("Full")()
    z = full(q, k, v, full.build_topology(tok), pe, [pe.encode(tok.pos)])
    g = _gamma(pe.freqs, tok.pos)                                      # [n, H, d]
    torch.testing.assert_close(z, _full_reference(q + g, k + g, v, 0.0))


@pytest.mark.parametrize("pos", ["FourierRelative", "FourierAbsolute", "MLP", "None"])
@pytest.mark.parametrize("att", TYPES)
def test_every_attention_and_embedding_builds_and_trains(att, pos):
    tok = voxel_tokens([random_voxel_grid(30, 5, seed=19)], channels=12)
    block = make_block(att, channels=16, pos=dict(type=pos), in_channels=12).train()
    assert block.out_channels == 12
    x = tok.features.clone().requires_grad_(True)
    out = block(tok.replace(x))
    assert out.features.shape == (30, 12) and torch.isfinite(out.features).all()
    out.features.pow(2).sum().backward()
    assert torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0
    assert all(p.grad is not None for p in block.layers[0].qkv.parameters())


# --------------------------------------------------------------------------- glue and errors

def test_tokens_from_sparse_round_trip_reuses_kernel_map():
    from lidar3d.sparse.sparse_tensor import SparseTensor
    grid = random_voxel_grid(25, 4, seed=20).int()
    coords = torch.cat([torch.zeros(25, 1, dtype=torch.int32), grid], 1)
    st = SparseTensor(torch.randn(25, 8), coords, stride=2)
    table = st.neighbors(3)
    tok = Tokens.from_sparse(st, voxel_size=0.1, origin=(-1.0, 0.0, 0.0))
    torch.testing.assert_close(tok.pos[:, 0], -1.0 + (grid[:, 0].float() + 0.5) * 0.2)
    block = build(dict(type="AttentionBlock", attention=dict(type="GHA"), channels=8, ffn_channels=8,
                       num_layers=1, num_heads=2), ATTENTION)
    topo = block.build_topology(tok)
    assert topo.levels[0].neighbors is table                      # reused, not searched again
    out = block(tok).to_sparse()
    assert out.features.shape == (25, 8) and out.coords is st.coords and out.stride == st.stride


def test_config_swap_changes_only_type():
    from lidar3d.config import Config
    cfg = Config(dict(model=dict(backbone=dict(attention=dict(
        type="AttentionBlock", attention=dict(type="GHA"), channels=16, ffn_channels=8, num_layers=1,
        num_heads=2)))))
    cfg.merge_from_dotlist(["model.backbone.attention.attention.type=Local"])
    block = build(cfg.model.backbone.attention.to_dict(), ATTENTION, in_channels=16)
    assert type(block.attention).__name__ == "LocalAttention"


def test_clear_errors():
    with pytest.raises(TypeError, match="unknown config key"):
        build(dict(type="GHA", kernal_size=3), ATTENTION)
    with pytest.raises(KeyError, match="not registered"):
        make_block("Fulll")
    with pytest.raises(ValueError, match="divisible"):
        make_block("Full", channels=10, heads=3)
    tok = point_tokens([5])
    tok.pos[2, 1] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        make_block("GHA")(tok)
    with pytest.raises(ValueError, match="input channels"):
        make_block("GHA")(tok.replace(torch.zeros(5, 3, dtype=torch.float64)))
    empty = Tokens(torch.zeros(0, 16, dtype=torch.float64), torch.zeros(0, 3, dtype=torch.float64))
    assert len(make_block("GHA")(empty)) == 0


def test_full_sdpa_path_equals_explicit_softmax():
    tok = point_tokens([20, 9])
    explicit = make_block("Full")(tok).features
    fused = make_block(dict(type="Full", use_sdpa=True))(tok).features
    torch.testing.assert_close(fused, explicit, atol=1e-10, rtol=0)
