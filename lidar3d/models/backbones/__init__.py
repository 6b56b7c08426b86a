"""models/backbones."""
from . import pointnet2, second  # noqa: F401
from . import minkunet  # noqa: F401
from ...sparse import voxel_encoder  # noqa: F401  (registers MeanVFE, VFE)
from . import sparse_encoder, voxelnet  # noqa: F401
