"""MinkUNet: a sparse ResNet encoder and a symmetric decoder with skip connections (MinkowskiEngine).

Layout (strides in input voxels)::

    stem  SubM k=5 -> init_channels                                     stride 1
    enc1..enc4: strided conv k=2 s=2, then ``layers[i]`` BasicBlocks      strides 2, 4, 8, 16
    dec1..dec4: inverse conv k=2 (back to the encoder sites), concat the
                encoder skip of that stride, then ``layers[4 + i]`` blocks  strides 8, 4, 2, 1

``depth`` picks MinkowskiEngine's block counts (14: all 1; 18: all 2; 34: 2, 3, 4, 6, 2, 2, 2, 2) and
``planes`` the eight stage widths (default 32, 64, 128, 256, 256, 128, 96, 96). The output is the
stride-1 SparseTensor on exactly the input sites and rows, ``out_channels = planes[7]``; the class
layer lives in SegHead. ``attention`` (an ATTENTION config, e.g. an ``AttentionBlock`` with GHA) runs
on the decoder output at ``attention_stride`` (thesis: 2 for 5 cm voxels, 4 for 2 cm).
"""
from __future__ import annotations

from typing import Optional, Sequence, Union

import torch
import torch.nn.functional as F
from torch import nn

from ...registry import ATTENTION, BACKBONES, build
from ...sparse.modules import SparseBatchNorm  # safe with 0 or 1 voxels in training
from ...sparse.conv import SparseConv3d, SparseInverseConv3d, SubMConv3d
from ...sparse.row_order import caller_rows, sorted_rows
from ...attention.tokens import Tokens

DEPTHS = {14: (1, 1, 1, 1, 1, 1, 1, 1), 18: (2, 2, 2, 2, 2, 2, 2, 2), 34: (2, 3, 4, 6, 2, 2, 2, 2)}


def _bn(channels: int) -> nn.Module:
    return SparseBatchNorm(channels)


def relu(x):
    return x.replace_feature(F.relu(x.features))


class BasicBlock(nn.Module):
    """Two 3x3x3 submanifold convs with BN, a residual (1x1x1 conv + BN when widths differ), ReLU."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()

        self.conv1 = SubMConv3d(in_channels, out_channels, 3, bias=False)
        self.bn1 = _bn(out_channels)
        self.conv2 = SubMConv3d(out_channels, out_channels, 3, bias=False)
        self.bn2 = _bn(out_channels)
        self.down = None
        if in_channels != out_channels:
            self.down = nn.ModuleList([SubMConv3d(in_channels, out_channels, 1, bias=False),
                                       _bn(out_channels)])

    def forward(self, x):
        out = relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        skip = x if self.down is None else self.down[1](self.down[0](x))
        return out.replace_feature(F.relu(out.features + skip.features))


class Stage(nn.Module):
    """``num_blocks`` BasicBlocks, the first one changing the width."""

    def __init__(self, in_channels: int, out_channels: int, num_blocks: int):
        super().__init__()
        self.blocks = nn.ModuleList(BasicBlock(in_channels if i == 0 else out_channels, out_channels)
                                    for i in range(num_blocks))
        self.out_channels = out_channels if num_blocks else in_channels

    def forward(self, x):
        for block in self.blocks:
            x = block(x)
        return x


@BACKBONES.register()
class MinkUNet(nn.Module):
    """Sparse U-Net (see module docstring).

    Args:
        in_channels: voxel feature channels.
        depth: 14, 18 or 34 (ignored when ``layers`` is given).
        layers: blocks per stage (8 ints), overrides ``depth``.
        planes: widths of the 4 encoder and 4 decoder stages.
        init_channels, stem_kernel: the stem (MinkowskiEngine: 32 channels, kernel 5).
        attention: ATTENTION config run on the decoder output at ``attention_stride`` (1, 2, 4 or 8);
            built with ``in_channels`` = that stage's width.
        voxel_size: metres per input voxel, for the attention tokens' positions (the Segmentor fills it).
    """

    input_type = "sparse"

    def __init__(self, in_channels: int = 3, depth: int = 34, layers: Optional[Sequence[int]] = None,
                 planes: Sequence[int] = (32, 64, 128, 256, 256, 128, 96, 96), init_channels: int = 32,
                 stem_kernel: int = 5, attention: Optional[dict] = None, attention_stride: int = 2,
                 voxel_size: Union[float, Sequence[float]] = 1.0):
        super().__init__()

        if layers is None:
            if depth not in DEPTHS:
                raise ValueError(f"MinkUNet: depth must be one of {sorted(DEPTHS)}, got {depth} "
                                 f"(or give layers=(8 ints))")
            layers = DEPTHS[depth]
        layers, planes = tuple(int(n) for n in layers), tuple(int(p) for p in planes)
        if len(layers) != 8 or len(planes) != 8:
            raise ValueError(f"MinkUNet: layers and planes need 8 entries (4 encoder + 4 decoder stages), "
                             f"got {len(layers)} and {len(planes)}")
        if attention_stride not in (1, 2, 4, 8):
            raise ValueError(f"MinkUNet: attention_stride must be 1, 2, 4 or 8 (a decoder stage), got {attention_stride}")
        self.layers, self.planes = layers, planes
        self.voxel_size = voxel_size
        self.stem = SubMConv3d(in_channels, init_channels, stem_kernel, bias=False)
        self.stem_bn = _bn(init_channels)
        skips = [init_channels]
        c = init_channels
        self.down, self.down_bn, self.enc = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        for i in range(4):
            self.down.append(SparseConv3d(c, c, 2, stride=2, bias=False, indice_key=f"down{i}"))
            self.down_bn.append(_bn(c))
            stage = Stage(c, planes[i], layers[i])
            self.enc.append(stage)
            c = stage.out_channels
            skips.append(c)
        self.up, self.up_bn, self.dec = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        self.dec_strides = []
        for i in range(4):
            self.up.append(SparseInverseConv3d(c, planes[4 + i], 2, bias=False, indice_key=f"down{3 - i}"))
            self.up_bn.append(_bn(planes[4 + i]))
            stage = Stage(planes[4 + i] + skips[3 - i], planes[4 + i], layers[4 + i])
            self.dec.append(stage)
            c = stage.out_channels
            self.dec_strides.append(2 ** (3 - i))
        self.attention_stride = int(attention_stride)
        self.attention = None
        if attention is not None:
            width = self.dec[self.dec_strides.index(self.attention_stride)].out_channels
            self.attention = build(attention, ATTENTION, in_channels=width)
        self.out_channels = c

    def _attend(self, x):
        tokens = Tokens.from_sparse(x, self.voxel_size)
        return x.replace_feature(self.attention(tokens).features)

    def forward(self, x):
        """``SparseTensor`` (stride 1, ``[N, in_channels]``) -> SparseTensor on the same rows, ``[N, out_channels]``.

        Rows in any order: the network runs on them sorted and returns them in the caller's order.
        """
        given = x
        x, order = sorted_rows(x)
        x = relu(self.stem_bn(self.stem(x)))
        skips = [x]
        for down, bn, stage in zip(self.down, self.down_bn, self.enc):
            x = stage(relu(bn(down(x))))
            skips.append(x)
        for i, (up, bn, stage) in enumerate(zip(self.up, self.up_bn, self.dec)):
            skip = skips[3 - i]
            x = relu(bn(up(x)))
            x = stage(x.replace_feature(torch.cat([x.features, skip.features], 1)))
            if self.attention is not None and self.dec_strides[i] == self.attention_stride and x.num_voxels:
                x = self._attend(x)
        return caller_rows(x, given, order)
