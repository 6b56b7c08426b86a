"""3DETR-m distance masking in Full attention (``mask_radius``) and its per-layer split in ThreeDETR."""
import math

import pytest
import torch

from lidar3d.attention import Tokens
from lidar3d.attention.full_attention import FlatTopology, FullAttention
from lidar3d.attention.positional_embedding import NoPosEmbed
from lidar3d.config import Config
from lidar3d.registry import ATTENTION, MODELS, build


def qkv(n, heads=2, dim=4, seed=0):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(n, heads, dim, generator=g, dtype=torch.float64) for _ in range(3)]


def reference(q, k, v, pos, radius):
    """softmax(q k^T / sqrt(d)) v with pairs farther than ``radius`` removed, written out per query."""
    out = torch.zeros_like(v)
    for i in range(q.shape[0]):
        near = (pos - pos[i]).norm(dim=1) <= radius
        s = torch.einsum("he,mhe->hm", q[i], k[near]) / math.sqrt(q.shape[-1])
        out[i] = torch.einsum("hm,mhd->hd", torch.softmax(s, dim=-1), v[near])
    return out


@pytest.mark.parametrize("use_sdpa", [False, True])
def test_masked_full_attention_matches_reference(use_sdpa):
    n = 40
    pos = torch.rand(n, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64) * 3
    batch = torch.zeros(n, dtype=torch.long)
    q, k, v = qkv(n)
    att = FullAttention(use_sdpa=use_sdpa, mask_radius=0.8)
    got = att(q, k, v, FlatTopology(pos, batch), NoPosEmbed(), [None])
    assert torch.allclose(got, reference(q, k, v, pos, 0.8), atol=1e-10)
    assert not torch.allclose(got, FullAttention()(q, k, v, FlatTopology(pos, batch), NoPosEmbed(), [None]))


def test_far_tokens_do_not_influence_and_batches_stay_apart():
    pos = torch.tensor([[0.0, 0, 0], [0.5, 0, 0], [5.0, 0, 0], [0.1, 0, 0]], dtype=torch.float64)
    batch = torch.tensor([0, 0, 0, 1])
    q, k, v = qkv(4)
    att = FullAttention(mask_radius=1.0)
    top = FlatTopology(pos, batch)
    out = att(q, k, v, top, NoPosEmbed(), [None])
    v2 = v.clone()
    v2[2] += 10.0     # far token of the same sample
    v2[3] += 10.0     # near token of another sample
    out2 = att(q, k, v2, top, NoPosEmbed(), [None])
    assert torch.allclose(out[:2], out2[:2])
    assert torch.allclose(out[2], v[2]) and torch.allclose(out2[2], v2[2])   # alone: attends only to itself


def test_per_layer_radii_and_validation():
    att = FullAttention(mask_radius=[0.16, None, 1.44])
    assert [att.radius(i) for i in range(4)] == [0.16, None, 1.44, None]
    assert FullAttention(mask_radius=0.5).radius(7) == 0.5
    with pytest.raises(ValueError, match="mask radii"):
        FullAttention(mask_radius=[0.2, -1.0])
    with pytest.raises(TypeError, match="mask_radius"):
        FullAttention(mask_radius="far")
    # inside a block, layer i uses radius i: a block whose second layer is unmasked differs from one
    # masked at both layers, and equals it when both radii cover the whole sample
    torch.manual_seed(0)
    tokens = Tokens.from_points(torch.rand(30, 3) * 4, torch.randn(30, 8), torch.zeros(30, dtype=torch.long))

    def block(radius):
        torch.manual_seed(3)
        b = build(dict(type="AttentionBlock", attention=dict(type="Full", mask_radius=radius), channels=8,
                       ffn_channels=8, num_layers=2, num_heads=2, pos_embed=None), ATTENTION).eval()
        return b(tokens).features

    assert torch.allclose(block([0.5, None]), block([0.5, 100.0]), atol=1e-6)
    assert not torch.allclose(block([0.5, None]), block([0.5, 0.5]), atol=1e-4)


def test_3detr_m_config_splits_radii_across_pooling():
    cfg = Config.fromfile("configs/3detr/3detr_m_simrooms.py")
    model = build(cfg.model, MODELS)
    assert model.encoder.attention.mask_radius == [0.16]
    assert model.encoder_after_pooling.attention.mask_radius == [0.64, 1.44]
    assert model.pooling is not None


def test_3detr_with_masking_and_pooling_trains_and_predicts():
    from lidar3d.datasets.collate import collate
    g = torch.Generator().manual_seed(0)
    xyz = torch.rand(600, 3, generator=g) * torch.tensor([4.0, 3.0, 1.0])
    sample = dict(points=torch.cat([xyz, torch.rand(600, 3, generator=g)], 1),
                  gt_boxes=torch.tensor([[1.0, 1.0, 0.4, 0.8, 0.8, 0.8, 0.0]]), gt_labels=torch.tensor([0]))
    cfg = dict(type="ThreeDETR", class_names=["cube"], in_channels=6, num_points=128, sa_radius=0.3,
               sa_num_samples=16, sa_channels=(32, 64),
               encoder=dict(type="AttentionBlock", attention=dict(type="Full", mask_radius=[0.3, 0.6, 1.2]),
                            channels=64, ffn_channels=64, num_layers=3, num_heads=4, pos_embed=None),
               encoder_pooling=dict(num_points=64, radius=0.4, num_samples=8),
               head=dict(type="ThreeDETRHead", num_queries=8, channels=64, ffn_channels=64, num_layers=2, num_heads=4))
    model = build(cfg, MODELS)
    batch = collate([sample, sample])
    losses = model.loss(batch)
    total = sum(v for key, v in losses.items() if key.startswith("loss"))
    total.backward()
    assert torch.isfinite(total)
    model.eval()
    with torch.no_grad():
        preds = model.predict(batch)
    assert len(preds) == 2
