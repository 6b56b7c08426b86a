"""Batch helpers: how many samples a batch holds, default batch ids, contiguous per-sample ranges.

A collated batch states its size (``batch['batch_size']``, set by ``collate``); code that only has
batch ids infers it with :func:`infer_batch_size` (the largest id + 1; 0 for no rows) and
:func:`batch_size_of` reads it from a batch dict (a batch holds at least one sample).
"""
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


def infer_batch_size(batch_ids: torch.Tensor, batch_size: Optional[int] = None) -> int:
    """``batch_size`` when given, else the largest batch id + 1 (0 when there are no rows)."""
    if batch_size is not None:
        return int(batch_size)
    return int(batch_ids.max().item()) + 1 if batch_ids.numel() else 0


def batch_size_of(batch: dict) -> int:
    """The number of samples of a collated batch dict: ``batch['batch_size']``, or inferred from the
    points' batch column for a hand-made dict (at least 1: a batch of one empty scan is one sample)."""
    if "batch_size" in batch:
        return int(batch["batch_size"])
    return max(infer_batch_size(batch["points"][:, 0]), 1)
