"""Segment reductions: mean and max of rows that share an index (e.g. points of one voxel)."""
from __future__ import annotations

from typing import Tuple

import torch


def _check(src: torch.Tensor, index: torch.Tensor, dim_size: int) -> None:
    if src.dim() != 2:
        raise ValueError(f"src must be [N, C], got shape {tuple(src.shape)}")
    if index.shape != (src.shape[0],):
        raise ValueError(f"index must be [{src.shape[0]}], got shape {tuple(index.shape)}")
    if index.numel() and (int(index.min()) < 0 or int(index.max()) >= dim_size):
        raise ValueError(f"index values must lie in [0, {dim_size}), got [{int(index.min())}, {int(index.max())}]")


def scatter_sum(src: torch.Tensor, index: torch.Tensor, dim_size: int) -> torch.Tensor:
    """``[dim_size, C]``: sum of the rows of ``src [N, C]`` with each ``index [N]`` value."""
    _check(src, index, dim_size)
    return src.new_zeros((dim_size, src.shape[1])).index_add_(0, index, src)


def scatter_mean(src: torch.Tensor, index: torch.Tensor, dim_size: int) -> torch.Tensor:
    """``[dim_size, C]``: mean of the rows of ``src [N, C]`` per index value; 0 for empty groups."""
    total = scatter_sum(src, index, dim_size)
    count = torch.bincount(index, minlength=dim_size).clamp_min(1).to(src.dtype)
    return total / count[:, None]


def scatter_max(src: torch.Tensor, index: torch.Tensor, dim_size: int) -> Tuple[torch.Tensor, torch.Tensor]:
    """Per index value, the channel-wise max of ``src [N, C]`` and the (lowest) row attaining it.

    Returns ``(values [dim_size, C], argmax int64 [dim_size, C])``; empty groups give 0 and -1.
    Differentiable in ``values`` (gradient goes to the max rows).
    """
    _check(src, index, dim_size)
    C = src.shape[1]
    idx = index[:, None].expand(-1, C)
    values = src.new_zeros((dim_size, C)).scatter_reduce(0, idx, src, reduce="amax", include_self=False)
    n = src.shape[0]
    rows = torch.arange(n, device=src.device)[:, None].expand(-1, C)
    is_max = src == values[index]
    cand = torch.where(is_max, rows, torch.full_like(rows, n))
    argmax = torch.full((dim_size, C), n, dtype=torch.long, device=src.device).scatter_reduce(
        0, idx, cand, reduce="amin", include_self=True)
    argmax = torch.where(argmax == n, torch.full_like(argmax, -1), argmax)
    return values, argmax
