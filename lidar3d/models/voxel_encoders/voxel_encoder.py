"""Voxel feature encoders: points of a batch -> SparseTensor of voxel features.

* ``MeanVFE``: the mean of each voxel's point features (x, y, z, features...).
* ``VFE``: VoxelNet's learnable encoder — a PointNet over the points of each voxel. Every point
  is augmented with its offset to the voxel's point mean and to the voxel centre; each layer is
  Linear + BatchNorm + ReLU per point followed by a per-voxel max that is concatenated back to
  the points (all but the last layer), the last layer's voxel max is the voxel feature.

Both voxelise internally (``lidar3d.ops.voxelize``; ``mode='hard'`` caps points per voxel and
voxels per sample as in VoxelNet/SECOND) and reduce with scatter ops over ``point2voxel``, so no
padded ``[V, max_points, C]`` tensor is needed.
"""
from __future__ import annotations

from typing import Optional, Sequence

import torch
from torch import nn

from ...ops.scatter import scatter_max, scatter_mean
from ...ops.voxelize import voxelize
from ...registry import BACKBONES
from ...sparse.modules import _batch_norm_features
from ...sparse.sparse_tensor import SparseTensor
from ...ops.batching import infer_batch_size


class _VoxelEncoderBase(nn.Module):
    def __init__(self, voxel_size: Sequence[float], point_cloud_range: Sequence[float], in_channels: int,
                 mode: str, max_points: int, max_voxels: Optional[int]):
        super().__init__()
        if in_channels < 3:
            raise ValueError(f"in_channels counts x, y, z and point features (>= 3), got {in_channels}")
        self.voxel_size = tuple(float(v) for v in voxel_size)
        self.point_cloud_range = tuple(float(v) for v in point_cloud_range)
        self.in_channels = in_channels
        self.mode = mode
        self.max_points = max_points
        self.max_voxels = max_voxels

    def _voxelize(self, points: torch.Tensor):
        if points.dim() != 2 or points.shape[1] != self.in_channels + 1:
            raise ValueError(f"{type(self).__name__}: points must be [N, 1 + {self.in_channels}] "
                             f"(batch, x, y, z, ...), got shape {tuple(points.shape)}")
        res = voxelize(points, self.voxel_size, self.point_cloud_range, mode=self.mode,
                       max_points=self.max_points, max_voxels=self.max_voxels)
        kept = torch.nonzero(res.point2voxel >= 0).squeeze(1)
        return res, kept, res.point2voxel[kept]

    def _output(self, feats, res, points, batch_size):
        return SparseTensor(feats, res.coords, 1, batch_size=infer_batch_size(points[:, 0], batch_size),
                            spatial_shape=res.grid_size)


@BACKBONES.register()
class MeanVFE(_VoxelEncoderBase):
    """Voxel feature = mean of its points' (x, y, z, features...); ``out_channels == in_channels``."""

    def __init__(self, voxel_size: Sequence[float], point_cloud_range: Sequence[float], in_channels: int = 4,
                 mode: str = "dynamic", max_points: int = 32, max_voxels: Optional[int] = None):
        super().__init__(voxel_size, point_cloud_range, in_channels, mode, max_points, max_voxels)
        self.out_channels = in_channels

    def forward(self, points: torch.Tensor, batch_size: Optional[int] = None) -> SparseTensor:
        """``points [N, 1 + in_channels]`` (batch, x, y, z, ...) -> SparseTensor ``[V, in_channels]``."""
        res, kept, pv = self._voxelize(points)
        feats = scatter_mean(points[kept, 1:], pv, res.coords.shape[0])
        return self._output(feats, res, points, batch_size)


@BACKBONES.register()
class VFE(_VoxelEncoderBase):
    """VoxelNet voxel feature encoding (PointNet per voxel); ``out_channels = feat_channels[-1]``."""

    def __init__(self, voxel_size: Sequence[float], point_cloud_range: Sequence[float], in_channels: int = 4,
                 feat_channels: Sequence[int] = (32, 128), with_cluster_center: bool = True,
                 with_voxel_center: bool = True, mode: str = "dynamic", max_points: int = 32,
                 max_voxels: Optional[int] = None):
        super().__init__(voxel_size, point_cloud_range, in_channels, mode, max_points, max_voxels)
        if not feat_channels:
            raise ValueError("VFE needs at least one feat_channels entry")
        self.with_cluster_center = with_cluster_center
        self.with_voxel_center = with_voxel_center
        c = in_channels + 3 * int(with_cluster_center) + 3 * int(with_voxel_center)
        self.linears = nn.ModuleList()
        self.norms = nn.ModuleList()
        for i, out in enumerate(feat_channels):
            last = i == len(feat_channels) - 1
            width = out if last else out // 2  # half the width, doubled by concatenating the voxel max
            if width < 1:
                raise ValueError(f"VFE feat_channels must be >= 2 before the last layer, got {list(feat_channels)}")
            self.linears.append(nn.Linear(c, width, bias=False))
            self.norms.append(nn.BatchNorm1d(width))
            c = 2 * width if not last else width
        self.out_channels = int(feat_channels[-1])

    def forward(self, points: torch.Tensor, batch_size: Optional[int] = None) -> SparseTensor:
        """``points [N, 1 + in_channels]`` (batch, x, y, z, ...) -> SparseTensor ``[V, out_channels]``."""
        res, kept, pv = self._voxelize(points)
        V = res.coords.shape[0]
        x = points[kept, 1:]
        parts = [x]
        xyz = x[:, :3]
        if self.with_cluster_center:
            parts.append(xyz - scatter_mean(xyz, pv, V)[pv])
        if self.with_voxel_center:
            vs = xyz.new_tensor(self.voxel_size)
            lo = xyz.new_tensor(self.point_cloud_range[:3])
            centre = (res.coords[:, 1:].to(xyz.dtype) + 0.5) * vs + lo
            parts.append(xyz - centre[pv])
        h = torch.cat(parts, 1)
        for i, (lin, bn) in enumerate(zip(self.linears, self.norms)):
            h = torch.relu(_batch_norm_features(bn, lin(h)))
            vmax = scatter_max(h, pv, V)[0]
            if i < len(self.linears) - 1:
                h = torch.cat([h, vmax[pv]], 1)
        return self._output(vmax, res, points, batch_size)
