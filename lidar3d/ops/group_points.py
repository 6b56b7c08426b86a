"""Grouping: gather the features of each query's neighbour list."""
from __future__ import annotations

import torch


def group_points(feats: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``[M, k, C]`` rows of ``feats [N, C]`` at ``idx [M, k]``; entries with idx -1 are zeros."""
    if feats.dim() != 2:
        raise ValueError(f"feats must be [N, C], got shape {tuple(feats.shape)}")
    if idx.numel() and int(idx.max()) >= feats.shape[0]:
        raise ValueError(f"idx refers to row {int(idx.max())} but feats has {feats.shape[0]} rows")
    out = feats[idx.clamp_min(0)]
    return torch.where((idx >= 0)[..., None], out, torch.zeros_like(out))
