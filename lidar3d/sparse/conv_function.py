"""The gather-GEMM-scatter sparse convolution as one autograd Function.

For every kernel offset ``k`` with pairs ``(in_rows, out_rows)``::

    out[out_rows] += features[in_rows] @ weight[k]

Destination rows are processed in chunks of at most ~``CHUNK_PAIRS`` pairs: for
every offset, the pairs whose destination falls in the chunk (a contiguous range, since pairs are
kept sorted by destination within each offset) are gathered and multiplied into one reused
buffer, and one ``F.embedding_bag(mode='sum')`` over a precomputed destination-
sorted order adds the buffer rows into the chunk's output rows. No scatter (``index_add_`` was
about 4x slower on CPU for the reduction) and no full-size partial outputs; it runs unchanged on CUDA.
The submanifold centre offset (identity pairs) is one dense matmul. After a map's first conv
(from its first, for kernels of more than ``EAGER_TILE_MIN_OFFSETS`` offsets), convs of at most
``TILE_MAX_CHANNELS`` channels (on CUDA, or on more than one CPU thread) run its tiled layout,
where a chunk's per-offset GEMMs are one ``bmm`` over equal row tiles (see ``ChunkLayout.tiled``).

Backward reuses the same map: the input gradient is the same computation with ``weight[k].T``
and in/out swapped; the weight gradient is ``features[in_rows].T @ grad[out_rows]`` per offset.
Only the input features and the weight are saved, so memory is linear in the number of voxels,
and the reused scratch buffers are bounded by ``BUFFER_ELEMENTS``.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from .kernel_map import KernelMap
from .row_order import ReorderedMap

#: Pairs per destination chunk, the same for every conv, so that all the convs through one map
#: share one chunk layout (built once per map and direction). A budget in pairs rather than in
#: buffer bytes keeps the per-offset GEMMs of wide convs long (about 2.4k rows each): against a
#: budget of 2**21 / C pairs, MinkUNet18 ran 0.87x (eval) and 0.74-0.86x (train step) at 5 cm
#: and 0.80x (train) at 2 cm / 125k voxels (2 CPU threads). Single convs of 32-256 channels
#: measured best or within noise at 2**16 over 2**14..2**19 pairs.
CHUNK_PAIRS = 1 << 16

#: Elements of one chunk buffer at most (64 MiB of float32): convs wider than
#: ``BUFFER_ELEMENTS / CHUNK_PAIRS`` = 256 channels take proportionally fewer pairs per chunk.
BUFFER_ELEMENTS = 1 << 24

#: Rows per tile of a tiled chunk layout, and the widest conv (max of C_in, C_out) that uses one.
#: Tiled, a chunk's 26 per-offset GEMMs are one ``bmm`` (2 threads, 21 k-117 k voxels x 32-64
#: channels: 5-9 % faster); wider convs have GEMMs large enough already, and their per-tile weight
#: copies grow as C^2. On one CPU thread the small GEMMs measured as fast or faster (21 k x 64:
#: 22.2 vs 24.5 ms), so there nothing is tiled. The weight gradient of a tiled chunk is one ``bmm``
#: over the tiles (padding rows zeroed) and one ``index_add_`` per offset.
TILE_ROWS = 256
TILE_MAX_CHANNELS = 64

_workspace = {}


def chunk_pairs(c_in: int, c_out: int) -> int:
    """Pairs per destination chunk of a ``c_in -> c_out`` conv (see ``CHUNK_PAIRS``)."""
    return max(256, min(CHUNK_PAIRS, BUFFER_ELEMENTS // max(1, c_in, c_out)))


def tile_rows(c_in: int, c_out: int, device: torch.device):
    """Rows per tile of a ``c_in -> c_out`` conv's chunk layout, or None for untiled (see ``TILE_ROWS``)."""
    if max(c_in, c_out) <= TILE_MAX_CHANNELS and (device.type != "cpu" or torch.get_num_threads() > 1):
        return TILE_ROWS
    return None


