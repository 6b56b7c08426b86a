"""Helpers to run a point op per batch sample: default batch ids and contiguous per-sample ranges."""
from __future__ import annotations

from typing import List, Optional, Tuple

import torch


def batch_or_zeros(batch: Optional[torch.Tensor], n: int, device) -> torch.Tensor:
    """``batch`` as int64 ``[n]``, or all zeros when None (one sample)."""
    if batch is None:
        return torch.zeros(n, dtype=torch.long, device=device)
    if batch.shape != (n,):
        raise ValueError(f"batch ids must have shape ({n},), got {tuple(batch.shape)}")
    return batch.long()


def group_by_batch(batch: torch.Tensor, num_batches: int) -> Tuple[torch.Tensor, List[int]]:
    """A stable order that groups rows by batch id, and the per-batch start offsets (``num_batches + 1``)."""
    order = torch.argsort(batch, stable=True)
    counts = torch.bincount(batch, minlength=num_batches)
    starts = [0] + torch.cumsum(counts, 0).tolist()
    return order, starts


def num_batches(*batches: torch.Tensor) -> int:
    top = [int(b.max().item()) + 1 for b in batches if b.numel()]
    return max(top) if top else 0
