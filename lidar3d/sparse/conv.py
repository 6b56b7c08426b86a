"""Sparse 3D convolutions with spconv-style names and arguments.

* ``SubMConv3d``: output sites = input sites (odd kernel, any dilation); offsets centred, -r..r.
* ``SparseConv3d``: output site ``o`` reads inputs ``o * stride - padding + k * dilation``
  (``k in [0, kernel_size)``) exactly like ``F.conv3d``; the output sites are the ``o >= 0`` (and
  inside the dense output extent when the input knows its ``spatial_shape``) that read at least
  one active input. ``kernel_size=2, stride=2`` gives the sites of ``downsample_coords``.
* ``SparseInverseConv3d``: the transposed conv through the map a ``SparseConv3d`` stored under
  the same ``indice_key``; its output sites are that conv's input sites.

Weights are ``[K, C_in, C_out]`` with offsets ordered lexicographically over (kx, ky, kz), i.e.
``F.conv3d`` weight ``w[c_out, c_in, ix, iy, iz] == weight[(ix * ky + iy) * kz + iz, c_in, c_out]`` on
a dense grid laid out ``[B, C, X, Y, Z]``. Kernel maps live in the input's shared cache, so every
(coordinate set, kernel, stride, dilation) is searched once per network forward.
"""
from __future__ import annotations

import math
from typing import Optional

import torch
from torch import nn

from .conv_function import sparse_conv
from .coords import IntOr3, triple
from .kernel_map import build_strided_map, conv_output_shape
from .sparse_tensor import SparseTensor


class _SparseConvBase(nn.Module):
    """Holds ``weight [K, C_in, C_out]`` and optional ``bias [C_out]``; subclasses pick the kernel map."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: IntOr3, stride: IntOr3 = 1,
                 padding: IntOr3 = 0, dilation: IntOr3 = 1, bias: bool = False, indice_key: Optional[str] = None):
        super().__init__()
        if in_channels < 1 or out_channels < 1:
            raise ValueError(f"channels must be positive, got in={in_channels} out={out_channels}")
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.kernel_size = triple(kernel_size, "kernel_size")
        self.stride = triple(stride, "stride")
        self.padding = triple(padding, "padding")
        self.dilation = triple(dilation, "dilation")
        self.indice_key = indice_key
        volume = self.kernel_size[0] * self.kernel_size[1] * self.kernel_size[2]
        self.weight = nn.Parameter(torch.empty(volume, in_channels, out_channels))
        self.bias = nn.Parameter(torch.empty(out_channels)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        # same bounds as nn.Conv3d's default init: U(-1/sqrt(fan_in), 1/sqrt(fan_in))
        bound = 1.0 / math.sqrt(self.weight.shape[0] * self.in_channels)
        nn.init.uniform_(self.weight, -bound, bound)
        if self.bias is not None:
            nn.init.uniform_(self.bias, -bound, bound)

    def extra_repr(self) -> str:
        return (f"{self.in_channels}, {self.out_channels}, kernel_size={self.kernel_size}, stride={self.stride}, "
                f"padding={self.padding}, dilation={self.dilation}, bias={self.bias is not None}, "
                f"indice_key={self.indice_key!r}")

    def _check(self, x: SparseTensor) -> None:
        if not isinstance(x, SparseTensor):
            raise TypeError(f"{type(self).__name__} expects a SparseTensor, got {type(x).__name__}")
        if x.features.shape[1] != self.in_channels:
            raise ValueError(f"{type(self).__name__} expects {self.in_channels} input channels, "
                             f"got {x.features.shape[1]}")

    def _finish(self, out: torch.Tensor) -> torch.Tensor:
        return out + self.bias if self.bias is not None else out


class SubMConv3d(_SparseConvBase):
    """Submanifold conv: outputs only at the active input sites (``stride``/``padding`` must stay default)."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: IntOr3 = 3, stride: IntOr3 = 1,
                 padding: IntOr3 = 0, dilation: IntOr3 = 1, bias: bool = False, indice_key: Optional[str] = None):
        super().__init__(in_channels, out_channels, kernel_size, stride, padding, dilation, bias, indice_key)
        if any(k % 2 == 0 for k in self.kernel_size):
            raise ValueError(f"SubMConv3d needs an odd kernel_size, got {self.kernel_size}")
        if self.stride != (1, 1, 1):
            raise ValueError(f"SubMConv3d keeps the input sites; stride must be 1, got {self.stride}")

    def forward(self, x: SparseTensor) -> SparseTensor:
        self._check(x)
        kmap = x.submanifold_map(self.kernel_size, self.dilation)
        return x.replace_feature(self._finish(sparse_conv(x.features, self.weight, kmap)))


