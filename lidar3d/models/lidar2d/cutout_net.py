"""DROW's 1D CNN over cutouts, split where temporal fusion (sum over T, or SPAAM) happens.

Thesis architecture (default ``channels``): blocks 1->64->64->128, 128->128->256, 256->256->512,
512->256->128 of kernel-3 convs with batch norm and LeakyReLU(0.1); a max-pool by 2 (and dropout)
after every block but the last, then a global average over the cutout. Over 56-point cutouts the
features at the fusion point (after block 2) are ``[N, 14, 256]``. Heads: a person logit and a
2D centre offset (in the point's polar frame, metres) per cutout, plus optionally a BEV box
(log w/w̄, log l/l̄, sin yaw, cos yaw; thesis eq. 6.1).
"""
from __future__ import annotations

from typing import Dict, Sequence, Tuple

import torch
import torch.nn as nn
import torch.nn.functional as F

from .conv1d import ConvBNAct1d, max_pool_length

THESIS_CHANNELS = ((64, 64, 128), (128, 128, 256), (256, 256, 512), (256, 128))


class CutoutNet(nn.Module):
    """``stage_a`` (blocks before fusion) -> fusion (caller's) -> ``stage_b`` -> ``heads``."""

    def __init__(self, num_points: int = 56, channels: Sequence[Sequence[int]] = THESIS_CHANNELS,
                 fuse_after: int = 2, dropout: float = 0.5, box_head: bool = False):
        super().__init__()
        if not 0 < fuse_after < len(channels):
            raise ValueError(f"fuse_after must be in [1, {len(channels) - 1}], got {fuse_after}")
        self.num_points = num_points
        self.fuse_after = fuse_after
        self.dropout = dropout
        blocks, cin = [], 1
        for block in channels:
            layers = []
            for cout in block:
                layers.append(ConvBNAct1d(cin, cout))
                cin = cout
            blocks.append(nn.Sequential(*layers))
        self.blocks = nn.ModuleList(blocks)
        self.out_channels = cin
        self.cls_head = nn.Linear(cin, 1)
        self.reg_head = nn.Linear(cin, 2)
        self.box_head = nn.Linear(cin, 4) if box_head else None
        length = num_points
        for _ in range(fuse_after):
            length //= 2
        if length < 1:
            raise ValueError(f"num_points={num_points} is too short for {fuse_after} pooling steps")
        self.feature_shape: Tuple[int, int] = (length, channels[fuse_after - 1][-1])

    def _run_blocks(self, x: torch.Tensor, start: int, stop: int) -> torch.Tensor:
        for i in range(start, stop):
            x = self.blocks[i](x)
            if i < len(self.blocks) - 1:
                x = max_pool_length(x)
                if self.dropout > 0 and self.training:
                    x = F.dropout(x, self.dropout, training=True)
        return x

    def stage_a(self, cutouts: torch.Tensor) -> torch.Tensor:
        """``cutouts [..., M]`` -> features ``[..., L, C]`` at the fusion point."""
        lead = cutouts.shape[:-1]
        x = cutouts.reshape(-1, cutouts.shape[-1], 1)
        x = self._run_blocks(x, 0, self.fuse_after)
        return x.reshape(*lead, *x.shape[1:])

    def stage_b(self, features: torch.Tensor) -> torch.Tensor:
        """Fused features ``[..., L, C]`` -> pooled ``[..., C_out]``."""
        lead = features.shape[:-2]
        x = features.reshape(-1, *features.shape[-2:])
        x = self._run_blocks(x, self.fuse_after, len(self.blocks)).mean(1)
        return x.reshape(*lead, x.shape[-1])

    def heads(self, pooled: torch.Tensor) -> Dict[str, torch.Tensor]:
        """``pooled [..., C]`` -> ``cls_logits [...]``, ``offsets [..., 2]`` (and ``boxes [..., 4]``)."""
        out = dict(cls_logits=self.cls_head(pooled).squeeze(-1), offsets=self.reg_head(pooled))
        if self.box_head is not None:
            out["boxes"] = self.box_head(pooled)
        return out

    def flops_per_cutout(self) -> Dict[str, int]:
        """FLOPs (2 x multiply-adds) of one cutout through each stage (convs and heads)."""
        length, stages = self.num_points, dict(stage_a=0, stage_b=0)
        for i, block in enumerate(self.blocks):
            key = "stage_a" if i < self.fuse_after else "stage_b"
            stages[key] += sum(layer.flops_per_position() for layer in block) * length
            if i < len(self.blocks) - 1:
                length //= 2
        stages["heads"] = 2 * self.out_channels * (3 + (4 if self.box_head is not None else 0))
        return stages
