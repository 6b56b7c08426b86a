"""Voxelisation of a batch of points: unique voxel coordinates and the point -> voxel index.

``dynamic`` mode keeps every point and reduces point features per voxel (mean or max);
``hard`` mode keeps at most ``max_points`` points per voxel (in input order) and at most
``max_voxels`` voxels per sample (in order of their first point), padded to ``[V, max_points, C]``.
The one out-of-range rule of lidar3d: points outside ``point_cloud_range`` or with a non-finite value
are dropped (``point2voxel = -1``). Without a range (``point_cloud_range=None``, the segmentor's use)
each sample's grid starts at the minimum corner of its own points, so no finite point is dropped.
"""
from __future__ import annotations

from typing import NamedTuple, Optional, Sequence

import torch

from .voxel_keys import coord_keys, keys_to_coords
from .scatter import scatter_max, scatter_mean


class Voxels(NamedTuple):
    """Result of :func:`voxelize` (fields a mode does not produce are None).

    coords: int32 ``[V, 4]`` (batch, x, y, z) voxel indices.
    point2voxel: int64 ``[N]`` row of each input point's voxel, -1 for dropped points.
    features: ``[V, 3 + C]`` mean/max of the points' (x, y, z, features...) (dynamic mode).
    voxels: ``[V, max_points, 3 + C]`` zero-padded points of each voxel (hard mode).
    num_points: int64 ``[V]`` points kept per voxel (both modes).
    grid_size: (X, Y, Z) voxels spanned by ``point_cloud_range`` (None without a range).
    """
    coords: torch.Tensor
    point2voxel: torch.Tensor
    features: Optional[torch.Tensor]
    voxels: Optional[torch.Tensor]
    num_points: torch.Tensor
    grid_size: tuple


def grid_size(voxel_size: Sequence[float], point_cloud_range: Sequence[float]) -> tuple:
    """Voxels per axis ``round((max - min) / size)`` of a range ``(x0, y0, z0, x1, y1, z1)``."""
    if len(voxel_size) != 3 or len(point_cloud_range) != 6:
        raise ValueError(f"voxel_size needs 3 values and point_cloud_range 6, got {list(voxel_size)} and "
                         f"{list(point_cloud_range)}")
    size = [int(round((point_cloud_range[i + 3] - point_cloud_range[i]) / voxel_size[i])) for i in range(3)]
    if min(size) < 1 or min(voxel_size) <= 0:
        raise ValueError(f"empty voxel grid {size} from voxel_size={list(voxel_size)}, range={list(point_cloud_range)}")
    return tuple(size)


def voxelize(points: torch.Tensor, voxel_size: Sequence[float], point_cloud_range: Optional[Sequence[float]],
             mode: str = "dynamic", reduce: str = "mean", max_points: int = 32,
             max_voxels: Optional[int] = None) -> Voxels:
    """Voxelise ``points [N, 4 + C]`` = (batch, x, y, z, features...) in metres.

    Voxel ``(x, y, z)`` index = ``floor((p - origin) / voxel_size)``, ``origin`` = ``range_min`` or,
    without a range, the minimum corner of the sample's points; voxels are sorted by (batch, x, y, z) in
    dynamic mode and by (batch, first point) in hard mode.
    """
    if points.dim() != 2 or points.shape[1] < 4:
        raise ValueError(f"points must be [N, 4 + C] (batch, x, y, z, ...), got shape {tuple(points.shape)}")
    if mode not in ("dynamic", "hard"):
        raise ValueError(f"voxelize mode must be 'dynamic' or 'hard', got {mode!r}")
    if reduce not in ("mean", "max"):
        raise ValueError(f"voxelize reduce must be 'mean' or 'max', got {reduce!r}")
    device = points.device
    n = points.shape[0]
    vs = torch.as_tensor(voxel_size, device=device, dtype=points.dtype)
    xyz = points[:, 1:4]
    finite = torch.isfinite(points).all(1)
    if point_cloud_range is not None:
        size = grid_size(voxel_size, point_cloud_range)
        lo = torch.tensor(point_cloud_range[:3], device=device, dtype=points.dtype)
        cell = torch.floor((xyz - lo) / vs)
        inside = finite & (cell >= 0).all(1) & (cell < torch.tensor(size, device=device, dtype=points.dtype)).all(1)
    else:
        size = None
        b = points[:, 0].long()
        num_samples = int(b.max()) + 1 if n else 0
        big = torch.full((num_samples, 3), float("inf"), dtype=points.dtype, device=device)
        lo = big.scatter_reduce(0, b[:, None].expand(-1, 3), torch.where(finite[:, None], xyz, big[0]),
                                reduce="amin")[b] if n else xyz
        cell = torch.floor((xyz - lo) / vs)
        inside = finite
    keep = torch.nonzero(inside).squeeze(1)
    cell = cell[keep].long()
    batch = points[keep, 0].long()
    feats = points[keep, 1:]
    keys = coord_keys(torch.cat([batch[:, None], cell], 1))
    uniq, inv = torch.unique(keys, sorted=True, return_inverse=True)
    num_vox = uniq.numel()
    point2voxel = torch.full((n,), -1, dtype=torch.long, device=device)
    if mode == "dynamic":
        point2voxel[keep] = inv
        counts = torch.bincount(inv, minlength=num_vox)
        if reduce == "mean":
            vfeat = scatter_mean(feats, inv, num_vox)
        else:
            vfeat = scatter_max(feats, inv, num_vox)[0]
        return Voxels(keys_to_coords(uniq), point2voxel, vfeat, None, counts, size)

    # hard mode: voxels ordered by (batch, first point), at most max_voxels per sample
    m = keep.numel()
    rank_in_input = torch.arange(m, device=device)
    first = torch.full((num_vox,), m, dtype=torch.long, device=device).scatter_reduce(
        0, inv, rank_in_input, reduce="amin", include_self=True)
    vbatch = keys_to_coords(uniq)[:, 0].long()
    vorder = torch.argsort(vbatch * (m + 1) + first)
    if max_voxels is not None:
        sorted_batch = vbatch[vorder]
        starts = torch.searchsorted(sorted_batch, sorted_batch, right=False)
        vorder = vorder[torch.arange(num_vox, device=device) - starts < max_voxels]
    new_id = torch.full((num_vox,), -1, dtype=torch.long, device=device)
    new_id[vorder] = torch.arange(vorder.numel(), device=device)
    pv = new_id[inv]
    # slot of each point among the points of its voxel, in input order
    porder = torch.argsort(pv, stable=True)
    spv = pv[porder]
    slot_sorted = torch.arange(m, device=device) - torch.searchsorted(spv, spv, right=False)
    slot = torch.empty_like(slot_sorted)
    slot[porder] = slot_sorted
    ok = (pv >= 0) & (slot < max_points)
    V = vorder.numel()
    voxels = points.new_zeros((V, max_points, feats.shape[1]))
    voxels[pv[ok], slot[ok]] = feats[ok]
    num_points = torch.bincount(pv[ok], minlength=V)
    point2voxel[keep[ok]] = pv[ok]
    return Voxels(keys_to_coords(uniq[vorder]), point2voxel, None, voxels, num_points, size)
