"""SECOND / VoxelNet sparse 3D encoder: submanifold stages with strided convs down to a BEV volume.

``SparseTensor`` at stride 1 on a grid of ``sparse_shape`` (X, Y, Z) voxels -> input SubM conv ->
stages (the first conv of every stage but the first is a stride-2 conv with kernel 3, the others
SubM 3x3x3; all conv + BN + ReLU) -> optional attention block on the last stage's voxels (thesis 7.4.2:
GHA at the end of the sparse encoder) -> output conv (kernel 3 and stride 2 along z only) -> ``to_bev``:
``[B, output_channels * Z_out, Y_out, X_out]``. Defaults are MMDetection3D's SECOND/CenterPoint
encoder; paddings are per stage and conv, an int or (px, py, pz).
"""
from __future__ import annotations

from typing import Optional, Sequence, Union

from torch import nn

from ...registry import ATTENTION, BACKBONES, build
from ...sparse.conv import SparseConv3d, SubMConv3d
from ...sparse.kernel_map import conv_output_shape
from ...sparse.modules import SparseBatchNorm, SparseReLU, SparseSequential
from ...sparse.row_order import sorted_rows
from ...sparse import SparseTensor
from ...attention.tokens import Tokens


@BACKBONES.register()
class SparseEncoder(nn.Module):
    """Sparse 3D encoder to a bird's-eye-view map (see module docstring).

    Args:
        in_channels: voxel feature channels.
        sparse_shape: (X, Y, Z) voxels of the grid (the VoxelNet wrapper fills it from the range).
        base_channels: width of the input conv.
        encoder_channels / encoder_paddings: per stage, per conv.
        output_channels: width of the z-strided output conv; ``out_channels = output_channels * Z_out``.
        attention: ATTENTION config (built with ``in_channels`` = last stage width).
        voxel_size, point_cloud_range: place attention tokens in metres.
    """

    def __init__(self, in_channels: int, sparse_shape: Sequence[int], base_channels: int = 16,
                 output_channels: int = 128,
                 encoder_channels: Sequence[Sequence[int]] = ((16,), (32, 32, 32), (64, 64, 64), (64, 64, 64)),
                 encoder_paddings: Sequence[Sequence] = ((1,), (1, 1, 1), (1, 1, 1), ((1, 1, 0), 1, 1)),
                 attention: Optional[dict] = None, voxel_size: Union[float, Sequence[float]] = 1.0,
                 point_cloud_range: Optional[Sequence[float]] = None):
        super().__init__()

        if len(encoder_channels) != len(encoder_paddings) or any(
                len(c) != len(p) for c, p in zip(encoder_channels, encoder_paddings)):
            raise ValueError("SparseEncoder: encoder_channels and encoder_paddings must have the same nesting")
        if len(sparse_shape) != 3:
            raise ValueError(f"SparseEncoder: sparse_shape must be (X, Y, Z), got {sparse_shape}")

        def block(conv, cout):
            return SparseSequential(conv, SparseBatchNorm(cout, eps=1e-3, momentum=0.01), SparseReLU())

        shape = tuple(int(s) for s in sparse_shape)
        self.sparse_shape = shape
        self.conv_input = block(SubMConv3d(in_channels, base_channels, 3), base_channels)
        c = base_channels
        self.stages = nn.ModuleList()
        strides = []
        for i, (chans, pads) in enumerate(zip(encoder_channels, encoder_paddings)):
            layers = []
            for j, (cout, pad) in enumerate(zip(chans, pads)):
                if i > 0 and j == 0:
                    layers.append(block(SparseConv3d(c, cout, 3, stride=2, padding=pad), cout))
                    shape = conv_output_shape(shape, (3, 3, 3), (2, 2, 2), _triple(pad), (1, 1, 1))
                else:
                    layers.append(block(SubMConv3d(c, cout, 3), cout))
                c = cout
            self.stages.append(SparseSequential(*layers))
            strides.append(2 ** i)
        self.attention = build(attention, ATTENTION, in_channels=c) if attention is not None else None
        self.conv_out = block(SparseConv3d(c, output_channels, (1, 1, 3), stride=(1, 1, 2)), output_channels)
        shape = conv_output_shape(shape, (1, 1, 3), (1, 1, 2), (0, 0, 0), (1, 1, 1))
        if min(shape) < 1:
            raise ValueError(f"SparseEncoder: sparse_shape {tuple(sparse_shape)} is too small for "
                             f"{len(encoder_channels) - 1} stride-2 stages and the z output conv")
        self.out_shape = shape                      # (X, Y, Z) of the output volume
        self.stage_strides = strides
        self.bev_stride = 2 ** (len(encoder_channels) - 1)   # input voxels per BEV cell along x and y
        self.out_channels = output_channels * shape[2]
        self.voxel_size = voxel_size
        self.point_cloud_range = point_cloud_range

    def forward(self, x):
        """SparseTensor (stride 1) -> BEV ``[B, out_channels, Y_out, X_out]``."""

        if x.spatial_shape is None:
            x = SparseTensor(x.features, x.coords, x.stride, x.cache, x.batch_size, self.sparse_shape)
        elif tuple(x.spatial_shape) != self.sparse_shape:
            raise ValueError(f"SparseEncoder: input spatial_shape {tuple(x.spatial_shape)} != configured "
                             f"sparse_shape {self.sparse_shape}")
        x = self.conv_input(sorted_rows(x)[0])     # the BEV output does not depend on the row order
        for stage in self.stages:
            x = stage(x)
        if self.attention is not None and x.num_voxels:

            origin = 0.0 if self.point_cloud_range is None else list(self.point_cloud_range[:3])
            x = x.replace_feature(self.attention(Tokens.from_sparse(x, self.voxel_size, origin)).features)
        x = self.conv_out(x)
        return x.to_bev(self.out_shape)


def _triple(v):
    return tuple(int(a) for a in v) if isinstance(v, (list, tuple)) else (int(v),) * 3
