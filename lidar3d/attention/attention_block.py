"""AttentionBlock: L layers of multi-head attention + feed-forward network on a token set (thesis 7.3.3).

    block = build(dict(type='AttentionBlock', attention=dict(type='GHA'), channels=256, ffn_channels=128,
                       num_layers=6, num_heads=8, pos_embed=dict(type='FourierRelative')),
                  ATTENTION, in_channels=C)
    tokens = block(tokens)          # same tokens, same feature width C

One layer (post-norm, as in Vaswani et al. 2017 and thesis fig. 7.3; ``norm_first=True`` gives pre-norm):

    x = LayerNorm(x + Dropout_a(W_o Attention(W_q x, W_k x, W_v x)))
    x = LayerNorm(x + Dropout_f(W_2 Dropout_f(ReLU(W_1 x))))

with attention-weight dropout ``attn_dropout`` inside the attention too. The attention type (Full,
Local, BigBird, GHA) is the only thing a config swaps; the topology it needs (windows, kNN, coarsening
and interpolation maps) and the positional codes of every level are built once per block forward and
shared by all layers. When ``in_channels`` differs from ``channels``, linear layers project in and out.
"""
from __future__ import annotations

from typing import Optional

import torch
from torch import nn

from lidar3d.registry import ATTENTION, build

from .mechanism import AttentionMechanism
from .tokens import Tokens


class AttentionLayer(nn.Module):
    """One multi-head attention + FFN layer; the attention mechanism is passed in by the block."""

    def __init__(self, channels: int, ffn_channels: int, num_heads: int, attn_dropout: float,
                 ffn_dropout: float, norm_first: bool, index: int = 0):
        super().__init__()
        self.index = index  # position in the block: mechanisms may vary per layer (Full's mask_radius)
        self.num_heads = num_heads
        self.qkv = nn.Linear(channels, 3 * channels)
        self.proj = nn.Linear(channels, channels)
        self.norm1 = nn.LayerNorm(channels)
        self.norm2 = nn.LayerNorm(channels)
        self.ffn = nn.Sequential(nn.Linear(channels, ffn_channels), nn.ReLU(inplace=True), nn.Dropout(ffn_dropout),
                                 nn.Linear(ffn_channels, channels))
        self.drop_attn = nn.Dropout(attn_dropout)
        self.drop_ffn = nn.Dropout(ffn_dropout)
        self.attn_dropout = attn_dropout
        self.norm_first = norm_first

    def _attention(self, x, mechanism, pos_embed, topology, codes):
        n, c = x.shape
        q, k, v = self.qkv(x).view(n, 3, self.num_heads, c // self.num_heads).unbind(1)
        p = self.attn_dropout if self.training else 0.0
        z = mechanism(q, k, v, topology, pos_embed, codes, p, layer=self.index)
        return self.drop_attn(self.proj(z.reshape(n, c)))

    def forward(self, x, mechanism, pos_embed, topology, codes):
        if self.norm_first:
            x = x + self._attention(self.norm1(x), mechanism, pos_embed, topology, codes)
            return x + self.drop_ffn(self.ffn(self.norm2(x)))
        x = self.norm1(x + self._attention(x, mechanism, pos_embed, topology, codes))
        return self.norm2(x + self.drop_ffn(self.ffn(x)))


@ATTENTION.register()
class AttentionBlock(nn.Module):
    """``num_layers`` attention layers of width ``channels`` (``ffn_channels`` inside the FFN).

    Args:
        attention: config of the mechanism, ``dict(type='Full'|'Local'|'BigBird'|'GHA', ...)``.
        pos_embed: ``dict(type='FourierRelative'|'FourierAbsolute'|'MLP'|'None', ...)`` or None.
        in_channels: feature width of the incoming tokens (the backbone passes it); default ``channels``.
        norm_first: pre-norm instead of the default post-norm.
    """

    def __init__(self, attention: dict, channels: int, ffn_channels: int, num_layers: int, num_heads: int,
                 attn_dropout: float = 0.1, ffn_dropout: float = 0.3,
                 pos_embed: Optional[dict] = dict(type="FourierRelative"), in_channels: Optional[int] = None,
                 norm_first: bool = False):
        super().__init__()
        if channels % num_heads:
            raise ValueError(f"AttentionBlock: channels={channels} must be divisible by num_heads={num_heads}")
        if num_layers < 1:
            raise ValueError(f"AttentionBlock: num_layers must be >= 1, got {num_layers}")
        self.in_channels = in_channels or channels
        self.channels = channels
        self.out_channels = self.in_channels
        self.attention = build(attention, ATTENTION)
        if not isinstance(self.attention, AttentionMechanism):
            raise TypeError(f"AttentionBlock: attention type {attention.get('type')!r} is not an attention "
                            "mechanism (lidar3d.attention.mechanism.AttentionMechanism: build_topology, forward)")
        self.pos_embed = build(pos_embed if pos_embed is not None else dict(type="None"), ATTENTION,
                               channels=channels, num_heads=num_heads)
        self.layers = nn.ModuleList(AttentionLayer(channels, ffn_channels, num_heads, attn_dropout, ffn_dropout,
                                                   norm_first, index=i) for i in range(num_layers))
        self.proj_in = nn.Linear(self.in_channels, channels) if self.in_channels != channels else None
        self.proj_out = nn.Linear(channels, self.in_channels) if self.in_channels != channels else None

    def build_topology(self, tokens: Tokens):
        """The neighbourhood topology of ``tokens`` for this block's attention type."""
        if not torch.isfinite(tokens.pos).all():
            raise ValueError("AttentionBlock: token positions contain NaN or inf")
        return self.attention.build_topology(tokens)

    def forward(self, tokens: Tokens, topology=None) -> Tokens:
        """``tokens`` with new features of the same width. ``topology`` (from :meth:`build_topology`)
        may be passed to reuse one built earlier for the same tokens."""
        if tokens.channels != self.in_channels:
            raise ValueError(f"AttentionBlock expects {self.in_channels} input channels, got {tokens.channels}")
        if len(tokens) == 0:
            return tokens.replace(tokens.features)
        x = tokens.features if self.proj_in is None else self.proj_in(tokens.features)
        if topology is None:
            topology = self.build_topology(tokens)
        codes = [self.pos_embed.encode(p) for p in topology.positions]
        for layer in self.layers:
            x = layer(x, self.attention, self.pos_embed, topology, codes)
        if self.proj_out is not None:
            x = self.proj_out(x)
        return tokens.replace(x)
