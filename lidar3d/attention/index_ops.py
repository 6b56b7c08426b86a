"""Gather-only index operations: every backward is a gather through a transposed table, never a scatter.

``index_add``/``scatter_add`` on CPU run an order of magnitude slower than ``index_select`` of the same
size (and on CUDA they are atomics, hence non-deterministic). Attention neighbourhoods, coarsening and
interpolation maps are fixed for a whole block, so their transposes are built once (a sort) and every
adjoint -- dK and dV of neighbourhood attention, the gradient of coarsening and of interpolation --
becomes a gather.

A *table* is Long ``[R, K]`` with ``-1`` padding: row ``r`` reads rows ``table[r]`` of some ``[M, ...]``
tensor. Its transpose is Long ``[M, Kt]`` holding, for each of the M rows, the flat positions
``r * K + k`` where it is read (``-1`` padding).
"""
from __future__ import annotations

import torch


def transpose_table(table: torch.Tensor, num_rows: int) -> torch.Tensor:
    """Transpose of ``table [R, K]`` (values in ``[-1, num_rows)``): Long ``[num_rows, Kt]`` flat positions."""
    flat = table.reshape(-1)
    pos = (flat >= 0).nonzero(as_tuple=True)[0]
    dst = flat[pos]
    dst_sorted, order = torch.sort(dst, stable=True)
    pos = pos[order]
    counts = torch.bincount(dst_sorted, minlength=num_rows)
    width = int(counts.max()) if counts.numel() and dst_sorted.numel() else 1
    starts = torch.cumsum(counts, 0) - counts
    slot = torch.arange(dst_sorted.numel(), device=table.device) - starts[dst_sorted]
    out = torch.full((num_rows, max(width, 1)), -1, dtype=torch.long, device=table.device)
    out[dst_sorted, slot] = pos
    return out


def _gather_sum(src: torch.Tensor, table_t: torch.Tensor, weight: torch.Tensor = None) -> torch.Tensor:
    """``out[m] = sum_e w[e] src[e]`` over the flat positions ``e`` in ``table_t[m]`` (``src [R*K, ...]``)."""
    valid = table_t >= 0
    g = src.index_select(0, table_t.clamp(min=0).reshape(-1)).view(table_t.shape + src.shape[1:])
    w = valid.to(src.dtype) if weight is None else torch.where(valid, weight[table_t.clamp(min=0)], 0.0)
    return (g * w.reshape(w.shape + (1,) * (src.dim() - 1))).sum(1)


class _GatherMean(torch.autograd.Function):
    """``out[r] = mean_k x[table[r, k]]`` over the valid entries of row r."""

    @staticmethod
    def forward(ctx, x, table, table_t):
        valid = table >= 0
        cnt = valid.sum(1).clamp(min=1)
        w = (valid.to(x.dtype) / cnt.unsqueeze(1).to(x.dtype))                          # [R, K]
        g = x.index_select(0, table.clamp(min=0).reshape(-1)).view(table.shape + x.shape[1:])
        ctx.save_for_backward(w, table_t)
        ctx.rest = x.shape[1:]
        return (g * w.reshape(w.shape + (1,) * (x.dim() - 1))).sum(1)

    @staticmethod
    def backward(ctx, grad):
        w, table_t = ctx.saved_tensors
        k = w.shape[1]
        # flat position e = r * K + k contributes w[r, k] * grad[r] to the row it read
        src = grad.repeat_interleave(k, dim=0) if grad.shape[0] else grad.new_zeros((0,) + grad.shape[1:])
        return _gather_sum(src, table_t, w.reshape(-1)), None, None


class _GatherRows(torch.autograd.Function):
    """``out[i] = x[index[i]]`` (zeros where ``index[i] = -1``); backward sums through ``index_t``."""

    @staticmethod
    def forward(ctx, x, index, index_t):
        out = x.index_select(0, index.clamp(min=0))
        out = out * (index >= 0).to(x.dtype).reshape((-1,) + (1,) * (x.dim() - 1))
        ctx.save_for_backward(index_t)
        return out

    @staticmethod
    def backward(ctx, grad):
        (index_t,) = ctx.saved_tensors
        return _gather_sum(grad, index_t), None, None


def gather_mean(x: torch.Tensor, table: torch.Tensor, table_t: torch.Tensor) -> torch.Tensor:
    """Mean of ``x [M, ...]`` over each row of ``table [R, K]`` -> ``[R, ...]``; ``table_t`` its transpose."""
    return _GatherMean.apply(x, table, table_t)


def gather_rows(x: torch.Tensor, index: torch.Tensor, index_t: torch.Tensor) -> torch.Tensor:
    """``x[index]`` with zero rows for ``-1``; ``index_t = transpose_table(index[:, None], len(x))``."""
    return _GatherRows.apply(x, index, index_t)
