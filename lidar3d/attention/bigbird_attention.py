"""BigBird attention (Zaheer et al., 2020) for point and voxel sets, as compared with GHA in thesis 7.4.3.

Every query attends to the union of

* its local neighbourhood (3x3x3 window for voxel tokens, ``k`` nearest neighbours for points),
* ``num_global`` global tokens of its sample (chosen by farthest point sampling, so they cover the
  scene), which in turn attend to *all* tokens of their sample,
* ``num_random`` tokens drawn uniformly from its sample (fresh each block forward while training,
  from a fixed seed in eval mode).

Duplicated keys in a query's list are counted once. Memory is linear: ``N (K + g + r)`` weights plus
``g n_b`` for the global rows. Random draws are indexed by the tokens' canonical order, so permuting
the input rows permutes the output (for the same random state).
"""
from __future__ import annotations

import math
from typing import Optional

import torch
from torch import nn

from lidar3d.ops.farthest_point_sample import farthest_point_sample
from lidar3d.ops.knn import knn
from lidar3d.registry import ATTENTION

from .canonical_order import canonical_order
from .index_ops import transpose_table
from .neighborhood_kernel import DEFAULT_CHUNK_ELEMENTS, neighborhood_attention
from .partial_softmax import merge_partials, normalize_partial
from lidar3d.sparse.sparse_tensor import SparseTensor


class BigBirdTopology:
    """Neighbour tables of BigBird, each with its transpose (for gather-only backward passes).

    ``neighbors [N, K+r]``: local + random keys (deduplicated, global tokens removed, -1 = none);
    ``global_ids [G]``: the global tokens of all samples; ``global_keys [N, g]``: each query's global
    tokens as indices into ``global_ids``; ``global_rows [G, n_max]``: all tokens of a global token's
    sample. Keys read by every query live in their own small table, so no transpose is ``N`` wide.
    """

    def __init__(self, pos, batch, neighbors, global_ids=None, global_keys=None, global_rows=None,
                 transposes=None):
        self.positions = [pos]
        self.batch = batch
        self.neighbors = neighbors
        self.global_ids = global_ids
        self.global_keys = global_keys
        self.global_rows = global_rows
        if transposes is None:
            n = pos.shape[0]
            transposes = [transpose_table(neighbors, n)]
            if global_ids is not None:
                transposes += [transpose_table(global_keys, len(global_ids)), transpose_table(global_rows, n)]
        self.transposes = transposes

    def to(self, device) -> "BigBirdTopology":
        move = lambda t: None if t is None else t.to(device)  # noqa: E731
        return BigBirdTopology(move(self.positions[0]), move(self.batch), move(self.neighbors),
                               move(self.global_ids), move(self.global_keys), move(self.global_rows),
                               [move(t) for t in self.transposes])


def _dedupe_rows(idx: torch.Tensor) -> torch.Tensor:
    """Sort each row and replace repeated entries by -1."""
    s, _ = torch.sort(idx, dim=1)
    dup = torch.zeros_like(s, dtype=torch.bool)
    dup[:, 1:] = s[:, 1:] == s[:, :-1]
    return s.masked_fill(dup, -1)


