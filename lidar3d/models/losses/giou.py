"""GIoU loss for axis-aligned 3D boxes (3DETR)."""
from __future__ import annotations

import torch
from torch import nn

from ...ops.boxes import axis_aligned_giou_3d
from ...registry import LOSSES


@LOSSES.register()
class AxisAlignedGIoULoss3D(nn.Module):
    """Mean of ``1 - GIoU`` between matched ``pred, target [N, 6+]`` (x, y, z, dx, dy, dz); 0 when N == 0."""

    def __init__(self, loss_weight: float = 1.0):
        super().__init__()
        self.loss_weight = float(loss_weight)

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if pred.shape[0] == 0:
            return pred.sum() * 0.0
        return (1 - axis_aligned_giou_3d(pred, target, pairwise=False)).mean() * self.loss_weight
