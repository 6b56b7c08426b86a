"""Full (regular) softmax attention, eq. 7.1: every token attends to every token of its own sample.

The default path spells out ``softmax(q k^T / sqrt(d)) v`` so that its memory is what eq. 7.2 costs
(the ``[H, n, n]`` attention matrix is kept for backward) -- the baseline the thesis measures GHA
against. ``use_sdpa=True`` calls ``torch.nn.functional.scaled_dot_product_attention`` instead, which
may pick a fused kernel that never stores the matrix. Samples of a batch are processed one after
another (a loop over samples, not tokens), so a batch costs ``sum n_b^2``, never ``(sum n_b)^2``.

``mask_radius`` adds 3DETR-m's distance masking: a token attends only to tokens of its sample within
that many metres (itself always included). A float masks every layer; a list gives one radius per
layer of the block (``None`` entries and layers past the list's end are unmasked), e.g. 3DETR-m's
``[0.16, 0.64, 1.44]``.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Union

import torch
import torch.nn.functional as F
from torch import nn

from lidar3d.registry import ATTENTION


class FlatTopology:
    """Topology of attention without neighbourhoods: positions and batch ids only."""

    def __init__(self, pos: torch.Tensor, batch: torch.Tensor, groups: List[torch.Tensor] = None):
        self.positions = [pos]
        self.batch = batch
        if groups is None:
            groups = []
            if batch.numel():
                order = torch.argsort(batch, stable=True)
                groups = [r for r in torch.split(order, torch.bincount(batch).tolist()) if r.numel()]
        self.groups = groups  # row indices of each non-empty sample

    def to(self, device) -> "FlatTopology":
        return FlatTopology(self.positions[0].to(device), self.batch.to(device), [g.to(device) for g in self.groups])


@ATTENTION.register(name="Full")
class FullAttention(nn.Module):

    def __init__(self, use_sdpa: bool = False,
                 mask_radius: Union[None, float, Sequence[Optional[float]]] = None):
        super().__init__()
        self.use_sdpa = use_sdpa
        radii = mask_radius if isinstance(mask_radius, (list, tuple)) or mask_radius is None else None
        if mask_radius is not None and radii is None and not isinstance(mask_radius, (int, float)):
            raise TypeError(f"Full: mask_radius must be None, a number or a list, got {mask_radius!r}")
        for r in ([] if radii is None else radii) + ([mask_radius] if radii is None and mask_radius is not None else []):
            if r is not None and not r > 0:
                raise ValueError(f"Full: mask radii must be > 0 metres, got {mask_radius!r}")
        self.mask_radius = mask_radius

    def extra_repr(self) -> str:
        return f"use_sdpa={self.use_sdpa}, mask_radius={self.mask_radius}"

    def radius(self, layer: int) -> Optional[float]:
        """Masking radius (m) of block layer ``layer``, or None when that layer is unmasked."""
        if isinstance(self.mask_radius, (list, tuple)):
            return self.mask_radius[layer] if layer < len(self.mask_radius) else None
        return self.mask_radius

    def build_topology(self, tokens) -> FlatTopology:
        return FlatTopology(tokens.pos.detach(), tokens.batch)

    def _attend(self, q2, k2, v, scale, dropout_p, allowed=None):
        # q2, k2 [n, H, E], v [n, H, d] -> [n, H, d]; allowed: bool [n, n] (True = may attend) or None
        if self.use_sdpa:
            out = F.scaled_dot_product_attention(q2.transpose(0, 1), k2.transpose(0, 1), v.transpose(0, 1),
                                                 attn_mask=allowed, dropout_p=dropout_p, scale=scale)
            return out.transpose(0, 1)
        s = torch.einsum("nhe,mhe->hnm", q2, k2) * scale
        if allowed is not None:
            s = s.masked_fill(~allowed, float("-inf"))
        a = torch.softmax(s.to(torch.promote_types(s.dtype, torch.float32)), dim=-1).to(v.dtype)
        if dropout_p > 0:
            a = F.dropout(a, dropout_p, training=True)
        return torch.einsum("hnm,mhd->nhd", a, v)

    def forward(self, q, k, v, topology: FlatTopology, pos_embed, codes, dropout_p: float = 0.0,
                layer: int = 0):
        scale = 1.0 / math.sqrt(q.shape[-1])
        q2, k2 = pos_embed.apply(q, k, codes[0])
        radius = self.radius(layer)
        pos = topology.positions[0]

        def allowed(rows):
            if radius is None:
                return None
            p = pos if rows is None else pos[rows]
            return torch.cdist(p, p) <= radius

        groups = topology.groups
        if len(groups) <= 1:
            return self._attend(q2, k2, v, scale, dropout_p, allowed(None))
        out = v.new_zeros(v.shape)
        for rows in groups:
            out = out.index_copy(0, rows, self._attend(q2[rows], k2[rows], v[rows], scale, dropout_p, allowed(rows)))
        return out