@ATTENTION.register(name="BigBird")
class BigBirdAttention(nn.Module):

    def __init__(self, kernel_size: int = 3, k: int = 16, num_global: int = 16, num_random: int = 8,
                 seed: int = 0, chunk_elements: Optional[int] = DEFAULT_CHUNK_ELEMENTS):
        super().__init__()
        if num_global < 0 or num_random < 0:
            raise ValueError(f"num_global and num_random must be >= 0, got {num_global}, {num_random}")
        self.kernel_size, self.k = kernel_size, k
        self.num_global, self.num_random, self.seed = num_global, num_random, seed
        self.chunk_elements = chunk_elements

    def extra_repr(self) -> str:
        return (f"kernel_size={self.kernel_size}, k={self.k}, num_global={self.num_global}, "
                f"num_random={self.num_random}")

    def _local(self, tokens) -> torch.Tensor:
        if tokens.is_voxel:
            st = getattr(tokens, "sparse", None)
            if st is None:
                st = SparseTensor(tokens.pos.new_zeros((len(tokens), 1)), tokens.coords())
            return st.neighbors(kernel_size=self.kernel_size, dilation=1)
        return knn(tokens.pos, tokens.pos, self.k, tokens.batch, tokens.batch)[0]

    def build_topology(self, tokens) -> BigBirdTopology:
        pos, batch = tokens.pos.detach(), tokens.batch
        n, dev = len(tokens), pos.device
        parts = [self._local(tokens)]
        global_keys = None
        num_samples = int(batch.max().item()) + 1 if n else 0
        counts = torch.bincount(batch, minlength=num_samples)
        starts = torch.cumsum(counts, 0) - counts
        order = canonical_order(pos, batch)
        global_ids = global_rows = None
        if self.num_global > 0 and n:
            g_num = counts.clamp(max=self.num_global)
            global_ids = order[farthest_point_sample(pos[order], batch[order], g_num)]   # grouped by sample
            g_batch = batch[global_ids]
            slot = torch.arange(len(global_ids), device=dev) - (torch.cumsum(g_num, 0) - g_num)[g_batch]
            table = torch.full((num_samples, self.num_global), -1, dtype=torch.long, device=dev)
            table[g_batch, slot] = torch.arange(len(global_ids), device=dev)
            global_keys = table[batch]                                                   # [N, g] into global_ids
            n_max = int(counts.max())
            col = torch.arange(n_max, device=dev)
            inside = col[None, :] < counts[g_batch][:, None]
            global_rows = torch.where(inside, order[(starts[g_batch][:, None] + col[None, :]).clamp(max=n - 1)],
                                      torch.full((), -1, dtype=torch.long, device=dev))
        if self.num_random > 0 and n:
            gen = None if self.training else torch.Generator().manual_seed(self.seed)
            u = torch.rand((n, self.num_random), generator=gen, dtype=torch.float64).to(dev)
            rank = torch.empty_like(order)
            rank[order] = torch.arange(n, device=dev)
            nb = counts[batch].unsqueeze(1)
            offs = torch.minimum((u[rank] * nb).long(), nb - 1)
            parts.append(order[starts[batch].unsqueeze(1) + offs])
        neighbors = _dedupe_rows(torch.cat(parts, 1))
        if global_ids is not None:
            is_global = torch.zeros(n, dtype=torch.bool, device=dev)
            is_global[global_ids] = True
            neighbors = neighbors.masked_fill(is_global[neighbors.clamp(min=0)], -1)  # counted once, below
        return BigBirdTopology(pos, batch, neighbors, global_ids, global_keys, global_rows)

    def forward(self, q, k, v, topology: BigBirdTopology, pos_embed, codes, dropout_p: float = 0.0,
                layer: int = 0):
        scale = 1.0 / math.sqrt(q.shape[-1])
        q2, k2 = pos_embed.apply(q, k, codes[0])
        t = topology.transposes
        part = neighborhood_attention(q2, k2, v, topology.neighbors, scale, dropout_p, self.chunk_elements, t[0])
        if topology.global_ids is None:
            return normalize_partial(part).to(q.dtype)
        g = topology.global_ids
        # every query attends to the global tokens of its sample ...
        part = merge_partials(part, neighborhood_attention(q2, k2[g], v[g], topology.global_keys, scale, dropout_p,
                                                           self.chunk_elements, t[1]))
        z = normalize_partial(part)
        # ... and the global tokens attend to every token of their sample
        zg = normalize_partial(neighborhood_attention(q2[g], k2, v, topology.global_rows, scale, dropout_p,
                                                      self.chunk_elements, t[2]))
        return z.index_copy(0, g, zg).to(q.dtype)
