"""Voxelised surface scenes for the sparse benchmarks and tests: occupancy like a LiDAR / ScanNet room.

A room of side ``L`` voxels: floor, four walls and random spheres, sampled densely enough that
their surfaces are fully covered, then voxelised. ``L`` is chosen from the requested voxel count.
"""
from __future__ import annotations

import math

import torch


def _sphere_points(centres: torch.Tensor, radii: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    counts = (4 * math.pi * radii.pow(2) * 6).long().clamp_min(8)
    c = torch.repeat_interleave(centres, counts, 0)
    r = torch.repeat_interleave(radii, counts, 0)
    v = torch.randn(c.shape, generator=g)
    return c + v / v.norm(dim=1, keepdim=True) * r[:, None]


def surface_voxels(num_voxels: int, batch_size: int = 1, seed: int = 0) -> torch.Tensor:
    """int32 ``[N, 4]`` (batch, x, y, z) unique voxels on surfaces, about ``num_voxels`` in total."""
    g = torch.Generator().manual_seed(seed)
    per = max(1, num_voxels // batch_size)
    side = max(8, int(math.sqrt(per / 2.6)))  # floor + walls + spheres ~ 2.6 L^2 voxels
    out = []
    for b in range(batch_size):
        step = 0.4
        u = torch.arange(0, side, step)
        h = torch.arange(0, side / 3, step)
        fu, fv = torch.meshgrid(u, u, indexing="ij")
        floor = torch.stack([fu.reshape(-1), fv.reshape(-1), torch.zeros(fu.numel())], 1)
        wu, wh = torch.meshgrid(u, h, indexing="ij")
        wu, wh = wu.reshape(-1), wh.reshape(-1)
        zero, far = torch.zeros_like(wu), torch.full_like(wu, side - 1)
        walls = torch.cat([torch.stack([wu, zero, wh], 1), torch.stack([wu, far, wh], 1),
                           torch.stack([zero, wu, wh], 1), torch.stack([far, wu, wh], 1)])
        n_sph = max(1, int(0.6 * side * side / (4 * math.pi * 25)))
        radii = 2 + torch.rand(n_sph, generator=g) * 6
        centres = torch.rand(n_sph, 3, generator=g) * torch.tensor([side, side, side / 3.0])
        pts = torch.cat([floor, walls, _sphere_points(centres, radii, g)])
        pts = pts[(pts >= 0).all(1) & (pts < side).all(1)]
        vox = torch.unique(torch.floor(pts).int(), dim=0)
        out.append(torch.cat([torch.full((len(vox), 1), b, dtype=torch.int32), vox], 1))
    coords = torch.cat(out)
    return coords[torch.randperm(len(coords), generator=g)]