def _buffer(like: torch.Tensor, role: str, rows: int, cols: int) -> torch.Tensor:
    """A reused ``[rows, cols]`` scratch buffer. Fresh large CPU allocations are mmapped and
    page-faulted on every call (tens of ms per conv), so one buffer per (device, dtype, role) is
    kept and grown; it only lives inside one conv call (never saved for backward)."""
    key = (like.device, like.dtype, role)
    need = rows * cols
    buf = _workspace.get(key)
    if buf is None or buf.numel() < need:
        buf = like.new_empty(max(need, 1))
        _workspace[key] = buf
    return buf[:need].view(rows, cols)


def apply_kernel_map(features: torch.Tensor, weight: torch.Tensor, kmap: KernelMap, transposed: bool = False,
                     grad_weight_from: torch.Tensor = None):
    """``[n_out, C_out]`` = the sparse conv of ``features [n_in, C_in]`` with ``weight [K, C_in, C_out]``.

    ``transposed=True`` runs the map backwards (outputs at the map's input sites): the transposed
    conv used by ``SparseInverseConv3d`` and by the input gradient. In the backward pass
    (``features`` = output gradient, ``weight`` = layer weight transposed per offset) pass the layer
    input as ``grad_weight_from`` to also get the layer's weight gradient ``[K, C_in, C_out]`` from
    the same gathered rows; the result is then ``(grad_input, grad_weight)``.
    """
    c_in, c_out = weight.shape[1], weight.shape[2]
    n_dst = kmap.n_in if transposed else kmap.n_out
    grad_w = None
    if grad_weight_from is not None:
        # weight [K, C_a, C_b] here is the layer weight transposed; its gradient is [K, C_b, C_a]
        grad_w = features.new_zeros((weight.shape[0], c_out, c_in))
    identity = None
    if kmap.identity_offset is not None:
        # submanifold centre: each chunk's output rows start as features[r0:r1] @ weight[centre]
        identity = weight[kmap.identity_offset]
        out = features.new_empty((n_dst, c_out))
        if grad_w is not None:
            torch.mm(grad_weight_from.t(), features, out=grad_w[kmap.identity_offset])
    else:
        out = features.new_zeros((n_dst, c_out))
    layout = kmap.conv_layout(transposed, chunk_pairs(c_in, c_out), tile_rows(c_in, c_out, features.device))
    src = layout.src
    dst = layout.dst if grad_w is not None else None
    weights = weight.unbind(0)
    for c, (r0, r1, p0, rows, segments, order, offsets, tile_k) in enumerate(layout.chunks):
        if rows == 0:
            if identity is not None:
                torch.mm(features[r0:r1], identity, out=out[r0:r1])
            continue
        products = _buffer(features, "products", rows, c_out)
        if grad_w is None or tile_k is not None:
            # one gather for the whole chunk (its source rows are one slice of the layout)
            gathered = torch.index_select(features, 0, src[p0:p0 + rows], out=_buffer(features, "gathered", rows, c_in))
            if tile_k is not None:
                torch.bmm(gathered.view(-1, layout.tile, c_in), weight.index_select(0, tile_k),
                          out=products.view(-1, layout.tile, c_out))
            else:
                for k, s, e in segments:
                    torch.mm(gathered[s:e], weights[k], out=products[s:e])
            if grad_w is not None:
                # weight gradient per tile, padding rows zeroed first so that they add nothing
                gathered.index_fill_(0, layout.pads[c], 0)
                rows_from = torch.index_select(grad_weight_from, 0, dst[p0:p0 + rows],
                                               out=_buffer(grad_weight_from, "weight_rows", rows, c_out))
                grad_w.index_add_(0, tile_k, torch.bmm(rows_from.view(-1, layout.tile, c_out).transpose(1, 2),
                                                       gathered.view(-1, layout.tile, c_in)))
        else:
            # per offset, so the gathered rows are still in cache for the weight-gradient GEMM
            for k, s, e in segments:
                gathered = features.index_select(0, src[p0 + s:p0 + e])
                torch.mm(gathered, weights[k], out=products[s:e])
                grad_w[k].addmm_(grad_weight_from.index_select(0, dst[p0 + s:p0 + e]).t(), gathered)
        summed = F.embedding_bag(order, products, offsets, mode="sum")
        if identity is not None:
            torch.addmm(summed, features[r0:r1], identity, out=out[r0:r1])
        else:
            out[r0:r1] += summed
    return out if grad_w is None else (out, grad_w)


