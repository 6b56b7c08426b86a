"""Sites given in any row order run through the kernel map of the same sites sorted.

A sparse conv gathers neighbour rows. When the rows are sorted by (batch, x, y, z), the neighbours of
a chunk of sites are close together in memory, and the neighbour search walks sorted keys; in random
row order every gather misses cache and the search needs extra indirections (on CPU, a SubMConv3d on
100k voxels in random order took about twice as long). So a map of unsorted sites is built on the
sites sorted, and a conv through it permutes the features into that order, runs, and permutes the
result back: two row gathers instead of a slower conv. The caller sees rows in its own order.
A network does better still by sorting once at its entry (:func:`sorted_rows`) and restoring the
caller's order once at its exit (:func:`caller_rows`).
"""
from __future__ import annotations

from typing import Optional, Tuple

import torch

from .coords import coord_keys


class RowOrder:
    """A permutation of ``N`` rows: ``order[s]`` is the caller row at sorted position ``s`` and
    ``rank[r]`` the sorted position of caller row ``r`` (both int64 ``[N]``)."""

    def __init__(self, order: torch.Tensor):
        self.order = order
        self.rank = torch.empty_like(order).scatter_(0, order, torch.arange(order.numel(), device=order.device))

    def to_sorted(self, rows: torch.Tensor) -> torch.Tensor:
        """Rows ``[N, ...]`` in caller order -> sorted order (differentiable)."""
        return _PermuteRows.apply(rows, self.order, self.rank)

    def to_caller(self, rows: torch.Tensor) -> torch.Tensor:
        """Rows ``[N, ...]`` in sorted order -> caller order (differentiable)."""
        return _PermuteRows.apply(rows, self.rank, self.order)

    def caller_index(self, sorted_index: torch.Tensor) -> torch.Tensor:
        """Sorted-position indices (any shape, -1 = none) -> caller rows (-1 kept)."""
        padded = torch.cat([self.order, self.order.new_full((1,), -1)])
        index = sorted_index.long()
        flat = torch.where(index < 0, self.order.numel(), index).reshape(-1)
        return padded.index_select(0, flat).view(index.shape)


def sort_keys(coords: torch.Tensor) -> Tuple[torch.Tensor, Optional[RowOrder]]:
    """``(keys, order)``: the packed keys (``coord_keys``) of ``coords [N, 4]`` in ascending order,
    and the :class:`RowOrder` that sorts the rows by (batch, x, y, z) (None if they are sorted)."""
    keys = coord_keys(coords)
    if coords.shape[0] < 2 or bool((keys[1:] > keys[:-1]).all()):
        return keys, None
    keys, order = torch.sort(keys)
    return keys, RowOrder(order)


class _PermuteRows(torch.autograd.Function):
    """``rows[take]`` whose backward is the gather by the inverse permutation (no scatter)."""

    @staticmethod
    def forward(ctx, rows, take, inverse):
        ctx.save_for_backward(inverse)
        return rows.index_select(0, take)

    @staticmethod
    def backward(ctx, grad):
        inverse, = ctx.saved_tensors
        return grad.index_select(0, inverse), None, None


class ReorderedMap:
    """The kernel map of sites in caller row order, held as the map ``inner`` of the same sites sorted.

    ``in_order`` / ``out_order``: the :class:`RowOrder` of the input / output sites (None where that
    side is sorted already). The pair lists (``in_idx``, ``out_idx``, ``ptr``, :meth:`pairs`) and
    :meth:`out_table` are in caller rows, like any kernel map's; the convs run through ``inner``
    (see :func:`~lidar3d.sparse.conv_function.sparse_conv`).
    """

    def __init__(self, inner, in_order: Optional[RowOrder], out_order: Optional[RowOrder]):
        self.inner = inner
        self.in_order = in_order
        self.out_order = out_order
        self.n_in, self.n_out = inner.n_in, inner.n_out
        self.kernel_volume = inner.kernel_volume
        self.identity_offset = inner.identity_offset
        self._caller = None
        self.table = None

    def __repr__(self) -> str:
        return f"ReorderedMap({self.inner!r})"

    def orders(self, transposed: bool) -> Tuple[Optional[RowOrder], Optional[RowOrder]]:
        """``(source order, destination order)`` of data flowing in->out (out->in when ``transposed``)."""
        return (self.out_order, self.in_order) if transposed else (self.in_order, self.out_order)

    def _caller_pairs(self):
        if self._caller is None:
            in_idx, out_idx = self.inner.in_idx, self.inner.out_idx
            if self.in_order is not None:
                in_idx = self.in_order.order.index_select(0, in_idx)
            if self.out_order is not None:
                out_idx = self.out_order.order.index_select(0, out_idx)
            self._caller = (in_idx, out_idx)
        return self._caller

    in_idx = property(lambda self: self._caller_pairs()[0])
    out_idx = property(lambda self: self._caller_pairs()[1])
    ptr = property(lambda self: self.inner.ptr)

    def pairs(self, k: int) -> Tuple[torch.Tensor, torch.Tensor]:
        """``(in_rows, out_rows)`` of offset ``k`` in caller rows (identity offset: empty)."""
        a, b = self.ptr[k], self.ptr[k + 1]
        return self.in_idx[a:b], self.out_idx[a:b]

    def num_pairs(self) -> int:
        return self.inner.num_pairs()

    def out_table(self) -> torch.Tensor:
        """int64 ``[n_out, K]`` in caller rows: input row feeding each output at each offset, -1 where none."""
        if self.table is None:
            table = self.inner.out_table()
            if self.out_order is not None:
                table = table.index_select(0, self.out_order.rank)
            if self.in_order is not None:
                table = self.in_order.caller_index(table)
            self.table = table
        return self.table


def sorted_rows(x):
    """``(x_sorted, order)``: the SparseTensor ``x`` with rows sorted by (batch, x, y, z), and the
    :class:`RowOrder` that undoes it (``x`` itself and None when already sorted). A network that
    sorts once at its entry and calls :func:`caller_rows` at its exit permutes the rows twice per
    forward instead of twice per conv on the unsorted sites."""
    from .sparse_tensor import SparseTensor

    _, order = sort_keys(x.coords)
    if order is None:
        return x, None
    # a fresh map cache for the new row order, sharing x's map state (indice keys, build counts)
    return SparseTensor(order.to_sorted(x.features), x.coords.index_select(0, order.order), x.stride,
                        x.cache.child(), x.batch_size, x.spatial_shape), order


def caller_rows(out, x, order: Optional[RowOrder]):
    """``out`` (on the sorted sites of :func:`sorted_rows`) back on ``x``'s rows, in ``x``'s order."""
    from .sparse_tensor import SparseTensor

    if order is None:
        return out
    return SparseTensor(order.to_caller(out.features), x.coords, out.stride, x.cache, x.batch_size, x.spatial_shape)
