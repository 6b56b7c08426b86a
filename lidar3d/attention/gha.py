"""Global Hierarchical Attention (GHA, thesis ch. 7, eq. 7.3-7.5, algorithm 2), voxel and point flavours.

Given per-head ``q, k, v [N, H, d]``:

1. coarsen: ``q~(h+1) = Coarsen(q~(h))`` (and k, v) for every level of the block's hierarchy;
2. from the coarsest level down, local attention inside each token's neighbourhood gives a partial
   softmax ``(Y, D, m)``; the partial of the token's parent at level h+1 is interpolated (inherited)
   and added (eq. 7.5) -- merged with a running maximum, as in online softmax, so the sums never
   overflow or underflow (logits of +-100 are fine in fp32, fp16 and bf16);
3. ``Z = Y(0) / D(0)``.

Nothing of size N x N is ever formed: each level costs one neighbourhood-attention call over its own
tokens, ``O(N_h K)`` memory, and the kernel (``neighborhood_kernel``) does not keep its ``[N, K, H, d]``
gathers for backward. Whether the voxel flavour (3x3x3 windows, 2x2x2 pooling) or the point flavour
(kNN, FPS) is used follows from the tokens: voxel tokens carry ``grid``.
"""
from __future__ import annotations

import math
from typing import List, Optional

import torch
from torch import nn

from lidar3d.registry import ATTENTION

from .hierarchy import Hierarchy
from .neighborhood_kernel import DEFAULT_CHUNK_ELEMENTS, neighborhood_attention
from .partial_softmax import interpolate_partial, merge_partials, normalize_partial
from .point_hierarchy import build_point_hierarchy
from .voxel_hierarchy import build_voxel_hierarchy


@ATTENTION.register(name="GHA")
class GlobalHierarchicalAttention(nn.Module):
    """GHA. ``kernel_size``: voxel window; ``k``: point kNN size (6 in 3DETR-GHA); ``sample_factor``:
    FPS reduction per point level; ``max_levels``: truncate the hierarchy (1 = local attention)."""

    def __init__(self, kernel_size: int = 3, k: int = 6, sample_factor: float = 2.0,
                 max_levels: Optional[int] = None, chunk_elements: Optional[int] = DEFAULT_CHUNK_ELEMENTS):
        super().__init__()
        if max_levels is not None and max_levels < 1:
            raise ValueError(f"max_levels must be >= 1 or None, got {max_levels}")
        self.kernel_size, self.k, self.sample_factor = kernel_size, k, sample_factor
        self.max_levels, self.chunk_elements = max_levels, chunk_elements

    def extra_repr(self) -> str:
        return (f"kernel_size={self.kernel_size}, k={self.k}, sample_factor={self.sample_factor}, "
                f"max_levels={self.max_levels}")

    def build_topology(self, tokens) -> Hierarchy:
        """The hierarchy for these tokens (built once per block forward, shared by its layers)."""
        if tokens.is_voxel:
            return build_voxel_hierarchy(tokens.pos, tokens.batch, tokens.grid, self.kernel_size,
                                         self.max_levels, getattr(tokens, "sparse", None))
        return build_point_hierarchy(tokens.pos, tokens.batch, self.k, self.sample_factor, self.max_levels)

    def forward(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, topology: Hierarchy,
                pos_embed, codes: List, dropout_p: float = 0.0, layer: int = 0) -> torch.Tensor:
        """``q, k, v [N, H, d]`` -> attention output ``[N, H, d]`` (input dtype); the same at every ``layer``."""
        n, h, d = q.shape
        scale = 1.0 / math.sqrt(d)
        qkv = [(q, k, v)]
        if len(topology) > 1:
            stacked = torch.stack([q, k, v], 1)                           # [N_0, 3, H, d]: coarsen once
            for lvl in range(len(topology) - 1):
                stacked = topology.coarsen(stacked, lvl)
                qkv.append(stacked.unbind(1))
        partial = None
        for lvl in reversed(range(len(topology))):
            ql, kl, vl = qkv[lvl]
            q2, k2 = pos_embed.apply(ql, kl, codes[lvl])
            level = topology.levels[lvl]
            local = neighborhood_attention(q2, k2, vl, level.neighbors, scale, dropout_p, self.chunk_elements,
                                           level.neighbors_t)
            if partial is not None:
                local = merge_partials(local, interpolate_partial(partial, topology, lvl))
            partial = local
        return normalize_partial(partial).to(q.dtype)


@ATTENTION.register(name="Local")
class LocalAttention(GlobalHierarchicalAttention):
    """Softmax attention inside each token's neighbourhood only: the 3x3x3 window of voxel tokens
    (from the sparse kernel maps) or the ``k`` nearest neighbours of point tokens. It is GHA truncated
    to its first level (thesis 7.3.1)."""

    def __init__(self, kernel_size: int = 3, k: int = 16, chunk_elements: Optional[int] = DEFAULT_CHUNK_ELEMENTS):
        super().__init__(kernel_size=kernel_size, k=k, max_levels=1, chunk_elements=chunk_elements)

    def extra_repr(self) -> str:
        return f"kernel_size={self.kernel_size}, k={self.k}"