def kernel_map_weight_grad(features: torch.Tensor, grad_out: torch.Tensor, kmap: KernelMap,
                           transposed: bool = False) -> torch.Tensor:
    """``[K, C_in, C_out]`` gradient of the weight: per offset ``features[src].T @ grad_out[dst]``."""
    K = kmap.kernel_volume
    grad_w = features.new_zeros((K, features.shape[1], grad_out.shape[1]))
    if kmap.identity_offset is not None:
        torch.mm(features.t(), grad_out, out=grad_w[kmap.identity_offset])
    for k in range(K):
        a, b = kmap.ptr[k], kmap.ptr[k + 1]
        if a == b:
            continue
        src, dst = kmap.in_idx[a:b], kmap.out_idx[a:b]
        if transposed:
            src, dst = dst, src
        torch.mm(features.index_select(0, src).t(), grad_out.index_select(0, dst), out=grad_w[k])
    return grad_w


class SparseConvFunction(torch.autograd.Function):
    """Autograd wrapper of :func:`apply_kernel_map` that saves only ``features`` and ``weight``."""

    @staticmethod
    def forward(ctx, features, weight, kmap, transposed):
        ctx.kmap = kmap
        ctx.transposed = transposed
        ctx.save_for_backward(features, weight)
        return apply_kernel_map(features, weight, kmap, transposed)

    @staticmethod
    def backward(ctx, grad_out):
        features, weight = ctx.saved_tensors
        grad_out = grad_out.contiguous()
        grad_x = grad_w = None
        if ctx.needs_input_grad[0] and ctx.needs_input_grad[1]:
            # one pass: the gathered gradient rows serve both the input and the weight gradient
            grad_x, grad_w = apply_kernel_map(grad_out, weight.transpose(1, 2), ctx.kmap, not ctx.transposed,
                                              grad_weight_from=features)
        elif ctx.needs_input_grad[0]:
            grad_x = apply_kernel_map(grad_out, weight.transpose(1, 2), ctx.kmap, not ctx.transposed)
        elif ctx.needs_input_grad[1]:
            grad_w = kernel_map_weight_grad(features, grad_out, ctx.kmap, ctx.transposed)
        return grad_x, grad_w, None, None


def sparse_conv(features: torch.Tensor, weight: torch.Tensor, kmap: KernelMap, transposed: bool = False) -> torch.Tensor:
    """Differentiable sparse conv of ``features`` through ``kmap`` (see :func:`apply_kernel_map`).

    Runs in the dtype of ``features`` (autocast is switched off inside; the weight is cast). A
    :class:`ReorderedMap` (sites not in sorted order) runs through its sorted map, with the rows
    permuted in and out, so input and output rows stay in the caller's order.
    """
    if features.shape[1] != weight.shape[1]:
        raise ValueError(f"features have {features.shape[1]} channels but the weight expects {weight.shape[1]}")
    if features.shape[0] != (kmap.n_out if transposed else kmap.n_in):
        raise ValueError(f"features have {features.shape[0]} rows but the kernel map expects "
                         f"{kmap.n_out if transposed else kmap.n_in}")
    src_order = dst_order = None
    if isinstance(kmap, ReorderedMap):
        (src_order, dst_order), kmap = kmap.orders(transposed), kmap.inner
    with torch.autocast(features.device.type, enabled=False):
        if src_order is not None:
            features = src_order.to_sorted(features)
        out = SparseConvFunction.apply(features.contiguous(), weight.to(features.dtype), kmap, transposed)
    return dst_order.to_caller(out) if dst_order is not None else out
