"""SECOND-FPN neck: bring every backbone stage to one resolution and concatenate."""
from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from ...registry import NECKS


@NECKS.register()
class SECONDFPN(nn.Module):
    """Stage ``i`` (``[B, in_channels[i], H_i, W_i]``) is upsampled by ``upsample_strides[i]``
    (transposed conv; a stride below 1 is a strided conv instead), BN + ReLU, then all are concatenated.

    Output: ``[B, sum(out_channels), H_0 * s_0, W_0 * s_0]``; ``out_channels`` is that sum.
    """

    def __init__(self, in_channels: Sequence[int] = (128, 256), out_channels: Sequence[int] = (256, 256),
                 upsample_strides: Sequence[float] = (1, 2)):
        super().__init__()
        if not (len(in_channels) == len(out_channels) == len(upsample_strides)):
            raise ValueError("SECONDFPN: in_channels, out_channels and upsample_strides need one entry per stage")
        self.deblocks = nn.ModuleList()
        for cin, cout, s in zip(in_channels, out_channels, upsample_strides):
            if s >= 1:
                s = int(round(s))
                conv = nn.ConvTranspose2d(cin, cout, s, stride=s, bias=False)
            else:
                k = int(round(1 / s))
                conv = nn.Conv2d(cin, cout, k, stride=k, bias=False)
            self.deblocks.append(nn.Sequential(conv, nn.BatchNorm2d(cout, eps=1e-3, momentum=0.01),
                                               nn.ReLU(inplace=True)))
        self.upsample_strides = list(upsample_strides)
        self.out_channels = int(sum(out_channels))

    def forward(self, feats: Sequence[torch.Tensor]) -> torch.Tensor:
        if len(feats) != len(self.deblocks):
            raise ValueError(f"SECONDFPN: got {len(feats)} maps for {len(self.deblocks)} stages")
        ups = [block(f) for block, f in zip(self.deblocks, feats)]
        shapes = {tuple(u.shape[-2:]) for u in ups}
        if len(shapes) != 1:
            raise ValueError(f"SECONDFPN: upsampled maps disagree in size {sorted(shapes)}; the BEV size "
                             f"must be divisible by the backbone strides")
        return torch.cat(ups, 1)
