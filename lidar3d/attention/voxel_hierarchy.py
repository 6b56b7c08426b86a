"""Voxel-GHA topology: 3x3x3 windows at every level, 2x2x2 average-pool coarsening, unpooling.

Level 0 holds the input voxels. Level h+1 holds the voxels of level h at twice the voxel size
(``lidar3d.sparse.downsample_coords``); a coarse token averages its <= 8 children (q, k, v and
position) and each child inherits its parent's partial result (unpooling). Windows are found with the
sparse kernel maps (``SparseTensor.neighbors``), so level 0 reuses the map a conv already built when
the tokens came from a SparseTensor.

Stopping rule, per sample: a sample stops at the first level where every one of its tokens lies in
every other's window (per-axis extent <= the window radius), i.e. its local attention at that level is
already exact softmax over the whole sample. Coarsening further would only add the same keys again.
This is the thesis's "until one token is left" without the redundant last levels, and it makes GHA
equal full attention when level 0 already holds the whole sample in one neighbourhood.
"""
from __future__ import annotations

from typing import Optional

import torch

from lidar3d.sparse.coords import downsample_coords
from lidar3d.sparse.sparse_tensor import SparseTensor

from .hierarchy import Hierarchy, Level, mean_by_index


def _window(coords: torch.Tensor, kernel_size: int, sparse=None) -> torch.Tensor:
    if sparse is None:
        sparse = SparseTensor(coords.new_zeros((coords.shape[0], 1), dtype=torch.float32), coords)
    return sparse.neighbors(kernel_size=kernel_size, dilation=1)


def _sample_extent_fits(grid: torch.Tensor, batch: torch.Tensor, num_samples: int, radius: int) -> torch.Tensor:
    """Bool ``[B]``: all tokens of sample b lie within ``radius`` of each other on every axis."""
    idx = batch.unsqueeze(1).expand(-1, 3)
    g = grid.long()
    lo = torch.zeros((num_samples, 3), dtype=torch.long, device=g.device).scatter_reduce(
        0, idx, g, "amin", include_self=False)
    hi = torch.zeros((num_samples, 3), dtype=torch.long, device=g.device).scatter_reduce(
        0, idx, g, "amax", include_self=False)
    return ((hi - lo) <= radius).all(1)


def build_voxel_hierarchy(pos: torch.Tensor, batch: torch.Tensor, grid: torch.Tensor, kernel_size: int = 3,
                          max_levels: Optional[int] = None, sparse=None) -> Hierarchy:
    """Levels of Voxel-GHA for voxel tokens (``grid`` int ``[N, 3]`` at the tokens' resolution).

    ``max_levels=1`` gives local attention's single windowed level. ``sparse`` (optional) is a
    SparseTensor with exactly these coordinates whose cached kernel map level 0 reuses.
    """
    if kernel_size % 2 == 0 or kernel_size < 3:
        raise ValueError(f"GHA/Local voxel windows need an odd kernel_size >= 3, got {kernel_size}")
    radius = kernel_size // 2
    num_samples = int(batch.max().item()) + 1 if batch.numel() else 0
    coords = torch.cat([batch.unsqueeze(1).to(torch.int32), grid.to(torch.int32)], 1)
    pos = pos.detach()
    levels = []
    while True:
        nbr = _window(coords, kernel_size, sparse if not levels else None)
        level = Level(pos, batch, nbr)
        levels.append(level)
        if (max_levels is not None and len(levels) >= max_levels) or len(batch) == 0:
            break
        active = ~_sample_extent_fits(coords[:, 1:], batch, num_samples, radius)[batch]
        if not bool(active.any()):
            break
        act_rows = active.nonzero(as_tuple=True)[0]
        coarse, parent = downsample_coords(coords[act_rows], 2)
        up = torch.full((len(batch),), -1, dtype=torch.long, device=batch.device)
        up[act_rows] = parent
        level.up = up
        pos = mean_by_index(pos[act_rows], parent, coarse.shape[0])
        coords = coarse
        batch = coarse[:, 0].long()
    return Hierarchy(levels)

