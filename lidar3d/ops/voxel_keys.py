"""Voxel coordinates ``(batch, x, y, z)`` packed into one sortable int64 key, and back.

16 bits per field, x / y / z shifted by 2**15: sorting keys sorts voxels by batch, then x, y, z, and a
fixed neighbour offset is one integer added to every key. Used by voxelisation (``ops``) and by the
sparse kernel maps (``sparse``), which sits above it.
"""
from __future__ import annotations

import torch

_FIELD = 1 << 16
_SHIFT = 1 << 15
#: Voxel coordinates must satisfy ``|x|, |y|, |z| <= COORD_LIMIT`` so that any kernel offset keeps a
#: packed field in range (offsets are at most 2**15 - COORD_LIMIT - 1 voxels).
COORD_LIMIT = (1 << 14) - 1
MAX_BATCH = (1 << 15) - 1


def coord_keys(coords: torch.Tensor) -> torch.Tensor:
    """Pack ``coords [N, 4]`` (batch, x, y, z) into int64 keys ``[N]`` ordered like (b, x, y, z)."""
    c = coords.long()
    keys = torch.add(c[:, 1], c[:, 0], alpha=_FIELD)          # Horner: ((b F + x) F + y) F + z + shifts
    keys = torch.add(c[:, 2], keys, alpha=_FIELD)
    keys = torch.add(c[:, 3], keys, alpha=_FIELD)
    return keys.add_(_SHIFT * (_FIELD * _FIELD + _FIELD + 1))


def keys_to_coords(keys: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`coord_keys`: int64 keys ``[N]`` -> int32 coords ``[N, 4]``."""
    z = keys % _FIELD - _SHIFT
    rest = keys // _FIELD
    y = rest % _FIELD - _SHIFT
    rest = rest // _FIELD
    x = rest % _FIELD - _SHIFT
    b = rest // _FIELD
    return torch.stack([b, x, y, z], 1).int()


def offset_key(dx: int, dy: int, dz: int) -> int:
    """The integer that moves a packed key by the voxel offset ``(dx, dy, dz)``."""
    return (dx * _FIELD + dy) * _FIELD + dz
