"""Sparse pooling: local max/average over a strided kernel, unpooling back, per-sample global pooling.

Local pooling uses the same output sites and cached map as ``SparseConv3d`` with the same
geometry (default 2x2x2, stride 2) and reduces over the *active* inputs of each output site (empty
voxels do not count as zeros). ``SparseUnpool3d`` copies each coarse feature back to the fine sites
of the pooling stored under its ``indice_key`` (a fine site read by several coarse sites gets
their mean).
"""
from __future__ import annotations

from typing import Optional

import torch
from torch import nn

from ..ops.scatter import scatter_mean
from .conv import strided_conv_sites
from .coords import IntOr3, triple
from .sparse_tensor import SparseTensor


class _SparsePool3d(nn.Module):
    reduce = "mean"

    def __init__(self, kernel_size: IntOr3 = 2, stride: Optional[IntOr3] = None, padding: IntOr3 = 0,
                 dilation: IntOr3 = 1, indice_key: Optional[str] = None):
        super().__init__()
        self.kernel_size = triple(kernel_size, "kernel_size")
        self.stride = triple(stride if stride is not None else kernel_size, "stride")
        self.padding = triple(padding, "padding")
        self.dilation = triple(dilation, "dilation")
        self.indice_key = indice_key

    def forward(self, x: SparseTensor) -> SparseTensor:
        out_coords, kmap, child, shape = strided_conv_sites(x, self.kernel_size, self.stride, self.padding,
                                                            self.dilation)
        if self.indice_key is not None:
            x.cache.shared.indice_keys[self.indice_key] = (x, kmap)
        src = x.features.index_select(0, kmap.in_idx)
        if self.reduce == "max":
            C = src.shape[1]
            feats = src.new_zeros((kmap.n_out, C)).scatter_reduce(
                0, kmap.out_idx[:, None].expand(-1, C), src, reduce="amax", include_self=False)
        else:
            feats = scatter_mean(src, kmap.out_idx, kmap.n_out)
        stride = tuple(a * b for a, b in zip(x.stride, self.stride))
        return SparseTensor(feats, out_coords, stride, child, x.batch_size, shape)


class SparseMaxPool3d(_SparsePool3d):
    """Max over the active voxels of each (default 2x2x2, stride 2) window."""
    reduce = "max"


class SparseAvgPool3d(_SparsePool3d):
    """Mean over the active voxels of each (default 2x2x2, stride 2) window."""
    reduce = "mean"


class SparseUnpool3d(nn.Module):
    """Inverse of the pooling (or strided conv) stored under ``indice_key``: back to its input sites."""

    def __init__(self, indice_key: str):
        super().__init__()
        self.indice_key = indice_key

    def forward(self, x: SparseTensor) -> SparseTensor:
        record = x.cache.shared.indice_keys.get(self.indice_key)
        if record is None:
            raise KeyError(f"SparseUnpool3d: nothing stored under indice_key={self.indice_key!r}")
        source, kmap = record
        if kmap.n_out != x.num_voxels:
            raise ValueError(f"SparseUnpool3d({self.indice_key!r}): input has {x.num_voxels} voxels, "
                             f"the stored pooling produced {kmap.n_out}")
        feats = scatter_mean(x.features.index_select(0, kmap.out_idx), kmap.in_idx, kmap.n_in)
        return SparseTensor(feats, source.coords, source.stride, source.cache, source.batch_size,
                            source.spatial_shape)


def global_pool(x: SparseTensor, reduce: str = "mean") -> torch.Tensor:
    """``[B, C]`` mean or max of each sample's voxel features (0 for a sample without voxels)."""
    b = x.coords[:, 0].long()
    B, C = x.batch_size, x.features.shape[1]
    if reduce == "mean":
        return scatter_mean(x.features, b, B)
    if reduce == "max":
        return x.features.new_zeros((B, C)).scatter_reduce(0, b[:, None].expand(-1, C), x.features,
                                                           reduce="amax", include_self=False)
    raise ValueError(f"global_pool reduce must be 'mean' or 'max', got {reduce!r}")


class SparseGlobalAvgPool(nn.Module):
    """SparseTensor -> ``[B, C]`` per-sample mean."""

    def forward(self, x: SparseTensor) -> torch.Tensor:
        return global_pool(x, "mean")


class SparseGlobalMaxPool(nn.Module):
    """SparseTensor -> ``[B, C]`` per-sample max."""

    def forward(self, x: SparseTensor) -> torch.Tensor:
        return global_pool(x, "max")
