"""Surface-like voxel token sets of an exact size, for attention tests and benchmarks.

LiDAR and RGB-D voxels lie on 2D surfaces, which is what makes a 3x3x3 window hold ~9 neighbours and
a 2x2x2 coarsening shrink a level ~4x. This makes such sets without any data: one voxel per (x, y)
column of a wavy height field ``z = A sin(x / w) cos(y / w)``, keeping the ``n`` columns nearest the
centre (a round patch), so the count is exact and the set is connected.
"""
from __future__ import annotations

import math

import torch

from .tokens import Tokens


def surface_voxel_grid(n: int, seed: int = 0) -> torch.Tensor:
    """int32 ``[n, 3]`` unique voxel coordinates on a wavy surface patch."""
    if n < 1:
        raise ValueError(f"need n >= 1 voxels, got {n}")
    gen = torch.Generator().manual_seed(seed)
    half = int(math.ceil(math.sqrt(n / math.pi))) + 2
    ax = torch.arange(-half, half + 1)
    x, y = torch.meshgrid(ax, ax, indexing="ij")
    x, y = x.reshape(-1), y.reshape(-1)
    phase = torch.rand(2, generator=gen) * 2 * math.pi
    wave = 6.0 + 4.0 * torch.rand(1, generator=gen)
    z = torch.round(3.0 * torch.sin(x / wave + phase[0]) * torch.cos(y / wave + phase[1])).long()
    d2 = (x * x + y * y).double() + torch.rand(x.shape, generator=gen, dtype=torch.float64) * 1e-3
    keep = torch.argsort(d2)[:n]
    return torch.stack([x[keep], y[keep], z[keep]], 1).int()


def surface_voxel_tokens(n: int, channels: int, batch_size: int = 1, voxel_size: float = 0.05, seed: int = 0,
                         device=None, dtype=torch.float32) -> Tokens:
    """``batch_size`` samples of ``n`` voxel tokens each, random ``N(0, 1)`` features ``[B n, channels]``."""
    grids = [surface_voxel_grid(n, seed + b) for b in range(batch_size)]
    grid = torch.cat(grids).to(device)
    batch = torch.arange(batch_size, device=device).repeat_interleave(n)
    gen = torch.Generator().manual_seed(seed + 1000)
    feats = torch.randn(batch_size * n, channels, generator=gen, dtype=dtype).to(device)
    pos = (grid.to(dtype) + 0.5) * voxel_size
    return Tokens(feats, pos, batch, grid)
