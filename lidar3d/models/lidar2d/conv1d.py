"""Channels-last 1D convolution (kernel 3, padding 1) + batch norm + LeakyReLU, built on matmuls.

Cutout features are stored as ``[N, L, C]`` (cutouts, positions along the cutout, channels), so each
tap of the kernel is one large GEMM ``[N L, C_in] @ [C_in, C_out]`` and the neighbouring taps are
added with a shift along L. On a CPU this is markedly faster than ``nn.Conv1d`` on ``[N, C, L]`` for
the DROW shapes (many short sequences), and it exports to ONNX as plain MatMul / Slice / Pad ops.
In eval mode the batch norm is folded into the weights on the fly (one small op per layer).
"""
from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F


class ConvBNAct1d(nn.Module):
    """``[N, L, C_in] -> [N, L, C_out]``: conv(k=3, pad=1, no bias) -> BatchNorm -> LeakyReLU(0.1)."""

    def __init__(self, in_channels: int, out_channels: int, negative_slope: float = 0.1):
        super().__init__()
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.negative_slope = negative_slope
        # weight[k] multiplies the input at position l + k - 1.
        self.weight = nn.Parameter(torch.empty(3, in_channels, out_channels))
        # He init with fan_in = 3 * C_in, as nn.Conv1d's weight [C_out, C_in, 3] would get.
        nn.init.kaiming_uniform_(self.weight.data.view(3 * in_channels, out_channels).t(), a=math.sqrt(5))
        self.bn = nn.BatchNorm1d(out_channels)

    def _conv(self, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor = None) -> torch.Tensor:
        n, length, cin = x.shape
        flat = x.reshape(n * length, cin)
        mid = flat @ weight[1] if bias is None else torch.addmm(bias, flat, weight[1])
        mid = mid.view(n, length, -1)
        if length == 1:
            return mid
        # Taps 0 and 2 over all positions (one extra row per cutout, but no copy of a strided slice).
        left = (flat @ weight[0]).view(n, length, -1)[:, :-1]    # input l-1 -> output l
        right = (flat @ weight[2]).view(n, length, -1)[:, 1:]    # input l+1 -> output l
        if torch.onnx.is_in_onnx_export():  # out-of-place form for the exporter
            return mid + F.pad(left, (0, 0, 1, 0)) + F.pad(right, (0, 0, 0, 1))
        mid[:, 1:] += left  # in place: half the memory traffic of padding (addmm's backward needs no output)
        mid[:, :-1] += right
        return mid

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1] != self.in_channels:
            raise ValueError(f"ConvBNAct1d expects {self.in_channels} channels last, got shape {tuple(x.shape)}")
        if self.training:
            y = self._conv(x, self.weight)
            n, length, cout = y.shape
            y = self.bn(y.reshape(n * length, cout)).view(n, length, cout)
        else:
            scale = self.bn.weight / torch.sqrt(self.bn.running_var + self.bn.eps)
            bias = self.bn.bias - self.bn.running_mean * scale
            y = self._conv(x, self.weight * scale, bias)
            if not torch.is_grad_enabled() and not torch.onnx.is_in_onnx_export():
                return F.leaky_relu_(y, self.negative_slope)
        return F.leaky_relu(y, self.negative_slope)

    def flops_per_position(self) -> int:
        """Multiply-adds x 2 per output position (the conv only)."""
        return 2 * 3 * self.in_channels * self.out_channels


def max_pool_length(x: torch.Tensor) -> torch.Tensor:
    """Max-pool ``[N, L, C]`` by 2 along L (an odd last position is dropped)."""
    n, length, c = x.shape
    half = length // 2
    return x[:, : 2 * half].reshape(n, half, 2, c).amax(2)
