"""SparseTensor: features of active voxels, their integer coordinates, stride, and shared kernel maps."""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import torch

from .coords import IntOr3, check_coords, triple
from .kernel_map import build_submanifold_map
from .kernel_map_cache import KernelMapCache
from .dense import sparse_to_dense
from .dense import sparse_to_bev
from ..ops.batching import infer_batch_size


class SparseTensor:
    """Active voxels of a batch of scenes.

    Args:
        features: float ``[N, C]``.
        coords: int ``[N, 4]`` (batch, x, y, z) voxel indices at this tensor's resolution (stored int32).
        stride: int or (sx, sy, sz): voxel size of this tensor in units of the input voxel size.
        cache: kernel-map cache of this coordinate set; pass one only for tensors with exactly
            these coordinates (``replace_feature`` does it for you).
        batch_size: number of samples; inferred from ``coords`` when None (0 for an empty tensor).
        spatial_shape: optional dense extent (X, Y, Z) of the grid; used by ``dense``/``to_bev`` and
            to clip strided-conv outputs like spconv.
    """

    def __init__(self, features: torch.Tensor, coords: torch.Tensor, stride: IntOr3 = 1,
                 cache: Optional[KernelMapCache] = None, batch_size: Optional[int] = None,
                 spatial_shape: Optional[Sequence[int]] = None):
        if features.dim() != 2:
            raise ValueError(f"features must be [N, C], got shape {tuple(features.shape)}")
        if coords.dim() != 2 or coords.shape[1] != 4:
            raise ValueError(f"coords must be [N, 4] (batch, x, y, z), got shape {tuple(coords.shape)}")
        if features.shape[0] != coords.shape[0]:
            raise ValueError(f"features has {features.shape[0]} rows but coords has {coords.shape[0]}")
        if features.device != coords.device:
            raise ValueError(f"features on {features.device} but coords on {coords.device}")
        if cache is None:
            check_coords(coords)
            cache = KernelMapCache()
        self.features = features
        self.coords = coords if coords.dtype == torch.int32 else coords.int()
        self.stride: Tuple[int, int, int] = triple(stride, "stride")
        self.cache = cache
        self.batch_size = infer_batch_size(self.coords[:, 0], batch_size)
        self.spatial_shape = tuple(int(s) for s in spatial_shape) if spatial_shape is not None else None

    def __repr__(self) -> str:
        return (f"SparseTensor(N={self.num_voxels}, C={self.features.shape[1]}, stride={self.stride}, "
                f"batch_size={self.batch_size}, spatial_shape={self.spatial_shape})")

    @property
    def num_voxels(self) -> int:
        return self.coords.shape[0]

    @property
    def device(self) -> torch.device:
        return self.features.device

    def replace_feature(self, features: torch.Tensor) -> "SparseTensor":
        """Same coordinates (and kernel-map cache) with new features ``[N, C']``."""
        if features.shape[0] != self.coords.shape[0]:
            raise ValueError(f"replace_feature: got {features.shape[0]} rows for {self.coords.shape[0]} voxels")
        return SparseTensor(features, self.coords, self.stride, self.cache, self.batch_size, self.spatial_shape)

    def submanifold_map(self, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1):
        """Cached :class:`KernelMap` of a submanifold conv on these sites."""
        ks, dl = triple(kernel_size, "kernel_size"), triple(dilation, "dilation")
        return self.cache.get(("subm", ks, dl), lambda: build_submanifold_map(self.coords, ks, dl))

    def neighbors(self, kernel_size: IntOr3 = 3, dilation: IntOr3 = 1) -> torch.Tensor:
        """int64 ``[N, K]`` (K = kx*ky*kz): row of the active neighbour at each kernel offset, -1 if none.

        Columns follow offsets (dx, dy, dz) lexicographic from -r to r, so column ``K // 2`` is the
        voxel itself. Cached in the shared kernel-map cache (the same map the convs use).
        """
        return self.submanifold_map(kernel_size, dilation).out_table()

    def dense(self, spatial_shape: Optional[Sequence[int]] = None, channels_first: bool = True) -> torch.Tensor:
        """Dense grid ``[B, C, X, Y, Z]`` (or ``[B, X, Y, Z, C]``); empty voxels are 0.

        ``spatial_shape`` (X, Y, Z) defaults to this tensor's, else to ``coords.max + 1``. Voxels
        outside the shape (or with negative coordinates) raise an error rather than vanish.
        """
        return sparse_to_dense(self, spatial_shape, channels_first)

    def to_bev(self, spatial_shape: Optional[Sequence[int]] = None) -> torch.Tensor:
        """Bird's-eye view ``[B, C * Z, Y, X]``: z folded into channels (channel ``c * Z + z``),
        rows along y and columns along x — the layout SECOND/CenterPoint BEV necks expect."""
        return sparse_to_bev(self, spatial_shape)
