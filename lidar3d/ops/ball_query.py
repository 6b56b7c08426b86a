"""Ball query (PointNet++): the first k reference points within a radius, per batch sample."""
from __future__ import annotations

from typing import Optional

import torch

from .batching import batch_or_zeros, group_by_batch, num_batches
from .knn import CHUNK_ELEMENTS, _check_xyz, squared_distances


def ball_query(query: torch.Tensor, ref: torch.Tensor, radius: float, k: int,
               query_batch: Optional[torch.Tensor] = None, ref_batch: Optional[torch.Tensor] = None) -> torch.Tensor:
    """int64 ``[M, k]``: the lowest-row ``ref`` points with ``|ref - query|^2 < radius^2`` (same batch).

    Follows the PointNet++ convention: rows are in increasing ref order, slots beyond the number
    found repeat the first one found, and a query with no ref inside the ball gets all -1.
    """
    _check_xyz(query, "query")
    _check_xyz(ref, "ref")
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    device = query.device
    M, N = query.shape[0], ref.shape[0]
    qb = batch_or_zeros(query_batch, M, device)
    rb = batch_or_zeros(ref_batch, N, device)
    out = torch.full((M, k), -1, dtype=torch.long, device=device)
    B = num_batches(qb, rb)
    q_order, q_starts = group_by_batch(qb, B)
    r_order, r_starts = group_by_batch(rb, B)
    r2 = float(radius) ** 2
    ref = ref.to(query.dtype)
    for b in range(B):
        q_rows = q_order[q_starts[b]:q_starts[b + 1]]
        r_rows = r_order[r_starts[b]:r_starts[b + 1]]   # stable sort keeps ref rows increasing
        nr = r_rows.numel()
        if q_rows.numel() == 0 or nr == 0:
            continue
        kk = min(k, nr)
        r_xyz = ref[r_rows]
        rank = torch.arange(nr, device=device)
        step = max(1, CHUNK_ELEMENTS // max(1, 3 * nr))
        for s in range(0, q_rows.numel(), step):
            rows = q_rows[s:s + step]
            inside = squared_distances(query[rows], r_xyz) < r2
            first = torch.topk(torch.where(inside, rank, nr), kk, dim=1, largest=False, sorted=True).values
            found = first < nr
            sel = r_rows[first.clamp_max(nr - 1)]
            head = torch.where(found[:, :1], sel[:, :1], torch.full_like(sel[:, :1], -1))
            res = torch.where(found, sel, head)
            out[rows, :kk] = res
            if kk < k:
                out[rows, kk:] = head
    return out
