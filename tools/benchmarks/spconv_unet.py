"""lidar3d's MinkUNet layout written with spconv 2.x layers: the reference of ``models --vs-spconv``.

Same modules, names and order as ``lidar3d.models.backbones.MinkUNet`` (stem SubM k5, four strided
k2 s2 convs each followed by a stage of BasicBlocks, four inverse convs each followed by a concat
with the encoder skip and a stage), so both networks have the same parameter count and the per-stage
hooks of the benchmark read both alike. Every submanifold conv of one resolution and kernel shares an
``indice_key``, so spconv builds each rulebook once per forward, as lidar3d's map cache does.
spconv is a benchmark-only package (``requirements/bench.txt``), never a dependency.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def _relu_bn(x, bn):
    return x.replace_feature(F.relu(bn(x.features)))


def build_spconv_unet(spconv, in_channels: int, layers, planes, init_channels: int = 32, stem_kernel: int = 5):
    """The spconv U-Net (an ``nn.Module`` taking and returning ``spconv.SparseConvTensor``)."""

    class BasicBlock(nn.Module):
        def __init__(self, cin, cout, level):
            super().__init__()
            self.conv1 = spconv.SubMConv3d(cin, cout, 3, bias=False, indice_key=f"subm{level}")
            self.bn1 = nn.BatchNorm1d(cout)
            self.conv2 = spconv.SubMConv3d(cout, cout, 3, bias=False, indice_key=f"subm{level}")
            self.bn2 = nn.BatchNorm1d(cout)
            self.down = None
            if cin != cout:
                self.down = nn.ModuleList([spconv.SubMConv3d(cin, cout, 1, bias=False, indice_key=f"subm{level}k1"),
                                           nn.BatchNorm1d(cout)])

        def forward(self, x):
            out = _relu_bn(self.conv1(x), self.bn1)
            out = self.conv2(out)
            f = self.bn2(out.features)
            skip = x.features if self.down is None else self.down[1](self.down[0](x).features)
            return out.replace_feature(F.relu(f + skip))

    class Stage(nn.Module):
        def __init__(self, cin, cout, n, level):
            super().__init__()
            self.blocks = nn.ModuleList(BasicBlock(cin if i == 0 else cout, cout, level) for i in range(n))

        def forward(self, x):
            for block in self.blocks:
                x = block(x)
            return x

    class SpconvUNet(nn.Module):
        def __init__(self):
            super().__init__()
            self.stem = spconv.SubMConv3d(in_channels, init_channels, stem_kernel, bias=False, indice_key="stem")
            self.stem_bn = nn.BatchNorm1d(init_channels)
            c, skips = init_channels, [init_channels]
            self.down, self.down_bn, self.enc = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
            for i in range(4):
                self.down.append(spconv.SparseConv3d(c, c, 2, stride=2, bias=False, indice_key=f"down{i}"))
                self.down_bn.append(nn.BatchNorm1d(c))
                self.enc.append(Stage(c, planes[i], layers[i], i + 1))
                c = planes[i]
                skips.append(c)
            self.up, self.up_bn, self.dec = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
            for i in range(4):
                self.up.append(spconv.SparseInverseConv3d(c, planes[4 + i], 2, bias=False, indice_key=f"down{3 - i}"))
                self.up_bn.append(nn.BatchNorm1d(planes[4 + i]))
                self.dec.append(Stage(planes[4 + i] + skips[3 - i], planes[4 + i], layers[4 + i], 3 - i))
                c = planes[4 + i]

        def forward(self, x):
            x = _relu_bn(self.stem(x), self.stem_bn)
            skips = [x]
            for down, bn, stage in zip(self.down, self.down_bn, self.enc):
                x = stage(_relu_bn(down(x), bn))
                skips.append(x)
            for i, (up, bn, stage) in enumerate(zip(self.up, self.up_bn, self.dec)):
                x = _relu_bn(up(x), bn)
                x = stage(x.replace_feature(torch.cat([x.features, skips[3 - i].features], 1)))
            return x

    return SpconvUNet()
