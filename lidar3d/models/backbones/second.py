"""SECOND 2D backbone: stages of strided 3x3 convs over a bird's-eye-view feature map."""
from __future__ import annotations

from typing import List, Sequence

import torch
from torch import nn

from ...registry import BACKBONES


def conv_bn_relu(cin: int, cout: int, stride: int = 1) -> List[nn.Module]:
    return [nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False),
            nn.BatchNorm2d(cout, eps=1e-3, momentum=0.01), nn.ReLU(inplace=True)]


@BACKBONES.register()
class SECOND(nn.Module):
    """``bev [B, in_channels, H, W]`` -> one map per stage, ``[B, out_channels[i], H / s_i, W / s_i]``.

    Stage ``i`` is a 3x3 conv with stride ``layer_strides[i]`` followed by ``layer_nums[i]`` 3x3 convs
    (each conv + BN + ReLU). ``strides`` (cumulative stride of each output) and ``out_channels`` tell
    the neck what it receives.
    """

    def __init__(self, in_channels: int = 128, out_channels: Sequence[int] = (128, 256),
                 layer_nums: Sequence[int] = (5, 5), layer_strides: Sequence[int] = (1, 2)):
        super().__init__()
        if not (len(out_channels) == len(layer_nums) == len(layer_strides)):
            raise ValueError("SECOND: out_channels, layer_nums and layer_strides need one entry per stage")
        self.stages = nn.ModuleList()
        c = in_channels
        strides, s = [], 1
        for cout, n, stride in zip(out_channels, layer_nums, layer_strides):
            layers = conv_bn_relu(c, cout, stride)
            for _ in range(n):
                layers += conv_bn_relu(cout, cout)
            self.stages.append(nn.Sequential(*layers))
            c = cout
            s *= stride
            strides.append(s)
        self.in_channels = in_channels
        self.out_channels = list(out_channels)
        self.strides = strides

    def forward(self, x: torch.Tensor) -> List[torch.Tensor]:
        outs = []
        for stage in self.stages:
            x = stage(x)
            outs.append(x)
        return outs
