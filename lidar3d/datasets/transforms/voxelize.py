"""Voxelize: group points into a regular grid as a pipeline step (numpy, before collation)."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ...registry import TRANSFORMS


@TRANSFORMS.register()
class Voxelize:
    """Adds ``voxel_coords int32 [V, 3]`` (x, y, z indices), ``voxel_features [V, C]`` (mean of the
    voxel's points), ``voxel_num_points int64 [V]`` and ``point2voxel int64 [N]`` to the sample.

    Points outside ``point_cloud_range`` get ``point2voxel = -1``. With ``max_voxels`` the voxels
    kept are those holding the most points (ties by grid order), so the result is deterministic.
    """

    def __init__(self, voxel_size: Sequence[float], point_cloud_range: Sequence[float],
                 max_voxels: Optional[int] = None):
        self.voxel_size = np.asarray(voxel_size, dtype=np.float64)
        self.range = np.asarray(point_cloud_range, dtype=np.float64)
        self.grid = np.round((self.range[3:] - self.range[:3]) / self.voxel_size).astype(np.int64)
        self.max_voxels = max_voxels

    def __call__(self, sample: dict) -> dict:
        pts = sample["points"]
        idx = np.floor((pts[:, :3] - self.range[:3]) / self.voxel_size).astype(np.int64)
        inside = ((idx >= 0) & (idx < self.grid)).all(axis=1)
        flat = (idx[:, 0] * self.grid[1] + idx[:, 1]) * self.grid[2] + idx[:, 2]
        keys, inverse, counts = np.unique(flat[inside], return_inverse=True, return_counts=True)
        if self.max_voxels is not None and len(keys) > self.max_voxels:
            order = np.argsort(-counts, kind="stable")[:self.max_voxels]
            remap = np.full(len(keys), -1, dtype=np.int64)
            remap[order] = np.arange(len(order))
            keys, counts, inverse = keys[order], counts[order], remap[inverse]
        p2v = np.full(len(pts), -1, dtype=np.int64)
        p2v[inside] = inverse
        valid = p2v >= 0
        feats = np.zeros((len(keys), pts.shape[1]), dtype=np.float64)
        np.add.at(feats, p2v[valid], pts[valid])
        feats /= np.maximum(counts, 1)[:, None]
        coords = np.stack([keys // (self.grid[1] * self.grid[2]), (keys // self.grid[2]) % self.grid[1],
                           keys % self.grid[2]], axis=1)
        sample.update(voxel_coords=coords.astype(np.int32), voxel_features=feats.astype(np.float32),
                      voxel_num_points=counts.astype(np.int64), point2voxel=p2v)
        return sample
