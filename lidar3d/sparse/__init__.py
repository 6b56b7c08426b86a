"""Sparse voxel tensors and convolutions in plain PyTorch (spconv / MinkowskiEngine-style API)."""
from .coords import coord_keys, downsample_coords, kernel_offsets, keys_to_coords  # noqa: F401
from .kernel_map import (KernelMap, SubmanifoldMap, build_strided_map, build_submanifold_map,  # noqa: F401
                         submanifold_table, submanifold_table_t)
from .kernel_map_cache import KernelMapCache  # noqa: F401
from .sparse_tensor import SparseTensor  # noqa: F401
from .conv import SparseConv3d, SparseInverseConv3d, SubMConv3d  # noqa: F401
from .modules import SparseActivation, SparseBatchNorm, SparseReLU, SparseSequential  # noqa: F401
from .pool import (SparseAvgPool3d, SparseGlobalAvgPool, SparseGlobalMaxPool, SparseMaxPool3d,  # noqa: F401
                   SparseUnpool3d, global_pool)
