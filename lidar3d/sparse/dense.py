"""Sparse -> dense conversion: the full grid and the bird's-eye view (z folded into channels)."""
from __future__ import annotations

from typing import Optional, Sequence

import torch


def _shape(st, spatial_shape: Optional[Sequence[int]]):
    if spatial_shape is None:
        spatial_shape = st.spatial_shape
    if spatial_shape is None:
        if st.num_voxels == 0:
            raise ValueError("dense(): an empty SparseTensor needs spatial_shape")
        spatial_shape = (st.coords[:, 1:].max(0).values + 1).tolist()
    shape = tuple(int(s) for s in spatial_shape)
    if st.num_voxels:
        lo = st.coords[:, 1:].min(0).values.tolist()
        hi = st.coords[:, 1:].max(0).values.tolist()
        if min(lo) < 0 or any(h >= s for h, s in zip(hi, shape)):
            raise ValueError(f"dense(): voxel coordinates span {lo}..{hi}, outside spatial_shape {shape}")
    return shape


def sparse_to_dense(st, spatial_shape=None, channels_first: bool = True) -> torch.Tensor:
    """``[B, C, X, Y, Z]`` (``channels_first``) or ``[B, X, Y, Z, C]`` grid of ``st.features``."""
    X, Y, Z = _shape(st, spatial_shape)
    C = st.features.shape[1]
    grid = st.features.new_zeros((st.batch_size, X, Y, Z, C))
    c = st.coords.long()
    grid[c[:, 0], c[:, 1], c[:, 2], c[:, 3]] = st.features
    return grid.permute(0, 4, 1, 2, 3).contiguous() if channels_first else grid


def sparse_to_bev(st, spatial_shape=None) -> torch.Tensor:
    """``[B, C * Z, Y, X]`` with channel ``c * Z + z``: the dense grid with z folded into channels.

    Returned in channels-last memory layout (``torch.channels_last``), the layout it is built in:
    no transposing copy, and the dense 2D convs after it run faster on CPU in that layout (the
    JRDB CenterPoint BEV network: 600 -> 500 ms on 2 threads).
    """
    X, Y, Z = _shape(st, spatial_shape)
    C = st.features.shape[1]
    bev = st.features.new_zeros((st.batch_size, Y, X, C, Z))
    c = st.coords.long()
    bev[c[:, 0], c[:, 2], c[:, 1], :, c[:, 3]] = st.features
    return bev.reshape(st.batch_size, Y, X, C * Z).permute(0, 3, 1, 2)
