"""The gather-GEMM-scatter sparse convolution as one autograd Function.

For every kernel offset ``k`` with pairs ``(in_rows, out_rows)``::

    out[out_rows] += features[in_rows] @ weight[k]

Backward reuses the same map: the input gradient is the same loop with ``weight[k].T`` and the
roles of in/out swapped, the weight gradient is ``features[in_rows].T @ grad[out_rows]``. Only the
input features and the weight are saved, so memory is linear in the number of voxels, and no
gathered ``[pairs, C]`` matrix outlives one offset.
"""
from __future__ import annotations

import torch

from .kernel_map import KernelMap


def apply_kernel_map(features: torch.Tensor, weight: torch.Tensor, kmap: KernelMap, transposed: bool = False) -> torch.Tensor:
    """``[n_out, C_out]`` = the sparse conv of ``features [n_in, C_in]`` with ``weight [K, C_in, C_out]``.

    ``transposed=True`` runs the map backwards (outputs at the map's input sites): the transposed
    conv used by ``SparseInverseConv3d`` and by the input gradient.
    """
    n_out = kmap.n_in if transposed else kmap.n_out
    c_out = weight.shape[2]
    if kmap.identity_offset is not None:
        out = features.mm(weight[kmap.identity_offset])
    else:
        out = features.new_zeros((n_out, c_out))
    for k in range(kmap.kernel_volume):
        a, b = kmap.ptr[k], kmap.ptr[k + 1]
        if a == b:
            continue
        src, dst = kmap.in_idx[a:b], kmap.out_idx[a:b]
        if transposed:
            src, dst = dst, src
        out.index_add_(0, dst, features.index_select(0, src).mm(weight[k]))
    return out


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
        if ctx.needs_input_grad[0]:
            grad_x = apply_kernel_map(grad_out, weight.transpose(1, 2), ctx.kmap, not ctx.transposed)
        if ctx.needs_input_grad[1]:
            grad_w = kernel_map_weight_grad(features, grad_out, ctx.kmap, ctx.transposed)
        return grad_x, grad_w, None, None


def sparse_conv(features: torch.Tensor, weight: torch.Tensor, kmap: KernelMap, transposed: bool = False) -> torch.Tensor:
    """Differentiable sparse conv of ``features`` through ``kmap`` (see :func:`apply_kernel_map`)."""
    if features.shape[1] != weight.shape[1]:
        raise ValueError(f"features have {features.shape[1]} channels but the weight expects {weight.shape[1]}")
    if features.shape[0] != (kmap.n_out if transposed else kmap.n_in):
        raise ValueError(f"features have {features.shape[0]} rows but the kernel map expects "
                         f"{kmap.n_out if transposed else kmap.n_in}")
    return SparseConvFunction.apply(features, weight, kmap, transposed)
