"""Integer voxel coordinates: checks, kernel offsets and downsampling, on the packed keys of
:mod:`lidar3d.ops.voxel_keys`.

A key packs ``(batch, x, y, z)`` into one int64 (16 bits per field, xyz shifted by 2**15) so that
sorting keys sorts voxels by batch, then x, then y, then z, and a fixed neighbour offset
``(dx, dy, dz)`` is one integer added to every key. Neighbour search is therefore a sort plus
``torch.searchsorted`` — never a dense grid sized by the scene.
"""
from __future__ import annotations

from typing import Sequence, Tuple, Union

import torch

from ..ops.voxel_keys import COORD_LIMIT, MAX_BATCH, coord_keys, keys_to_coords, offset_key  # noqa: F401

IntOr3 = Union[int, Sequence[int]]


def triple(value: IntOr3, name: str = "value") -> Tuple[int, int, int]:
    """``3 -> (3, 3, 3)``; a 3-sequence (x, y, z) is returned as a tuple of ints."""
    if isinstance(value, int):
        return (value, value, value)
    value = tuple(int(v) for v in value)
    if len(value) != 3:
        raise ValueError(f"{name} must be an int or 3 ints (x, y, z), got {value}")
    return value


def check_coords(coords: torch.Tensor) -> None:
    """Raise a clear error unless ``coords`` is an integer ``[N, 4]`` tensor within the packable range."""
    if coords.dim() != 2 or coords.shape[1] != 4:
        raise ValueError(f"coords must be [N, 4] (batch, x, y, z), got shape {tuple(coords.shape)}")
    if coords.dtype.is_floating_point or coords.dtype == torch.bool:
        raise TypeError(f"coords must be an integer tensor, got {coords.dtype}")
    if coords.shape[0] == 0:
        return
    lo = coords.min(0).values.tolist()
    hi = coords.max(0).values.tolist()
    if lo[0] < 0 or hi[0] > MAX_BATCH:
        raise ValueError(f"batch indices must lie in [0, {MAX_BATCH}], got [{lo[0]}, {hi[0]}]")
    if min(lo[1:]) < -COORD_LIMIT or max(hi[1:]) > COORD_LIMIT:
        raise ValueError(f"voxel coordinates must lie in [-{COORD_LIMIT}, {COORD_LIMIT}], got "
                         f"min {lo[1:]} max {hi[1:]} (use a coarser voxel size or a smaller range)")


def kernel_offsets(kernel_size: IntOr3, dilation: IntOr3 = 1, device=None) -> torch.Tensor:
    """Offsets ``[K, 3]`` (dx, dy, dz) of a centred odd kernel, lexicographic from -r to r.

    Column ``K // 2`` is the centre; column ``K - 1 - k`` is the mirror ``-offset`` of column ``k``.
    """
    ks = triple(kernel_size, "kernel_size")
    dil = triple(dilation, "dilation")
    if any(k % 2 == 0 for k in ks):
        raise ValueError(f"a centred (submanifold) kernel needs odd sizes, got {ks}")
    axes = [torch.arange(-(k // 2), k // 2 + 1, device=device) * d for k, d in zip(ks, dil)]
    return torch.cartesian_prod(*axes).reshape(-1, 3)


def downsample_coords(coords: torch.Tensor, factor: IntOr3 = 2) -> Tuple[torch.Tensor, torch.Tensor]:
    """Coarse voxel sites of ``coords`` at ``factor`` times the voxel size.

    Args:
        coords: int ``[N, 4]`` (batch, x, y, z).
        factor: int or (fx, fy, fz).
    Returns:
        coarse: int32 ``[M, 4]`` unique ``(batch, floor(x / fx), floor(y / fy), floor(z / fz))`` sorted
            by (batch, x, y, z).
        parent: int64 ``[N]``: row of ``coarse`` that contains point ``i``.
    """
    check_coords(coords)
    f = torch.tensor(triple(factor, "factor"), device=coords.device, dtype=torch.long)
    if (f <= 0).any():
        raise ValueError(f"factor must be positive, got {f.tolist()}")
    c = coords.long()
    coarse = torch.cat([c[:, :1], torch.div(c[:, 1:], f, rounding_mode="floor")], 1)
    keys, parent = torch.unique(coord_keys(coarse), sorted=True, return_inverse=True)
    return keys_to_coords(keys), parent
