"""VoxelNet: collated points -> voxel feature encoder -> sparse 3D encoder -> BEV -> SECOND -> FPN neck.

One BACKBONES entry that detectors (CenterPoint, SECOND) build from a single config; each part is
its own registered module (``MeanVFE``/``VFE``, ``SparseEncoder``, ``SECOND``, ``SECONDFPN``) and gets its
channels, grid size and range from the part before it, so the config never repeats them.
"""
from __future__ import annotations

from typing import Optional, Sequence

import torch
from torch import nn

from ...registry import BACKBONES, NECKS, build
from ...ops.voxelize import grid_size
from ...ops.batching import infer_batch_size


@BACKBONES.register()
class VoxelNet(nn.Module):
    """``forward(points [N, 4 + C], batch_size) -> [B, out_channels, H, W]`` BEV features.

    ``H, W`` = the BEV grid (y rows, x columns) of ``point_cloud_range`` divided by ``out_stride``
    input voxels; a detector head maps cell ``(iy, ix)`` to metres with ``point_cloud_range`` and the
    map size. Attributes: ``in_channels``, ``out_channels``, ``out_stride``, ``grid_size`` (X, Y, Z), ``voxel_size``,
    ``point_cloud_range``.

    Args:
        in_channels: point columns after the batch index (x, y, z, features...).
        voxel_size: (x, y, z) metres; point_cloud_range: (x0, y0, z0, x1, y1, z1) metres.
        voxel_encoder: BACKBONES config (``MeanVFE`` default or ``VFE``).
        middle_encoder: ``SparseEncoder`` config (``attention=...`` goes here).
        backbone: 2D backbone config (``SECOND``); neck: NECKS config (``SECONDFPN``) or None.
    """

    input_type = "points"

    def __init__(self, in_channels: int, voxel_size: Sequence[float], point_cloud_range: Sequence[float],
                 voxel_encoder: Optional[dict] = None, middle_encoder: Optional[dict] = None,
                 backbone: Optional[dict] = None, neck: Optional[dict] = None):
        super().__init__()

        self.in_channels = int(in_channels)
        self.voxel_size = tuple(float(v) for v in voxel_size)
        self.point_cloud_range = tuple(float(v) for v in point_cloud_range)
        self.grid_size = grid_size(self.voxel_size, self.point_cloud_range)
        self.voxel_encoder = build(voxel_encoder or dict(type="MeanVFE"), BACKBONES, in_channels=in_channels,
                                   voxel_size=self.voxel_size, point_cloud_range=self.point_cloud_range)
        self.middle_encoder = build(middle_encoder or dict(type="SparseEncoder"), BACKBONES,
                                    in_channels=self.voxel_encoder.out_channels, sparse_shape=self.grid_size,
                                    voxel_size=self.voxel_size, point_cloud_range=self.point_cloud_range)
        self.backbone = build(backbone or dict(type="SECOND"), BACKBONES,
                              in_channels=self.middle_encoder.out_channels)
        out_channels, stride = self.backbone.out_channels, self.backbone.strides
        self.neck = None
        if neck is not None:
            self.neck = build(neck, NECKS, in_channels=list(out_channels))
            out_channels = self.neck.out_channels
            stride = [s / u for s, u in zip(stride, self.neck.upsample_strides)]
            if len(set(stride)) != 1:
                raise ValueError(f"VoxelNet: the neck's upsample_strides bring the stages to different "
                                 f"resolutions {stride}")
            self.out_channels = int(out_channels)
        else:
            self.out_channels = int(out_channels[-1])
        self.out_stride = self.middle_encoder.bev_stride * stride[-1]

    def forward(self, points: torch.Tensor, batch_size: Optional[int] = None) -> torch.Tensor:
        batch_size = max(infer_batch_size(points[:, 0], batch_size), 1)   # one BEV map even for no points
        voxels = self.voxel_encoder(points, batch_size)
        bev = self.middle_encoder(voxels)
        feats = self.backbone(bev)
        return self.neck(feats) if self.neck is not None else feats[-1]