class SparseConv3d(_SparseConvBase):
    """Regular (site-dilating, usually strided) sparse conv; stores its map under ``indice_key``."""

    def forward(self, x: SparseTensor) -> SparseTensor:
        self._check(x)
        out_coords, kmap, child, shape = strided_conv_sites(x, self.kernel_size, self.stride, self.padding,
                                                            self.dilation)
        if self.indice_key is not None:
            x.cache.shared.indice_keys[self.indice_key] = (x, kmap)
        feats = self._finish(sparse_conv(x.features, self.weight, kmap))
        stride = tuple(a * b for a, b in zip(x.stride, self.stride))
        return SparseTensor(feats, out_coords, stride, child, x.batch_size, shape)


class SparseInverseConv3d(_SparseConvBase):
    """Transposed conv through the map of the ``SparseConv3d`` with the same ``indice_key``.

    Output sites (and stride, cache) are that conv's input sites; with weight ``W[k]`` this layer is
    the adjoint of the strided conv with weight ``W[k].T``.
    """

    def __init__(self, in_channels: int, out_channels: int, kernel_size: IntOr3, indice_key: str = None,
                 bias: bool = False, stride: IntOr3 = 1, padding: IntOr3 = 0, dilation: IntOr3 = 1):
        if indice_key is None:
            raise ValueError("SparseInverseConv3d needs the indice_key of the SparseConv3d it inverts")
        super().__init__(in_channels, out_channels, kernel_size, stride, padding, dilation, bias, indice_key)

    def forward(self, x: SparseTensor) -> SparseTensor:
        self._check(x)
        record = x.cache.shared.indice_keys.get(self.indice_key)
        if record is None:
            raise KeyError(f"SparseInverseConv3d: no SparseConv3d with indice_key={self.indice_key!r} ran "
                           f"earlier in this forward (known: {sorted(x.cache.shared.indice_keys)})")
        source, kmap = record
        if kmap.kernel_volume != self.weight.shape[0]:
            raise ValueError(f"SparseInverseConv3d kernel volume {self.weight.shape[0]} != {kmap.kernel_volume} "
                             f"of the conv stored under {self.indice_key!r}")
        if kmap.n_out != x.num_voxels:
            raise ValueError(f"SparseInverseConv3d({self.indice_key!r}): input has {x.num_voxels} voxels but the "
                             f"stored conv produced {kmap.n_out}")
        feats = self._finish(sparse_conv(x.features, self.weight, kmap, transposed=True))
        return SparseTensor(feats, source.coords, source.stride, source.cache, source.batch_size,
                            source.spatial_shape)


def strided_conv_sites(x: SparseTensor, kernel_size, stride, padding, dilation):
    """Cached ``(out_coords, kmap, child_cache, out_spatial_shape)`` of a strided conv on ``x``'s sites."""
    ks, st, pd, dl = (triple(v) for v in (kernel_size, stride, padding, dilation))

    def build():
        coords, kmap = build_strided_map(x.coords, ks, st, pd, dl, x.spatial_shape)
        shape = conv_output_shape(x.spatial_shape, ks, st, pd, dl) if x.spatial_shape is not None else None
        return coords, kmap, x.cache.child(), shape

    return x.cache.get(("conv", ks, st, pd, dl), build)
