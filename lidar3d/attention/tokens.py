"""Tokens: the set of features an attention block reads and writes (voxels or points, batched).

A token set is flat across the batch, like a SparseTensor: ``batch[i]`` says which sample token ``i``
belongs to, and attention never crosses samples. Voxel tokens carry their integer voxel coordinates
``grid`` (used for 3x3x3 windows and 2x2x2 coarsening); point tokens have ``grid=None`` and use kNN.
"""
from __future__ import annotations

from typing import Optional, Sequence, Union

import torch


class Tokens:
    """``features [N, C]`` (the name SparseTensor uses too), ``pos float [N, 3]`` metres, ``batch Long [N]``, ``grid Int [N, 3]`` or None.

    ``stride`` is the voxel stride of ``grid`` relative to the input voxel size (kept so that a block
    can hand its output back to a SparseTensor at the same resolution).
    """

    def __init__(self, features: torch.Tensor, pos: torch.Tensor, batch: Optional[torch.Tensor] = None,
                 grid: Optional[torch.Tensor] = None, stride: Union[int, Sequence[int]] = 1):
        if features.dim() != 2:
            raise ValueError(f"Tokens.features must be [N, C], got shape {tuple(features.shape)}")
        n = features.shape[0]
        if pos.shape != (n, 3):
            raise ValueError(f"Tokens.pos must be [N={n}, 3] metres, got shape {tuple(pos.shape)}")
        if not pos.dtype.is_floating_point:
            raise TypeError(f"Tokens.pos must be a float tensor (metres), got {pos.dtype}")
        if batch is None:
            batch = torch.zeros(n, dtype=torch.long, device=features.device)
        if batch.shape != (n,):
            raise ValueError(f"Tokens.batch must be [N={n}], got shape {tuple(batch.shape)}")
        if grid is not None:
            if grid.shape != (n, 3):
                raise ValueError(f"Tokens.grid must be [N={n}, 3] integer voxel coords, got {tuple(grid.shape)}")
            if grid.dtype.is_floating_point:
                raise TypeError(f"Tokens.grid must be an integer tensor, got {grid.dtype}")
        self.features = features
        self.pos = pos
        self.batch = batch.long()
        self.grid = grid
        self.stride = stride
        self.sparse = None  # the SparseTensor these voxel tokens came from (its kernel maps are reused)

    def __len__(self) -> int:
        return self.features.shape[0]

    def __repr__(self) -> str:
        kind = "voxel" if self.is_voxel else "point"
        return (f"Tokens({kind}, N={len(self)}, C={self.channels}, batch_size={self.batch_size}, "
                f"stride={self.stride})")

    @property
    def channels(self) -> int:
        return self.features.shape[1]

    @property
    def is_voxel(self) -> bool:
        return self.grid is not None

    @property
    def batch_size(self) -> int:
        return int(self.batch.max().item()) + 1 if len(self) else 0

    @property
    def device(self) -> torch.device:
        return self.features.device

    def replace(self, features: torch.Tensor) -> "Tokens":
        """Same tokens (positions, batch, grid, source SparseTensor) with new features ``[N, C']``."""
        if features.shape[0] != len(self):
            raise ValueError(f"Tokens.replace: got {features.shape[0]} rows for {len(self)} tokens")
        out = Tokens(features, self.pos, self.batch, self.grid, self.stride)
        out.sparse = self.sparse
        return out

    def coords(self) -> torch.Tensor:
        """int32 ``[N, 4]`` (batch, x, y, z) for voxel tokens, as SparseTensor stores them."""
        if self.grid is None:
            raise ValueError("point tokens have no voxel grid (grid=None)")
        return torch.cat([self.batch.unsqueeze(1).to(self.grid.dtype), self.grid], 1).int()

    @classmethod
    def from_points(cls, xyz: torch.Tensor, features: torch.Tensor, batch: Optional[torch.Tensor] = None) -> "Tokens":
        """Point tokens from coordinates ``xyz [N, 3]`` (metres), ``features [N, C]``, ``batch [N]``."""
        return cls(features, xyz, batch, None, 1)

    @classmethod
    def from_sparse(cls, st, voxel_size: Union[float, Sequence[float]], origin: Union[float, Sequence[float]] = 0.0
                    ) -> "Tokens":
        """Voxel tokens from a SparseTensor (``features [N, C]``, ``coords int [N, 4]``, ``stride``).

        ``pos`` is the voxel centre in metres: ``origin + (coords + 0.5) * voxel_size * stride`` when the
        coords are in units of the stride, which is how ``lidar3d.sparse`` stores strided tensors.
        ``voxel_size`` is the *input* (stride-1) voxel size; ``origin`` the metric position of voxel 0
        (e.g. the point-cloud-range minimum).
        """
        coords = st.coords
        features = st.features
        stride = getattr(st, "stride", 1)
        s = torch.as_tensor(stride if not isinstance(stride, int) else [stride] * 3,
                            dtype=features.dtype, device=features.device)
        vs = torch.as_tensor(voxel_size if not isinstance(voxel_size, (int, float)) else [voxel_size] * 3,
                             dtype=features.dtype, device=features.device)
        org = torch.as_tensor(origin if not isinstance(origin, (int, float)) else [origin] * 3,
                              dtype=features.dtype, device=features.device)
        grid = coords[:, 1:].int()
        pos = org + (grid.to(features.dtype) + 0.5) * vs * s
        tokens = cls(features, pos, coords[:, 0].long(), grid, stride)
        tokens.sparse = st
        return tokens

    def to_sparse(self, like=None):
        """A SparseTensor with these features: ``like``'s coordinates, stride and kernel-map cache
        (default: the SparseTensor the tokens came from)."""
        like = like if like is not None else self.sparse
        if like is None:
            raise ValueError("Tokens.to_sparse needs a SparseTensor to copy coordinates from "
                             "(these tokens were not made with Tokens.from_sparse)")
        return like.replace_feature(self.features)
